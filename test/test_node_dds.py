# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The transmissibility node over real DDS: in-process, across processes, fed by ``play``.

Each test runs on its own ROS_DOMAIN_ID with discovery on this machine only, and every wait
is bounded.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys

import numpy as np
import pytest

from conftest import claim_domains, dds_env, REPO, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import (  # noqa: E402
    Parameter as ParameterMsg,
    ParameterType,
    ParameterValue,
)
from rcl_interfaces.srv import SetParameters  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline  # noqa: E402
from wbv_ros.core.rig import record, RigConfig  # noqa: E402
from wbv_ros.nodes.messages import from_multiarray, imu_msg  # noqa: E402
from wbv_ros.offline.analyze import feed  # noqa: E402
from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag  # noqa: E402

# Concurrent runs of this suite on one machine must not hear each other: a domain per process.
DOMAIN = claim_domains(4)


def _h1_from_msg(msg: Float64MultiArray) -> np.ndarray:
    a = from_multiarray(msg)  # [channel, frequency, re_im]
    return a[..., 0] + 1j * a[..., 1]


def _offline_h1(tr) -> np.ndarray:
    nf, q, p = tr.h1.shape
    return tr.h1.transpose(1, 2, 0).reshape(q * p, nf)


def test_publisher_to_node_to_subscriber_in_process(ros):
    from rclpy.executors import SingleThreadedExecutor

    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    rec = record(RigConfig(seed=5, segments=('head',), body=(RigConfig().body[0],)), 14.0,
                 start_ns=1_700_000_000 * 10 ** 9)
    qos = [rclpy.parameter.Parameter(f'qos_overrides.{t}.subscription.{k}', value=v)
           for t in default_topics(['head']).values()
           for k, v in (('reliability', 'reliable'), ('depth', 10000))]
    node = TransmissibilityNode(context=ros, parameter_overrides=[
        rclpy.parameter.Parameter('segments', value=['head']),
        rclpy.parameter.Parameter('welch.nperseg', value=256),
        rclpy.parameter.Parameter('publish_period_s', value=0.0)] + qos)
    peer = rclpy.create_node('test_peer', context=ros)
    pubs = {n: peer.create_publisher(Imu, t, 1000) for n, t in
            default_topics(['head']).items()}
    got: list = []
    h1s: list = []
    peer.create_subscription(DiagnosticArray, '/wbv/transmissibility/summary', got.append, 10)
    peer.create_subscription(Float64MultiArray, '/wbv/transmissibility/h1', h1s.append, 10)
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    ex.add_node(peer)
    try:
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()),
                          10.0)
        # Interleave the streams in stamp order, as sensors would deliver them.
        order = sorted(((int(t), n, i) for n, c in rec.items() for i, t in enumerate(c.t_ns)))
        for k, (_, name, i) in enumerate(order):
            pubs[name].publish(imu_msg(int(rec[name].t_ns[i]), rec[name].acc[i]))
            if k % 50 == 49:
                for _ in range(60):  # one callback per spin_once
                    ex.spin_once(timeout_sec=0)
        ref = TransmissibilityPipeline(node.config)
        feed(ref, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
        want = ref.n_averages
        assert want >= 10

        def done() -> bool:
            return bool(got) and float(got[-1].status[0].values[3].value) == want
        assert spin_until(ex, done, 20.0), (len(got), node.pipeline.health())
        assert spin_until(ex, lambda: len(h1s) >= len(got), 5.0)
        h = node.pipeline.health()['streams']
        assert h['platform']['received'] == rec['platform'].t_ns.size  # nothing lost
        np.testing.assert_allclose(_h1_from_msg(h1s[-1]), _offline_h1(ref.estimate()),
                                   rtol=1e-9, atol=1e-12)
        names = [s.name for s in got[-1].status]
        assert names[:3] == ['head.x/platform.x', 'head.x/platform.y', 'head.x/platform.z']
    finally:
        node.destroy_node()
        peer.destroy_node()


def _start_node(params_file: Path, domain: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.nodes.transmissibility', '--ros-args',
         '--params-file', str(params_file), *extra],
        env=dds_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=REPO)


def _stop(proc: subprocess.Popen) -> tuple[str, str]:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            return proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
    return proc.communicate(timeout=10)


def test_node_runs_with_params_file_and_rejects_invalid_values(tmp_path):
    domain = DOMAIN + 1
    proc = _start_node(REPO / 'config' / 'transmissibility.yaml', domain)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_param_client', context=context)
    try:
        client = node.create_client(SetParameters, '/wbv/wbv_transmissibility/set_parameters')
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(node)
        assert spin_until(ex, client.service_is_ready, 30.0), _stop(proc)

        def set_param(name: str, value: ParameterValue):
            fut = client.call_async(SetParameters.Request(
                parameters=[ParameterMsg(name=name, value=value)]))
            assert spin_until(ex, fut.done, 10.0)
            return fut.result().results[0]
        bad = set_param('welch.overlap', ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                        double_value=0.99))
        assert not bad.successful and 'welch.overlap' in bad.reason
        bad = set_param('band_hz', ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                                                  double_array_value=[5.0, 200.0]))
        assert not bad.successful and 'Nyquist' in bad.reason
        bad = set_param('welch.window', ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                       string_value='nonsense'))
        assert not bad.successful and 'window' in bad.reason
        good = set_param('welch.nperseg', ParameterValue(
            type=ParameterType.PARAMETER_INTEGER, integer_value=512))
        assert good.successful, good.reason
        assert proc.poll() is None
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        _stop(proc)


def test_invalid_params_file_refused_at_start_up(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    fs_hz: 200.0\n    welch:\n'
                   '      nperseg: 1024\n      detrend: quadratic\n')
    proc = _start_node(bad, DOMAIN + 2)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        out, err = _stop(proc)
        pytest.fail('node did not refuse the invalid parameter file')
    assert proc.returncode == 2
    assert 'detrend' in err and 'quadratic' in err


def test_live_node_fed_by_play_equals_offline_analysis(tmp_path):
    """``wbv-ros play`` → node in its own process → same H1 as ``analyze`` (1e-9)."""
    domain = DOMAIN + 3
    cfg = RigConfig(seed=8)
    rec = record(cfg, 16.0, start_ns=1_700_000_000 * 10 ** 9)
    topics = default_topics(cfg.segments)
    bag = write_imu_bag(tmp_path / 'run', {topics[n]: ImuSeries(c.t_ns, c.acc)
                                           for n, c in rec.items()}, storage='mcap')
    params = tmp_path / 'p.yaml'
    qos = ''.join(f'      {t}:\n        subscription:\n          reliability: reliable\n'
                  f'          depth: 5000\n' for t in topics.values())
    params.write_text('/**:\n  ros__parameters:\n    fs_hz: 200.0\n    publish_period_s: 0.0\n'
                      '    welch:\n      nperseg: 512\n    qos_overrides:\n' + qos)
    proc = _start_node(params, domain)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('test_play_listener', context=context)
    got: list = []
    h1s: list = []
    node.create_subscription(DiagnosticArray, '/wbv/transmissibility/summary', got.append, 50)
    node.create_subscription(Float64MultiArray, '/wbv/transmissibility/h1', h1s.append, 50)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    player = None
    try:
        assert spin_until(ex, lambda: node.count_publishers('/wbv/transmissibility/h1') > 0,
                          30.0), _stop(proc)
        player = subprocess.Popen(
            [sys.executable, '-m', 'wbv_ros.cli', 'play', str(bag), '--rate', '2',
             '--reliable', '--wait-subscribers', '20'], env=dds_env(domain),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        ref = TransmissibilityPipeline(PipelineConfig(fs=200.0, nperseg=512, noverlap=256))
        feed(ref, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
        want = ref.n_averages

        def done() -> bool:
            return bool(got) and float(got[-1].status[0].values[3].value) >= want
        ok = spin_until(ex, done, 60.0)
        assert player.wait(timeout=30) == 0, player.communicate()
        assert ok, (len(got), got[-1].status[0].values[3].value if got else None)
        assert spin_until(ex, lambda: len(h1s) >= len(got), 5.0)
        np.testing.assert_allclose(_h1_from_msg(h1s[-1]), _offline_h1(ref.estimate()),
                                   rtol=1e-9, atol=1e-12)
    finally:
        if player is not None and player.poll() is None:
            player.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        _stop(proc)


@pytest.mark.parametrize('frame', ['', 'a', 'imu', 'head_imu', 'x' * 13])
def test_imu_sample_reads_rclpy_serialized_messages(frame):
    from rclpy.serialization import serialize_message

    from wbv_ros.nodes.messages import imu_sample
    msg = imu_msg(1_700_000_123_456_789_012, (0.25, -1.5, 9.80665), frame)
    msg.angular_velocity.x = 7.0  # other fields must not leak into the pick
    msg.orientation.w = 1.0
    t, x, y, z = imu_sample(serialize_message(msg))
    assert (t, x, y, z) == (1_700_000_123_456_789_012, 0.25, -1.5, 9.80665)
