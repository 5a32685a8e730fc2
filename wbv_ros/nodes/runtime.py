# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Graph conventions every wbv_ros node follows: namespace, names, diagnostics.

* Every node starts in :data:`DEFAULT_NAMESPACE` (``/wbv``) unless the caller gives another
  one; ``--ros-args -r __ns:=/rig2`` (rcl's namespace remap, which overrides the namespace
  given in code) moves it, and with it every relative topic and ``~/`` service.
* Topic parameters default to relative names (``platform/imu``, ``comfort``); an absolute
  value given by a user stays absolute. ``/diagnostics``, ``/clock`` and
  ``/parameter_events`` are absolute, as ROS tools expect.
* ``/diagnostics`` statuses are named as ``diagnostic_updater`` names them
  (``<node name>: <task>``, the node name without namespace or slash) and their
  ``hardware_id`` is the sensor's ``frame_id`` when known, else the topic.
"""

from __future__ import annotations

import struct
from typing import Any

DEFAULT_NAMESPACE = '/wbv'
"""Namespace of every wbv_ros node unless told otherwise (DESIGN.md ✦ Topics)."""
DIAGNOSTICS_TOPIC = '/diagnostics'
"""Absolute: aggregators and rqt_robot_monitor listen there whatever the namespace."""
ALARMS_SUFFIX = 'alarms'
"""The comfort node's exposure alarms go on ``<comfort output_prefix>/alarms``."""


def node_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """``rclpy.node.Node`` keyword arguments with the wbv namespace as the default."""
    out = dict(kwargs)
    if not out.get('namespace'):
        out['namespace'] = DEFAULT_NAMESPACE
    return out


def status_name(node: Any, task: str) -> str:
    """A ``/diagnostics`` status name as ``diagnostic_updater`` makes it: ``node: task``."""
    return f'{node.get_name()}: {task}'


def hardware_id(frame_id: str | None, topic: str) -> str:
    """
    ``hardware_id`` of a status: the sensor's frame, else the topic without its leading '/'.

    Without the slash, tools that build paths from ``hardware_id`` (PlotJuggler's
    ``/diagnostics/<hardware_id>/...``) do not get an empty path element.
    """
    return frame_id if frame_id else topic.lstrip('/')


def imu_frame_id(raw: bytes) -> str:
    """``header.frame_id`` of a serialized ``sensor_msgs/Imu`` (CDR, either byte order)."""
    endian = '<' if raw[1] == 1 else '>'
    (n,) = struct.unpack_from(endian + 'I', raw, 12)
    return raw[16:16 + max(n - 1, 0)].decode('utf-8', 'replace')
