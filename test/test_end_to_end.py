# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
From recordings to a live prediction: simulate → identify → model → prediction node over DDS.

The identified model file is what the prediction node runs as it comes out (issue 5).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import claim_domains, dds_env

rclpy = pytest.importorskip('rclpy')

from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.nodes.messages import imu_msg  # noqa: E402

DOMAIN = claim_domains()


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'wbv_ros.cli', *args],
                          capture_output=True, text=True, timeout=300)


def test_simulate_identify_model_and_predict_live(tmp_path):
    bags = []
    for seed, (mass, height) in enumerate(((72.0, 1.74), (81.0, 1.82)), start=1):
        bag = tmp_path / f'subject{seed}'
        r = _cli('simulate', 'supine_planar_litter', '--out', str(bag), '--duration', '40',
                 '--seed', str(seed), '--mass', str(mass), '--height', str(height))
        assert r.returncode == 0, r.stderr
        bags.append(str(bag))
    out = tmp_path / 'litter_fit.yaml'
    r = _cli('identify', *bags, '--model', 'supine_planar_litter', '--out', str(out),
             '--json', str(tmp_path / 'fit.json'), '--quiet')
    assert r.returncode == 0, r.stderr
    fit = json.loads((tmp_path / 'fit.json').read_text())
    assert fit  # the identification document was written
    r = _cli('model', str(out), '--json', str(tmp_path / 'model.json'), '--quiet')
    assert r.returncode == 0, r.stderr
    model = json.loads((tmp_path / 'model.json').read_text())
    assert model['stable'] is True
    sternum = next(c for c in model['channels'] if c['output'] == 'sternum.z')
    assert sternum['peaks'][0]['frequency_hz'] == pytest.approx(5.5, abs=0.3)

    proc = subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.nodes.prediction', '--ros-args', '-p',
         f'model:={out}'], env=dds_env(DOMAIN), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('e2e_peer', context=context)
    got: list = []
    node.create_subscription(Imu, '/wbv/predicted/sternum/imu', got.append, 1000)
    pub = node.create_publisher(Imu, '/wbv/platform/imu', 1000)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.communicate()
        assert pub.get_subscription_count() > 0
        t0 = 1_700_000_000 * 10 ** 9
        rng = np.random.default_rng(0)
        for i in range(600):
            acc = (0.0, 0.0, 9.80665 + 0.3 * rng.standard_normal())
            pub.publish(imu_msg(t0 + i * 5_000_000, acc))
            ex.spin_once(timeout_sec=0.0)
            time.sleep(0.002)
        deadline = time.monotonic() + 30
        while len(got) < 400 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        assert len(got) >= 400, (len(got), proc.poll())
        z = np.array([m.linear_acceleration.z for m in got])
        assert np.all(np.isfinite(z))
        assert abs(np.mean(z) - 9.80665) < 0.2  # |H(0)| = 1: gravity passes through
        assert got[0].header.stamp.sec == 1_700_000_000
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
