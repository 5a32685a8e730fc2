# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Independent truth generator of the diagnosis validation suite (not part of the product).

``mechanics`` (Lagrangian linearisation and exact FOH simulation), ``structures`` (the thesis
structures and each hidden effect as a physical element), ``recorder`` (sensor realities and
rosbag2 bags), ``cases`` (the suite's case catalogue). It imports nothing from
``wbv_ros.core.models``; the suite reads subject sheets (parameter values) off the catalog.
Import with ``bench/`` on ``sys.path``.
"""
