# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
One small exception hierarchy for all of wbv_ros.

Domain errors also subclass the matching builtin (python-control style), so callers can catch
either ``WbvError`` or the standard type.
"""

from __future__ import annotations

__all__ = [
    'BagError', 'ConfigError', 'DataError', 'FitError', 'ModelError', 'OutputError', 'WbvError'
]


class WbvError(Exception):
    """Base class of every error raised by wbv_ros."""


class ConfigError(WbvError, ValueError):
    """A configuration value (parameter, option, file field) is invalid."""


class DataError(WbvError, ValueError):
    """Input data cannot be used (wrong shape, too short, non-finite where forbidden)."""


class ModelError(WbvError, ValueError):
    """A biodynamic model is malformed, physically impossible or unstable."""


class FitError(WbvError, RuntimeError):
    """An identification failed or the data cannot identify the parameters."""

    def __init__(self, msg: str, result: object | None = None) -> None:
        super().__init__(msg)
        self.result = result


class BagError(WbvError):
    """A recording (bag or file) cannot be read or lacks what was asked for."""


class OutputError(WbvError, OSError):
    """An output path cannot be written safely (device, FIFO, symlink, directory, no room)."""
