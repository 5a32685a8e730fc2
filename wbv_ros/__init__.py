# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""wbv_ros: live whole-body-vibration monitoring for ROS 2 Jazzy."""

__version__ = '0.1.0'
