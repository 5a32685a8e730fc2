# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``mounting`` / ``gravity.window_s`` parameters of the nodes (real rclpy nodes).

A tilted platform IMU with its mounting configured predicts what the aligned one does; the
gravity estimate and its warning reach ``/diagnostics`` over DDS; bad values are refused at
start-up and at run time.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import claim_domains, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.core.errors import ConfigError  # noqa: E402
from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params  # noqa: E402
from wbv_ros.core.rig import GRAVITY  # noqa: E402
from wbv_ros.nodes.comfort import ComfortNode  # noqa: E402
from wbv_ros.nodes.messages import imu_msg, imu_sample  # noqa: E402
from wbv_ros.nodes.prediction import PredictionNode  # noqa: E402
from wbv_ros.nodes.transmissibility import TransmissibilityNode  # noqa: E402

pytestmark = pytest.mark.dds
DOMAIN = claim_domains()
T0 = 1_700_000_000 * 10 ** 9
RPY = (180.0, 10.0, 90.0)


def _platform(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    t = T0 + np.arange(n) * 5_000_000
    acc = 0.3 * rng.standard_normal((n, 3))
    acc[:, 2] += GRAVITY
    return t, acc


def _tilted(acc: np.ndarray) -> np.ndarray:
    return Rotation.from_euler('xyz', RPY, degrees=True).inv().apply(acc)


# Batched (a count), and each sample at once (latency_s 0: Predictor.push_sample, the
# gravity tracker fed in blocks).
LATENCIES = {'batch 50': [Parameter('batch', value=50)],
             'at once': [Parameter('latency_s', value=0.0)]}


@pytest.mark.parametrize('latency', list(LATENCIES))
def test_prediction_node_mounting_gravity_and_refusals(ros, latency):
    node = PredictionNode(context=ros, parameter_overrides=[
        Parameter('model', value='seated_headneck_2dof_passive'),
        Parameter('mounting', value='platform=' + ','.join(map(str, RPY))),
        *LATENCIES[latency]])
    try:
        t, acc = _platform(400)
        for i, a in enumerate(_tilted(acc)):  # the node's raw (CDR) path, as from DDS
            node._on_raw(serialize_message(
                imu_msg(int(t[i]), a, 'platform_imu')))
        node._publish_diagnostics()  # reports what the tracker has (it flushes first)
        assert node.predictor.counters.received == t.size
        st = node.mounting.values('platform')
        assert float(st['gravity_tilt_deg']) == pytest.approx(180.0 - 10.0, abs=0.2)
        assert float(st['gravity_residual_tilt_deg']) == pytest.approx(0.0, abs=0.2)
        assert st['gravity_warning'] == 'no'
        # Bad values at run time are refused with the reason; the mounting stays.
        res = node.set_parameters([Parameter('mounting', value='platform=1,2')])[0]
        assert not res.successful and 'roll,pitch,yaw' in res.reason
        res = node.set_parameters([Parameter('mounting', value='head=0,0,10')])[0]
        assert not res.successful and 'not a sensor here' in res.reason
        assert np.allclose(node.mounting.mountings['platform'].matrix,
                           Rotation.from_euler('xyz', RPY, degrees=True).as_matrix())
    finally:
        node.destroy_node()


@pytest.mark.parametrize('latency', [0.005, 0.0])
def test_prediction_output_matches_core_on_aligned_input(ros, latency):
    """Predictions published by the node from tilted + mounted input = core on aligned."""
    got: list[np.ndarray] = []
    node = PredictionNode(context=ros, parameter_overrides=[
        Parameter('model', value='seated_headneck_2dof_passive'),
        Parameter('latency_s', value=latency),
        Parameter('mounting', value='platform=' + ','.join(map(str, RPY)))])
    try:
        t, acc = _platform(200)
        orig = node._pubs['head'].publish
        # The node publishes serialized Imu bytes: decoded by the one codec.
        node._pubs['head'].publish = lambda m: (got.append(np.array(imu_sample(m)[1:])),
                                                orig(m))
        for i, a in enumerate(_tilted(acc)):
            node._on_raw(serialize_message(
                imu_msg(int(t[i]), a, 'platform_imu')))
        node._drain()  # what the latency_s timer does
        vals = {p.name: p.default for p in PREDICTION_PARAMS}
        vals['model'] = 'seated_headneck_2dof_passive'
        ref = predictor_from_params(vals).predict(t, acc)['head'].acc
        out = np.array(got)
        fin = np.isfinite(ref)
        assert fin.any() and np.allclose(out[fin], ref[fin], rtol=1e-9, atol=1e-9)
    finally:
        node.destroy_node()


def test_bad_mounting_refuses_to_start(ros):
    with pytest.raises(ConfigError, match='mounting'):
        TransmissibilityNode(context=ros, parameter_overrides=[
            Parameter('mounting', value='head=0,0')])
    with pytest.raises(ConfigError, match='not a sensor here'):
        ComfortNode(context=ros, parameter_overrides=[
            Parameter('mounting', value='knee=0,0,10')])


def test_upside_down_platform_is_reported_on_diagnostics_over_dds(ros):
    node = TransmissibilityNode(context=ros, parameter_overrides=[
        Parameter('segments', value=['head']), Parameter('diagnostics_period_s', value=0.2),
        Parameter('qos_overrides./wbv/platform/imu.subscription.reliability',
                  value='reliable')])
    io = rclpy.create_node('test_mounting_io', context=ros)
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    ex.add_node(io)
    try:
        pub = io.create_publisher(Imu, '/wbv/platform/imu', QoSProfile(depth=200))
        diags: list[DiagnosticArray] = []
        io.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0, 10.0)
        t, acc = _platform(100)
        for i, a in enumerate(_tilted(acc)):
            pub.publish(imu_msg(int(t[i]), a, 'platform_imu'))
        assert spin_until(ex, lambda: node.mounting.trackers.get('platform') is not None
                          and node.mounting.trackers['platform'].estimate().samples >= 100,
                          10.0)

        def platform_status():
            for d in reversed(diags):
                for s in d.status:
                    if s.name.endswith(': platform'):
                        vals = {kv.key: kv.value for kv in s.values}
                        if vals.get('received') == '100':
                            return s, vals
            return None, {}
        assert spin_until(ex, lambda: platform_status()[0] is not None, 5.0)
        st, vals = platform_status()
        assert st.level == b'\x01' and 'upside-down' in st.message
        assert float(vals['gravity_tilt_deg']) == pytest.approx(170.0, abs=0.5)
        assert vals['mounting_rpy_deg'] == 'none'
        # Now configured: the next estimate restarts and is judged after the mounting.
        res = node.set_parameters([Parameter('mounting',
                                             value='platform=' + ','.join(map(str, RPY)))])
        assert res[0].successful
        assert node.mounting.trackers == {}
    finally:
        ex.shutdown()
        node.destroy_node()
        io.destroy_node()


def test_comfort_node_meters_a_mounted_tilted_imu_like_the_aligned_one(ros):
    from wbv_ros.core.comfort import LocationMeter
    node = ComfortNode(context=ros, parameter_overrides=[
        Parameter('segments', value=['head']), Parameter('predicted', value=False),
        Parameter('transmissibility.enabled', value=False),
        Parameter('mounting', value='head=' + ','.join(map(str, RPY)))])
    try:
        rng = np.random.default_rng(11)
        t = T0 + np.arange(3000) * 5_000_000
        acc = 0.8 * rng.standard_normal((t.size, 3))
        acc[:, 2] += GRAVITY
        cb = node._callback('head')
        for k, a in enumerate(_tilted(acc)):
            # raw subscription: the callback gets the serialized message
            cb(serialize_message(imu_msg(int(t[k]), a, 'head_imu')))
        node.drain()
        got = node.locations['head'].meter.metrics()
        ref = LocationMeter('head', node.config.meter)
        ref.push(t, acc)
        want = ref.metrics()
        assert got is not None and want is not None
        assert np.allclose(got.a_w, want.a_w, rtol=1e-9)
        assert np.allclose(got.vdv, want.vdv, rtol=1e-9)
        vals = node.mounting.values('head')
        # 10 s of 0.8 m/s^2 white noise: the mean's direction is good to ~0.3 deg.
        assert float(vals['gravity_residual_tilt_deg']) == pytest.approx(0.0, abs=0.6)
        assert node.mounting.warnings('head') == []
        assert node.mounting.values('platform')['mounting_rpy_deg'] == 'none'
    finally:
        node.destroy_node()
