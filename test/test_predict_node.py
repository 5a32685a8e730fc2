# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The prediction node over real DDS: publisher → prediction node → subscriber.

Runs on its own ROS_DOMAIN_ID (64) with discovery on this machine only; every wait is
bounded in time.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import claim_domains, dds_env, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.core.errors import ConfigError  # noqa: E402
from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params  # noqa: E402
from wbv_ros.core.rig import GRAVITY  # noqa: E402
from wbv_ros.nodes.messages import imu_msg, stamp_ns  # noqa: E402
from wbv_ros.nodes.prediction import imu_sample, PredictionNode  # noqa: E402

pytestmark = pytest.mark.dds
DOMAIN = claim_domains()
T0 = 1_700_000_000 * 10 ** 9


def _platform(n: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    t = T0 + np.arange(n) * 5_000_000 + rng.integers(-40_000, 40_000, n)
    acc = 0.3 * rng.standard_normal((n, 3))
    acc[:, 2] += GRAVITY
    return t, acc


# Batching: a count with each message at once, the default 5 ms latency bound, a long bound
# capped by a count (the predictions must not depend on how the stream was batched).
BATCHINGS = {'batch 3': {'batch': 3, 'latency_s': 0.0}, 'default 5 ms': {},
             'each at once (push_sample)': {'latency_s': 0.0},
             '0.2 s or 7': {'latency_s': 0.2, 'batch': 7}}


@pytest.mark.parametrize('batching', list(BATCHINGS))
def test_predicted_samples_over_dds_match_the_core_predictor(ros, batching):
    node = PredictionNode(context=ros, parameter_overrides=[
        Parameter('model', value='supine_planar_rigid'),
        *(Parameter(k, value=v) for k, v in BATCHINGS[batching].items()),
        Parameter('diagnostics_period_s', value=0.2),
        # Reliable input for the test (best effort by default, like sensor drivers): on a
        # loaded box best effort may drop a sample, and the comparison needs them all.
        Parameter('qos_overrides./wbv/platform/imu.subscription.reliability',
                  value='reliable')])
    io = rclpy.create_node('test_prediction_io', context=ros)
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    ex.add_node(io)
    try:
        # Writer history > everything sent: reliable delivery cannot overwrite unacknowledged
        # samples on a loaded box.
        pub = io.create_publisher(Imu, '/wbv/platform/imu', QoSProfile(depth=1000))
        got: dict[str, list] = {s: [] for s in ('head', 'sternum', 'pelvis')}
        msgs: list[Imu] = []
        for seg in got:
            def cb(m: Imu, seg: str = seg) -> None:
                a = m.linear_acceleration
                got[seg].append((stamp_ns(m.header.stamp), a.x, a.y, a.z))
                msgs.append(m)
            io.create_subscription(Imu, f'/wbv/predicted/{seg}/imu', cb, QoSProfile(depth=500))
        diags: list[DiagnosticArray] = []
        io.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
        # Matched both ways before anything is sent (best-effort input: nothing is resent).
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                          and node.count_publishers('/wbv/platform/imu') > 0
                          and all(p.get_subscription_count() > 0
                                  for p in node._pubs.values()), 10.0)
        spin_until(ex, lambda: False, 0.3)
        t, acc = _platform(600)
        for i0 in range(0, t.size, 20):  # bursts, with time for the node between them
            for i in range(i0, min(i0 + 20, t.size)):
                pub.publish(imu_msg(int(t[i]), acc[i], 'platform_imu'))
            # The node has the burst before the next goes (a loaded box is slow to take it).
            spin_until(ex, lambda: node.predictor.counters.received + len(node._buf)
                       >= min(i0 + 20, t.size), 10.0)
        assert spin_until(ex, lambda: all(len(v) >= t.size for v in got.values()), 15.0), \
            ({k: len(v) for k, v in got.items()}, node.predictor.counters, len(node._buf))
        ref = predictor_from_params({p.name: p.default for p in PREDICTION_PARAMS}).predict(
            t, acc)
        for seg, rows in got.items():
            arr = np.array([r[1:] for r in rows])
            np.testing.assert_array_equal(np.array([r[0] for r in rows]), t)  # input's stamps
            # batches vs one call: the lifted recursion sums in another order
            np.testing.assert_allclose(arr[:, 2], ref[seg].acc[:, 2], rtol=1e-10, atol=1e-10)
            assert np.all(np.isnan(arr[:, :2]))  # x, y: not predicted by this model
        # Every message as the node built it before it published bytes (a template): frame
        # <segment>_imu, no orientation or rate estimate (REP-145), zero covariances.
        frames = {m.header.frame_id for m in msgs}
        assert frames == {f'{seg}_imu' for seg in got}
        for m in msgs[::97]:
            assert m.orientation_covariance[0] == -1.0 and m.angular_velocity_covariance[0] == -1.0
            assert list(m.orientation_covariance[1:]) == [0.0] * 8
            assert (m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w) == \
                (0.0, 0.0, 0.0, 1.0)
            assert list(m.linear_acceleration_covariance) == [0.0] * 9

        def status():
            for d in reversed(diags):
                for s in d.status:
                    if s.name.endswith(': model'):
                        return s, {kv.key: kv.value for kv in s.values}
            return None, {}
        assert spin_until(ex, lambda: status()[1].get('predicted') == str(t.size), 5.0)
        st, vals = status()
        assert 'supine_planar_rigid at 200.' in st.message and st.level == b'\x00'
        assert vals['stable'] == 'True' and vals['gaps'] == '0' and vals['resets'] == '1'
    finally:
        ex.shutdown()
        node.destroy_node()
        io.destroy_node()


def test_latency_bound_predicts_a_lone_sample_without_more_input(ros):
    """
    Each sample is published alone and must be predicted before the next one is sent: the
    latency timer, not a message count, releases it (ordering and content, no timing).
    """
    node = PredictionNode(context=ros, parameter_overrides=[
        Parameter('model', value='supine_planar_rigid'), Parameter('latency_s', value=0.02),
        Parameter('batch', value=1000),
        Parameter('qos_overrides./wbv/platform/imu.subscription.reliability',
                  value='reliable')])
    io = rclpy.create_node('test_prediction_latency', context=ros)
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(node)
    ex.add_node(io)
    try:
        # Writer history > everything sent: reliable delivery cannot overwrite unacknowledged
        # samples on a loaded box.
        pub = io.create_publisher(Imu, '/wbv/platform/imu', QoSProfile(depth=1000))
        got: list[tuple[int, float]] = []
        io.create_subscription(
            Imu, '/wbv/predicted/head/imu',
            lambda m: got.append((stamp_ns(m.header.stamp), m.linear_acceleration.z)),
            QoSProfile(depth=500))
        assert spin_until(ex, lambda: pub.get_subscription_count() > 0
                          and node._pubs['head'].get_subscription_count() > 0, 10.0)
        t, acc = _platform(60)
        for i in range(40):  # the rate is measured first (rate_window samples held)
            pub.publish(imu_msg(int(t[i]), acc[i], 'platform_imu'))
        assert spin_until(ex, lambda: len(got) >= 40, 10.0), (len(got), node.predictor.counters)
        for i in range(40, t.size):
            pub.publish(imu_msg(int(t[i]), acc[i], 'platform_imu'))
            # Nothing else arrives until this sample's prediction is out.
            assert spin_until(ex, lambda: len(got) > i, 10.0), (i, len(got), len(node._buf))
            assert got[-1][0] == int(t[i]) and len(got) == i + 1
        ref = predictor_from_params({p.name: p.default for p in PREDICTION_PARAMS}).predict(
            t, acc)
        np.testing.assert_array_equal([g[0] for g in got], t)
        np.testing.assert_allclose([g[1] for g in got], ref['head'].acc[:, 2], rtol=1e-10,
                                   atol=1e-10)
    finally:
        ex.shutdown()
        node.destroy_node()
        io.destroy_node()


def test_model_swap_at_run_time_is_validated(ros):
    node = PredictionNode(context=ros, parameter_overrides=[
        Parameter('model', value='supine_planar_rigid')])
    try:
        res = node.set_parameters([Parameter('model', value='no_such_model')])[0]
        assert not res.successful and 'unknown model' in res.reason
        res = node.set_parameters_atomically([
            Parameter('model', value='seated_headneck_1dof_passive'),
            Parameter('set', value='anthropometry=winter')])
        assert not res.successful and 'unstable' in res.reason
        assert node.predictor.model_name == 'supine_planar_rigid'  # still running the old
        res = node.set_parameters([Parameter('model', value='seated_headneck_2dof_passive'),
                                   Parameter('posture', value='flexion')])
        assert all(r.successful for r in res)
        assert node.predictor.model_name == 'seated_headneck_2dof_passive'
        assert node.predictor.segments == ('head',) and set(node._pubs) == {'head'}
        assert node.swaps >= 1
        # Feed a few samples directly through the raw path: the batch decode is exact.
        t, acc = _platform(40)
        for i in range(t.size):
            node._on_raw(rclpy.serialization.serialize_message(
                imu_msg(int(t[i]), acc[i], 'platform_imu')))
        node._drain()  # what the latency timer does
        assert node.predictor.counters.received == 40
    finally:
        node.destroy_node()


def test_refuses_an_unstable_model_at_start_up(ros):
    with pytest.raises(ConfigError, match='unstable'):
        PredictionNode(context=ros, parameter_overrides=[
            Parameter('model', value='seated_headneck_1dof_passive'),
            Parameter('set', value='anthropometry=winter')])


def test_raw_decode_matches_the_message():
    import rclpy.serialization
    for frame in ('', 'a', 'platform_imu', 'x' * 13):
        m = imu_msg(T0 + 123, (1.5, -2.25, 9.80665), frame)
        assert imu_sample(rclpy.serialization.serialize_message(m)) == \
            (T0 + 123, 1.5, -2.25, 9.80665)


def test_predicted_bytes_decode_to_the_message_the_node_used_to_build():
    """The template's bytes vs ``serialize_message`` of the Imu the node built per sample."""
    import math

    import rclpy.serialization

    from wbv_ros.nodes.prediction import predicted_template
    for seg in ('head', 'sternum', 'pelvis', 'upper_torso'):
        tpl = predicted_template(seg)
        for t, acc in ((T0 + 123_456_789, (1.5, -2.25, 9.80665)),
                       (0, (float('nan'), float('nan'), -0.5)), (-1, (0.0, 0.0, 0.0))):
            ref = Imu()
            ref.header.frame_id = f'{seg}_imu'
            ref.orientation_covariance[0] = -1.0
            ref.angular_velocity_covariance[0] = -1.0
            ref.header.stamp.sec, ref.header.stamp.nanosec = divmod(t, 10 ** 9)
            la = ref.linear_acceleration
            la.x, la.y, la.z = acc
            raw = tpl.pack(t, *acc)
            want = rclpy.serialization.serialize_message(ref)
            assert len(raw) == len(want)
            # rclpy leaves the alignment bytes after frame_id unset: compare all others.
            pad = range(16 + len(seg) + 5, 4 + (12 + len(seg) + 5 + 7) // 8 * 8)
            assert [b for i, b in enumerate(raw) if i not in pad] == \
                [b for i, b in enumerate(want) if i not in pad]
            back = rclpy.serialization.deserialize_message(raw, Imu)
            assert back.header == ref.header and back.orientation == ref.orientation
            assert list(back.orientation_covariance) == list(ref.orientation_covariance)
            assert list(back.angular_velocity_covariance) == \
                list(ref.angular_velocity_covariance)
            got = (back.linear_acceleration.x, back.linear_acceleration.y,
                   back.linear_acceleration.z)
            assert all(g == a or (math.isnan(g) and math.isnan(a)) for g, a in zip(got, acc))


def test_spin_for_events_executor_delivers_a_burst_once_and_runs_timers(ros):
    """spin_for (EventsExecutor: all callbacks of the period in one call): none lost or twice."""
    experimental = pytest.importorskip('rclpy.experimental')
    from wbv_ros.nodes.runtime import IMU_QOS, spin_for
    io = rclpy.create_node('test_spin_for', context=ros)
    ex = experimental.EventsExecutor(context=ros)
    got: list[int] = []
    ticks = [0]
    io.create_subscription(Imu, '/wbv/test/spin_for', lambda raw: got.append(imu_sample(raw)[0]),
                           IMU_QOS, raw=True)
    io.create_timer(0.01, lambda: ticks.__setitem__(0, ticks[0] + 1))
    pub = io.create_publisher(Imu, '/wbv/test/spin_for', QoSProfile(depth=3000))
    ex.add_node(io)
    try:
        deadline = time.monotonic() + 10
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            spin_for(ex, 0.05)
        for i in range(2000):  # a burst, then nothing: the queue (5000) holds it all
            pub.publish(imu_msg(T0 + i, (0.0, 0.0, 9.8), 'platform_imu'))
        deadline = time.monotonic() + 15
        while len(got) < 2000 and time.monotonic() < deadline:
            spin_for(ex, 0.1)
        spin_for(ex, 0.3)  # anything more would be a duplicate
        assert got == [T0 + i for i in range(2000)]
        assert ticks[0] > 0
    finally:
        ex.shutdown()
        io.destroy_node()


def test_sigint_while_predicting_ends_the_node_quietly(ros):
    """Ctrl-C with samples flowing: exit code 0, nothing on stderr but the start-up line."""
    proc = subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.nodes.prediction', '--ros-args', '-p',
         # The 34-state model sample by sample: the node is inside a callback most of the
         # time, where Python's default SIGINT handler would raise KeyboardInterrupt.
         'model:=supine_3d_litter', '-p', 'latency_s:=0.0', '-p', 'diagnostics_period_s:=0.05'],
        env=dds_env(DOMAIN), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    io = rclpy.create_node('test_prediction_sigint', context=ros)
    ex = SingleThreadedExecutor(context=ros)
    ex.add_node(io)
    got: list[int] = []
    io.create_subscription(Imu, '/wbv/predicted/head/imu', lambda m: got.append(1),
                           QoSProfile(depth=1000))
    pub = io.create_publisher(Imu, '/wbv/platform/imu', QoSProfile(depth=1000))
    t, acc = _platform(4000)
    try:
        i = 0
        deadline = time.monotonic() + 60
        # Timers, subscription and publishers all busy when the signal comes.
        while len(got) < 100 and time.monotonic() < deadline:
            pub.publish(imu_msg(int(t[i % t.size]) + i // t.size, acc[i % t.size], 'p'))
            i += 1
            spin_until(ex, lambda: False, 0.002)
            assert proc.poll() is None, proc.communicate()
        assert len(got) >= 100
        proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 10
        while proc.poll() is None and time.monotonic() < deadline:
            pub.publish(imu_msg(int(t[i % t.size]), acc[i % t.size], 'p'))
            i += 1
            spin_until(ex, lambda: False, 0.002)
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
        lines = [x for x in err.splitlines() if x.strip()]
        assert len(lines) == 1 and 'predicting head' in lines[0], err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        ex.shutdown()
        io.destroy_node()
