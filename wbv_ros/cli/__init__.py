# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The ``wbv-ros`` command line: one module per command, the top layer of the package."""

from wbv_ros.cli.main import build_parser, main

__all__ = ['build_parser', 'main']
