# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Fault injection over real DDS: the live nodes never die from input, and say what happened.

Every case feeds a clean part, then the fault, through real publishers on the test's own
ROS_DOMAIN_ID (``conftest.claim_domains``) into the in-process nodes, and asserts both the
documented reaction (the counter and level on ``/diagnostics``) and that the estimate of the
clean part is kept (equal to the offline pipeline fed the same samples, 1e-9, or at least as
many averages). Cases marked ``slow`` (rig kill/restart, loop replay, rate wander) are the
second CI stage: ``python -m pytest -q -m slow test/test_faults_dds.py``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from typing import Any, Callable

import numpy as np
import pytest

from conftest import claim_domains, dds_env, REPO, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from wbv_ros.core.pipeline import TransmissibilityPipeline  # noqa: E402
from wbv_ros.nodes.messages import imu_msg  # noqa: E402
from wbv_ros.nodes.runtime import IMU_QOS, IMU_QUEUE_DEPTH  # noqa: E402

pytestmark = pytest.mark.dds
DOMAIN = claim_domains(2)
T0 = 1_700_000_000 * 10 ** 9
FS = 200.0
TOPICS = {'platform': '/wbv/platform/imu', 'head': '/wbv/body/head/imu',
          'sternum': '/wbv/body/sternum/imu'}
MALFORMED = b'\x00\x01\x00\x00\x07'  # 5 bytes: a CDR header and one byte of nothing
RELIABLE = [('reliability', 'reliable'), ('depth', 20000)]


def _streams(duration: float, t0: int = T0, seed: int = 0,
             stamps: np.ndarray | None = None) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """A broadband platform and a head that lags and scales it, 200 Hz, head 2 ms later."""
    rng = np.random.default_rng(seed)
    t = stamps if stamps is not None else \
        t0 + np.round(np.arange(int(duration * FS)) / FS * 1e9).astype(np.int64)
    u = rng.standard_normal((t.size, 3))
    y = 0.8 * np.roll(u, 2, axis=0) + 0.1 * rng.standard_normal((t.size, 3))
    return {'platform': (t, u), 'head': (t + 2_000_000, y)}


def _shift(streams: dict, shift_ns: int) -> dict:
    return {n: (t + shift_ns, a) for n, (t, a) in streams.items()}


class Graph:
    """The nodes under test, a publishing peer and a /diagnostics listener on one executor."""

    def __init__(self, ros: Any, comfort: bool = False, reliable: bool = True,
                 extra: tuple[Parameter, ...] = (), segments: tuple[str, ...] = ('head',),
                 others: tuple[Callable[..., Any], ...] = ()) -> None:
        from wbv_ros.nodes.comfort import ComfortNode
        from wbv_ros.nodes.transmissibility import TransmissibilityNode
        qos = [Parameter(f'qos_overrides.{t}.subscription.{k}', value=v)
               for t in TOPICS.values() for k, v in RELIABLE] if reliable else []
        common = [Parameter('segments', value=list(segments)),
                  Parameter('diagnostics_period_s', value=0.2), *extra]
        self.tr = TransmissibilityNode(context=ros, parameter_overrides=[
            *common, *qos, Parameter('welch.nperseg', value=256),
            Parameter('publish_period_s', value=0.0)])
        self.nodes: list[Any] = [self.tr]
        self.cf = None
        if comfort:
            self.cf = ComfortNode(context=ros, parameter_overrides=[
                *common, *qos, Parameter('predicted', value=False),
                Parameter('transmissibility.enabled', value=False),
                Parameter('exposure.persist', value=False),
                Parameter('publish_period_s', value=0.2)])
            self.nodes.append(self.cf)
        self.nodes += [make(context=ros) for make in others]
        self.peer = rclpy.create_node('fault_peer', context=ros)
        pub_qos = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE) \
            if reliable else IMU_QOS
        self.pubs = {n: self.peer.create_publisher(Imu, t, pub_qos) for n, t in TOPICS.items()}
        self.diag: dict[str, Any] = {}
        self.comfort_msgs: list[DiagnosticArray] = []
        self.peer.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 100)
        self.peer.create_subscription(DiagnosticArray, '/wbv/comfort',
                                      self.comfort_msgs.append, 10)
        # EventsExecutor: a callback costs no wait-set rebuild (6 nodes would be slow otherwise)
        self.ex = EventsExecutor(context=ros)
        for n in (*self.nodes, self.peer):
            self.ex.add_node(n)
        want = ['platform', *segments]
        assert spin_until(self.ex, lambda: all(self.pubs[n].get_subscription_count()
                                               >= 1 + comfort for n in want), 20.0)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
        for st in msg.status:
            self.diag[st.name] = (stamp, st)

    def status(self, name: str) -> tuple[int, str, dict[str, str]]:
        """Level, message and values of the newest /diagnostics status ``name``."""
        st = self.diag[name][1]
        return st.level[0], st.message, {kv.key: kv.value for kv in st.values}

    def send(self, streams: dict, spin_every: int = 100) -> int:
        """Publish the streams interleaved in stamp order; return the messages sent."""
        order = sorted((int(t[i]), n, i) for n, (t, _) in streams.items()
                       for i in range(t.size))
        msgs = {n: imu_msg(0, (0.0, 0.0, 0.0), f'{n}_imu') for n in streams}
        for k, (stamp, name, i) in enumerate(order):
            m = msgs[name]
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            a = streams[name][1][i]
            m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = \
                float(a[0]), float(a[1]), float(a[2])
            self.pubs[name].publish(m)
            if spin_every and k % spin_every == spin_every - 1:
                for _ in range(spin_every):
                    self.ex.spin_once(timeout_sec=0)
        return len(order)

    def received(self, name: str) -> int:
        """Samples of ``name`` the transmissibility node has (buffered or pushed)."""
        c = self.tr.pipeline.health()['streams'].get(name)
        return (int(c['received']) if c else 0) + len(self.tr._buf.get(name, ()))

    def wait(self, cond: Callable[[], bool], timeout: float = 20.0) -> bool:
        return spin_until(self.ex, cond, timeout)

    def wait_received(self, counts: dict[str, int], timeout: float = 30.0) -> None:
        assert self.wait(lambda: all(self.received(n) >= c for n, c in counts.items()),
                         timeout), {n: self.received(n) for n in counts}
        self.tr._drain()

    def fresh_diagnostics(self, timeout: float = 10.0) -> None:
        """Wait for a /diagnostics round of every node published after now."""
        # Stamped after now: a round published before (still queued) does not count.
        t0 = self.tr.get_clock().now().nanoseconds
        keys = ['wbv_transmissibility: estimate'] + (['wbv_comfort: node'] if self.cf else [])
        assert self.wait(lambda: all(k in self.diag and self.diag[k][0] >= t0 for k in keys),
                         timeout), list(self.diag)

    def close(self) -> None:
        self.ex.shutdown()
        for n in (*self.nodes, self.peer):
            n.destroy_node()


def _offline(node: Any, streams_list: list[dict]) -> TransmissibilityPipeline:
    ref = TransmissibilityPipeline(node.config)
    for streams in streams_list:
        for name, (t, a) in streams.items():
            ref.push(name, t, a)
    return ref


def _same_estimate(node: Any, ref: TransmissibilityPipeline) -> None:
    node._drain()
    assert node.pipeline.n_averages == ref.n_averages > 0
    np.testing.assert_allclose(node.pipeline.estimate().h1, ref.estimate().h1, rtol=1e-9,
                               atol=1e-12)


# -- a malformed message ------------------------------------------------------------------------
def test_malformed_imu_message_is_dropped_and_counted_by_every_consumer(ros):
    from wbv_ros.nodes.dashboard import DashboardNode
    from wbv_ros.nodes.diagnosis import DiagnosisNode
    from wbv_ros.nodes.prediction import PredictionNode
    g = Graph(ros, comfort=True, others=(
        lambda context: PredictionNode(context=context, parameter_overrides=[
            Parameter('model', value='rig')]),
        lambda context: DiagnosisNode(context=context, parameter_overrides=[
            Parameter('diagnostics_period_s', value=0.2)]),
        lambda context: DashboardNode(context=context, parameter_overrides=[
            Parameter('port', value=0)])))
    pred, diag, dash = g.nodes[-3:]
    try:
        first, second = _streams(3.0), _streams(3.0, T0 + 3 * 10 ** 9, seed=1)
        g.send(first)
        for name in ('platform', 'head'):
            g.pubs[name].publish(MALFORMED)  # any participant of the domain can send this
        junk = g.peer.create_publisher(Float64MultiArray, '/wbv/transmissibility/h1', 10)
        junk_d = g.peer.create_publisher(DiagnosticArray, '/wbv/comfort/alarms', 10)
        assert g.wait(lambda: junk.get_subscription_count() >= 2
                      and junk_d.get_subscription_count() >= 1)
        junk.publish(MALFORMED)
        junk_d.publish(MALFORMED)
        g.send(second)
        n = first['platform'][0].size + second['platform'][0].size
        g.wait_received({'platform': n, 'head': n})
        counts = lambda: (sum(g.cf.guard.malformed.values()),  # noqa: E731
                          pred.guard.malformed.get('platform'),
                          sum(diag.guard.malformed.values()), dash.state.bad_messages)
        # comfort: platform + head; prediction: platform; diagnosis: h1; dashboard: h1, alarms
        assert g.wait(lambda: counts() == (2, 1, 1, 2)), counts()
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            level, text, values = g.status(f'wbv_transmissibility: {name}')
            assert values['malformed'] == '1'
        # Dropped, not fatal: the estimate is that of every clean sample (as offline).
        _same_estimate(g.tr, _offline(g.tr, [first, second]))
        g.cf.drain()
        assert g.cf.locations['platform'].meter.counters.received == n
        assert pred.published > 0
    finally:
        g.close()


def test_malformed_message_reaction_is_warn_on_diagnostics(ros):
    g = Graph(ros)
    try:
        clean = _streams(3.0)
        g.send(clean)
        g.wait_received({'platform': 600, 'head': 600})
        g.fresh_diagnostics()
        g.pubs['head'].publish(MALFORMED)
        assert g.wait(lambda: g.tr.guard.malformed['head'] == 1)
        g.fresh_diagnostics()
        level, text, values = g.status('wbv_transmissibility: head')
        assert level == 1 and 'malformed' in text and values['malformed'] == '1'
        _same_estimate(g.tr, _offline(g.tr, [clean]))
    finally:
        g.close()


# -- segments changed at run time ---------------------------------------------------------------
def test_segments_changed_at_run_time_are_swapped_safely(ros):
    from rcl_interfaces.msg import Parameter as ParamMsg, ParameterType, ParameterValue
    from rclpy.parameter import Parameter as P
    g = Graph(ros, comfort=True)
    try:
        clean = _streams(3.0)
        sternum = {'sternum': clean['head']}
        g.send({**clean, **sternum})
        # Remove the live 'head' while its messages are in flight: no KeyError, no death.
        for node in (g.tr, g.cf):
            assert node.set_parameters([P('segments', value=['sternum'])])[0].successful
        more = _streams(3.0, T0 + 3 * 10 ** 9, seed=2)
        g.send({**more, 'sternum': more['head']})
        assert g.wait(lambda: g.received('sternum') > 300)
        assert list(g.tr.pipeline.config.segments) == ['sternum']
        assert 'sternum' in g.cf.locations and 'head' not in g.cf.locations
        # An untyped empty list ('segments:=[]' or '[]' from a YAML file) is refused with
        # the reason by both nodes; a typed empty list is platform-only for the comfort node
        # and refused by the transmissibility node (it needs a body segment).
        unset = P.from_parameter_msg(ParamMsg(name='segments', value=ParameterValue(
            type=ParameterType.PARAMETER_NOT_SET)))
        for node in (g.tr, g.cf):
            res = node.set_parameters([unset])[0]
            assert not res.successful and 'segments' in res.reason
        empty = P('segments', P.Type.STRING_ARRAY, [])
        res = g.tr.set_parameters([empty])[0]
        assert not res.successful and 'at least one' in res.reason
        assert g.cf.set_parameters([empty])[0].successful
        g.send(_streams(1.0, T0 + 6 * 10 ** 9, seed=3))
        g.fresh_diagnostics()
        assert list(g.cf.locations) == ['platform']
        assert g.cf.locations['platform'].meter.counters.received > 0
    finally:
        g.close()


# -- stamp jumps --------------------------------------------------------------------------------
@pytest.mark.parametrize('jump_s', [10.0, 1e6])
def test_forward_stamp_jump_is_a_break_and_keeps_the_averages(ros, jump_s):
    g = Graph(ros)
    try:
        clean = _streams(4.0)
        after = _streams(4.0, T0 + 4 * 10 ** 9 + int(jump_s * 1e9), seed=1)
        g.send(clean)
        g.send(after)
        g.wait_received({'platform': 1600, 'head': 1600})
        ref = _offline(g.tr, [clean])
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            level, text, values = g.status(f'wbv_transmissibility: {name}')
            assert values['breaks'] == '1'
        # The clean part's averages are kept; the part after the jump adds its own.
        assert g.tr.pipeline.n_averages >= 2 * ref.n_averages - 2
        assert _offline(g.tr, [clean, after]).n_averages == g.tr.pipeline.n_averages
    finally:
        g.close()


@pytest.mark.parametrize('back_s', [10.0, 1e6])
def test_stamps_jumping_back_are_dropped_then_rejoined_by_a_break(ros, back_s):
    g = Graph(ros)
    try:
        clean = _streams(4.0)
        back = _streams(4.0 + min(back_s, 20.0), T0 + 4 * 10 ** 9 - int(back_s * 1e9), seed=1)
        g.send(clean)
        n = g.send(back) // 2
        g.wait_received({'platform': 800 + n, 'head': 800 + n})
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            level, text, values = g.status(f'wbv_transmissibility: {name}')
            assert values['jumps_back'] == '1' and int(values['out_of_order']) > 0
            assert values['breaks'] == ('1' if back_s < 14 else '0')
        ref = _offline(g.tr, [clean])
        if back_s > 14:  # never passes the old stamps: the estimate is the clean part's
            _same_estimate(g.tr, ref)
        else:  # rejoined after a break, not spliced: the clean averages plus the new ones
            assert g.tr.pipeline.n_averages > ref.n_averages
            assert _offline(g.tr, [clean, back]).n_averages == g.tr.pipeline.n_averages
    finally:
        g.close()


# -- jitter and wander --------------------------------------------------------------------------
def _wandering(duration: float, wander: float, jitter: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out, t = [], 0.0
    while t < duration:
        r = FS * (1 + rng.uniform(-wander, wander))
        n = int(r)
        out.append(t + np.arange(n) / r)
        t += n / r
    ts = np.concatenate(out)
    ts = np.sort(ts + jitter / FS * rng.uniform(-1, 1, ts.size))
    return T0 + np.round(ts * 1e9).astype(np.int64)


@pytest.mark.slow
def test_rate_jitter_and_wander_do_not_restart_the_estimate(ros):
    g = Graph(ros)
    try:
        streams = _streams(0.0, stamps=_wandering(20.0, 0.3, 0.3, seed=4))
        n = g.send(streams) // 2
        g.wait_received({'platform': n, 'head': n}, timeout=60.0)
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            level, text, values = g.status(f'wbv_transmissibility: {name}')
            assert values['rate_changes'] == '0'
        _, _, est = g.status('wbv_transmissibility: estimate')
        assert est['restarts'] == '0'
        _same_estimate(g.tr, _offline(g.tr, [streams]))  # every sample averaged, as offline
    finally:
        g.close()


# -- a burst ------------------------------------------------------------------------------------
def test_burst_up_to_the_queue_depth_is_not_lost(ros):
    burst = 1000
    assert burst <= IMU_QUEUE_DEPTH
    g = Graph(ros, comfort=True, reliable=False)  # the nodes' default sensor-data QoS
    try:
        streams = _streams(burst / FS)
        g.send(streams, spin_every=0)  # all at once, nobody spinning: a burst
        g.wait_received({'platform': burst, 'head': burst})
        assert g.wait(lambda: g.cf.locations['head'].meter.counters.received
                      + len(g.cf.locations['head'].buf) == burst)
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            level, text, values = g.status(f'wbv_transmissibility: {name}')
            assert values['received'] == str(burst) and values['missing'] == '0'
            level, text, values = g.status(f'wbv_comfort: {name}')
            assert values['missing'] == '0'
        _same_estimate(g.tr, _offline(g.tr, [streams]))
    finally:
        g.close()


def test_lost_samples_are_counted_from_the_stamps(ros):
    g = Graph(ros, comfort=True)
    try:
        streams = _streams(4.0)
        t, a = streams['head']
        keep = np.ones(t.size, bool)
        keep[300:340] = False  # 40 messages lost on the way
        g.send({'platform': streams['platform'], 'head': (t[keep], a[keep])})
        g.wait_received({'platform': 800, 'head': 760})
        assert g.wait(lambda: g.cf.locations['head'].meter.counters.received
                      + len(g.cf.locations['head'].buf) == 760)
        g.cf.drain()
        assert g.cf._loss['head'].missing == 40
        g.fresh_diagnostics()
        assert g.status('wbv_transmissibility: head')[2]['missing'] == '40'
        assert g.wait(lambda: g.status('wbv_comfort: head')[2].get('missing') == '40'
                      if 'wbv_comfort: head' in g.diag else False)
    finally:
        g.close()


# -- silence ------------------------------------------------------------------------------------
def test_silent_stream_goes_stale_and_comfort_stops_presenting_it_as_current(ros):
    g = Graph(ros, comfort=True, extra=(Parameter('stale_s', value=0.5),))
    try:
        clean = _streams(3.0)
        g.send(clean)
        g.wait_received({'platform': 600, 'head': 600})
        assert g.wait(lambda: any(st.name == 'head' and 'stale' not in st.message
                                  for m in g.comfort_msgs for st in m.status))
        time.sleep(0.6)  # silence
        g.fresh_diagnostics()
        for node in ('wbv_transmissibility', 'wbv_comfort'):
            level, text, _ = g.status(f'{node}: head')
            assert level == 1 and text.startswith('stale'), (node, text)
        g.comfort_msgs.clear()
        assert g.wait(lambda: bool(g.comfort_msgs))
        head = [st for st in g.comfort_msgs[-1].status if st.name == 'head'][0]
        assert head.level == b'\x01' and head.message.startswith('stale')
        assert {kv.key: kv.value for kv in head.values}['stale'] == 'yes'
        _same_estimate(g.tr, _offline(g.tr, [clean]))  # the estimate is kept
    finally:
        g.close()


# -- a rig killed and restarted -----------------------------------------------------------------
@pytest.mark.slow
def test_rig_killed_and_restarted_back_in_time_is_a_break_not_a_splice(ros):
    from wbv_ros.nodes.rig import SimulatedRigNode
    g = Graph(ros)

    def rig() -> Any:
        r = SimulatedRigNode(context=ros, parameter_overrides=[
            Parameter('segments', value=['head']), Parameter('speed', value=4.0)])
        g.ex.add_node(r)
        return r
    try:
        first = rig()
        spin_until(g.ex, lambda: False, 3.0)  # 12 s of rig time in 3 s: stamps run ahead
        g.ex.remove_node(first)
        first.destroy_node()  # killed
        g.tr._drain()
        before = g.tr.pipeline.n_averages
        assert before > 0
        second = rig()  # restarted: its stamps start at the clock, ≈ 9 s back
        try:
            assert g.wait(lambda: g.tr.pipeline.health()['streams']['head']['breaks'] >= 1,
                          20.0)
        finally:
            g.ex.remove_node(second)
            second.destroy_node()
        g.fresh_diagnostics()
        for name in ('platform', 'head'):
            _, _, values = g.status(f'wbv_transmissibility: {name}')
            assert values['jumps_back'] == '1' and int(values['breaks']) >= 1
        assert g.tr.pipeline.n_averages >= before  # the first run's averages are kept
    finally:
        g.close()


# -- loop replay --------------------------------------------------------------------------------
@pytest.mark.slow
def test_loop_replay_is_dropped_as_out_of_order_and_keeps_the_first_pass(ros):
    # --keep-stamps replays like `ros2 bag play --loop`: the recorded stamps in every pass.
    g = Graph(ros, reliable=False)
    bag = REPO / 'bags' / 'rig_head_mcap'
    player = subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.cli', 'play', str(bag), '--loop', '--keep-stamps',
         '--rate', '4', '--wait-subscribers', '20', '--clock-hz', '0'], env=dds_env(DOMAIN),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        assert g.wait(lambda: g.tr.pipeline.health()['streams']['platform']['jumps_back'] >= 1,
                      60.0), (player.poll(), g.tr.pipeline.health()['streams'])
        g.tr._drain()
        first_pass = g.tr.pipeline.n_averages
        assert first_pass > 0
        spin_until(g.ex, lambda: False, 1.0)
        g.fresh_diagnostics()
        level, text, values = g.status('wbv_transmissibility: platform')
        assert int(values['out_of_order']) > 0 and values['jumps_back'] == '1'
        assert g.tr.pipeline.n_averages == first_pass  # kept, and nothing spliced onto it
        assert player.poll() is None
    finally:
        player.terminate()
        player.communicate(timeout=10)
        g.close()


@pytest.mark.slow
def test_loop_replay_continues_the_time_axis_and_keeps_averaging(ros):
    # wbv-ros play --loop shifts every pass by the bag span: one long recording, no jump back.
    g = Graph(ros, reliable=False)
    bag = REPO / 'bags' / 'rig_head_mcap'  # 10 s: a pass every 2.5 s at --rate 4
    player = subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.cli', 'play', str(bag), '--loop', '--rate', '4',
         '--wait-subscribers', '20', '--clock-hz', '0'], env=dds_env(DOMAIN),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        assert g.wait(lambda: g.tr.pipeline.health()['streams']['platform']['received']
                      >= 2000, 60.0), (player.poll(), g.tr.pipeline.health()['streams'])
        g.tr._drain()
        first_pass = g.tr.pipeline.n_averages
        # Two more passes (5 s at --rate 4), then the averages must have grown.
        spin_until(g.ex, lambda: g.tr.pipeline.health()['streams']['platform']['received']
                   >= 6000, 30.0)
        g.tr._drain()
        streams = g.tr.pipeline.health()['streams']
        assert streams['platform']['received'] >= 6000, streams
        assert g.tr.pipeline.n_averages > first_pass
        for name in ('platform', 'head'):
            assert streams[name]['jumps_back'] == 0 and streams[name]['out_of_order'] == 0, \
                streams[name]
        assert player.poll() is None
    finally:
        player.terminate()
        player.communicate(timeout=10)
        g.close()


@pytest.mark.parametrize('node, value, name', [
    ('transmissibility', 5, 'fs_hz'), ('transmissibility', 256.0, 'welch.nperseg'),
    ('comfort', -5.0, 'fs_hz'), ('comfort', 'x', 'publish_period_s'),
    ('diagnosis', 1.5, 'nperseg'), ('rig', 'fast', 'speed')])
def test_descriptor_errors_become_config_errors_naming_the_parameter(ros, node, value, name):
    import importlib

    from wbv_ros.core.errors import ConfigError
    mod = importlib.import_module(f'wbv_ros.nodes.{node}')
    cls = {'transmissibility': 'TransmissibilityNode', 'comfort': 'ComfortNode',
           'diagnosis': 'DiagnosisNode', 'rig': 'SimulatedRigNode'}[node]
    with pytest.raises(ConfigError, match=name.replace('.', r'\.')):
        getattr(mod, cls)(context=ros, parameter_overrides=[Parameter(name, value=value)])


@pytest.mark.slow
def test_descriptor_errors_at_start_up_exit_2_with_one_line():
    cases = [('transmissibility', 'fs_hz:=5', 'fs_hz'),
             ('transmissibility', 'segments:=[]', 'segments'),
             ('diagnosis', 'nperseg:=1.5', 'nperseg')]
    procs = [subprocess.Popen([sys.executable, '-m', f'wbv_ros.nodes.{mod}', '--ros-args',
                               '-p', arg], env=dds_env(DOMAIN + 1), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, cwd=REPO)
             for mod, arg, _ in cases]
    for (mod, arg, name), proc in zip(cases, procs):
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f'{mod} {arg}: did not refuse')
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert proc.returncode == 2, (mod, arg, err[-2000:])
        assert len(lines) == 1 and lines[0].startswith('error:') and name in lines[0], err


def test_a_qos_override_does_not_leak_into_later_nodes(ros):
    # rclpy applies qos_overrides to the profile it is given, in place: a node given the
    # shared IMU_QOS would make every later node of the process subscribe reliable (and hear
    # nothing from a best-effort player).
    from wbv_ros.nodes.runtime import IMU_QOS
    before = (IMU_QOS.reliability, IMU_QOS.depth)
    g = Graph(ros, reliable=True, comfort=True)
    g.close()
    assert (IMU_QOS.reliability, IMU_QOS.depth) == before
