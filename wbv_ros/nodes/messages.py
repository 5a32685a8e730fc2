# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Message ↔ array conversions shared by the nodes (and duck-typed for rosbags messages).

Layouts are documented in README.md, "Nodes" (each node's topic table).
"""

from __future__ import annotations

from array import array
from typing import Any, Iterable, Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from wbv_ros.core.pipeline import ChannelSummary
from wbv_ros.core.spectral import Transmissibility
from wbv_ros.offline.imucodec import (
    decode_many,
    imu_sample as codec_imu_sample,
    ImuBatch,
)

__all__ = ['from_multiarray', 'imu_block', 'imu_msg', 'imu_sample', 'key_values', 'multiarray',
           'stamp_ns', 'status', 'summary_msg', 'time_msg', 'transmissibility_msgs']


def stamp_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (rclpy or rosbags) → integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def imu_sample(raw: bytes) -> tuple[int, float, float, float]:
    """
    Stamp [ns] and linear acceleration [m/s²] of a serialized ``sensor_msgs/Imu``.

    Decoded by the one Imu codec (:func:`wbv_ros.offline.imucodec.imu_sample`: CDR of either
    byte order, layout checked).

    Raises
    ------
    wbv_ros.offline.imucodec.ImuCodecError
        The bytes are not an Imu (a :class:`~wbv_ros.core.errors.DataError`); callbacks
        drop and count such a message.
    """
    return codec_imu_sample(raw)


def imu_block(raws: list[bytes], stream: str = '', guard: Any = None, logger: Any = None
              ) -> ImuBatch:
    """
    Stamps and accelerations of one stream's serialized ``sensor_msgs/Imu`` messages.

    Read by the one codec's vectorized decoder
    (:func:`~wbv_ros.offline.imucodec.decode_many`: either byte order, layout checked per
    message), which drops the malformed messages and lists them in ``bad``; the values are
    those of :func:`imu_sample` per message, without its per-message Python cost.

    Parameters
    ----------
    raws : list of bytes
        The messages, in arrival order.
    stream, guard, logger
        With a :class:`~wbv_ros.nodes.runtime.InputGuard`: the malformed messages are counted
        in ``guard.malformed[stream]`` and logged (throttled), as the guard does when a
        per-message callback raises.
    """
    n = len(raws)
    batch = decode_many(raws, strict=False)
    if batch.bad.size and guard is not None:  # dropped and counted, as the guard's wrap does
        guard.malformed[stream] = guard.malformed.get(stream, 0) + int(batch.bad.size)
        guard.last_problem = (f'{stream}: malformed message dropped ({batch.bad.size} of {n}: '
                              f'{batch.reason})')
        if logger is not None:
            logger.warning(guard.last_problem, throttle_duration_sec=5.0)
    return batch


def time_msg(t_ns: int) -> Time:
    """Integer nanoseconds → ``builtin_interfaces/Time``."""
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def imu_msg(t_ns: int, acc: Iterable[float], frame_id: str = 'imu') -> Imu:
    """Build an Imu with only the linear acceleration filled in (orientation marked unknown)."""
    msg = Imu()
    msg.header.stamp = time_msg(t_ns)
    msg.header.frame_id = frame_id
    x, y, z = acc
    msg.linear_acceleration.x = float(x)
    msg.linear_acceleration.y = float(y)
    msg.linear_acceleration.z = float(z)
    msg.orientation_covariance[0] = -1.0
    return msg


def multiarray(data: NDArray[np.float64], labels: Iterable[str]) -> Float64MultiArray:
    """Build a row-major ``Float64MultiArray`` with one labelled dimension per array axis."""
    data = np.ascontiguousarray(data, dtype=np.float64)
    msg = Float64MultiArray()
    dims = []
    stride = data.size
    for size, label in zip(data.shape, labels):
        dims.append(MultiArrayDimension(label=label, size=int(size), stride=int(stride)))
        stride = stride // size if size else 0
    msg.layout.dim = dims
    msg.layout.data_offset = 0
    msg.data = array('d', data.tobytes())
    return msg


def from_multiarray(msg: Float64MultiArray) -> NDArray[np.float64]:
    """Inverse of :func:`multiarray` (the shape comes from the layout)."""
    shape = [d.size for d in msg.layout.dim]
    return np.asarray(msg.data, dtype=np.float64)[msg.layout.data_offset:].reshape(shape)


def transmissibility_msgs(tr: Transmissibility) -> dict[str, Float64MultiArray]:
    """
    Messages of one update, keyed by topic suffix.

    ``h1``/``h2``: [channel, frequency, re_im]; ``coherence``: [channel, frequency];
    ``multiple_coherence``: [output, frequency]; ``frequency``: [frequency] in Hz. Channels
    are outputs outer, inputs inner (the order of the ``summary`` statuses).
    """
    nf, q, p = tr.h1.shape

    def complex_rows(h: NDArray[np.complex128]) -> NDArray[np.float64]:
        rows = np.ascontiguousarray(h.transpose(1, 2, 0)).reshape(q * p, nf)
        return rows.view(np.float64).reshape(q * p, nf, 2)

    return {
        'frequency': multiarray(tr.f, ['frequency']),
        'h1': multiarray(complex_rows(tr.h1), ['channel', 'frequency', 're_im']),
        'h2': multiarray(complex_rows(tr.h2), ['channel', 'frequency', 're_im']),
        'coherence': multiarray(tr.coherence.transpose(1, 2, 0).reshape(q * p, nf),
                                ['channel', 'frequency']),
        'multiple_coherence': multiarray(tr.multiple_coherence.T, ['output', 'frequency']),
    }


def key_values(d: Mapping[str, Any]) -> list[KeyValue]:
    """Key/values with numbers formatted exactly (repr) so they parse back losslessly."""
    out = []
    for k, v in d.items():
        text = repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)
        out.append(KeyValue(key=str(k), value=text))
    return out


def summary_msg(summaries: Iterable[ChannelSummary], n_averages: float, t_ns: int,
                node_name: str, note: str = '') -> DiagnosticArray:
    """
    One DiagnosticStatus per channel (name ``output/input``) with the summary values.

    ``note`` (e.g. fewer averages than inputs: the values are undetermined) makes every
    status WARN with the note as its message instead of 'transmissibility'.
    """
    msg = DiagnosticArray()
    msg.header.stamp = time_msg(t_ns)
    level = DiagnosticStatus.WARN if note else DiagnosticStatus.OK
    for s in summaries:
        st = DiagnosticStatus(level=level, name=f'{s.output}/{s.input}',
                              hardware_id=node_name, message=note or 'transmissibility')
        st.values = key_values({'peak_frequency_hz': s.peak_frequency_hz,
                                'peak_magnitude': s.peak_magnitude,
                                'mean_coherence': s.mean_coherence,
                                'n_averages': float(n_averages)})
        msg.status.append(st)
    return msg


def status(name: str, level: int, message: str, values: Mapping[str, Any],
           hardware_id: str = '') -> DiagnosticStatus:
    """Build a DiagnosticStatus from plain values."""
    st = DiagnosticStatus(level=bytes([level]) if isinstance(level, int) else level,
                          name=name, message=message, hardware_id=hardware_id)
    st.values = key_values(values)
    return st
