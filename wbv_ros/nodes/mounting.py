# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Sensor mounting in the live nodes: the ``mounting`` and ``gravity.window_s`` parameters.

Each node that reads IMUs drains its buffered samples into arrays and hands every sensor's
block to :meth:`NodeMounting.apply` before any core object sees it (the node's one place
where samples enter): the block is added to that sensor's gravity estimate (raw, sensor
frame) and rotated into the ISO axes when a mounting is configured. The estimate and its
warnings go on ``/diagnostics`` (:meth:`NodeMounting.values`). The parameters are validated
on every change (a bad value is refused with the reason; the running mounting stays).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from rcl_interfaces.msg import SetParametersResult

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.mounting import GravityTracker, Mounting, parse_mountings
from wbv_ros.core.params import Param
from wbv_ros.nodes.runtime import values

__all__ = ['KEYS', 'mounting_config', 'NodeMounting']

KEYS = ('mounting', 'gravity.window_s')


def mounting_config(vals: dict[str, Any], known: Sequence[str] | None = None
                    ) -> tuple[dict[str, Mounting], float]:
    """
    Validate the mountings and gravity window from parameter values.

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    text = vals.get('mounting', '')
    if not isinstance(text, str):
        raise ConfigError(f"mounting={text!r} must be a string like 'head=0,90,0; "
                          "platform=180,0,0'")
    try:
        mountings = parse_mountings(text, known)
    except ConfigError as err:
        raise ConfigError(f'mounting: {err}') from None
    window = vals.get('gravity.window_s', 10.0)
    if isinstance(window, bool) or not isinstance(window, (int, float)) or not window >= 0:
        raise ConfigError(f'gravity.window_s={window!r} must be a number >= 0 [s]')
    return mountings, float(window)


class NodeMounting:
    """
    Mountings and gravity estimates of one node's sensors.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its parameters ``mounting`` and ``gravity.window_s`` are declared).
    table : sequence of Param
        The node's parameter table (its values are what ``known`` and ``keep_level`` read).
    known : callable
        Parameter values → the sensor names a mounting may name (e.g. platform + segments).
    keep_level : callable
        Parameter values → clipping level [m/s²] below which rotated samples must stay
        recognisable as clipped (0: none); see :meth:`Mounting.apply`.

    Raises
    ------
    ConfigError
        At start-up, for an invalid value (the node refuses to start).
    """

    def __init__(self, node: Any, table: Sequence[Param],
                 known: Callable[[dict[str, Any]], Sequence[str]],
                 keep_level: Callable[[dict[str, Any]], float] = lambda v: 0.0) -> None:
        self._node = node
        self._table = table
        self._known = known
        self._keep = keep_level
        self.mountings: dict[str, Mounting] = {}
        self.window_s = 10.0
        self.trackers: dict[str, GravityTracker] = {}
        self.keep_level = 0.0
        self._configure(self._vals())
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _vals(self, pending: dict[str, Any] | None = None) -> dict[str, Any]:
        return values(self._node, self._table, pending)

    def _configure(self, vals: dict[str, Any]) -> None:
        mountings, window = mounting_config(vals, self._known(vals))
        if mountings.keys() != self.mountings.keys() or window != self.window_s or any(
                not np.array_equal(m.matrix, self.mountings[k].matrix)
                for k, m in mountings.items()):
            self.trackers = {}  # a new mounting: a new estimate (its warnings judge it)
        self.mountings, self.window_s = mountings, window
        self.keep_level = float(self._keep(vals))

    def _on_set(self, changes: list[Any]) -> SetParametersResult:
        pending = {p.name: p.value for p in changes}
        if not any(k in pending for k in (*KEYS, 'segments')):
            return SetParametersResult(successful=True)
        try:
            mounting_config(self._vals(pending), self._known(self._vals(pending)))
        except (ConfigError, TypeError, ValueError) as err:  # TypeError: an untyped value
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _post_set(self, changes: list[Any]) -> None:
        self._configure(self._vals())

    def apply(self, name: str, t_ns: NDArray[np.int64], acc: NDArray[np.float64]
              ) -> NDArray[np.float64]:
        """Track the gravity of sensor ``name`` and rotate its block into the ISO axes."""
        self.track(name, t_ns, acc)
        return self.rotate(name, acc)

    def track(self, name: str, t_ns: NDArray[np.int64], acc: NDArray[np.float64]) -> None:
        """Feed a block of sensor ``name`` (sensor frame) to its gravity tracker only."""
        tr = self.trackers.get(name)
        if tr is None:
            tr = self.trackers[name] = GravityTracker(name, self.window_s,
                                                      self.mountings.get(name))
        tr.push(t_ns, acc)

    def rotate(self, name: str, acc: NDArray[np.float64]) -> NDArray[np.float64]:
        """Rotate a block of sensor ``name`` into the ISO axes (unchanged without a mounting)."""
        m = self.mountings.get(name)
        return acc if m is None else m.apply(acc, self.keep_level)

    def rotates(self, name: str) -> bool:
        """Whether sensor ``name`` has a mounting (its samples are rotated)."""
        return name in self.mountings

    def values(self, name: str) -> dict[str, Any]:
        """``/diagnostics`` key/values of one sensor: its mounting and gravity estimate."""
        m = self.mountings.get(name)
        out: dict[str, Any] = {'mounting_rpy_deg': 'none' if m is None else
                               ','.join(f'{v:.6g}' for v in m.rpy_deg())}
        tr = self.trackers.get(name)
        est = tr.estimate() if tr is not None else None
        if est is not None:
            out.update(est.diagnostic_values())
        return out

    def warnings(self, name: str) -> list[str]:
        """Return the gravity warnings of one sensor (upside down, tilted, gain)."""
        tr = self.trackers.get(name)
        est = tr.estimate() if tr is not None else None
        return list(est.warnings) if est is not None else []
