# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The one ``sensor_msgs/msg/Imu`` codec: serialized bytes ↔ stamps and accelerations.

Layout of a ROS 2 (CDR, XCDR1) Imu after the 4-byte encapsulation header (``00 01``
little-endian, ``00 00`` big-endian); alignment counts from the end of that header::

    0   int32  header.stamp.sec
    4   uint32 header.stamp.nanosec
    8   uint32 len(frame_id) + 1, then the characters and a NUL
    ..  padding to a multiple of 8
    off float64 × 37: orientation (4), its covariance (9), angular_velocity (3),
        its covariance (9), linear_acceleration (3), its covariance (9)

so the doubles start at ``4 + ceil8(12 + len)`` and, given a message length, at the same
place for every frame_id that fits that length: a group of equal-length messages decodes
with one numpy view. ROS 1 (``rosbag`` v2.0) is the same without the encapsulation header,
padding and NUL, with a ``seq`` before the stamp and unsigned seconds.

Every reader here checks the layout and raises :class:`ImuCodecError` (a
:class:`~wbv_ros.core.errors.DataError`) that says what is wrong, never ``struct.error`` or
``IndexError``: the nodes drop and count such a message, the bag reader names it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import itemgetter
import struct
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import DataError

__all__ = ['decode', 'decode_many', 'encode', 'encode_many', 'IMU_TYPE', 'ImuBatch',
           'ImuCodecError', 'ImuMessage', 'imu_sample']

IMU_TYPE = 'sensor_msgs/msg/Imu'
N_DOUBLES = 4 + 9 + 3 + 9 + 3 + 9
BODY_BYTES = 8 * N_DOUBLES
# Index of linear_acceleration.x among the doubles: orientation, its covariance, angular
# velocity and its covariance come first.
ACC_DOUBLE = 4 + 9 + 3 + 9
ACC_AFTER_HEADER = 8 * ACC_DOUBLE
_NS = 1_000_000_000
_INT32 = (-2 ** 31, 2 ** 31 - 1)
# rosbags accepts up to 3 bytes after the last field (4-byte alignment of the payload).
_MAX_TRAILING = 3


class ImuCodecError(DataError):
    """
    Bytes that are not a serialized ``sensor_msgs/msg/Imu`` (the message says why).

    Attributes
    ----------
    index : int or None
        Position of the first bad message in the batch given to :func:`decode_many`
        (None for a single message).
    count : int
        Number of bad messages in that batch (1 for a single message).
    """

    def __init__(self, msg: str, index: int | None = None, count: int = 1) -> None:
        super().__init__(msg)
        self.reason = msg
        self.index = index
        self.count = count


@dataclass(frozen=True)
class ImuMessage:
    """
    One ``sensor_msgs/msg/Imu`` as plain numbers.

    Attributes
    ----------
    t_ns : int
        ``header.stamp`` [ns] (sec × 1e9 + nanosec; sec is an int32 in ROS 2).
    frame_id : str
        ``header.frame_id``.
    orientation : tuple of 4 float
        Quaternion x, y, z, w (REP-145: w = 1 and covariance[0] = -1 when unknown).
    orientation_covariance, angular_velocity_covariance, linear_acceleration_covariance :
        tuple of 9 float
        Row-major 3 × 3 covariances.
    angular_velocity : tuple of 3 float
        [rad/s].
    linear_acceleration : tuple of 3 float
        Specific force [m/s²].
    """

    t_ns: int
    frame_id: str = ''
    orientation: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)
    orientation_covariance: tuple[float, ...] = (-1.0,) + (0.0,) * 8
    angular_velocity: tuple[float, ...] = (0.0, 0.0, 0.0)
    angular_velocity_covariance: tuple[float, ...] = (0.0,) * 9
    linear_acceleration: tuple[float, ...] = (0.0, 0.0, 0.0)
    linear_acceleration_covariance: tuple[float, ...] = (0.0,) * 9

    def doubles(self) -> tuple[float, ...]:
        """The 37 float64 fields in wire order."""
        parts = (self.orientation, self.orientation_covariance, self.angular_velocity,
                 self.angular_velocity_covariance, self.linear_acceleration,
                 self.linear_acceleration_covariance)
        for name, part, size in zip(('orientation', 'orientation_covariance',
                                     'angular_velocity', 'angular_velocity_covariance',
                                     'linear_acceleration', 'linear_acceleration_covariance'),
                                    parts, (4, 9, 3, 9, 3, 9)):
            if len(part) != size:
                raise ImuCodecError(f'{name} has {len(part)} values, not {size}')
        return tuple(float(v) for p in parts for v in p)


@dataclass(frozen=True)
class ImuBatch:
    """
    What :func:`decode_many` read from a sequence of messages.

    Attributes
    ----------
    t_ns : ndarray of int64 (n,)
        Stamps [ns] of the good messages, in input order.
    acc : ndarray of float64 (n, 3)
        Their linear acceleration [m/s²].
    frame_id : str
        frame_id of the first good message ('' if none).
    bad : ndarray of intp
        Input positions of the messages that could not be decoded (dropped from the arrays).
    reason : str
        What is wrong with the first of them ('' if none).
    """

    t_ns: NDArray[np.int64]
    acc: NDArray[np.float64]
    frame_id: str = ''
    bad: NDArray[np.intp] = field(default_factory=lambda: np.empty(0, np.intp))
    reason: str = ''


def _stamp_parts(t_ns: int) -> tuple[int, int]:
    sec, nsec = divmod(int(t_ns), _NS)
    if not _INT32[0] <= sec <= _INT32[1]:
        raise ImuCodecError(f'stamp {t_ns} ns is outside the int32 seconds of a ROS 2 Time')
    return sec, nsec


def encode(msg: ImuMessage, little_endian: bool = True) -> bytes:
    """
    Serialize one Imu to CDR, byte for byte what ``rosbags`` ``serialize_cdr`` writes.

    Parameters
    ----------
    msg : ImuMessage
        The message.
    little_endian : bool
        Encapsulation ``CDR_LE`` (what every ROS 2 middleware on x86/ARM writes) or
        ``CDR_BE``.

    Raises
    ------
    ImuCodecError
        A stamp outside int32 seconds or a field with the wrong number of values.
    """
    e = '<' if little_endian else '>'
    sec, nsec = _stamp_parts(msg.t_ns)
    fid = msg.frame_id.encode('utf-8') + b'\0'
    head = struct.pack(f'{e}iII', sec, nsec, len(fid)) + fid
    pad = b'\0' * ((-len(head)) % 8)
    return (b'\0\1\0\0' if little_endian else b'\0\0\0\0') + head + pad + \
        struct.pack(f'{e}{N_DOUBLES}d', *msg.doubles())


def encode_many(t_ns: NDArray[np.int64], acc: NDArray[np.float64], frame_id: str = 'imu',
                acc_covariance: float = 0.0) -> list[bytes]:
    """
    Serialize a stream of Imu messages (little-endian CDR) with numpy.

    Each row equals :func:`encode` of ``ImuMessage(t, frame_id, linear_acceleration=a,
    linear_acceleration_covariance=diag(acc_covariance))``: orientation unknown (REP-145:
    w = 1, covariance[0] = -1), angular velocity zero.

    Parameters
    ----------
    t_ns : ndarray of int64 (n,)
        Stamps [ns].
    acc : ndarray (n, 3)
        Linear acceleration [m/s²].
    frame_id : str
        header.frame_id of every message.
    acc_covariance : float
        Diagonal of the linear acceleration covariance [(m/s²)²].
    """
    t = np.asarray(t_ns, np.int64)
    n = t.size
    sec = t // _NS
    if n and (sec.min() < _INT32[0] or sec.max() > _INT32[1]):
        raise ImuCodecError('a stamp is outside the int32 seconds of a ROS 2 Time')
    fid = frame_id.encode('utf-8') + b'\0'
    off = 4 + (12 + len(fid) + 7) // 8 * 8
    buf = np.zeros((n, off + BODY_BYTES), np.uint8)
    buf[:, 1] = 1  # CDR_LE
    buf[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(n, 4)
    buf[:, 8:12] = (t % _NS).astype('<u4').view(np.uint8).reshape(n, 4)
    buf[:, 12:16] = np.frombuffer(struct.pack('<I', len(fid)), np.uint8)
    buf[:, 16:16 + len(fid)] = np.frombuffer(fid, np.uint8)
    doubles = np.zeros((n, N_DOUBLES))
    doubles[:, 3] = 1.0  # orientation w
    doubles[:, 4] = -1.0  # orientation_covariance[0] = -1: no orientation estimate
    doubles[:, ACC_DOUBLE:ACC_DOUBLE + 3] = acc
    doubles[:, ACC_DOUBLE + 3:ACC_DOUBLE + 12:4] = acc_covariance
    buf[:, off:] = doubles.astype('<f8').view(np.uint8).reshape(n, -1)
    return [row.tobytes() for row in buf]


def _layout(raw: bytes | memoryview, ros1: bool = False) -> tuple[str, int, int]:
    """
    Check one message's layout; return (byte order, frame_id length, offset of the doubles).

    The one place that says what a malformed Imu is; :func:`decode_many` asks it for the
    reason of every message its vectorized check refuses.
    """
    size = len(raw)
    if ros1:
        if size < 16:
            raise ImuCodecError(f'{size} bytes: shorter than a ROS 1 Imu header (16)')
        (slen,) = struct.unpack_from('<I', raw, 12)
        need = 16 + slen + BODY_BYTES
        if slen > size:
            raise ImuCodecError(f'frame_id length {slen} exceeds the message ({size} bytes)')
        if size != need:
            raise ImuCodecError(f'{size} bytes: a ROS 1 Imu with a {slen}-byte frame_id has '
                                f'{need}')
        return '<', slen, 16 + slen
    if size < 4:
        raise ImuCodecError(f'{size} bytes: shorter than the 4-byte CDR header')
    if raw[0] != 0 or raw[1] not in (0, 1):
        raise ImuCodecError(f'encapsulation {bytes(raw[:2]).hex()} is not CDR (0001 little-, '
                            '0000 big-endian)')
    if size < 16:
        raise ImuCodecError(f'{size} bytes: shorter than an Imu header (16)')
    order = '<' if raw[1] == 1 else '>'
    (slen,) = struct.unpack_from(f'{order}I', raw, 12)
    if slen > size - 16:
        raise ImuCodecError(f'frame_id length {slen} exceeds the message ({size} bytes)')
    if slen and raw[15 + slen] != 0:
        raise ImuCodecError('frame_id is not NUL-terminated')
    off = 4 + (12 + slen + 7) // 8 * 8
    if not 0 <= size - off - BODY_BYTES <= _MAX_TRAILING:
        raise ImuCodecError(f'{size} bytes: an Imu with a {slen}-byte frame_id has '
                            f'{off + BODY_BYTES}')
    return order, slen, off


def _stamp(raw: bytes | memoryview, order: str, ros1: bool) -> int:
    sec, nsec = struct.unpack_from(f'{order}{"I" if ros1 else "i"}I', raw, 4)
    return int(sec) * _NS + int(nsec)


def _frame(raw: bytes | memoryview, slen: int, ros1: bool) -> str:
    chars = bytes(raw[16:16 + slen])
    return (chars if ros1 else chars[:-1]).decode('utf-8', 'replace')


def decode(raw: bytes | memoryview, ros1: bool = False) -> ImuMessage:
    """
    Deserialize one Imu (ROS 2 CDR of either byte order, or ROS 1).

    Raises
    ------
    ImuCodecError
        The bytes are not an Imu (too short, wrong header, absurd frame_id length, ...).
    """
    order, slen, off = _layout(raw, ros1)
    d = struct.unpack_from(f'{order}{N_DOUBLES}d', raw, off)
    return ImuMessage(_stamp(raw, order, ros1), _frame(raw, slen, ros1), d[0:4], d[4:13],
                      d[13:16], d[16:25], d[25:28], d[28:37])


_LE_HEAD = struct.Struct('<iII')
_LE_ACC = struct.Struct('<3d')


def imu_sample(raw: bytes | memoryview) -> tuple[int, float, float, float]:
    """
    Stamp [ns] and linear acceleration [m/s²] of one serialized ROS 2 Imu (the node hot path).

    Raises
    ------
    ImuCodecError
        The bytes are not an Imu.
    """
    size = len(raw)
    if size >= 16 and raw[0] == 0 and raw[1] == 1:  # little-endian: the usual case, inline
        sec, nsec, slen = _LE_HEAD.unpack_from(raw, 4)
        off = 4 + (12 + slen + 7) // 8 * 8
        if 0 <= size - off - BODY_BYTES <= _MAX_TRAILING and (slen == 0 or raw[15 + slen] == 0):
            x, y, z = _LE_ACC.unpack_from(raw, off + ACC_AFTER_HEADER)
            return sec * _NS + nsec, x, y, z
    order, _, off = _layout(raw)  # raises with the reason unless big-endian and fine
    x, y, z = struct.unpack_from(f'{order}3d', raw, off + ACC_AFTER_HEADER)
    return _stamp(raw, order, False), x, y, z


def _take(datas: Sequence[bytes], idx: NDArray[np.intp]) -> list[bytes]:
    """``[datas[i] for i in idx]`` with the loop in C."""
    if idx.size == 1:
        return [datas[int(idx[0])]]
    return list(itemgetter(*idx.tolist())(datas))


def _u32(rows: NDArray[np.uint8], at: int, order: str) -> NDArray[np.int64]:
    return rows[:, at:at + 4].copy().view(f'{order}u4')[:, 0].astype(np.int64)


def _group(rows: NDArray[np.uint8], length: int, ros1: bool
           ) -> tuple[NDArray[np.bool_], NDArray[np.int64], NDArray[np.float64]]:
    """Vectorized :func:`_layout` + decode of equal-length messages: (ok, t_ns, acc)."""
    k = rows.shape[0]
    t_ns = np.zeros(k, np.int64)
    acc = np.zeros((k, 3))
    ok = np.zeros(k, bool)
    if length < 16 + BODY_BYTES:
        return ok, t_ns, acc
    if ros1:
        orders = [('<', np.ones(k, bool))]
        off = length - BODY_BYTES  # the only layout a ROS 1 Imu of this length can have
    else:
        # A CDR Imu of this length has its doubles at the one offset ≡ 4 (mod 8) within
        # _MAX_TRAILING bytes of the end: the same for every message of the group.
        off = length - BODY_BYTES - (length - BODY_BYTES - 4) % 8
        if length - BODY_BYTES - off > _MAX_TRAILING:
            return ok, t_ns, acc
        orders = [('<', (rows[:, 0] == 0) & (rows[:, 1] == 1)),
                  ('>', (rows[:, 0] == 0) & (rows[:, 1] == 0))]
    for order, sel in orders:
        if not sel.any() or off < 16:
            continue
        r = rows if sel.all() else rows[sel]
        slen = _u32(r, 12, order)
        if ros1:
            good = slen == off - 16
        else:
            good = (4 + (12 + slen + 7) // 8 * 8 == off) & (slen <= length - 16)
            nul = np.ones(r.shape[0], bool)
            has = good & (slen > 0)
            nul[has] = r[np.flatnonzero(has), 15 + slen[has]] == 0
            good &= nul
        sec = r[:, 4:8].copy().view(f'{order}{"u4" if ros1 else "i4"}')[:, 0].astype(np.int64)
        where = np.flatnonzero(sel)[good]
        t_ns[where] = sec[good] * _NS + _u32(r, 8, order)[good]
        a = r[good, off + ACC_AFTER_HEADER:off + ACC_AFTER_HEADER + 24]
        acc[where] = a.copy().view(f'{order}f8').astype(np.float64)
        ok[where] = True
    return ok, t_ns, acc


def decode_many(datas: Sequence[bytes], ros1: bool = False, strict: bool = True) -> ImuBatch:
    """
    Stamps and accelerations of many serialized Imu messages, vectorized.

    Messages are grouped by length; each group is one ``(k, length)`` byte array whose
    header fields and acceleration are numpy views (no per-message Python objects).

    Parameters
    ----------
    datas : sequence of bytes
        Serialized messages (one topic, in the order wanted).
    ros1 : bool
        ROS 1 serialization instead of ROS 2 CDR.
    strict : bool
        Raise on the first malformed message; otherwise drop malformed messages and list
        them in ``ImuBatch.bad``.

    Returns
    -------
    ImuBatch

    Raises
    ------
    ImuCodecError
        ``strict`` and a message is not an Imu: ``index`` is its position, ``count`` how
        many are bad, the message says what is wrong with the first.
    """
    n = len(datas)
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=n)
    t_ns = np.zeros(n, np.int64)
    acc = np.zeros((n, 3))
    ok = np.zeros(n, bool)
    for length in np.unique(lengths):
        idx = np.flatnonzero(lengths == length)
        rows = np.frombuffer(b''.join(_take(datas, idx)), dtype=np.uint8).reshape(
            idx.size, int(length))
        g_ok, g_t, g_acc = _group(rows, int(length), ros1)
        ok[idx], t_ns[idx], acc[idx] = g_ok, g_t, g_acc
    bad = np.flatnonzero(~ok)
    reason = ''
    if bad.size:
        first = int(bad[0])
        try:
            _layout(datas[first], ros1)
            reason = 'not an Imu'  # unreachable while _group and _layout agree
        except ImuCodecError as err:
            reason = str(err)
        if strict:
            raise ImuCodecError(reason, index=first, count=int(bad.size))
        t_ns, acc = t_ns[ok], acc[ok]
    frame = ''
    if t_ns.size:
        first_ok = datas[int(np.argmax(ok))]
        _, slen, _ = _layout(first_ok, ros1)
        frame = _frame(first_ok, slen, ros1)
    return ImuBatch(t_ns, acc, frame, bad, reason)
