# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
# Parameters of the dashboard node (wbv_ros/nodes/dashboard.py; README "Dashboard").
/**:
  ros__parameters:
    host: 127.0.0.1               # never 0.0.0.0 unless the page must be seen from elsewhere
    port: 8765                    # the launch argument dashboard_port overrides it
