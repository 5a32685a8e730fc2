# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Real-DDS tests of the comfort node: publisher -> comfort node -> subscriber, every wait bounded.

The node's a_w must equal the core ComfortMeter on the same samples; SEAT of a body IMU that
sees twice the platform's vibration is 2; the action value raises a WARN on
/wbv/comfort/alarms while /diagnostics (graph health) stays OK;
``~/reset`` restarts the exposure; a 50 Hz stream is refused with the reason while the node
keeps running; invalid parameters are refused with a reason.
"""

from __future__ import annotations

import os
import time
from typing import Any, Callable

import numpy as np
import pytest

from conftest import claim_domains

DOMAIN = str(claim_domains())

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from wbv_ros.core.comfort import ComfortMeter  # noqa: E402
from wbv_ros.nodes.comfort import ComfortNode  # noqa: E402
from wbv_ros.nodes.messages import imu_msg  # noqa: E402

pytestmark = pytest.mark.dds

FS = 200.0
T0_NS = 1_700_000_000 * 1_000_000_000
G = np.array([0.0, 0.0, 9.81])
TIMEOUT_S = 10.0


class Graph:
    """The comfort node plus a test node with publishers, subscribers and a reset client."""

    def __init__(self) -> None:
        rclpy.init()
        self.node = ComfortNode(parameter_overrides=[
            Parameter('segments', value=['head', 'sternum']),
            Parameter('publish_period_s', value=0.1),
            Parameter('diagnostics_period_s', value=0.1),
            Parameter('transmissibility.nperseg', value=256),
            Parameter('float_topics', value=['aw_z', 'vector_sum', 'seat_aw_z']),
            Parameter('reset_enabled', value=True), Parameter('exposure.persist', value=False)])
        self.test = rclpy.create_node('wbv_comfort_test')
        qos = QoSProfile(depth=500)
        self.pubs = {name: self.test.create_publisher(Imu, topic, qos) for name, topic in (
            ('platform', '/wbv/platform/imu'), ('head', '/wbv/body/head/imu'),
            ('sternum', '/wbv/body/sternum/imu'),
            ('predicted/head', '/wbv/predicted/head/imu'))}
        self.comfort: list[DiagnosticArray] = []
        self.diags: list[DiagnosticArray] = []
        self.alarms: list[DiagnosticArray] = []
        self.floats: list[float] = []
        self.test.create_subscription(DiagnosticArray, '/wbv/comfort', self.comfort.append, 50)
        self.test.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 50)
        self.test.create_subscription(DiagnosticArray, '/wbv/comfort/alarms',
                                      self.alarms.append, 50)
        self.test.create_subscription(Float64, '/wbv/comfort/platform/aw_z',
                                      lambda m: self.floats.append(m.data), 50)
        self.reset_client = self.test.create_client(Trigger, '/wbv/wbv_comfort/reset')
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.node)
        self.ex.add_node(self.test)
        self.wait_for(lambda: all(p.get_subscription_count() > 0
                                  for p in self.pubs.values()))

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.test.destroy_node()
        rclpy.try_shutdown()

    def wait_for(self, cond: Callable[[], bool], timeout: float = TIMEOUT_S) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.ex.spin_once(timeout_sec=0.02)
        return cond()

    def received(self, name: str) -> int:
        loc = self.node.locations[name]
        return loc.meter.counters.received + len(loc.buf)

    def send(self, streams: dict[str, tuple[np.ndarray, np.ndarray]], batch: int = 40) -> None:
        """Publish every stream in batches, waiting until the node has each batch."""
        n = max(len(t) for t, _ in streams.values())
        for start in range(0, n, batch):
            goal = {}
            for name, (t, acc) in streams.items():
                for k in range(start, min(start + batch, len(t))):
                    self.pubs[name].publish(imu_msg(int(t[k]), acc[k]))
                goal[name] = self.received(name) + len(t[start:start + batch])
            assert self.wait_for(lambda: all(self.received(s) >= g for s, g in goal.items()))

    def latest_status(self, msgs: list[DiagnosticArray], name: str) -> Any:
        for msg in reversed(msgs):
            for st in msg.status:
                if st.name == name:
                    return st
        return None


def values_of(st: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}


@pytest.fixture(scope='module')
def graph() -> Any:
    env = {'ROS_DOMAIN_ID': DOMAIN, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # before rclpy.init: this module's own DDS domain
    try:
        g = Graph()
        yield g
        g.close()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def record(seconds: float, rms: float, seed: int, fs: float = FS, start_s: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(round(seconds * fs))
    t = T0_NS + np.round((start_s + np.arange(n) / fs) * 1e9).astype(np.int64)
    return t, rms * rng.standard_normal((n, 3))


def test_aw_equals_core_meter_and_seat(graph: Graph) -> None:
    t, vib = record(6.0, 0.3, seed=1)
    plat = vib + G
    head = 2.0 * vib + G
    graph.send({'platform': (t, plat), 'head': (t, head), 'predicted/head': (t, head)})
    n_before = len(graph.comfort)
    assert graph.wait_for(lambda: len(graph.comfort) > n_before + 1
                          and graph.latest_status(graph.comfort, 'head') is not None)
    n0, f0 = len(graph.comfort), len(graph.floats)
    graph.node.publish_metrics()  # everything is drained now
    assert graph.wait_for(lambda: len(graph.comfort) > n0 and len(graph.floats) > f0)
    want = ComfortMeter(FS)
    want.update(plat)
    m = want.metrics()
    st = graph.latest_status(graph.comfort, 'platform')
    got = values_of(st)
    for i, a in enumerate('xyz'):
        assert float(got[f'aw_{a}']) == pytest.approx(m.a_w[i], rel=1e-9)
        assert float(got[f'vdv_{a}']) == pytest.approx(m.vdv[i], rel=1e-9)
        assert float(got[f'mtvv_{a}']) == pytest.approx(m.mtvv[i], rel=1e-9)
    assert float(got['vector_sum']) == pytest.approx(m.vector_sum, rel=1e-9)
    assert got['label'] == m.label
    assert float(got['fs_hz']) == FS
    assert int(got['samples']) == len(t)
    head_st = values_of(graph.latest_status(graph.comfort, 'head'))
    pred_st = values_of(graph.latest_status(graph.comfort, 'predicted/head'))
    for vals in (head_st, pred_st):
        for a in 'xyz':
            assert float(vals[f'seat_aw_{a}']) == pytest.approx(2.0, rel=1e-9)
            assert float(vals[f'seat_vdv_{a}']) == pytest.approx(2.0, rel=1e-9)
            wt = float(vals[f'weighted_transmissibility_{a}'])
            assert wt == pytest.approx(2.0, rel=1e-6)
    assert graph.floats[-1] == pytest.approx(m.a_w[2], rel=1e-9)


def test_low_rate_stream_refused_node_keeps_running(graph: Graph) -> None:
    t, vib = record(3.0, 0.3, seed=2, fs=50.0)
    graph.send({'sternum': (t, vib + G)})
    name = 'wbv_comfort: sternum'  # diagnostic_updater's 'node name: task'
    n0 = len(graph.diags)
    assert graph.wait_for(lambda: len(graph.diags) > n0 + 1)
    st = graph.latest_status(graph.diags, name)
    assert st.level == b'\x02'
    assert 'refused' in st.message and 'fs=50' in st.message and 'Wk' in st.message
    assert st.hardware_id == 'imu'  # the sensor's frame_id, not the node name
    comfort = graph.latest_status(graph.comfort, 'sternum')
    assert comfort is not None and 'refused' in comfort.message
    n1 = len(graph.comfort)
    assert graph.wait_for(lambda: len(graph.comfort) > n1)  # still publishing


def test_invalid_parameter_refused_with_reason(graph: Graph) -> None:
    res = graph.node.set_parameters([Parameter('posture', value='sideways')])[0]
    assert not res.successful and 'sideways' in res.reason
    res = graph.node.set_parameters([Parameter('float_topics', value=['aw_q'])])[0]
    assert not res.successful and 'aw_q' in res.reason
    assert graph.node.get_parameter('posture').value == 'seated'


def test_reset_service_then_action_value_warns(graph: Graph) -> None:
    assert graph.wait_for(lambda: graph.reset_client.service_is_ready())
    future = graph.reset_client.call_async(Trigger.Request())
    assert graph.wait_for(future.done)
    assert future.result().success
    loc = graph.node.locations['platform']
    assert loc.meter.counters.received == 0 and loc.values is None
    # A short exposure reference (1 s instead of 8 h) and a vertical 5 Hz sine of a_w ~ 0.37
    # m/s²: after 5 s A(1 s) = 0.37 sqrt(5) ~ 0.83 m/s², above the 0.5 action value, below
    # the 1.15 limit value (and below the 0.8 m/s² comfort warning).
    res = graph.node.set_parameters([Parameter('exposure.reference_s', value=1.0)])[0]
    assert res.successful
    t, vib = record(5.0, 0.0, seed=3, start_s=100.0)
    vib[:, 2] = 0.5 * np.sin(2.0 * np.pi * 5.0 * (t - t[0]) * 1e-9)
    graph.send({'platform': (t, vib + G)})
    # The node has every sample (metered or still buffered) before the message is taken.
    assert graph.wait_for(lambda: graph.received('platform') == t.size)

    def warned() -> bool:
        st = graph.latest_status(graph.alarms, 'platform')
        return st is not None and st.level == b'\x01' and 'action value' in st.message
    assert graph.wait_for(warned)
    alarm = graph.latest_status(graph.alarms, 'platform')
    assert values_of(alarm)['eav_exceeded'] == 'True' and alarm.hardware_id == 'imu'
    # The person's exposure is no system fault: the graph's health stays OK meanwhile.
    n0 = len(graph.diags)
    assert graph.wait_for(lambda: len(graph.diags) > n0 + 1)
    health = graph.latest_status(graph.diags, 'wbv_comfort: platform')
    assert health.level == b'\x00' and 'action value' not in health.message
    graph.node.publish_metrics()  # everything is drained now
    # A timer message published just before may still arrive after this call: wait for the
    # message that holds every sample (the older ones have fewer, and a shorter duration).

    def complete() -> bool:
        st = graph.latest_status(graph.comfort, 'platform')
        return st is not None and values_of(st).get('samples') == str(t.size)
    assert graph.wait_for(complete)
    vals = values_of(graph.latest_status(graph.comfort, 'platform'))
    assert 0.5 < float(vals['a8']) < 1.15
    assert vals['eav_exceeded'] == 'True' and vals['elv_exceeded'] == 'False'
    # The duration is what was metered at that message: its samples over the rate - and,
    # with every sample drained, the whole 5 s.
    assert float(vals['duration_s']) == pytest.approx(int(vals['samples']) / FS, rel=1e-9)
    assert int(vals['samples']) == t.size
