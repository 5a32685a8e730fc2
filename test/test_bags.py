# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Bags: CDR layout, sqlite3/mcap round trips, real third-party bags, CLI errors."""

from __future__ import annotations

import json
from pathlib import Path
import shutil
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
import yaml

from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.imu import ImuSeries as CoreImuSeries
from wbv_ros.core.rig import record, RigConfig
import wbv_ros.offline.bag as bagmod
from wbv_ros.offline.bag import (
    bag_topics,
    default_topics,
    imu_cdr,
    IMU_TYPE,
    ImuSeries,
    read_imu_streams,
    write_imu_bag,
)
from wbv_ros.offline.imucodec import encode, ImuMessage

REPO = Path(__file__).resolve().parents[1]

STORE = get_typestore(Stores.ROS2_JAZZY)
PHIDGETS = 'imu_tools_phidgets'


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'wbv_ros.cli', *args],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.mark.parametrize('frame', ['imu', 'head_imu', 'x', 'a' * 13])
def test_imu_cdr_equals_rosbags_serialization(frame):
    rng = np.random.default_rng(1)
    t = np.sort(rng.integers(0, (2 ** 31 - 1) * 10 ** 9, 3))  # int32 seconds
    acc = rng.standard_normal((3, 3))
    for raw, ti, ai in zip(imu_cdr(t, acc, frame, 0.01), t, acc):
        Imu = STORE.types['sensor_msgs/msg/Imu']
        Header = STORE.types['std_msgs/msg/Header']
        Time = STORE.types['builtin_interfaces/msg/Time']
        Quat = STORE.types['geometry_msgs/msg/Quaternion']
        Vec = STORE.types['geometry_msgs/msg/Vector3']
        ocov = np.zeros(9)
        ocov[0] = -1.0
        msg = Imu(header=Header(stamp=Time(sec=int(ti // 10 ** 9), nanosec=int(ti % 10 ** 9)),
                                frame_id=frame),
                  orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=ocov,
                  angular_velocity=Vec(x=0.0, y=0.0, z=0.0),
                  angular_velocity_covariance=np.zeros(9),
                  linear_acceleration=Vec(x=ai[0], y=ai[1], z=ai[2]),
                  linear_acceleration_covariance=np.diag([0.01] * 3).ravel())
        assert bytes(STORE.serialize_cdr(msg, 'sensor_msgs/msg/Imu')) == raw


@pytest.fixture(scope='module')
def rig_streams():
    rec = record(RigConfig(seed=2), 12.0, start_ns=1_700_000_000 * 10 ** 9)
    topics = default_topics(RigConfig().segments)
    return {topics[n]: ImuSeries(c.t_ns, c.acc, f'{n}_imu') for n, c in rec.items()}


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_round_trip(tmp_path, rig_streams, storage):
    path = write_imu_bag(tmp_path / 'bag', rig_streams, storage=storage)
    roles = {t.split('/')[-2] if 'body' in t else 'platform': t for t in rig_streams}
    back = read_imu_streams(path, roles)
    for role, topic in roles.items():
        assert np.array_equal(back[role].t_ns, rig_streams[topic].t_ns)
        assert np.array_equal(back[role].acc, rig_streams[topic].acc)
        assert back[role].frame_id == rig_streams[topic].frame_id
    # The fast field picker agrees with rosbags' own deserializer.
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            break
    role = 'platform' if conn.topic.endswith('platform/imu') else conn.topic.split('/')[-2]
    assert msg.linear_acceleration.z == back[role].acc[0, 2]
    with pytest.raises(BagError, match='exists'):
        write_imu_bag(tmp_path / 'bag', rig_streams, storage=storage)


def test_analyze_same_result_from_sqlite3_and_mcap(tmp_path, rig_streams):
    docs = []
    for storage in ('sqlite3', 'mcap'):
        bag = write_imu_bag(tmp_path / storage, rig_streams, storage=storage)
        out = tmp_path / f'{storage}.json'
        r = _cli('analyze', str(bag), '--json', str(out), '--fs', '200', '--quiet')
        assert r.returncode == 0, r.stderr
        doc = json.loads(out.read_text())
        docs.append(doc['channels'])
    assert docs[0] == docs[1]
    assert len(docs[0]) == 27


def _phidgets(realdata: Path) -> dict[str, Path]:
    d = realdata / PHIDGETS
    return {'ros1': d / 'phidgets_imu_upside_down.bag',
            'sqlite3': d / 'phidgets_imu_upside_down_rosbag2',
            'mcap': d / 'phidgets_imu_upside_down_mcap'}


def test_real_bag_reads_identically_as_ros1_sqlite3_and_mcap(realdata):
    series = {k: read_imu_streams(p, {'platform': '/imu/data_raw'})['platform']
              for k, p in _phidgets(realdata).items()}
    ref = series['ros1']
    assert ref.t_ns.size == 13964  # SOURCES.md
    assert ref.acc[:, 2].mean() == pytest.approx(-9.88, abs=0.02)  # upside down
    assert ref.frame_id == 'imu'
    for k in ('sqlite3', 'mcap'):
        assert np.array_equal(series[k].t_ns, ref.t_ns), k
        assert np.array_equal(series[k].acc, ref.acc), k


def test_real_bag_analysis_json_and_report(realdata, tmp_path):
    """Same IMU as platform and head: H1 is exactly 1, the same in all three formats."""
    docs = {}
    for kind, path in _phidgets(realdata).items():
        out = tmp_path / f'{kind}.json'
        rep = tmp_path / f'report_{kind}'
        r = _cli('analyze', str(path), '--topic', 'platform=/imu/data_raw', '--topic',
                 'head=/imu/data_raw', '--nperseg', '512', '--json', str(out), '--report',
                 str(rep), '--quiet')
        assert r.returncode == 0, r.stderr
        docs[kind] = json.loads(out.read_text())
        assert (rep / 'transmissibility_head.png').stat().st_size > 10_000
        assert (rep / 'index.html').exists()
    doc = docs['ros1']
    assert doc['schema'] == 'wbv_ros.analysis/1'
    assert doc['welch']['fs_hz'] == 250.0
    health = doc['health'][str(_phidgets(realdata)['ros1'])]['streams']['platform']
    assert health['received'] == 13964
    for ch in doc['channels']:
        same = ch['output'].split('.')[1] == ch['input'].split('.')[1]
        h = np.array([v for v in ch['h1_magnitude'][1:]], dtype=float)
        np.testing.assert_allclose(h, 1.0 if same else 0.0, atol=1e-6)
    for kind in ('sqlite3', 'mcap'):
        assert docs[kind]['channels'] == doc['channels'], kind


def test_low_rate_real_bag(realdata, tmp_path):
    """The 50 Hz Jackal bag: the band is clipped below its 25 Hz Nyquist frequency."""
    out = tmp_path / 'j.json'
    r = _cli('analyze', str(realdata / 'robot_localization_jackal' / 'test2.bag'), '--topic',
             'platform=/imu/data', '--topic', 'base=/imu/data', '--nperseg', '256',
             '--json', str(out), '--quiet')
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    assert doc['welch']['fs_hz'] == 50.0
    assert doc['config']['band_hz'][1] <= 22.5


def test_missing_topic_is_one_line_exit_2(tmp_path, rig_streams):
    bag = write_imu_bag(tmp_path / 'b', rig_streams, storage='mcap')
    r = _cli('analyze', str(bag), '--topic', 'platform=/nope/imu', '--topic',
             'head=/wbv/body/head/imu')
    assert r.returncode == 2
    assert r.stderr.count('\n') == 1
    assert '/nope/imu' in r.stderr and '/wbv/platform/imu' in r.stderr


@pytest.mark.parametrize('damage', ['truncate', 'garbage', 'missing'])
def test_malformed_bag_is_one_line_exit_2(tmp_path, rig_streams, damage):
    bag = write_imu_bag(tmp_path / 'b', rig_streams, storage='sqlite3')
    db = next(bag.glob('*.db3'))
    if damage == 'truncate':
        data = db.read_bytes()
        db.write_bytes(data[:len(data) // 3])
    elif damage == 'garbage':
        (bag / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed\n')
    else:
        bag = tmp_path / 'not_there'
    out = tmp_path / 'x.json'
    r = _cli('analyze', str(bag), '--json', str(out))
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.count('\n') == 1 and 'error' in r.stderr
    assert not out.exists()
    assert not list(tmp_path.glob('.x.json*'))  # no half-written file left behind


def test_bad_option_is_one_line_exit_2(tmp_path, rig_streams):
    bag = write_imu_bag(tmp_path / 'b', rig_streams, storage='mcap')
    for args in (['--nperseg', '4'], ['--overlap', '1.5'], ['--band', '5,1'],
                 ['--topic', 'platform'], ['--inputs', 'q'], ['--window', 'nope']):
        r = _cli('analyze', str(bag), *args)
        assert r.returncode == 2, (args, r.stderr)
        assert r.stderr.count('\n') == 1, (args, r.stderr)


def test_one_imu_series_type_for_rig_bags_and_pipeline():
    rec = record(RigConfig(seed=1), 1.0)
    assert ImuSeries is CoreImuSeries
    assert all(type(c) is CoreImuSeries for c in rec.values())


def _read_both(path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[dict, dict]:
    """The bulk read and rosbags' message iterator (the fallback) on the same bag."""
    topics = {t: t for t, kind in bag_topics(path).items() if kind == IMU_TYPE}
    fast = read_imu_streams(path, topics)
    with monkeypatch.context() as m:
        m.setattr(bagmod, '_read_storages', lambda reader, conns: None)
        m.setattr(bagmod, '_open_sqlite3', lambda path: None)
        slow = read_imu_streams(path, topics)
    return fast, slow


def _assert_same(fast: dict, slow: dict) -> None:
    assert fast.keys() == slow.keys()
    for t in fast:
        assert np.array_equal(fast[t].t_ns, slow[t].t_ns), t
        assert np.array_equal(fast[t].acc, slow[t].acc, equal_nan=True), t
        assert fast[t].frame_id == slow[t].frame_id, t


@pytest.mark.parametrize('name', ['rig_head_faults_mcap', 'rig_head_mcap', 'rig_trunk_sqlite3'])
def test_bulk_read_equals_rosbags_iteration_on_the_sample_bags(name, monkeypatch):
    """Same samples, same order (the faults bag has swaps, duplicates and late messages)."""
    fast, slow = _read_both(REPO / 'bags' / name, monkeypatch)
    _assert_same(fast, slow)
    assert sum(s.t_ns.size for s in fast.values()) > 4000


def test_bulk_read_equals_rosbags_iteration_on_the_real_bags(realdata, monkeypatch):
    for path in _phidgets(realdata).values():
        _assert_same(*_read_both(path, monkeypatch))


def _write_raw_bag(path: Path, messages: list[tuple[str, int, bytes]], storage: str = 'sqlite3',
                   compression: str | None = None) -> Path:
    """A bag written by rosbags from raw payloads (which may be anything)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    writer = Writer(path, version=9, storage_plugin=plugin)
    if compression:
        writer.set_compression(CompressionMode[compression.upper()], CompressionFormat.ZSTD)
    with writer:
        conns = {}
        for topic, t, raw in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, IMU_TYPE, typestore=STORE)
            writer.write(conns[topic], t, raw)
    return path


def _mixed_messages(n: int = 60) -> list[tuple[str, int, bytes]]:
    """Two topics, interleaved, equal receive times across topics, both CDR byte orders."""
    out = []
    for i in range(n):
        for k, topic in enumerate(('/a/imu', '/b/imu')):
            m = ImuMessage(10 ** 18 + i * 10 ** 7, ('a' * (i % 9)) if k else 'b_imu',
                           linear_acceleration=(i, k, -i))
            out.append((topic, 10 ** 18 + (i // 2) * 10 ** 7, encode(m, little_endian=i % 3 > 0)))
    return out


@pytest.mark.parametrize('storage, compression', [('sqlite3', None), ('mcap', None),
                                                  ('sqlite3', 'message'), ('mcap', 'file')])
def test_bulk_read_mixed_lengths_byte_orders_and_compression(tmp_path, monkeypatch, storage,
                                                             compression):
    bag = _write_raw_bag(tmp_path / 'b', _mixed_messages(), storage, compression)
    fast, slow = _read_both(bag, monkeypatch)
    _assert_same(fast, slow)
    assert fast['/b/imu'].acc[:, 0].tolist() == list(range(60))
    assert fast['/a/imu'].frame_id == 'b_imu' and fast['/b/imu'].frame_id == ''


@pytest.mark.parametrize('storage', ['sqlite3', 'mcap'])
def test_malformed_message_is_a_bag_error_naming_topic_and_index(tmp_path, storage):
    msgs = _mixed_messages(10)
    # After the 4th /b/imu message, received at the same time: the 5th in bag order.
    msgs.insert(8, ('/b/imu', 10 ** 18 + 10 ** 7, b'\0\1\0\0\7'))
    bag = _write_raw_bag(tmp_path / 'b', msgs, storage)
    with pytest.raises(BagError) as err:
        read_imu_streams(bag, {'platform': '/a/imu', 'head': '/b/imu'})
    text = str(err.value)
    assert '/b/imu message 4 ' in text and '5 bytes' in text and '\n' not in text
    got = read_imu_streams(bag, {'platform': '/a/imu', 'head': '/b/imu'}, on_malformed='drop')
    assert got['head'].malformed == 1 and got['head'].t_ns.size == 10
    assert got['platform'].malformed == 0 and got['platform'].t_ns.size == 10
    with pytest.raises(ConfigError):
        read_imu_streams(bag, {'platform': '/a/imu'}, on_malformed='ignore')


def test_garbage_payload_bag_is_one_line_exit_2(tmp_path):
    rng = np.random.default_rng(0)
    msgs = [(topic, 10 ** 18 + i * 10 ** 7, encode(ImuMessage(10 ** 18 + i * 10 ** 7, 'imu')))
            for i in range(400) for topic in ('/wbv/platform/imu', '/wbv/body/head/imu')]
    msgs[501] = (msgs[501][0], msgs[501][1], rng.bytes(300))
    bag = _write_raw_bag(tmp_path / 'g', msgs, 'mcap')
    r = _cli('analyze', str(bag), '--quiet')
    assert r.returncode == 2, r.stderr
    assert r.stderr.count('\n') == 1 and '/wbv/body/head/imu message 250' in r.stderr


def test_plain_sqlite3_bags_are_read_without_rosbags_opening_them(tmp_path, monkeypatch):
    """rosbags' opening counts every topic's messages (a scan of the table): not needed."""
    sq = REPO / 'bags' / 'rig_trunk_sqlite3'
    topics = {t: t for t, kind in bag_topics(sq).items() if kind == IMU_TYPE}
    want = read_imu_streams(sq, topics)
    with monkeypatch.context() as m:
        def refuse(paths):
            raise AssertionError('rosbags opened the bag')
        m.setattr(bagmod, 'open_anyreader', refuse)
        _assert_same(read_imu_streams(sq, topics), want)
        with AnyReader([sq], default_typestore=STORE) as reader:
            assert bag_topics(sq) == {c.topic: c.msgtype for c in reader.connections}
    # What is not plainly such a bag is left to rosbags.
    assert bagmod._open_sqlite3(REPO / 'bags' / 'rig_head_mcap') is None
    zbag = _write_raw_bag(tmp_path / 'z', _mixed_messages(4), 'sqlite3', 'message')
    assert bagmod._open_sqlite3(zbag) is None
    odd = tmp_path / 'odd'
    shutil.copytree(sq, odd)
    meta = odd / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('/wbv/body/pelvis/imu', '/wbv/body/knee/imu'))
    assert bagmod._open_sqlite3(odd) is None  # the topics tables disagree with the metadata


def test_split_sqlite3_bag_reads_file_after_file_as_rosbags(tmp_path, monkeypatch):
    msgs = _mixed_messages(40)
    second = msgs[40:]
    second[0], second[1] = second[1], second[0]  # the other topic first: other topic ids
    parts = [_write_raw_bag(tmp_path / 'p0', msgs[:40]), _write_raw_bag(tmp_path / 'p1', second)]
    split = tmp_path / 'split'
    split.mkdir()
    for i, part in enumerate(parts):
        shutil.copy(next(part.glob('*.db3')), split / f'split_{i}.db3')
    info = yaml.safe_load((parts[0] / 'metadata.yaml').read_text())
    meta = info['rosbag2_bagfile_information']
    meta['relative_file_paths'] = ['split_0.db3', 'split_1.db3']
    meta['message_count'] = len(msgs)
    for t in meta['topics_with_message_count']:
        t['message_count'] = len(msgs) // 2
    (split / 'metadata.yaml').write_text(yaml.safe_dump(info))
    with bagmod._open_sqlite3(split) as opened:
        ids = [{n: i for i, n, _ in rows} for _, rows in opened.files]
    assert ids[0]['/a/imu'] != ids[1]['/a/imu']
    fast, slow = _read_both(split, monkeypatch)
    _assert_same(fast, slow)
    assert fast['/b/imu'].acc[:, 0].tolist() == list(range(40))


def test_sqlite3_read_failure_is_left_to_rosbags(monkeypatch):
    sq = REPO / 'bags' / 'rig_trunk_sqlite3'
    topics = {t: t for t, kind in bag_topics(sq).items() if kind == IMU_TYPE}
    want = read_imu_streams(sq, topics)

    def broken(self, conns):
        raise RuntimeError('disk image is malformed')
    monkeypatch.setattr(bagmod._Sqlite3Bag, 'read', broken)
    _assert_same(read_imu_streams(sq, topics), want)
