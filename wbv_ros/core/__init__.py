# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Numerics of wbv_ros: no rclpy, no rosbags (test_layers.py enforces this).

The bottom layer (core <- offline <- nodes <- cli, docs/ARCHITECTURE.md). Modules:

Signals and spectra
    ``imu`` (a series of timestamped IMU samples), ``align`` (timestamped IMU streams onto
    one grid), ``spectral`` (streaming Welch, H1/H2, coherence, peaks), ``pipeline``
    (align + spectra: what live nodes and replay share),
    ``mounting`` (rotate each IMU into the basicentric axes, check its gravity),
    ``plotbins`` (band-limited, log-binned spectra for plotting tools), ``dashboard`` (the
    numbers behind ``dashboard_node``).
Comfort and exposure (ISO 2631-1)
    ``weighting`` (frequency weightings, streaming filters), ``comfort`` (a_w, VDV, MTVV, the
    meter), ``seat`` (SEAT, weighted transmissibility, location meters), ``exposure_record``
    (a shift's partial exposures), ``iso5982`` (the ISO 5982 mean seat-to-head curve).
Models
    ``models`` (the biodynamic catalog of Wang (2012), state-space realization, model files),
    ``predict`` (streaming model prediction), ``rig`` (the simulated rig),
    ``frf`` (the measured transmissibility of a recording, the Welch kernel, the held-out
    split), ``fit`` (fit catalog parameters to a measured transmissibility: ``params``,
    ``evaluate``, ``identify``; ``start``, the start strategy of the 3-D fits; ``synthetic``
    recordings for tests and benchmarks),
    ``diagnose`` (where a re-fitted model fails and what physics it lacks: ``objective``,
    ``locate``, ``candidates``, ``effects``, ``cross``, ``verdict``).
Infrastructure
    ``params`` (parameter tables of the nodes and their validation), ``files`` (safe atomic
    output files, bounded YAML input), ``errors`` (the exception hierarchy), ``counters``
    (the one base of the sample counters).
"""
