# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Real-DDS tests of the comfort node as a shift-long meter.

* one IMU: ``segments: []`` meters the platform alone; clipped samples mark overload z;
* a prediction with NaN on x and y (a vertical-only model) is metered on z, and says so;
* the exposure record: a restarted node continues the shift (A(8) from the energy sum, VDV
  from the fourth-power sum of the two runs); a corrupt record is reported and ignored;
* ``~/reset`` exists only with ``reset_enabled``.

Truth of each run: a 7.943 Hz vertical sine, whose Wk factor is 1.037 (ISO 8041-1 Annex B),
so a_w = A / sqrt(2) * 1.037; the combination formulas are written out here.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conftest import claim_domains, spin_until

DOMAIN = claim_domains()

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.core.align import SATURATION_MPS2  # noqa: E402
from wbv_ros.nodes.comfort import ComfortNode  # noqa: E402
from wbv_ros.nodes.messages import imu_msg  # noqa: E402

pytestmark = pytest.mark.dds

FS = 200.0
F_SINE = 10 ** 0.9  # 7.943 Hz, an exact one-third-octave centre
WK = 1.037  # ISO 8041-1 Annex B, Wk at 7.943 Hz
T0_NS = 1_700_000_000 * 1_000_000_000


class Rig:
    """A comfort node and a peer that publishes IMU samples and records the outputs."""

    def __init__(self, context: Any, **params: Any) -> None:
        base = {'publish_period_s': 0.1, 'diagnostics_period_s': 0.1,
                'transmissibility.enabled': False, 'exposure.persist': False}
        base.update(params)
        overrides = [Parameter(k, Parameter.Type.STRING_ARRAY, v) if k == 'segments'
                     else Parameter(k, value=v) for k, v in base.items()]
        self.node = ComfortNode(context=context, parameter_overrides=overrides)
        self.peer = rclpy.create_node('comfort_exposure_peer', context=context)
        qos = QoSProfile(depth=1000)
        self.pubs = {'platform': self.peer.create_publisher(Imu, '/wbv/platform/imu', qos),
                     'predicted/head': self.peer.create_publisher(
                         Imu, '/wbv/predicted/head/imu', qos)}
        self.comfort: list[DiagnosticArray] = []
        self.diags: list[DiagnosticArray] = []
        self.peer.create_subscription(DiagnosticArray, '/wbv/comfort', self.comfort.append, 50)
        self.peer.create_subscription(DiagnosticArray, '/diagnostics', self.diags.append, 50)
        self.ex = SingleThreadedExecutor(context=context)
        self.ex.add_node(self.node)
        self.ex.add_node(self.peer)

    def wait(self, cond: Any, timeout: float = 10.0) -> bool:
        return spin_until(self.ex, cond, timeout)

    def received(self, name: str) -> int:
        loc = self.node.locations[name]
        return loc.meter.counters.received + len(loc.buf)

    def send(self, name: str, t: np.ndarray, acc: np.ndarray) -> None:
        pub = self.pubs[name]
        assert self.wait(lambda: pub.get_subscription_count() > 0)
        goal = self.received(name)
        for start in range(0, t.size, 100):
            for k in range(start, min(start + 100, t.size)):
                pub.publish(imu_msg(int(t[k]), acc[k]))
            goal += min(100, t.size - start)
            assert self.wait(lambda: self.received(name) >= goal)

    def latest(self, name: str) -> dict[str, str] | None:
        for msg in reversed(self.comfort):
            for st in msg.status:
                if st.name == name:
                    return {kv.key: kv.value for kv in st.values} | {'_message': st.message}
        return None

    def values(self, name: str, samples: int) -> dict[str, str]:
        """
        Values of ``name`` from the /wbv/comfort message that has metered ``samples``.

        Every sample has reached the node (``send``); a timer message published before the
        last drain may still be in flight, so wait for the one with all of them.
        """
        self.node.publish_metrics()

        def complete() -> bool:
            v = self.latest(name)
            return v is not None and v.get('samples') == str(samples)
        assert self.wait(complete), self.latest(name)
        v = self.latest(name)
        assert v is not None
        return v

    def node_status(self) -> Any:
        name = f'{self.node.get_name()}: node'  # diagnostic_updater naming
        n0 = len(self.diags)
        assert self.wait(lambda: len(self.diags) > n0)
        for msg in reversed(self.diags):
            for st in msg.status:
                if st.name == name:
                    return st
        raise AssertionError('no node status')

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()


def sine(seconds: float, amplitude: float, start_s: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(round(seconds * FS))
    ts = start_s + np.arange(n) / FS
    acc = np.zeros((n, 3))
    acc[:, 2] = 9.81 + amplitude * np.sin(2 * np.pi * F_SINE * ts)
    return T0_NS + np.round(ts * 1e9).astype(np.int64), acc


def test_one_imu_node_meters_the_platform_and_marks_overload(ros: Any) -> None:
    rig = Rig(ros, segments=[])
    try:
        assert list(rig.node.locations) == ['platform']
        t, acc = sine(6.0, 1.0, 0.0)
        acc[[700, 701], 2] = SATURATION_MPS2  # two clipped samples
        rig.send('platform', t, acc)
        v = rig.values('platform', t.size - 2)  # the clipped ones left out
        assert float(v['aw_z']) == pytest.approx(WK / math.sqrt(2), rel=0.02)
        assert v['overload'] == 'z' and v['overload_z'] == 'True'
        assert v['overload_x'] == 'False' and 'overload z (ISO 8041-1)' in v['_message']
        assert rig.node._reset_srv is None  # reset_enabled defaults to false
        me = rig.node.get_fully_qualified_name()
        assert rig.wait(lambda: f'{me}/get_parameters' in
                        {n for n, _ in rig.peer.get_service_names_and_types()})
        names = {n for n, _ in rig.peer.get_service_names_and_types()}
        assert f'{me}/reset' not in names
    finally:
        rig.close()


def test_prediction_with_nan_axes_metered_on_its_finite_axis(ros: Any) -> None:
    rig = Rig(ros, segments=['head'], reset_enabled=True)
    try:
        assert rig.node._reset_srv is not None
        t, acc = sine(6.0, 0.5, 0.0)
        acc[:, :2] = np.nan  # the model predicts z only
        rig.send('predicted/head', t, acc)
        v = rig.values('predicted/head', t.size)
        assert v['axes'] == 'z' and v['aw_x'] == 'nan' and v['aw_y'] == 'nan'
        assert float(v['aw_z']) == pytest.approx(0.5 * WK / math.sqrt(2), rel=0.02)
        assert 'metering z (no x, y in the prediction)' in v['_message']
    finally:
        rig.close()


def _expected(runs: list[tuple[float, float]]) -> tuple[float, float]:
    """A(8) and VDV of sine runs (amplitude, seconds) combined as ISO 2631-1 does."""
    aw = [(a * WK / math.sqrt(2), s) for a, s in runs]
    a8 = math.sqrt(sum(x * x * s for x, s in aw) / 28800.0)  # energy sum, z: k = 1
    # VDV of a sine: (integral a^4 dt)^(1/4) = a_peak (3 T / 8)^(1/4)
    vdv = sum((a * WK) ** 4 * 3.0 * s / 8.0 for a, s in runs) ** 0.25
    return a8, vdv


def test_exposure_record_survives_a_restart(ros: Any, tmp_path: Path) -> None:
    state = tmp_path / 'shift.json'
    params = {'segments': [], 'exposure.persist': True, 'exposure.state_file': str(state)}
    rig = Rig(ros, **params)
    try:
        t, acc = sine(6.0, 1.0, 0.0)
        rig.send('platform', t, acc)
        first = rig.values('platform', t.size)
    finally:
        rig.close()  # writes the record at shutdown
    doc = json.loads(state.read_text())
    assert doc['schema'] == 'wbv_ros.exposure_record/1'
    assert len(doc['locations']['platform']) == 1
    rig = Rig(ros, **params)
    try:
        st = rig.node_status()
        assert 'continued' in st.message and st.level == b'\x00'
        t, acc = sine(4.0, 2.0, 100.0)
        rig.send('platform', t, acc)
        v = rig.values('platform', t.size)
        a8, vdv = _expected([(1.0, 6.0), (2.0, 4.0)])
        assert int(v['exposure_parts']) == 2
        assert float(v['duration_s']) == pytest.approx(10.0)
        assert float(v['exposure_duration_s']) == pytest.approx(10.0)
        assert float(v['a8']) == pytest.approx(a8, rel=0.03)
        assert float(v['vdv_z']) == pytest.approx(vdv, rel=0.03)
        assert float(v['a8']) > float(first['a8'])
    finally:
        rig.close()
    assert len(json.loads(state.read_text())['locations']['platform']) == 2


def test_corrupt_exposure_record_reported_and_ignored(ros: Any, tmp_path: Path) -> None:
    state = tmp_path / 'shift.json'
    state.write_text('{"schema": "wbv_ros.exposure_record/1", "locations": {"platform": [{')
    rig = Rig(ros, segments=[], **{'exposure.persist': True,
                                   'exposure.state_file': str(state)})
    try:
        st = rig.node_status()
        assert st.level == b'\x01' and 'not JSON' in st.message and 'ignored' in st.message
        assert (tmp_path / 'shift.json.corrupt').exists()  # kept for whoever looks into it
        t, acc = sine(3.0, 1.0, 0.0)
        rig.send('platform', t, acc)
        v = rig.values('platform', t.size)
        assert int(v['exposure_parts']) == 1
        assert float(v['duration_s']) == pytest.approx(3.0)
    finally:
        rig.close()
    assert json.loads(state.read_text())['locations']['platform'][0]['duration_s'] == \
        pytest.approx(3.0)


def test_demo_flags_column_shows_node_flags() -> None:
    from wbv_ros.core.comfort import ComfortMeter, location_values
    from wbv_ros.nodes.demo import _flags
    t, acc = sine(12.0, 0.2, 0.0)
    acc[1200:1210, 2] += 30.0  # a shock: crest factor and MTVV ratio flags
    m = ComfortMeter(FS)
    m.update(acc)
    m.mark_overload([False, False, True])
    kv = {k: str(v) for k, v in location_values(m.metrics()).items()}  # as the node sends
    assert kv['additional_methods_advised'] not in ('no', 'True')
    text = _flags(kv)
    assert text.startswith('overload z; additional methods: ')
    assert 'crest factor z' in text
    quiet = ComfortMeter(FS)
    quiet.update(sine(12.0, 0.2, 0.0)[1])
    assert _flags({k: str(v) for k, v in location_values(quiet.metrics()).items()}) == ''
