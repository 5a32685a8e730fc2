# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Namespaces and time over real DDS: ``-r __ns:=`` moves a graph, two graphs share a domain
without cross-talk, and every node follows ``/clock`` from ``wbv-ros play`` with
``use_sim_time``. Every wait is bounded; each test has its own ROS_DOMAIN_ID.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
from typing import Any, Iterator

import numpy as np
import pytest

from conftest import claim_domains, dds_env, REPO, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.experimental import EventsExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from wbv_ros.core.rig import record, RigConfig  # noqa: E402
from wbv_ros.nodes.messages import stamp_ns  # noqa: E402
from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag  # noqa: E402

pytestmark = pytest.mark.dds
DOMAIN = claim_domains(3)
T0_NS = 1_700_000_000 * 10 ** 9  # bag time: 2023, far from the wall clock


def _context(domain: int, *ros_args: str) -> Any:
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(args=['test', '--ros-args', *ros_args] if ros_args else None, context=ctx)
    return ctx


@pytest.fixture
def contexts() -> Iterator[list[Any]]:
    made: list[Any] = []
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    yield made
    for ctx in made:
        rclpy.try_shutdown(context=ctx)
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _nodes(ctx: Any, **extra: Any) -> dict[str, Any]:
    from wbv_ros.nodes.comfort import ComfortNode
    from wbv_ros.nodes.diagnosis import DiagnosisNode
    from wbv_ros.nodes.prediction import PredictionNode
    from wbv_ros.nodes.rig import SimulatedRigNode
    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    return {'transmissibility': TransmissibilityNode(context=ctx, **extra),
            'prediction': PredictionNode(context=ctx, **extra),
            'comfort': ComfortNode(context=ctx, **extra),
            'diagnosis': DiagnosisNode(context=ctx, **extra),
            'rig': SimulatedRigNode(context=ctx, **extra)}


def _names(nodes: dict[str, Any]) -> set[str]:
    out = set()
    for n in nodes.values():
        out |= {p.topic_name for p in n.publishers} | {s.topic_name for s in n.subscriptions}
        out |= {s.service_name for s in n.services}  # resolved (srv_name: as given)
    return out


@pytest.mark.parametrize('ros_args, ns', [((), '/wbv'), (('-r', '__ns:=/rig2'), '/rig2')])
def test_every_node_defaults_to_wbv_and_ros_args_move_it(contexts, ros_args, ns) -> None:
    """rcl's ``__ns`` remap overrides the namespace the code gives (checked, not assumed)."""
    ctx = _context(DOMAIN, *ros_args)
    contexts.append(ctx)
    nodes = _nodes(ctx)
    try:
        for n in nodes.values():
            assert n.get_namespace() == ns
        names = _names(nodes)
        for rel in ('platform/imu', 'body/head/imu', 'body/pelvis/imu', 'predicted/head/imu',
                    'transmissibility/h1', 'transmissibility/summary', 'comfort',
                    'comfort/alarms', 'diagnosis', 'wbv_comfort/set_parameters',
                    'wbv_transmissibility/set_parameters'):
            assert f'{ns}/{rel}' in names, (rel, sorted(names))
        assert f'{ns}/wbv_comfort/reset' not in names  # only with reset_enabled: true
        # Absolute, as ROS tools expect; nothing else escapes the namespace.
        assert {n for n in names if not n.startswith(ns + '/')} == \
            {'/diagnostics', '/parameter_events'}
    finally:
        for n in nodes.values():
            n.destroy_node()


def test_absolute_topic_given_by_the_user_stays_absolute(contexts) -> None:
    from wbv_ros.nodes.comfort import ComfortNode
    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    ctx = _context(DOMAIN, '-r', '__ns:=/rig2')
    contexts.append(ctx)
    over = [Parameter('platform_topic', value='/imu/data_raw'),
            Parameter('output_prefix', value='/lab/tr')]
    tn = TransmissibilityNode(context=ctx, parameter_overrides=over)
    cn = ComfortNode(context=ctx, parameter_overrides=[
        Parameter('platform_topic', value='/imu/data_raw'),
        Parameter('body_topic', value='seat/{segment}')])
    try:
        names = _names({'t': tn, 'c': cn})
        assert '/imu/data_raw' in names and '/lab/tr/h1' in names
        assert '/rig2/seat/head' in names and '/rig2/body/head/imu' in names
    finally:
        tn.destroy_node()
        cn.destroy_node()


def test_two_graphs_side_by_side_without_cross_talk(contexts) -> None:
    """Rig + transmissibility in /wbv and in /rig2 (moved by ``-r __ns``), one DDS domain."""
    from wbv_ros.nodes.rig import SimulatedRigNode
    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    domain = DOMAIN + 1
    graphs = {}
    for ns, seed, segs in (('/wbv', 1, ['head']), ('/rig2', 2, ['pelvis', 'head'])):
        ctx = _context(domain, *(('-r', f'__ns:={ns}') if ns != '/wbv' else ()))
        contexts.append(ctx)
        tn = TransmissibilityNode(context=ctx, parameter_overrides=[
            Parameter('segments', value=segs), Parameter('welch.nperseg', value=128),
            Parameter('publish_period_s', value=0.0),
            Parameter('diagnostics_period_s', value=0.2)])
        rig = SimulatedRigNode(context=ctx, parameter_overrides=[
            Parameter('segments', value=segs), Parameter('seed', value=seed),
            Parameter('speed', value=1.0)])
        sent: dict[str, int] = {}

        def tap(name: str, chunk: Any, sent: dict[str, int] = sent) -> None:
            sent[name] = sent.get(name, 0) + chunk.t_ns.size
        rig.taps.append(tap)
        ex = EventsExecutor(context=ctx)  # ≈3x cheaper per message: fewer drops
        ex.add_node(tn)
        ex.add_node(rig)
        graphs[ns] = (tn, rig, ex, sent)
    diags: list[DiagnosticArray] = []
    obs = rclpy.create_node('observer', context=contexts[0])
    obs.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 50)
    graphs['/wbv'][2].add_node(obs)
    try:
        def spin_both() -> None:
            for _, _, ex, _ in graphs.values():
                ex.spin_once(timeout_sec=0.005)

        class _Both:
            def spin_once(self, timeout_sec: float) -> None:
                spin_both()
        assert spin_until(_Both(), lambda: all(g[0].updates >= 2 for g in graphs.values()),
                          60.0), {ns: g[0].updates for ns, g in graphs.items()}
        for ns, (tn, rig, ex, sent) in graphs.items():
            h = tn.pipeline.health()['streams']
            assert set(h) == {'platform', *rig.rig_config.segments}
            for name, c in h.items():
                # Cross-talk would mix in the other rig's samples: more than this rig sent,
                # stamps out of order and about twice the rate (best effort may drop some).
                assert 0 < c['received'] <= sent[name], (ns, name, c['received'], sent[name])
                assert c['out_of_order'] == 0 and c['duplicates'] == 0, (ns, name, c)
            assert h['platform']['rate_hz'] == pytest.approx(200.0, rel=0.05)
            assert obs.count_publishers(f'{ns}/platform/imu') == 1
            assert obs.count_subscribers(f'{ns}/platform/imu') == 1
        topics = {t for t, _ in obs.get_topic_names_and_types()}
        assert '/rig2/body/pelvis/imu' in topics and '/wbv/body/pelvis/imu' not in topics
        assert not any(t.startswith(('/rig2/wbv', '/wbv/rig2')) for t in topics)
        # On /diagnostics both graphs report, told apart by their topics (hardware_id is the
        # sensor frame, named alike in both rigs) and never named with a leading slash.
        assert spin_until(_Both(), lambda: len(diags) > 6, 10.0)
        seen = {}
        for arr in diags:
            for st in arr.status:
                assert not st.hardware_id.startswith('/') and not st.name.startswith('/')
                if st.name == 'wbv_transmissibility: platform':
                    seen[{kv.key: kv.value for kv in st.values}['topic']] = st.hardware_id
        assert seen == {'/wbv/platform/imu': 'platform_imu',
                        '/rig2/platform/imu': 'platform_imu'}
    finally:
        obs.destroy_node()
        for tn, rig, ex, _ in graphs.values():
            ex.shutdown()
            tn.destroy_node()
            rig.destroy_node()


def _bag_under(tmp_path: Path, namespace: str, seconds: float) -> Path:
    cfg = RigConfig(seed=4, segments=('head',), body=(RigConfig().body[0],))
    rec = record(cfg, seconds, start_ns=T0_NS)
    topics = default_topics(cfg.segments, namespace)
    streams = {topics[n]: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()}
    return write_imu_bag(tmp_path / 'run', streams, storage='mcap')


def test_every_node_follows_play_clock_with_use_sim_time(contexts, tmp_path) -> None:
    """
    ``wbv-ros play`` publishes /clock; nodes with use_sim_time stamp in bag time.

    The bag was recorded under /rig1 and is played into /lab (``--namespace /rig1 --ros-args
    -r __ns:=/lab``), where the nodes run; the rig runs in /simrig beside them on sim time.
    """
    from rosgraph_msgs.msg import Clock
    domain = DOMAIN + 2
    bag = _bag_under(tmp_path, '/rig1', 12.0)
    ctx = _context(domain)
    contexts.append(ctx)
    sim = [Parameter('use_sim_time', value=True)]
    nodes = _nodes(ctx, namespace='/lab', parameter_overrides=sim +
                   [Parameter('diagnostics_period_s', value=0.2)])
    nodes['rig'].destroy_node()
    from wbv_ros.nodes.rig import SimulatedRigNode
    nodes['rig'] = SimulatedRigNode(context=ctx, namespace='/simrig', parameter_overrides=sim)
    obs = rclpy.create_node('observer', context=ctx)
    diags: list[DiagnosticArray] = []
    clocks: list[Clock] = []
    rig_imu: list[Imu] = []
    obs.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 100)
    obs.create_subscription(Clock, '/clock', clocks.append, 100)
    obs.create_subscription(Imu, '/simrig/platform/imu', rig_imu.append, 500)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (*nodes.values(), obs):
        ex.add_node(n)
    player = subprocess.Popen(
        [sys.executable, '-m', 'wbv_ros.cli', 'play', str(bag), '--namespace', '/rig1',
         '--wait-subscribers', '20', '--reliable', '--ros-args', '-r', '__ns:=/lab'],
        env=dds_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        cwd=REPO)
    try:
        # The player's topics land in /lab, under the nodes.
        assert spin_until(ex, lambda: nodes['comfort'].locations['head'].meter.counters
                          .received + len(nodes['comfort'].locations['head'].buf) > 200,
                          40.0), player.poll()
        end = T0_NS + 12 * 10 ** 9

        def in_bag_time(t_ns: int) -> bool:
            return T0_NS - 10 ** 9 <= t_ns <= end + 10 ** 9
        by_node: dict[str, list[int]] = {}

        def reported() -> bool:
            for arr in diags:
                for st in arr.status:
                    by_node.setdefault(st.name.split(':')[0], []).append(
                        stamp_ns(arr.header.stamp))
            diags.clear()
            return {'wbv_transmissibility', 'wbv_prediction', 'wbv_comfort',
                    'wbv_diagnosis'} <= set(by_node) and len(rig_imu) > 50
        assert spin_until(ex, reported, 30.0), (set(by_node), len(rig_imu))
        assert clocks and all(in_bag_time(stamp_ns(c.clock)) for c in clocks)
        for name, stamps in by_node.items():
            # Diagnostics published after the first /clock carry bag time, not wall time.
            later = [t for t in stamps if t > 0]
            assert later and all(in_bag_time(t) for t in later), (name, later[:3])
        rig_t = np.array([stamp_ns(m.header.stamp) for m in rig_imu])
        assert in_bag_time(int(rig_t.min())) and in_bag_time(int(rig_t.max()))
        assert player.wait(timeout=40) == 0, player.communicate()
    finally:
        if player.poll() is None:
            player.kill()
        player.communicate()
        ex.shutdown()
        for n in (*nodes.values(), obs):
            n.destroy_node()


def test_analyze_reads_a_bag_recorded_under_another_namespace(tmp_path, capsys) -> None:
    import json

    from wbv_ros.cli import main
    bag = _bag_under(tmp_path, '/rig1', 8.0)
    with pytest.raises(SystemExit) as exc:
        main(['analyze', str(bag), '--quiet'])
    assert exc.value.code == 2
    assert '--namespace /rig1' in capsys.readouterr().err
    out = tmp_path / 'a.json'
    with pytest.raises(SystemExit) as exc:
        main(['analyze', str(bag), '--namespace', '/rig1', '--quiet', '--json', str(out)])
    assert exc.value.code == 0
    doc = json.loads(out.read_text())
    assert {c['output'].split('.')[0] for c in doc['channels']} == {'head'}
    with pytest.raises(SystemExit) as exc:
        main(['analyze', str(bag), '--namespace', 'rig1'])
    assert exc.value.code == 2
    assert 'absolute ROS namespace' in capsys.readouterr().err


@pytest.mark.parametrize('frame', ['', 'a', 'imu', 'head_imu', 'rig2/platform_imu', 'x' * 13])
def test_frame_id_read_from_the_cdr_bytes(frame) -> None:
    from rclpy.serialization import serialize_message

    from wbv_ros.nodes.messages import imu_msg
    from wbv_ros.nodes.runtime import hardware_id, imu_frame_id
    raw = serialize_message(imu_msg(1_700_000_000_123_456_789, (0.1, 0.2, 9.8), frame))
    assert imu_frame_id(raw) == frame
    assert hardware_id(imu_frame_id(raw), '/wbv/platform/imu') == (frame or 'wbv/platform/imu')
