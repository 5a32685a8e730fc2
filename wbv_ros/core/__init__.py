# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Numerics of wbv_ros: no rclpy, no rosbags (a test enforces this).

Modules: ``spectral`` (streaming Welch, H1/H2, coherence), ``align`` (timestamped streams onto
one grid), ``pipeline`` (align + spectra, shared by live nodes and replay), ``rig`` (the
simulated rig), ``errors``.
"""
