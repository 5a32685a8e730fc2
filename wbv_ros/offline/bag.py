# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Read and write IMU recordings with rosbags: rosbag2 (sqlite3, mcap) and ROS 1 bags.

Reading picks only the header stamp and the linear acceleration out of the serialized bytes
(ROS 2 CDR or ROS 1), grouped by message length and decoded with one numpy view per group,
instead of deserializing whole messages: that is what keeps ``analyze`` close to the rate at
which rosbags can iterate a bag. Messages that do not fit the fast path (big-endian CDR) are
deserialized by rosbags.
"""

from __future__ import annotations

from dataclasses import dataclass
import gc
from operator import itemgetter
from pathlib import Path
import shutil
import tempfile
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.files import check_output_dir

IMU_TYPE = 'sensor_msgs/msg/Imu'
PLATFORM_TOPIC = '/wbv/platform/imu'
# Bytes of an Imu after the header's frame_id (aligned): orientation, its covariance, angular
# velocity and its covariance come before linear_acceleration.
_ACC_AFTER_HEADER = 32 + 72 + 24 + 72

TopicChooser = Callable[[dict[str, str]], Mapping[str, str]]
"""Bag topic → message type, to role → topic (see :func:`read_imu_streams`)."""


def body_topic(segment: str, namespace: str = '/wbv') -> str:
    """Default topic of a body segment's IMU, e.g. ``/wbv/body/head/imu``."""
    return f'{namespace}/body/{segment}/imu'


def default_topics(segments: Sequence[str], namespace: str = '/wbv') -> dict[str, str]:
    """Role → topic for the platform and the given segments (DESIGN.md bag layout)."""
    out = {'platform': f'{namespace}/platform/imu'}
    out.update({s: body_topic(s, namespace) for s in segments})
    return out


def parse_topic_overrides(items: Iterable[str]) -> dict[str, str]:
    """
    Parse ``role=/topic`` strings from the command line.

    Raises
    ------
    ConfigError
        If an item is not ``role=/topic``.
    """
    out = {}
    for item in items:
        role, sep, topic = item.partition('=')
        if not sep or not role or not topic.startswith('/'):
            raise ConfigError(f'--topic {item!r} must look like role=/topic (e.g. '
                              f'platform=/imu/data_raw)')
        out[role.strip()] = topic.strip()
    return out


@dataclass(frozen=True)
class ImuSeries:
    """
    One IMU stream: stamps [ns] (header.stamp) and linear acceleration [m/s²] (n, 3).

    ``record_ns`` is the bag's receive time of each message when it differs from the stamp
    (a driver that delivers late or out of order); None means "received at the stamp".
    """

    t_ns: NDArray[np.int64]
    acc: NDArray[np.float64]
    frame_id: str = ''
    record_ns: NDArray[np.int64] | None = None


def _anyreader(paths: Sequence[Path]):  # type: ignore[no-untyped-def]
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import get_typestore, Stores
    missing = [str(p) for p in paths if not Path(p).exists()]
    if missing:
        raise BagError(f'no such bag: {", ".join(missing)}')
    try:
        reader = AnyReader([Path(p) for p in paths],
                           default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except AnyReaderError as err:
        raise BagError(f'cannot read {", ".join(map(str, paths))}: {err}') from err
    except Exception as err:  # rosbags raises assorted errors on corrupt files
        raise BagError(f'cannot read {", ".join(map(str, paths))}: '
                       f'{type(err).__name__}: {err}') from err
    return reader


def bag_topics(path: Path) -> dict[str, str]:
    """Topic → message type of a bag."""
    reader = _anyreader([path])
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def read_imu_streams(path: Path, topics: Mapping[str, str] | TopicChooser
                     ) -> dict[str, ImuSeries]:
    """
    Read the IMU streams of one bag (opened once).

    Parameters
    ----------
    path : Path
        A rosbag2 directory (sqlite3 or mcap), a ``.db3``/``.mcap`` file's directory, or a ROS
        1 ``.bag`` file.
    topics : mapping or callable
        Role → topic (several roles may share a topic), or a function that receives the
        bag's topic → message type and returns that mapping (so that choosing the topics
        needs no second opening of the bag).

    Returns
    -------
    dict
        Role → :class:`ImuSeries`, samples in bag order (the pipeline sorts out disorder).

    Raises
    ------
    BagError
        If the bag cannot be read, a topic is missing or is not ``sensor_msgs/msg/Imu``.
    """
    from wbv_ros.offline import progress
    path = Path(path)
    reader = _anyreader([path])
    try:
        by_topic = {c.topic: c for c in reader.connections}
        if callable(topics):
            topics = topics({c.topic: c.msgtype for c in reader.connections})
        wanted = sorted(set(topics.values()))
        for role, topic in topics.items():
            if topic not in by_topic:
                imus = sorted(t for t, c in by_topic.items() if c.msgtype == IMU_TYPE)
                raise BagError(f'{path}: topic {topic} ({role}) not in bag; Imu topics there: '
                               f'{", ".join(imus) or "none"} (map one with --topic '
                               f'{role}=/topic)')
            if by_topic[topic].msgtype != IMU_TYPE:
                raise BagError(f'{path}: topic {topic} ({role}) is {by_topic[topic].msgtype}, '
                               f'not {IMU_TYPE}')
        conns = [c for c in reader.connections if c.topic in wanted]
        # One pass over every wanted connection; the per-message work stays in C (list(),
        # map, itemgetter): the grouping by topic and the decoding are numpy operations.
        readers = getattr(reader, 'readers', [])
        # The cyclic garbage collector would scan the growing list of message tuples again
        # and again (none of them is garbage): paused while they are collected.
        collect = gc.isenabled()
        gc.disable()
        try:
            if len(readers) == 1:  # skip AnyReader's merge of several bags (same order)
                it = readers[0].messages(connections=conns)
            else:
                it = reader.messages(connections=conns)
            if progress.enabled():  # per-message bar only on a terminal (it costs a loop)
                it = progress.bar(it, f'reading {path.name}', unit='msg',
                                  total=sum(int(getattr(c, 'msgcount', 0)) for c in conns)
                                  or None)
            msgs = list(it)
            datas = list(map(itemgetter(2), msgs))
            conn_ids = np.fromiter(map(id, map(itemgetter(0), msgs)), dtype=np.int64,
                                   count=len(msgs))
            del msgs
        except Exception as err:  # a truncated or corrupt bag fails mid-iteration
            raise BagError(f'{path}: cannot read messages: {type(err).__name__}: {err}') \
                from err
        finally:
            if collect:
                gc.enable()
        lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
        ros1 = not reader.is2
        series = {}
        for topic in wanted:
            ids = [id(c) for c in conns if c.topic == topic]
            sel = np.flatnonzero(np.isin(conn_ids, ids)) if len(ids) > 1 else \
                np.flatnonzero(conn_ids == ids[0])
            series[topic] = _decode(datas, sel, lengths[sel], ros1, reader)
    finally:
        reader.close()
    return {role: series[topic] for role, topic in topics.items()}


def _take(datas: list[bytes], idx: NDArray[np.intp]) -> Sequence[bytes]:
    """``[datas[i] for i in idx]`` with the loop in C."""
    if idx.size == 1:
        return [datas[int(idx[0])]]
    return itemgetter(*idx.tolist())(datas)  # type: ignore[no-any-return]


def _decode(datas: list[bytes], sel: NDArray[np.intp], lengths: NDArray[np.int64],
            ros1: bool, reader) -> ImuSeries:  # type: ignore[no-untyped-def]
    """Decode the messages ``datas[sel]`` of lengths ``lengths`` (one topic, bag order)."""
    n = sel.size
    t_ns = np.empty(n, np.int64)
    acc = np.empty((n, 3))
    frame = ''
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        blob = np.frombuffer(b''.join(_take(datas, sel[idx])), dtype=np.uint8)
        rows = blob.reshape(idx.size, int(length))
        if ros1:
            # seq u32, stamp (u32 sec, u32 nsec), frame_id (u32 len, no NUL), then packed f64.
            sec = rows[:, 4:8].copy().view('<u4')[:, 0].astype(np.int64)
            nsec = rows[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
            slen = rows[:, 12:16].copy().view('<u4')[:, 0].astype(np.int64)
            start = 16 + slen
            off = start + _ACC_AFTER_HEADER
            ok = np.ones(idx.size, bool)
        else:
            little = rows[:, 1] == 1
            sec = rows[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64)
            nsec = rows[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
            slen = rows[:, 12:16].copy().view('<u4')[:, 0].astype(np.int64)
            # CDR alignment counts from after the 4-byte encapsulation header.
            body = 12 + slen
            body = (body + 7) // 8 * 8
            off = 4 + body + _ACC_AFTER_HEADER
            ok = little
        ok &= off + 24 <= length
        every = bool(np.all(ok))
        good = idx if every else idx[ok]
        if good.size:
            offs = off if every else off[ok]
            r = rows if every else rows[ok]  # no copy of the whole group in the usual case
            if np.all(offs == offs[0]):
                vals = r[:, offs[0]:offs[0] + 24].copy().view('<f8')
            else:
                vals = np.stack([r[k, o:o + 24].copy().view('<f8') for k, o in enumerate(offs)])
            acc[good] = vals
            t_ns[good] = sec[ok] * 1_000_000_000 + nsec[ok]
            if not frame:
                # Both layouts put frame_id's characters at byte 16.
                frame = bytes(r[0, 16:16 + int(slen[ok][0])]).rstrip(b'\0').decode(
                    'utf-8', 'replace')
        for i in idx[~ok]:
            msg = reader.deserialize(datas[int(sel[i])], IMU_TYPE)
            t_ns[i] = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
            a = msg.linear_acceleration
            acc[i] = (a.x, a.y, a.z)
            frame = frame or msg.header.frame_id
    return ImuSeries(t_ns, acc, frame)


def imu_cdr(t_ns: NDArray[np.int64], acc: NDArray[np.float64], frame_id: str = 'imu',
            acc_covariance: float = 0.0) -> list[bytes]:
    """
    Serialize Imu messages to little-endian CDR with numpy (orientation unknown, REP-145).

    Equal to ``typestore.serialize_cdr`` of the same messages (a test checks this): the
    orientation covariance[0] is -1 ("orientation not provided"), angular velocity zero.
    """
    fid = frame_id.encode() + b'\0'
    head = 12 + len(fid)
    pad = (-head) % 8
    n = len(t_ns)
    size = 4 + head + pad + _ACC_AFTER_HEADER + 24 + 72
    buf = np.zeros((n, size), np.uint8)
    buf[:, 1] = 1  # CDR_LE
    t = np.asarray(t_ns, np.int64)
    buf[:, 4:8] = (t // 1_000_000_000).astype('<i4').view(np.uint8).reshape(n, 4)
    buf[:, 8:12] = (t % 1_000_000_000).astype('<u4').view(np.uint8).reshape(n, 4)
    buf[:, 12:16] = np.frombuffer(np.uint32(len(fid)).astype('<u4').tobytes(), np.uint8)
    buf[:, 16:16 + len(fid)] = np.frombuffer(fid, np.uint8)
    o = 4 + head + pad
    doubles = np.zeros((n, (size - o) // 8))
    doubles[:, 3] = 1.0  # orientation w
    doubles[:, 4] = -1.0  # orientation_covariance[0] = -1: no orientation estimate
    base = (_ACC_AFTER_HEADER) // 8
    doubles[:, base:base + 3] = acc
    doubles[:, base + 3] = doubles[:, base + 7] = doubles[:, base + 11] = acc_covariance
    buf[:, o:] = doubles.astype('<f8').view(np.uint8).reshape(n, -1)
    return [row.tobytes() for row in buf]


# What a rosbag2 directory holds: its metadata and its storage files (sqlite3 with journal
# files, or mcap); anything else means the directory is not (only) a bag.
_BAG_FILE_SUFFIXES = ('.db3', '.db3-shm', '.db3-wal', '.db3-journal', '.mcap', '.zstd')


def check_replaceable_bag(path: Path) -> None:
    """
    Refuse to replace ``path`` unless it is a rosbag2 directory and nothing else.

    ``--overwrite`` deletes the old bag; a directory with other files in it (or a file, a
    symlink, a device) is not a bag and must never be removed on that flag.

    Raises
    ------
    BagError
        ``path`` is not a plain directory holding only metadata.yaml and storage files.
    """
    if path.is_symlink() or not path.is_dir():
        raise BagError(f'{path} is not a bag directory: refusing to replace it')
    names = [e.name for e in path.iterdir()]
    others = [n for n in names if n != 'metadata.yaml' and not n.endswith(_BAG_FILE_SUFFIXES)]
    if 'metadata.yaml' not in names or others:
        what = f'holds {others[0]!r}' if others else 'has no metadata.yaml'
        raise BagError(f'{path} is not a bag ({what}): refusing to replace it')
    if any(not (path / n).is_file() or (path / n).is_symlink() for n in names):
        raise BagError(f'{path} holds something other than bag files: refusing to replace it')


def write_imu_bag(path: Path, streams: Mapping[str, ImuSeries], storage: str = 'sqlite3',
                  overwrite: bool = False) -> Path:
    """
    Write IMU streams to a rosbag2 bag (Jazzy typestore), in receive-time order.

    The bag is written to a temporary directory beside ``path`` and renamed at the end, so a
    failure never leaves a half-written bag.

    Parameters
    ----------
    path : Path
        Bag directory to create.
    streams : mapping
        Topic → :class:`ImuSeries`.
    storage : {'sqlite3', 'mcap'}
        Storage plugin.
    overwrite : bool
        Replace an existing bag.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    plugins = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}
    if storage not in plugins:
        raise ConfigError(f'storage={storage!r} must be sqlite3 or mcap')
    path = Path(path)
    if path.exists() or path.is_symlink():
        if not overwrite:
            raise BagError(f'{path} exists (pass overwrite to replace it)')
        check_replaceable_bag(path)
    check_output_dir(path.parent)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix='.wbv-bag-', dir=path.parent))
    inner = tmp / path.name
    store = get_typestore(Stores.ROS2_JAZZY)
    try:
        with Writer(inner, version=9, storage_plugin=plugins[storage]) as writer:
            conns, stamps, datas, which = [], [], [], []
            for ci, (topic, s) in enumerate(streams.items()):
                conns.append(writer.add_connection(topic, IMU_TYPE, typestore=store))
                datas.extend(imu_cdr(s.t_ns, s.acc, s.frame_id or 'imu'))
                stamps.append(np.asarray(s.t_ns if s.record_ns is None else s.record_ns,
                                         np.int64))
                which.append(np.full(len(s.t_ns), ci))
            t_all = np.concatenate(stamps) if stamps else np.empty(0, np.int64)
            w_all = np.concatenate(which) if which else np.empty(0, int)
            for i in np.argsort(t_all, kind='stable'):
                writer.write(conns[w_all[i]], int(t_all[i]), datas[i])
        if path.exists():
            shutil.rmtree(path)
        inner.rename(path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
