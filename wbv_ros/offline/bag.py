# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Read and write IMU recordings with rosbags: rosbag2 (sqlite3, mcap) and ROS 1 bags.

Reading takes the serialized bytes of the wanted topics in bulk and decodes only the header
stamp and the linear acceleration with the one Imu codec (:mod:`wbv_ros.offline.imucodec`,
vectorized: no per-message Python objects), instead of deserializing whole messages. For
the two rosbag2 storages the bytes come without rosbags' per-message generators: sqlite3 in
one query (the one rosbags runs), mcap straight from the chunks through their message indexes.
A plain rosbag2 sqlite3 directory is also opened without rosbags (its metadata and the topics
tables: rosbags' opening counts the messages of every topic, a scan of the whole table that
costs about what reading it does). Anything else (ROS 1 bags, several bags, per-message
compression, an mcap without indexes, anything odd) goes through rosbags; the result is the
same, in the same order.
"""

from __future__ import annotations

import gc
from operator import itemgetter
from pathlib import Path, PurePath
import shutil
import tempfile
from typing import Any, Callable, Iterable, Mapping, NamedTuple, Sequence, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import BagError, ConfigError
from wbv_ros.core.files import check_output_dir
from wbv_ros.core.imu import ImuSeries
from wbv_ros.offline.imucodec import decode_packed, encode_many, IMU_TYPE, ImuCodecError

if TYPE_CHECKING:  # rosbags is imported where a bag is opened (start-up time)
    from rosbags.highlevel import AnyReader

__all__ = ['bag_topics', 'body_topic', 'check_replaceable_bag', 'default_topics', 'imu_cdr',
           'IMU_TYPE', 'ImuSeries', 'open_anyreader', 'parse_topic_overrides', 'PLATFORM_TOPIC',
           'read_imu_streams', 'write_imu_bag']

PLATFORM_TOPIC = '/wbv/platform/imu'
ON_MALFORMED = ('raise', 'drop')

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


def open_anyreader(paths: Sequence[Path]) -> AnyReader:
    """
    Open the bags ``paths`` with rosbags' :class:`AnyReader` (ROS 2 Jazzy types for ROS 1 bags).

    Raises
    ------
    BagError
        A bag is missing or cannot be read (truncated, corrupt).
    """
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


class _Topic(NamedTuple):
    """A topic of a bag opened without rosbags (what the readers here use of a connection)."""

    topic: str
    msgtype: str


class _Sqlite3Bag:
    """
    A rosbag2 sqlite3 directory opened without rosbags: metadata and the topics tables.

    rosbags' sqlite3 reader counts every topic's messages and the whole table when it opens
    a file (scans of the messages table that cost about what reading them does); the bulk
    read needs neither. :func:`_open_sqlite3` opens only what it can vouch for; the messages
    are read by :meth:`read` with the query of :func:`_read_sqlite3`.
    """

    is2 = True  # ROS 2 CDR

    def __init__(self, files: Sequence[tuple[Any, list[tuple[int, str, str]]]],
                 connections: Sequence[_Topic]) -> None:
        self.files = list(files)  # (apsw connection, [(topic id, name, type)]) per file
        self.connections = list(connections)

    def read(self, conns: Sequence[_Topic]) -> dict[str, Packed]:
        """Read the messages of ``conns``' topics, file after file (as rosbags does)."""
        wanted = {c.topic for c in conns}
        parts: dict[str, list[Packed]] = {t: [] for t in wanted}
        for db, topics in self.files:
            mine = {cid: name for cid, name, ty in topics if name in wanted and ty == IMU_TYPE}
            if mine:
                for topic, part in _read_sqlite3(db, mine).items():
                    parts[topic].append(part)
        return {t: _pack(p) for t, p in parts.items()}

    def close(self) -> None:
        """Close the database files."""
        for db, _ in self.files:
            db.close()
        self.files = []

    def __enter__(self) -> _Sqlite3Bag:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _open_sqlite3(path: Path) -> _Sqlite3Bag | None:
    """
    Open a plain rosbag2 sqlite3 directory without rosbags; None if it is not plainly one.

    Plainly one: a metadata.yaml of version <= 9 naming storage sqlite3, no compression,
    CDR topics, and files whose topics tables hold exactly the topics of the metadata.
    Anything else, or any error (a missing or corrupt file, unreadable metadata), is left
    to rosbags, which reads it or says what is wrong.
    """
    meta = path / 'metadata.yaml'
    if not meta.is_file():
        return None
    files: list[tuple[Any, list[tuple[int, str, str]]]] = []
    try:
        import apsw  # rosbags' own sqlite3 binding (faster rows than the stdlib's)
        import yaml
        loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
        info = yaml.load(meta.read_text(), Loader=loader)['rosbag2_bagfile_information']
        if info['storage_identifier'] != 'sqlite3' or int(info['version']) > 9 or \
                str(info.get('compression_mode') or 'none').lower() != 'none':
            return None
        listed = [t['topic_metadata'] for t in info['topics_with_message_count']]
        if any(t['serialization_format'] != 'cdr' for t in listed):
            return None
        for name in info['relative_file_paths']:
            db = apsw.Connection(f'file:{path / PurePath(name).name}?immutable=1',
                                 flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI)
            files.append((db, []))  # closed below if anything fails
            rows: list[Any] = db.execute('SELECT id, name, type FROM topics').fetchall()
            files[-1] = (db, [(int(i), str(n), str(t)) for i, n, t in rows])
        connections = [_Topic(str(t['name']), str(t['type'])) for t in listed]
        if not files or {(n, t) for _, tops in files for _, n, t in tops} != set(connections):
            raise ValueError('topics of the files and the metadata differ')
    except Exception:  # noqa: BLE001 - anything odd: rosbags decides
        for db, _ in files:
            db.close()
        return None
    return _Sqlite3Bag(files, connections)


def _open(path: Path) -> Any:
    """Open the bag ``path`` with :func:`_open_sqlite3` if it can, else with rosbags."""
    return _open_sqlite3(path) or open_anyreader([path])


def bag_topics(path: Path) -> dict[str, str]:
    """Topic → message type of a bag."""
    reader = _open(Path(path))
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def read_imu_streams(path: Path, topics: Mapping[str, str] | TopicChooser,
                     on_malformed: str = 'raise') -> dict[str, ImuSeries]:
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
    on_malformed : {'raise', 'drop'}
        What a message that is not an Imu does: stop the read with a :class:`BagError` naming
        the topic and the message (what the commands do: a bad recording is exit 2), or be
        dropped and counted in :attr:`ImuSeries.malformed`.

    Returns
    -------
    dict
        Role → :class:`ImuSeries`, samples in bag order (the pipeline sorts out disorder).

    Raises
    ------
    BagError
        If the bag cannot be read, a topic is missing or is not ``sensor_msgs/msg/Imu``, or
        (``on_malformed='raise'``) a message is not an Imu.
    """
    from wbv_ros.offline import progress
    if on_malformed not in ON_MALFORMED:
        raise ConfigError(f'on_malformed={on_malformed!r} must be one of {ON_MALFORMED}')
    path = Path(path)
    reader = _open(path)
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
        # On a terminal, one bar step for the bulk read and one per topic decoded.
        steps = progress.bar(['read', *wanted], f'reading {path.name}', unit='step')
        next(steps)
        packed = _read_packed(reader, conns, path)
        series = {}
        for topic in steps:
            blob, starts, lengths = packed[topic]
            try:
                b = decode_packed(blob, starts, lengths, ros1=not reader.is2,
                                  strict=on_malformed == 'raise')
            except ImuCodecError as err:
                more = f' ({err.count} such messages)' if err.count > 1 else ''
                raise BagError(f'{path}: {topic} message {err.index} (counted from 0 in bag '
                               f'order) is not an Imu: {err.reason}{more}') from None
            series[topic] = ImuSeries(b.t_ns, b.acc, b.frame_id, malformed=int(b.bad.size))
    finally:
        reader.close()
    return {role: series[topic] for role, topic in topics.items()}


Packed = tuple[NDArray[np.uint8], NDArray[np.int64], NDArray[np.int64]]
"""Messages of one topic: a byte buffer, each message's start and length in it (bag order)."""


def _read_packed(reader: Any, conns: Sequence[Any], path: Path) -> dict[str, Packed]:
    """
    Read the serialized messages of ``conns``, by topic, in the order rosbags would yield them.

    Raises
    ------
    BagError
        The bag cannot be read (truncated, corrupt).
    """
    # The cyclic garbage collector would scan the growing lists of message objects again and
    # again (none of them is garbage): paused while they are collected.
    collect = gc.isenabled()
    gc.disable()
    try:
        try:
            fast = reader.read(conns) if isinstance(reader, _Sqlite3Bag) else \
                _read_storages(reader, conns)
        except Exception:  # noqa: BLE001 - anything odd: rosbags' own iterator decides
            fast = None
        if fast is not None:
            return fast
        if isinstance(reader, _Sqlite3Bag):  # rosbags reads it (or says what is wrong)
            wanted = {c.topic for c in conns}
            other = open_anyreader([path])
            try:
                return _read_packed(other, [c for c in other.connections if c.topic in wanted],
                                    path)
            finally:
                other.close()
        return _read_iterated(reader, conns)
    except BagError:
        raise
    except Exception as err:  # a truncated or corrupt bag fails mid-iteration
        raise BagError(f'{path}: cannot read messages: {type(err).__name__}: {err}') from err
    finally:
        if collect:
            gc.enable()


def _pack(parts: Sequence[tuple[Sequence[bytes] | NDArray[np.uint8], NDArray[np.int64],
                                NDArray[np.int64]]]) -> Packed:
    """Join (buffer or list of messages, starts, lengths) parts into one :data:`Packed`."""
    blobs, starts, lengths, base = [], [], [], 0
    for data, st, ln in parts:
        blob = data if isinstance(data, np.ndarray) else \
            np.frombuffer(b''.join(data), dtype=np.uint8)
        blobs.append(blob)
        starts.append(np.asarray(st, np.int64) + base)
        lengths.append(np.asarray(ln, np.int64))
        base += blob.size
    if not blobs:
        return np.empty(0, np.uint8), np.empty(0, np.int64), np.empty(0, np.int64)
    if len(blobs) == 1:
        return blobs[0], starts[0], lengths[0]
    return np.concatenate(blobs), np.concatenate(starts), np.concatenate(lengths)


def _listed(datas: Sequence[bytes]) -> tuple[Sequence[bytes], NDArray[np.int64],
                                             NDArray[np.int64]]:
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
    return datas, np.cumsum(lengths) - lengths, lengths


def _split(topic_of: NDArray[np.int64], datas: list[bytes], topics: Mapping[int, str]
           ) -> dict[str, Packed]:
    """
    Messages by topic (order kept): ``topic_of[i]`` is a key of ``topics`` for ``datas[i]``.

    One join of every message; the topics share that buffer (only starts and lengths differ).
    """
    blob, starts, lengths = _pack([_listed(datas)])
    keys: dict[str, list[int]] = {}
    for key, topic in topics.items():
        keys.setdefault(topic, []).append(key)
    out = {}
    for topic, ks in keys.items():
        sel = np.flatnonzero(topic_of == ks[0]) if len(ks) == 1 else \
            np.flatnonzero(np.isin(topic_of, ks))
        out[topic] = (blob, starts[sel], lengths[sel])
    return out


def _read_iterated(reader: Any, conns: Sequence[Any]) -> dict[str, Packed]:
    """Any bag rosbags reads: one pass of its message iterator, the rest in C and numpy."""
    readers = getattr(reader, 'readers', [])
    if len(readers) == 1:  # skip AnyReader's merge of several bags (same order)
        it = readers[0].messages(connections=conns)
    else:
        it = reader.messages(connections=conns)
    msgs = list(it)
    datas = list(map(itemgetter(2), msgs))
    conn_ids = np.fromiter(map(id, map(itemgetter(0), msgs)), dtype=np.int64, count=len(msgs))
    del msgs
    return _split(conn_ids, datas, {id(c): c.topic for c in conns})


def _read_storages(reader: Any, conns: Sequence[Any]) -> dict[str, Packed] | None:
    """
    Bulk reads from rosbag2 storage files (sqlite3, indexed mcap); None if not applicable.

    Files of a split bag are read one after the other, as rosbags' ``Reader`` does.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.rosbag2.storage_mcap import McapReader
    from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
    readers = getattr(reader, 'readers', [])
    if len(readers) != 1 or not isinstance(readers[0], Reader):
        return None
    directory = readers[0].storage
    storages = getattr(directory, 'storages', None)
    if not storages or getattr(directory.metadata, 'compression_mode', '') == 'message':
        return None
    wanted = {c.topic for c in conns}
    parts: dict[str, list[Packed]] = {t: [] for t in wanted}
    for storage in storages:
        mine = {c.id: c.topic for c in storage.connections
                if c.topic in wanted and c.msgtype == IMU_TYPE}
        if not mine:
            continue
        if isinstance(storage, Sqlite3Reader):
            got = _read_sqlite3(storage.dbconn, mine)
        elif isinstance(storage, McapReader) and storage.chunks:
            got = _read_mcap(storage, mine)
        else:
            return None
        for topic, part in got.items():
            parts[topic].append(part)
    return {t: _pack(p) for t, p in parts.items()}


def _read_sqlite3(db: Any, topics: Mapping[int, str]) -> dict[str, Packed]:
    """One query of the database ``db`` for every wanted topic id, in rosbags' order."""
    ids = list(topics)
    rows = db.execute(
        'SELECT topic_id, data FROM messages WHERE topic_id IN '
        f'({",".join("?" * len(ids))}) ORDER BY timestamp', ids).fetchall()
    datas = list(map(itemgetter(1), rows))
    topic_of = np.fromiter(map(itemgetter(0), rows), dtype=np.int64, count=len(rows))
    del rows
    return _split(topic_of, datas, topics)


def _read_mcap(storage: Any, topics: Mapping[int, str]) -> dict[str, Packed]:
    """
    Messages of an indexed mcap file, from each chunk's message index: no record loop.

    The order is rosbags': by log time, ties by chunk and then by place in the chunk.
    """
    from rosbags.rosbag2.storage_mcap import decompress
    blobs, base = [], 0
    starts: dict[int, list[NDArray[np.int64]]] = {c: [] for c in topics}
    times: dict[int, list[NDArray[np.int64]]] = {c: [] for c in topics}
    with open(storage.path, 'rb') as fh:
        for chunk in sorted(storage.chunks, key=lambda c: c.chunk_start_offset):
            here = [c for c in topics if chunk.channel_count.get(c, 0)]
            if not here:
                continue
            fh.seek(chunk.chunk_start_offset + 9 + 24)
            (crc,) = np.frombuffer(fh.read(4), '<u4')
            fh.seek(chunk.chunk_start_offset + 9 + 40 + len(chunk.compression))
            raw = decompress(fh.read(chunk.compressed_size), chunk.compression,
                             chunk.uncompressed_size, int(crc))
            blob = np.frombuffer(raw, dtype=np.uint8)
            for cid in here:
                fh.seek(chunk.message_index_offsets[cid])
                head = fh.read(15)  # opcode 0x07, record length, channel id, array length
                if head[0] != 0x07 or int.from_bytes(head[9:11], 'little') != cid:
                    raise ValueError('message index record expected')
                size = int.from_bytes(head[11:15], 'little')
                index = np.frombuffer(fh.read(size), '<u8').reshape(-1, 2).astype(np.int64)
                off = index[:, 1]
                # A message record: opcode 0x05, u64 length, u16 channel, u32 sequence, u64
                # log time, u64 publish time, then the data.
                rec = _gather_u8(blob, off, 11)
                if np.any(rec[:, 0] != 0x05) or np.any(
                        rec[:, 9:11].copy().view('<u2')[:, 0] != cid):
                    raise ValueError('message index does not point at its messages')
                starts[cid].append(base + off + 31)
                times[cid].append(index[:, 0])
            blobs.append(blob)
            base += blob.size
    whole = np.concatenate(blobs) if len(blobs) > 1 else \
        (blobs[0] if blobs else np.empty(0, np.uint8))
    out: dict[str, Packed] = {}
    by_topic: dict[str, list[int]] = {}
    for cid, topic in topics.items():
        by_topic.setdefault(topic, []).append(cid)
    for topic, cids in by_topic.items():
        st = np.concatenate([a for c in cids for a in starts[c]] or [np.empty(0, np.int64)])
        lt = np.concatenate([a for c in cids for a in times[c]] or [np.empty(0, np.int64)])
        order = np.lexsort((st, lt))  # log time, then chunk and place in it
        st = st[order]
        lengths = _gather_u8(whole, st - 30, 8).copy().view('<u8')[:, 0].astype(np.int64) - 22
        out[topic] = (whole, st, lengths)
    return out


def _gather_u8(blob: NDArray[np.uint8], at: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """``blob[at[i]:at[i] + width]`` for every i as a (k, width) array."""
    if at.size and (at.min() < 0 or at.max() + width > blob.size):
        raise ValueError('offset outside the chunk')
    rows: NDArray[np.uint8] = np.lib.stride_tricks.sliding_window_view(blob, width)[at]
    return rows


def imu_cdr(t_ns: NDArray[np.int64], acc: NDArray[np.float64], frame_id: str = 'imu',
            acc_covariance: float = 0.0) -> list[bytes]:
    """Little-endian CDR Imu messages (:func:`wbv_ros.offline.imucodec.encode_many`)."""
    return encode_many(t_ns, acc, frame_id, acc_covariance)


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
