# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The one base of every sample-counter class.

Each consumer of IMU samples counts what happened to them (the aligner per stream:
:class:`wbv_ros.core.align.StreamCounters`; a comfort meter: ``MeterCounters``; the predictor:
``PredictorCounters``). They share this base so that ``/diagnostics``, JSON and the shared
sample screen (:meth:`wbv_ros.core.align.Screened.count`) treat them alike.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ['Counters', 'ScreenCounters']


@dataclass
class Counters:
    """Base of the counter dataclasses: integer (or float rate) fields, in declared order."""

    def as_dict(self) -> dict[str, float]:
        """Counters by name, in declaration order (the order of ``/diagnostics`` values)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def add(self, name: str, n: int) -> None:
        """Add ``n`` to counter ``name`` when this class has it (the shared screen's counts)."""
        if hasattr(self, name):
            setattr(self, name, getattr(self, name) + n)


@dataclass
class ScreenCounters(Counters):
    """The shared sample screen's counts, first in every consumer that screens its samples."""

    received: int = 0
    accepted: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    non_finite: int = 0
    saturated: int = 0
