# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``python -m wbv_ros.cli``: the ``wbv-ros`` command."""

from wbv_ros.cli.main import main

main()
