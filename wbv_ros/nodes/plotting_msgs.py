# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Transmissibility topics that Foxglove and PlotJuggler can plot against frequency.

The array topics (``<prefix>/frequency``, ``h1``, …; ``std_msgs/Float64MultiArray``) stay as
they are; they have no header, and no tool plots one of them against another. Per channel
(output ``head.z`` / input ``platform.z``) this module adds two stamped topics, chosen from
what the tools read:

``<prefix>/spectrum/head_z/platform_z`` — ``geometry_msgs/PolygonStamped``
    One point per estimate bin in ``plot.band_hz`` (full resolution): ``x`` frequency [Hz],
    ``y`` |H1|, ``z`` ordinary coherence. Foxglove's Plot panel draws an XY plot when the
    x-axis value is a message path: "The path can point to a single value or an array of
    values in the message", shown for the latest message ("msg path (current)" in the older
    panel, "Message path" with time range "Latest" in the current one;
    https://docs.foxglove.dev/docs/visualization/panels/plot), and its message path syntax
    slices arrays of structs: ``/topic.polygon.points[:].y``
    (https://docs.foxglove.dev/docs/visualization/message-path-syntax). Frequency and |H1|
    are fields of the same array element, so they always have the same length and come
    from the same estimate.

``<prefix>/bins/head_z/platform_z`` — ``sensor_msgs/JointState``
    At most ``plot.bins`` (default 100) log-spaced bins (``wbv_ros/core/plotbins.py``):
    ``name`` the bin's frequency (``'05.08Hz'``), ``position`` mean |H1|, ``velocity``
    phase [deg], ``effort`` mean coherence. PlotJuggler turns every array element into its
    own time series named ``/topic/field[i]`` (rosx_introspection ``FieldsVector::toStr``)
    and, by default, skips a whole array longer than ``max_array_size`` — 100 in its ROS 2
    subscriber (plotjuggler-ros-plugins ``plugins/parser_configuration.cpp``; the dialog's
    help: "If the size of an Arrays is larger than this maximum value, the entire array is
    skipped"), 500 with clamping in the newer loaders (PlotJuggler/plotjuggler-ros-plugins#57:
    a user's arrays over 100 elements). ``sensor_msgs/JointState`` has a parser of its own
    that names each series after the joint: ``/topic/<name>/position`` (facontidavide/PlotJuggler
    ``plotjuggler_plugins/ParserROS/ros_parser.cpp``, ``parseJointStateMsg``), so every bin
    is a series named by its frequency: |H1| at 5 Hz over time is one drag and drop, and the
    topic stays within the array limit either way. PlotJuggler plots time series and XY
    curves of two series, not one array against another; an |H1|-vs-Hz curve there needs a
    reactive Lua script (README).

Both carry ``header.stamp`` = the newest sample in the estimate (as ``<prefix>/summary``) and
``header.frame_id`` = the channel (``head.z/platform.z``; not a TF frame). The polygon is
encoded straight into CDR from arrays (with one rclpy ``Point32`` object per bin an update
costs ≈ 3× more, bench/bench_plot_topics.py); a test checks rclpy and rosbags read it and
rosbags writes the same bytes.
"""

from __future__ import annotations

from array import array
import struct
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray
from rclpy.exceptions import NameValidationException
from rclpy.qos import QoSProfile

from wbv_ros.core.plotbins import band_index, bin_labels, bin_spectrum, plot_settings
from wbv_ros.core.spectral import Transmissibility

__all__ = ['bins_msg', 'bins_topic', 'BINS_TYPE', 'channel_token', 'plot_messages',
           'PlotPublishers', 'polygon_cdr', 'spectrum_topic', 'SPECTRUM_TYPE']

SPECTRUM_TYPE = 'geometry_msgs/msg/PolygonStamped'
BINS_TYPE = 'sensor_msgs/msg/JointState'


def channel_token(label: str) -> str:
    """``'head.z'`` → ``'head_z'`` (a ROS name token)."""
    return label.replace('.', '_')


def spectrum_topic(prefix: str, output: str, inp: str) -> str:
    """Topic of one channel's full-resolution spectrum."""
    return f'{prefix}/spectrum/{channel_token(output)}/{channel_token(inp)}'


def bins_topic(prefix: str, output: str, inp: str) -> str:
    """Topic of one channel's log-binned spectrum."""
    return f'{prefix}/bins/{channel_token(output)}/{channel_token(inp)}'


def _cdr_string(offset: int, text: str) -> tuple[bytes, int]:
    """Encode a CDR string (uint32 length with the NUL, bytes, NUL) aligned at ``offset``."""
    raw = text.encode() + b'\0'
    pad = (-offset) % 4
    return b'\0' * pad + struct.pack('<I', len(raw)) + raw, offset + pad + 4 + len(raw)


def polygon_cdr(t_ns: int, frame_id: str, x: NDArray[np.float64], y: NDArray[np.float64],
                z: NDArray[np.float64]) -> bytes:
    """
    Serialize a ``geometry_msgs/PolygonStamped`` (little-endian CDR) with points (x, y, z).

    Layout: encapsulation header, ``header.stamp`` (int32 sec, uint32 nanosec),
    ``header.frame_id``, then ``polygon.points`` as a uint32 count and float32 triples
    (4-byte aligned).
    """
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    out = [b'\x00\x01\x00\x00', struct.pack('<iI', sec, nsec)]
    frame, off = _cdr_string(8, frame_id)
    out.append(frame)
    pad = (-off) % 4
    pts = np.empty((len(x), 3), dtype='<f4')
    pts[:, 0], pts[:, 1], pts[:, 2] = x, y, z
    out += [b'\0' * pad, struct.pack('<I', len(x)), pts.tobytes()]
    return b''.join(out)


def bins_msg(t_ns: int, frame_id: str, names: list[str], magnitude: NDArray[np.float64],
             phase_deg: NDArray[np.float64], coherence: NDArray[np.float64]) -> Any:
    """Build the ``sensor_msgs/JointState`` of one channel's binned spectrum."""
    from sensor_msgs.msg import JointState

    from wbv_ros.nodes.messages import time_msg
    msg = JointState()
    msg.header.stamp = time_msg(int(t_ns))
    msg.header.frame_id = frame_id
    msg.name = names
    msg.position = array('d', np.ascontiguousarray(magnitude, np.float64).tobytes())
    msg.velocity = array('d', np.ascontiguousarray(phase_deg, np.float64).tobytes())
    msg.effort = array('d', np.ascontiguousarray(coherence, np.float64).tobytes())
    return msg


def plot_messages(tr: Transmissibility, t_ns: int,
                  vals: Mapping[str, Any]) -> dict[tuple[str, str], tuple[bytes, Any]]:
    """
    Build the plotting messages of one update: (output, input) → (polygon CDR, JointState).

    Empty when ``plot.enabled`` is false.
    """
    s = plot_settings(vals)
    if not s.enabled:
        return {}
    band = (s.band_hz[0], min(s.band_hz[1], float(tr.f[-1])))
    k = band_index(tr.f, band)
    f = tr.f[k]
    mag = np.abs(tr.h1[k])
    coh = tr.coherence[k]
    b = bin_spectrum(tr, band, s.bins)
    names = bin_labels(b.f)
    out = {}
    for ci, (o, i) in enumerate(tr.channel_labels()):
        qi, pi = divmod(ci, len(tr.input_labels))
        label = f'{o}/{i}'
        out[(o, i)] = (polygon_cdr(t_ns, label, f, mag[:, qi, pi], coh[:, qi, pi]),
                       bins_msg(t_ns, label, names, b.magnitude[:, qi, pi],
                                b.phase_deg[:, qi, pi], b.coherence[:, qi, pi]))
    return out


class PlotPublishers:
    """
    Publishers of the plotting topics of one node, created per channel on first use.

    Channels that disappear (a runtime change of segments or axes) and every channel when
    ``plot.enabled`` is switched off lose their publishers.
    """

    def __init__(self, node: Any, prefix: str, qos: QoSProfile) -> None:
        self._node = node
        self._prefix = prefix
        self._qos = qos
        self._pubs: dict[tuple[str, str], tuple[Any, Any]] = {}
        self._bad: set[tuple[str, str]] = set()
        # Switching plot.enabled off removes the topics at once, not at the next update.
        node.add_post_set_parameters_callback(self._post_set)

    def _post_set(self, changes: list[Any]) -> None:
        if any(p.name == 'plot.enabled' and not p.value for p in changes):
            self.close()

    def close(self) -> None:
        """Destroy every plotting publisher."""
        for pubs in self._pubs.values():
            for pub in pubs:
                self._node.destroy_publisher(pub)
        self._pubs.clear()

    def publish(self, tr: Transmissibility, t_ns: int, vals: Mapping[str, Any]) -> None:
        """Publish the plotting messages of ``tr`` stamped ``t_ns`` [ns]."""
        from geometry_msgs.msg import PolygonStamped
        from sensor_msgs.msg import JointState
        msgs = plot_messages(tr, t_ns, vals)
        for key in [k for k in self._pubs if k not in msgs]:
            for pub in self._pubs.pop(key):
                self._node.destroy_publisher(pub)
        for (o, i), (polygon, joints) in msgs.items():
            if (o, i) not in self._pubs and (o, i) not in self._bad:
                try:
                    self._pubs[(o, i)] = (
                        self._node.create_publisher(
                            PolygonStamped, spectrum_topic(self._prefix, o, i), self._qos),
                        self._node.create_publisher(
                            JointState, bins_topic(self._prefix, o, i), self._qos))
                except NameValidationException as err:
                    # A segment name that is no ROS name token (e.g. '1st'): the node keeps
                    # running; that channel has no plotting topics.
                    self._bad.add((o, i))
                    self._node.get_logger().warning(f'no plotting topics for {o}/{i}: {err}')
            if (o, i) in self._pubs:
                spectrum_pub, bins_pub = self._pubs[(o, i)]
                spectrum_pub.publish(polygon)
                bins_pub.publish(joints)

    @property
    def topics(self) -> list[str]:
        """Names of the topics published so far (as given, before remapping)."""
        return [t for o, i in self._pubs
                for t in (spectrum_topic(self._prefix, o, i), bins_topic(self._prefix, o, i))]
