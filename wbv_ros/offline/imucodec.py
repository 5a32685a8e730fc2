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

:class:`ImuTemplate` serializes one message once and re-stamps it per sample (a publisher's
hot path); every result equals :func:`encode`.

Every reader here checks the layout and raises :class:`ImuCodecError` (a
:class:`~wbv_ros.core.errors.DataError`) that says what is wrong, never ``struct.error`` or
``IndexError``: the nodes drop and count such a message, the bag reader names it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import struct
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import DataError

__all__ = ['decode', 'decode_many', 'decode_packed', 'encode', 'encode_many', 'IMU_TYPE',
           'ImuBatch', 'ImuCodecError', 'ImuMessage', 'imu_sample', 'ImuTemplate']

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
        """Return the 37 float64 fields in wire order."""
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


class ImuTemplate:
    """
    One Imu serialized once, re-stamped and given a new linear acceleration per sample.

    What a publisher of many messages that differ only in stamp and acceleration (the
    prediction node) needs: :func:`encode` of ``base`` once, then per sample two
    ``struct.pack_into`` on a copy of those bytes; each result equals :func:`encode` of
    ``base`` with that stamp and acceleration, byte for byte.

    Parameters
    ----------
    base : ImuMessage
        Everything but the stamp and linear acceleration (frame_id, orientation, covariances).
    little_endian : bool
        ``CDR_LE`` (default) or ``CDR_BE``.
    """

    __slots__ = ('_buf', '_head', '_acc', '_acc_at')

    def __init__(self, base: ImuMessage, little_endian: bool = True) -> None:
        self._buf = bytearray(encode(base, little_endian))
        e = '<' if little_endian else '>'
        self._head = struct.Struct(f'{e}iI')
        self._acc = struct.Struct(f'{e}3d')
        self._acc_at = len(self._buf) - BODY_BYTES + ACC_AFTER_HEADER

    def pack(self, t_ns: int, x: float, y: float, z: float) -> bytes:
        """
        Serialize the base message with stamp ``t_ns`` [ns] and acceleration x, y, z [m/s²].

        Raises
        ------
        ImuCodecError
            A stamp outside int32 seconds.
        """
        sec, nsec = divmod(t_ns, _NS)
        if not _INT32[0] <= sec <= _INT32[1]:
            raise ImuCodecError(f'stamp {t_ns} ns is outside the int32 seconds of a ROS 2 Time')
        buf = self._buf
        self._head.pack_into(buf, 4, sec, nsec)
        self._acc.pack_into(buf, self._acc_at, x, y, z)
        return bytes(buf)

    def pack_many(self, t_ns: Sequence[int], acc: Sequence[Sequence[float]]) -> list[bytes]:
        """:meth:`pack` of every stamp [ns] and (x, y, z) row [m/s²] (plain Python numbers)."""
        pack = self.pack
        return [pack(t, x, y, z) for t, (x, y, z) in zip(t_ns, acc)]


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


def _gather(blob: NDArray[np.uint8], at: NDArray[np.int64], width: int) -> NDArray[np.uint8]:
    """``blob[at[i]:at[i] + width]`` for every i, as a (k, width) array (one fancy index)."""
    if at.size == 0:
        return np.empty((0, width), np.uint8)
    # Rows of a sliding window view: one index per message, a short copy each.
    return np.lib.stride_tricks.sliding_window_view(blob, width)[at]


def decode_packed(blob: NDArray[np.uint8], starts: NDArray[np.int64],
                  lengths: NDArray[np.int64], ros1: bool = False,
                  strict: bool = True) -> ImuBatch:
    """
    Stamps and accelerations of many serialized Imu messages held in one byte buffer.

    Only the bytes needed are gathered (the 16-byte header, the frame_id's NUL and the 24
    bytes of linear_acceleration), each as one numpy fancy index over all messages: no
    per-message Python objects, whatever the mix of lengths and byte orders.

    Parameters
    ----------
    blob : ndarray of uint8
        Buffer holding the messages (e.g. decompressed bag chunks or their concatenation).
    starts, lengths : ndarray of int64 (n,)
        Offset and length of each message in ``blob``, in the order wanted.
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
    starts = np.asarray(starts, np.int64)
    lengths = np.asarray(lengths, np.int64)
    n = starts.size
    ok = lengths >= 16 + BODY_BYTES  # the shortest Imu: empty frame_id
    if np.any(starts[ok] + lengths[ok] > blob.size):
        raise ImuCodecError('a message extends past the end of its buffer')
    cand = np.flatnonzero(ok)
    head = _gather(blob, starts[cand], 16)
    if ros1:
        little = np.ones(cand.size, bool)
        slen = head[:, 12:16].copy().view('<u4')[:, 0].astype(np.int64)
        off = 16 + slen
        good = lengths[cand] == off + BODY_BYTES
        sec = head[:, 4:8].copy().view('<u4')[:, 0].astype(np.int64)
    else:
        little = head[:, 1] == 1
        good = (head[:, 0] == 0) & (head[:, 1] <= 1)
        words = head[:, 4:16].copy()
        le, be = words.view('<u4'), words.view('>u4')
        fields = np.where(little[:, None], le, be).astype(np.int64)
        sec = np.where(little, words[:, 0:4].copy().view('<i4')[:, 0],
                       words[:, 0:4].copy().view('>i4')[:, 0]).astype(np.int64)
        slen = fields[:, 2]
        off = 4 + (12 + slen + 7) // 8 * 8
        spare = lengths[cand] - off - BODY_BYTES
        good &= (slen <= lengths[cand] - 16) & (spare >= 0) & (spare <= _MAX_TRAILING)
        has = np.flatnonzero(good & (slen > 0))
        good[has] = blob[starts[cand[has]] + 15 + slen[has]] == 0
        fields[:, 0] = sec
    ok[cand] = good
    t_ns = np.zeros(n, np.int64)
    acc = np.zeros((n, 3))
    keep = cand[good]
    nsec = (head[:, 8:12].copy().view('<u4')[:, 0] if ros1 else fields[:, 1]).astype(np.int64)
    t_ns[keep] = sec[good] * _NS + nsec[good]
    raw_acc = _gather(blob, starts[keep] + off[good] + ACC_AFTER_HEADER, 24)
    lit = little[good]
    acc[keep[lit]] = raw_acc[lit].view('<f8')
    acc[keep[~lit]] = raw_acc[~lit].view('>f8').astype(np.float64)
    bad = np.flatnonzero(~ok)
    reason = ''
    if bad.size:
        first = int(bad[0])
        s0, n0 = int(starts[first]), int(lengths[first])
        try:
            _layout(blob[s0:s0 + n0].tobytes(), ros1)
            reason = 'not an Imu'  # unreachable while this function and _layout agree
        except ImuCodecError as err:
            reason = str(err)
        if strict:
            raise ImuCodecError(reason, index=first, count=int(bad.size))
        t_ns, acc = t_ns[ok], acc[ok]
    frame = ''
    if keep.size:
        s0 = int(starts[keep[0]])
        k0 = int(slen[good][0])
        frame = _frame(blob[s0:s0 + 16 + k0].tobytes(), k0, ros1)
    return ImuBatch(t_ns, acc, frame, bad, reason)


def decode_many(datas: Sequence[bytes], ros1: bool = False, strict: bool = True) -> ImuBatch:
    """
    Stamps and accelerations of many serialized Imu messages, vectorized.

    The messages are joined into one buffer and read by :func:`decode_packed`.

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
        As :func:`decode_packed`.
    """
    lengths = np.fromiter(map(len, datas), dtype=np.int64, count=len(datas))
    starts = np.cumsum(lengths) - lengths
    blob = np.frombuffer(b''.join(datas), dtype=np.uint8)
    return decode_packed(blob, starts, lengths, ros1, strict)
