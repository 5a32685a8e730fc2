# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""wbv_ros.nodes."""
