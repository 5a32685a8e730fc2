# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros play``: publish a bag into the live graph with its timing and ``/clock``.

Messages go out as their serialized CDR bytes (ROS 1 bags are converted by rosbags), so the
live graph receives exactly what was recorded. Timing follows the bag's record timestamps,
scaled by ``--rate``; ``/clock`` carries the bag time (nodes started with
``use_sim_time:=true`` follow it).

``--loop`` plays the bag again and again on one continuing time axis: pass ``k`` is shifted
by ``k`` times the bag's span plus one record interval, in ``/clock`` and in the
``header.stamp`` of every message that starts with a ``std_msgs/Header`` (patched in the CDR
bytes), so the live graph sees one long recording and keeps averaging. ``--keep-stamps``
republishes the recorded stamps unchanged in every pass, as ``ros2 bag play --loop`` does: the
nodes then see time jump back and drop the later passes as out of order (README
"Faults").

The player is a node in the ``/wbv`` namespace like the others: topics recorded under
``--namespace`` (default ``/wbv``) are published relative to it, so a bag recorded under
``/rig1`` plays into the default graph with ``--namespace /rig1``, and any bag plays into
another graph with ``--ros-args -r __ns:=/rig2``. Other topics keep their recorded names;
``--remap FROM=TO`` names a topic outright.
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
import struct
import time
from typing import Any

from wbv_ros.core.errors import BagError, ConfigError

__all__ = ['check_play_options', 'loop_shift_ns', 'play', 'RATE_RANGE', 'relative_topic',
           'shift_header_stamp']


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        return None


def relative_topic(topic: str, namespace: str) -> str:
    """``topic`` relative to ``namespace`` when it lies under it, else unchanged (absolute)."""
    prefix = namespace.rstrip('/') + '/'
    return topic[len(prefix):] if topic.startswith(prefix) and len(topic) > len(prefix) \
        else topic


def _remaps(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        src, sep, dst = item.partition('=')
        if not sep or not src.startswith('/') or not dst.startswith('/'):
            raise ConfigError(f'--remap {item!r} must look like /from=/to')
        out[src] = dst
    return out


def shift_header_stamp(data: bytes, shift_ns: int) -> bytes:
    """
    Shift the ``header.stamp`` of a CDR message that starts with a ``std_msgs/Header``.

    Parameters
    ----------
    data : bytes
        The serialized message: 4 bytes of encapsulation (byte 1 odd: little endian), then
        ``stamp.sec`` (int32) and ``stamp.nanosec`` (uint32).
    shift_ns : int
        Added to the stamp [ns].

    Returns
    -------
    bytes
        The message with the new stamp (unchanged when too short to hold a header, or when
        the shifted stamp would not fit an int32 of seconds).
    """
    if shift_ns == 0 or len(data) < 12:
        return data
    order = '<' if data[1] & 1 else '>'
    sec, nsec = struct.unpack_from(f'{order}iI', data, 4)
    t = sec * 1_000_000_000 + nsec + shift_ns
    sec, nsec = divmod(t, 1_000_000_000)
    if not -2**31 <= sec < 2**31:
        return data
    out = bytearray(data)
    struct.pack_into(f'{order}iI', out, 4, sec, nsec)
    return bytes(out)


def loop_shift_ns(spans: dict[str, tuple[int, int, int]]) -> int:
    """
    Time shift between two passes of ``--loop``: the bag's span plus one record interval.

    Parameters
    ----------
    spans : dict
        Per topic ``(first, last, count)`` of the played record times [ns].

    Returns
    -------
    int
        [ns]; one interval is the mean record interval of the fastest topic (1 ms when no
        topic has two messages).
    """
    if not spans:
        return 1_000_000
    first = min(v[0] for v in spans.values())
    last = max(v[1] for v in spans.values())
    steps = [(v[1] - v[0]) // (v[2] - 1) for v in spans.values() if v[2] > 1 and v[1] > v[0]]
    return last - first + (min(steps) if steps else 1_000_000)


RATE_RANGE = (1e-3, 1e3)
"""Speed factors ``--rate`` accepts: beyond them the wall-clock schedule of a bag overflows
(1e-300 made its first due time 1e290 s) or every message is late."""


def check_play_options(args: argparse.Namespace) -> None:
    """
    Refuse player options that would hang or overflow, before any node starts.

    Raises
    ------
    ConfigError
        ``--rate`` outside :data:`RATE_RANGE`, a negative or non-finite ``--clock-hz`` or
        ``--wait-subscribers``.
    """
    import math
    lo, hi = RATE_RANGE
    if not (math.isfinite(args.rate) and lo <= args.rate <= hi):
        raise ConfigError(f'--rate {args.rate:g} must be within [{lo:g}, {hi:g}]')
    if not (math.isfinite(args.clock_hz) and 0.0 <= args.clock_hz <= 10000.0):
        raise ConfigError(f'--clock-hz {args.clock_hz:g} must be within [0, 10000] (0: none)')
    if not (math.isfinite(args.wait_subscribers) and 0.0 <= args.wait_subscribers <= 3600.0):
        raise ConfigError(f'--wait-subscribers {args.wait_subscribers:g} must be within '
                          '[0, 3600] s')


def play(args: argparse.Namespace) -> int:
    """Run the player; returns the exit code."""
    check_play_options(args)
    import rclpy
    from rclpy.qos import qos_profile_sensor_data, QoSProfile, ReliabilityPolicy
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    from rosgraph_msgs.msg import Clock

    from wbv_ros.nodes.messages import time_msg
    from wbv_ros.nodes.runtime import DEFAULT_NAMESPACE
    from wbv_ros.offline.bag import open_anyreader

    remap = _remaps(args.remap)
    path = Path(args.bag)
    reader: AnyReader = open_anyreader([path])
    store = get_typestore(Stores.ROS2_JAZZY)
    namespace = getattr(args, 'namespace', DEFAULT_NAMESPACE)
    # --ros-args (e.g. -r __ns:=/rig2) apply to the player as to any node.
    rclpy.init(args=['wbv-ros', *getattr(args, 'ros_args', [])])
    node = rclpy.create_node('wbv_player', namespace=DEFAULT_NAMESPACE)
    try:
        reliability = ReliabilityPolicy.RELIABLE if args.reliable else \
            qos_profile_sensor_data.reliability
        qos = QoSProfile(depth=1000, reliability=reliability)
        pubs, by_topic, conns = {}, {}, []
        for c in reader.connections:
            cls = _msg_class(c.msgtype)
            if cls is None:
                node.get_logger().warning(f'skipping {c.topic}: no Python type {c.msgtype}')
                continue
            topic = remap.get(c.topic) or relative_topic(c.topic, namespace)
            if topic not in pubs:
                pubs[topic] = node.create_publisher(cls, topic, qos)
            by_topic[c.topic] = pubs[topic]
            conns.append(c)
        if not conns:
            raise BagError(f'{path}: no topic with a message type this ROS install knows')
        clock_pub = node.create_publisher(Clock, '/clock', QoSProfile(depth=10)) \
            if args.clock_hz > 0 else None
        _wait_for_subscribers(node, pubs, args.wait_subscribers)
        ros1 = not reader.is2
        stamped = {c.topic for c in conns if _has_header(store, c.msgtype)}
        shift, step = 0, None
        while True:
            spans = _play_once(node, reader, conns, by_topic, clock_pub, args, ros1, store,
                               time_msg, shift, stamped)
            if not args.loop:
                break
            if step is None:
                step = 0 if getattr(args, 'keep_stamps', False) else loop_shift_ns(spans)
            shift += step
        # Give the last messages time to leave before the publishers go away.
        time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _wait_for_subscribers(node: Any, pubs: dict[str, Any], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() > 0 for p in pubs.values()):
            time.sleep(0.2)  # let the matched readers finish their own set-up
            return
        time.sleep(0.02)


def _has_header(store: Any, msgtype: str) -> bool:
    """Whether the message type's first field is a ``std_msgs/msg/Header``."""
    try:
        fields = store.fielddefs[msgtype][1]
    except KeyError:
        return False
    return bool(fields) and fields[0][1][1] in ('std_msgs/msg/Header', 'std_msgs/Header')


def _play_once(node: Any, reader: Any, conns: list[Any], pubs: dict[str, Any],
               clock_pub: Any, args: argparse.Namespace, ros1: bool, store: Any,
               time_msg: Any, shift_ns: int = 0, stamped: set[str] | None = None
               ) -> dict[str, tuple[int, int, int]]:
    """Play the bag once with its stamps shifted by ``shift_ns``; return each topic's span."""
    from rosgraph_msgs.msg import Clock
    seen: dict[str, tuple[int, int, int]] = {}
    t_bag0 = None
    t_wall0 = time.monotonic()
    next_clock = 0.0
    clock_period = 1.0 / args.clock_hz if args.clock_hz > 0 else None
    for conn, t_bag, raw in reader.messages(connections=conns):
        if t_bag0 is None:
            t_bag0 = t_bag
        due = t_wall0 + (t_bag - t_bag0) * 1e-9 / args.rate
        delay = due - time.monotonic()
        if delay > 0.0005:
            time.sleep(delay)
        if clock_pub is not None and clock_period is not None \
                and time.monotonic() >= next_clock:
            clock_pub.publish(Clock(clock=time_msg(t_bag + shift_ns)))
            next_clock = time.monotonic() + clock_period
        data = bytes(store.ros1_to_cdr(raw, conn.msgtype) if ros1 else raw)
        if shift_ns and stamped is not None and conn.topic in stamped:
            data = shift_header_stamp(data, shift_ns)
        pubs[conn.topic].publish(data)
        first, _, n = seen.get(conn.topic, (t_bag, t_bag, 0))
        seen[conn.topic] = (first, t_bag, n + 1)
    return seen
