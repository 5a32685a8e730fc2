# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Declare the core parameter tables on rclpy nodes, with descriptors and ranges."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from wbv_ros.core.params import Param


def descriptor(p: Param) -> ParameterDescriptor:
    """The rcl descriptor (description, range) shown by ``ros2 param describe``."""
    d = ParameterDescriptor(description=p.description, read_only=p.read_only)
    if isinstance(p.default, list):
        # rcl cannot type an empty list ('segments: []' arrives as BYTE_ARRAY): accept any
        # type here, the table's validator checks that it is a list of the right items.
        d.dynamic_typing = True
    if p.lo is not None and p.hi is not None and not isinstance(p.default, bool):
        if isinstance(p.default, int):
            d.integer_range = [IntegerRange(from_value=int(p.lo), to_value=int(p.hi), step=0)]
        elif isinstance(p.default, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(p.lo),
                                                         to_value=float(p.hi), step=0.0)]
    return d


def declare(node: Any, table: Sequence[Param]) -> None:
    """Declare every parameter of ``table`` on ``node`` with its descriptor."""
    node.declare_parameters('', [(p.name, p.default, descriptor(p)) for p in table])


def values(node: Any, table: Sequence[Param],
           overrides: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Current values by name, with ``overrides`` (a pending set) applied."""
    out = {p.name: node.get_parameter(p.name).value for p in table}
    out.update(overrides or {})
    return out
