# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The IMU stream type shared by the simulated rig, bags, CSV files and the pipeline.

One stream of one accelerometer: integer stamps and specific force, nothing else the
transmissibility and comfort numerics need. It is what :func:`wbv_ros.core.rig.record` and
``SimulatedRig.step`` return, what ``wbv_ros.offline.bag`` reads and writes, and what
``wbv_ros.offline.analyze.feed`` pushes into a pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ['ImuSeries']


@dataclass(frozen=True)
class ImuSeries:
    """
    One IMU stream: stamps and linear acceleration.

    Attributes
    ----------
    t_ns : ndarray of int64 (n,)
        ``header.stamp`` of each sample [ns].
    acc : ndarray of float64 (n, 3)
        Linear acceleration (specific force, REP-145) x, y, z [m/s²].
    frame_id : str
        ``header.frame_id`` of the stream ('' when unknown).
    record_ns : ndarray of int64 (n,) or None
        Receive time of each message in a bag [ns] when it differs from the stamp (a driver
        that delivers late or out of order); None means "received at the stamp".
    malformed : int
        Messages of this stream dropped because they could not be decoded (a bag read with
        ``on_malformed='drop'``); 0 otherwise.
    """

    t_ns: NDArray[np.int64]
    acc: NDArray[np.float64]
    frame_id: str = ''
    record_ns: NDArray[np.int64] | None = None
    malformed: int = 0
