# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The Foxglove / PlotJuggler topics of the transmissibility node, over real DDS and in a bag.

Neither tool runs here, so the layout is checked against what their documentation and
source say they read (wbv_ros/nodes/plotting_msgs.py quotes them): Foxglove's Plot panel
plots ``/topic.polygon.points[:].y`` against ``/topic.polygon.points[:].x`` of the latest
message (same array, so same length; frequency must increase for a line plot); PlotJuggler's
ROS 2 subscriber skips arrays longer than ``max_array_size`` (100 by default) and names a
``sensor_msgs/JointState`` series ``/topic/<name>/position``. A real node is fed IMU messages
over DDS; what arrives is compared with an offline pipeline fed the same samples, then
written to an MCAP bag with rosbags' Jazzy typestore (the format both tools open) and read
back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import claim_domains, spin_until

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PolygonStamped  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from wbv_ros.core.params import defaults, TRANSMISSIBILITY_PARAMS  # noqa: E402
from wbv_ros.core.pipeline import TransmissibilityPipeline  # noqa: E402
from wbv_ros.core.plotbins import (  # noqa: E402
    bin_labels,
    bin_spectrum,
    PLOTJUGGLER_DEFAULT_MAX_ARRAY,
)
from wbv_ros.core.rig import ImuSpec, record, RigConfig  # noqa: E402
from wbv_ros.nodes.messages import imu_msg, stamp_ns  # noqa: E402
from wbv_ros.nodes.plotting_msgs import (  # noqa: E402
    bins_topic,
    plot_messages,
    polygon_cdr,
    spectrum_topic,
)
from wbv_ros.offline.analyze import feed  # noqa: E402
from wbv_ros.offline.bag import default_topics, ImuSeries  # noqa: E402

DOMAIN = claim_domains(1)
PREFIX = '/wbv/transmissibility'
BINS = 40  # fewer than the 76 Welch bins in 0.5–30 Hz at fs 100 Hz, nperseg 256: merging


def _channels() -> list[tuple[str, str]]:
    return [(f'head.{o}', f'platform.{i}') for o in 'xyz' for i in 'xyz']


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    """Run the node on rig data over DDS; return what arrived, the node's estimate and more."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    mp = pytest.MonkeyPatch()
    mp.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    mp.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context)
    # 100 Hz IMUs (separate clocks, one with drift) keep the DDS traffic, and the test, short.
    rig = RigConfig(seed=11, segments=('head',), platform=ImuSpec(rate_hz=100.0),
                    body=(ImuSpec(rate_hz=100.0, clock_offset_s=0.0013, drift_ppm=40.0),))
    rec = record(rig, 10.0, start_ns=1_700_000_000 * 10 ** 9)
    topics = default_topics(['head'])
    qos = [Parameter(f'qos_overrides.{t}.subscription.{k}', value=v) for t in topics.values()
           for k, v in (('reliability', 'reliable'), ('depth', 10000))]
    node = TransmissibilityNode(context=context, parameter_overrides=[
        Parameter('segments', value=['head']), Parameter('fs_hz', value=100.0),
        Parameter('welch.nperseg', value=256),
        Parameter('publish_period_s', value=0.0), Parameter('plot.bins', value=BINS)] + qos)
    peer = rclpy.create_node('test_plot_peer', context=context)
    pubs = {n: peer.create_publisher(Imu, t, 1000) for n, t in topics.items()}
    got: dict[str, list[bytes]] = {}

    def keep(topic: str):
        got[topic] = []
        return lambda raw: got[topic].append(raw)
    for o, i in _channels():
        for topic, kind in ((spectrum_topic(PREFIX, o, i), PolygonStamped),
                            (bins_topic(PREFIX, o, i), JointState)):
            peer.create_subscription(kind, topic, keep(topic), 50, raw=True)
    summaries: list = []
    peer.create_subscription(DiagnosticArray, f'{PREFIX}/summary', summaries.append, 50)
    ex = SingleThreadedExecutor(context=context)
    ex.add_node(node)
    ex.add_node(peer)
    try:
        assert spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()),
                          10.0)
        order = sorted((int(t), n, k) for n, c in rec.items() for k, t in enumerate(c.t_ns))
        for j, (_, name, k) in enumerate(order):
            pubs[name].publish(imu_msg(int(rec[name].t_ns[k]), rec[name].acc[k]))
            if j % 50 == 49:
                for _ in range(60):
                    ex.spin_once(timeout_sec=0)
        ref = TransmissibilityPipeline(node.config)
        feed(ref, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
        want = ref.n_averages
        assert want >= 5

        def done() -> bool:
            return bool(summaries) and float(summaries[-1].status[0].values[3].value) == want \
                and all(len(v) >= len(summaries) for v in got.values())
        assert spin_until(ex, done, 20.0), (len(summaries), {k: len(v) for k, v in got.items()})
        found = dict(peer.get_topic_names_and_types())
        # Switched off at run time: the plotting topics go, the rest stays.
        bad = node.set_parameters([Parameter('plot.band_hz', value=[0.0, 30.0])])[0]
        off = node.set_parameters([Parameter('plot.enabled', value=False)])[0]
        spectrum0 = spectrum_topic(PREFIX, 'head.z', 'platform.z')
        gone = spin_until(ex, lambda: peer.count_publishers(spectrum0) == 0
                          and peer.count_publishers(f'{PREFIX}/h1') == 1, 10.0)
        yield {'got': got, 'summaries': summaries, 'ref': ref.estimate(), 'types': found,
               'bad': bad, 'off': off, 'gone': gone, 'bag_dir': tmp_path_factory.mktemp('b')}
    finally:
        node.destroy_node()
        peer.destroy_node()
        rclpy.try_shutdown(context=context)
        mp.undo()


def test_topics_and_types_are_the_documented_ones(live):
    for o, i in _channels():
        assert live['types'][spectrum_topic(PREFIX, o, i)] == ['geometry_msgs/msg/PolygonStamped']
        assert live['types'][bins_topic(PREFIX, o, i)] == ['sensor_msgs/msg/JointState']
    assert spectrum_topic(PREFIX, 'head.z', 'platform.z') == \
        '/wbv/transmissibility/spectrum/head_z/platform_z'
    # The array topics of the DESIGN contract are still there.
    assert live['types'][f'{PREFIX}/h1'] == ['std_msgs/msg/Float64MultiArray']


def test_foxglove_spectrum_is_frequency_and_h1_of_the_estimate(live):
    """One point per Welch bin in 0.5–30 Hz; x = f, y = |H1|, z = coherence (float32)."""
    tr = live['ref']
    stamp = stamp_ns(live['summaries'][-1].header.stamp)
    band = (tr.f >= 0.5) & (tr.f <= 30.0)
    for c, (o, i) in enumerate(tr.channel_labels()):
        msg = deserialize_message(live['got'][spectrum_topic(PREFIX, o, i)][-1], PolygonStamped)
        assert stamp_ns(msg.header.stamp) == stamp  # the estimate's stamp, as the summary
        assert msg.header.frame_id == f'{o}/{i}'  # the channel, in the message too
        pts = np.array([(p.x, p.y, p.z) for p in msg.polygon.points])
        assert pts.shape == (int(band.sum()), 3)
        assert np.all(np.diff(pts[:, 0]) > 0)  # a line plot against frequency
        qi, pi = divmod(c, 3)
        np.testing.assert_allclose(pts[:, 0], tr.f[band], rtol=1e-7)  # float32 of the truth
        np.testing.assert_allclose(pts[:, 1], np.abs(tr.h1[band, qi, pi]), rtol=1e-6)
        np.testing.assert_allclose(pts[:, 2], tr.coherence[band, qi, pi], rtol=1e-6,
                                   atol=1e-7)


def test_plotjuggler_bins_are_named_series_within_its_array_limit(live):
    tr = live['ref']
    stamp = stamp_ns(live['summaries'][-1].header.stamp)
    b = bin_spectrum(tr, (0.5, 30.0), BINS)
    assert b.count.max() > 1  # the test exercises merging
    names = bin_labels(b.f)
    for c, (o, i) in enumerate(tr.channel_labels()):
        msg = deserialize_message(live['got'][bins_topic(PREFIX, o, i)][-1], JointState)
        assert stamp_ns(msg.header.stamp) == stamp and msg.header.frame_id == f'{o}/{i}'
        n = len(msg.name)
        assert 0 < n <= BINS <= PLOTJUGGLER_DEFAULT_MAX_ARRAY
        assert len(msg.position) == len(msg.velocity) == len(msg.effort) == n
        # Series /topic/<name>/position: names unique, frequency-ordered, parse back to Hz.
        assert len(set(msg.name)) == n and list(msg.name) == sorted(msg.name) == names
        hz = np.array([float(s[:-2]) for s in msg.name])
        assert np.all(np.diff(hz) > 0) and hz[0] >= 0.5 - 0.005 and hz[-1] <= 30.005
        qi, pi = divmod(c, 3)
        np.testing.assert_allclose(msg.position, b.magnitude[:, qi, pi], rtol=1e-9)
        np.testing.assert_allclose(msg.velocity, b.phase_deg[:, qi, pi], rtol=1e-9,
                                   atol=1e-9)
        np.testing.assert_allclose(msg.effort, b.coherence[:, qi, pi], rtol=1e-9)
        assert np.all(np.isfinite(msg.position))  # PlotJuggler drops NaN samples


def test_plot_parameters_validated_and_switched_off_at_run_time(live):
    assert not live['bad'].successful and 'plot.band_hz' in live['bad'].reason
    assert live['off'].successful
    assert live['gone'], 'the plotting topics stayed after plot.enabled:=false'


def test_recorded_bag_opens_with_the_jazzy_typestore(live):
    """Record what arrived into MCAP (schemas embedded, as the tools need) and read it back."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    path = live['bag_dir'] / 'plots'
    topics = {spectrum_topic(PREFIX, 'head.z', 'platform.z'): 'geometry_msgs/msg/PolygonStamped',
              bins_topic(PREFIX, 'head.z', 'platform.z'): 'sensor_msgs/msg/JointState'}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for topic, kind in topics.items():
            conn = writer.add_connection(topic, kind, typestore=store)
            for k, raw in enumerate(live['got'][topic]):
                writer.write(conn, 1_700_000_000 * 10 ** 9 + k, raw)
    with AnyReader([path], default_typestore=store) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in conns.items()} == topics
        for c in conns.values():
            assert c.msgcount == len(live['got'][c.topic])
            # The definition rides in the bag: Foxglove and PlotJuggler need no ROS install.
            assert 'float32 x' in c.msgdef.data or 'float64[] position' in c.msgdef.data
        last = {}
        for conn, _, raw in reader.messages():
            last[conn.topic] = reader.deserialize(raw, conn.msgtype)
    poly = last[spectrum_topic(PREFIX, 'head.z', 'platform.z')]
    ref = deserialize_message(live['got'][spectrum_topic(PREFIX, 'head.z', 'platform.z')][-1],
                              PolygonStamped)
    assert poly.header.frame_id == 'head.z/platform.z'
    assert (poly.header.stamp.sec, poly.header.stamp.nanosec) == \
        (ref.header.stamp.sec, ref.header.stamp.nanosec)
    assert [(p.x, p.y, p.z) for p in poly.polygon.points] == \
        [(p.x, p.y, p.z) for p in ref.polygon.points]
    joints = last[bins_topic(PREFIX, 'head.z', 'platform.z')]
    assert len(joints.name) == len(joints.position) <= BINS
    assert joints.name[0].endswith('Hz')


def test_polygon_cdr_is_what_rclpy_and_rosbags_read_and_write():
    """The hand-made CDR decodes to the same fields in both and re-encodes identically."""
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(2)
    for frame in ('', 'a', 'head.z/platform.z', 'x' * 13):
        n = int(rng.integers(0, 40))
        x, y, z = (rng.standard_normal(n) for _ in range(3))
        raw = polygon_cdr(1_700_000_123_456_789_012, frame, x, y, z)
        msg = deserialize_message(raw, PolygonStamped)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1_700_000_123, 456_789_012)
        assert msg.header.frame_id == frame
        got = np.array([(p.x, p.y, p.z) for p in msg.polygon.points]).reshape(n, 3)
        np.testing.assert_array_equal(got, np.column_stack([x, y, z]).astype(np.float32))
        theirs = store.deserialize_cdr(raw, 'geometry_msgs/msg/PolygonStamped')
        assert theirs.header.frame_id == frame and len(theirs.polygon.points) == n
        # rosbags zero-fills the padding, as polygon_cdr does (rclpy leaves it undefined).
        assert store.serialize_cdr(theirs, 'geometry_msgs/msg/PolygonStamped') == raw
        assert deserialize_message(serialize_message(msg), PolygonStamped) == msg


def test_band_above_nyquist_is_clipped_and_empty_band_gives_empty_messages():
    from wbv_ros.core.spectral import Transmissibility
    f = np.linspace(0, 20.0, 201)
    h = np.ones((201, 1, 1), complex)
    tr = Transmissibility(f=f, h1=h, h2=h, coherence=np.ones(h.shape),
                          multiple_coherence=np.ones((201, 1)), n_averages=3.0,
                          input_labels=('platform.z',), output_labels=('head.z',))
    vals = defaults(TRANSMISSIBILITY_PARAMS)
    raw, joints = plot_messages(tr, 5, vals)[('head.z', 'platform.z')]
    pts = deserialize_message(raw, PolygonStamped).polygon.points
    assert len(pts) == 196 and math.isclose(pts[-1].x, 20.0)  # 0.5 … 20 Hz, not 30
    assert 0 < len(joints.name) <= 100
    vals['plot.band_hz'] = [25.0, 30.0]
    raw, joints = plot_messages(tr, 5, vals)[('head.z', 'platform.z')]
    assert len(deserialize_message(raw, PolygonStamped).polygon.points) == 0
    assert len(joints.name) == 0
    vals['plot.enabled'] = False
    assert plot_messages(tr, 5, vals) == {}


def test_a_channel_without_a_valid_topic_name_is_skipped_not_fatal(ros):
    from rclpy.qos import QoSProfile

    from wbv_ros.core.spectral import Transmissibility
    from wbv_ros.nodes.plotting_msgs import PlotPublishers
    f = np.linspace(0, 50.0, 101)
    h = np.ones((101, 2, 1), complex)
    tr = Transmissibility(f=f, h1=h, h2=h, coherence=np.ones(h.shape),
                          multiple_coherence=np.ones((101, 2)), n_averages=3.0,
                          input_labels=('platform.z',), output_labels=('1st.z', 'head.z'))
    node = rclpy.create_node('test_plot_names', context=ros)
    try:
        plots = PlotPublishers(node, PREFIX, QoSProfile(depth=1))
        plots.publish(tr, 5, defaults(TRANSMISSIBILITY_PARAMS))  # no exception
        plots.publish(tr, 6, defaults(TRANSMISSIBILITY_PARAMS))
        assert plots.topics == [spectrum_topic(PREFIX, 'head.z', 'platform.z'),
                                bins_topic(PREFIX, 'head.z', 'platform.z')]
        plots.close()
        assert plots.topics == []
    finally:
        node.destroy_node()
