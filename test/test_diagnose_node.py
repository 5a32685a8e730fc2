# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The diagnosis node over real DDS: transmissibility messages in, mismatch alerts out.

Runs on its own ROS_DOMAIN_ID (40-49 by process id) with discovery on this machine only;
every wait is bounded in time.
"""

from __future__ import annotations

import time

import pytest

from conftest import claim_domains

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from wbv_ros.core.fit.synthetic import synthetic_recording  # noqa: E402
from wbv_ros.core.models import build_model  # noqa: E402
from wbv_ros.core.pipeline import summarize  # noqa: E402
from wbv_ros.core.spectral import (  # noqa: E402
    CrossSpectralAccumulator,
    transmissibility,
    WelchConfig,
)
from wbv_ros.nodes.diagnosis import DiagnosisNode  # noqa: E402
from wbv_ros.nodes.messages import summary_msg, transmissibility_msgs  # noqa: E402

pytestmark = pytest.mark.dds
DOMAIN = claim_domains()
NAME = 'supine_planar_rigid'


def _messages(delay_s: float) -> tuple[dict, DiagnosticArray]:
    truth = build_model(NAME, overrides={'delay_s': delay_s})
    u, y, ins, outs = synthetic_recording(truth, 90.0, 100.0, seed=2, output_noise=0.3)
    cfg = WelchConfig(fs=100.0, nperseg=256, noverlap=128)
    acc = CrossSpectralAccumulator(cfg, u.shape[1], y.shape[1])
    acc.push(u, y)
    tr = transmissibility(acc.estimate(), ins, outs)
    return transmissibility_msgs(tr), summary_msg(summarize(tr, (0.5, 20.0)), tr.n_averages,
                                                  1_700_000_000 * 10 ** 9, 'test')


def _run(ros, delay_s: float) -> DiagnosticArray:
    node = DiagnosisNode(context=ros, parameter_overrides=[
        Parameter('model', value=NAME), Parameter('nperseg', value=256),
        Parameter('diagnostics_period_s', value=0.2)])
    src = rclpy.create_node('tr_source', context=ros)
    sink = rclpy.create_node('sink', context=ros)
    qos = QoSProfile(depth=10)
    pubs = {k: src.create_publisher(Float64MultiArray, f'/wbv/transmissibility/{k}', qos)
            for k in ('frequency', 'h1', 'h2', 'coherence', 'multiple_coherence')}
    summ = src.create_publisher(DiagnosticArray, '/wbv/transmissibility/summary', qos)
    got: list[DiagnosticArray] = []
    health: list[DiagnosticArray] = []
    sink.create_subscription(DiagnosticArray, '/wbv/diagnosis', got.append, qos)
    sink.create_subscription(DiagnosticArray, '/diagnostics', health.append, qos)
    ex = SingleThreadedExecutor(context=ros)
    for n in (node, src, sink):
        ex.add_node(n)
    msgs, summary = _messages(delay_s)
    deadline = time.monotonic() + 20.0
    try:
        while time.monotonic() < deadline and not (got and health and node.checks):
            if summ.get_subscription_count() and not node.checks:
                for k, m in msgs.items():
                    pubs[k].publish(m)
                summ.publish(summary)
            ex.spin_once(timeout_sec=0.05)
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown()
        for n in (node, src, sink):
            n.destroy_node()
    assert got, 'no diagnosis message within 20 s'
    assert any(st.name.startswith('wbv_diagnosis') for h in health for st in h.status)
    return got[-1]


def test_node_alerts_on_a_delay_and_is_quiet_on_the_model(ros) -> None:
    bad = _run(ros, 0.015)
    assert bad.status and all(st.level == b'\x01' for st in bad.status)
    assert any('phase mismatch' in st.message for st in bad.status)
    good = _run(ros, 0.0)
    assert len(good.status) == 1 and good.status[0].level == b'\x00'
    assert good.status[0].message == 'model explains the live data'
