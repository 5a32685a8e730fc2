# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros demo``: the live node graph on the simulated rig, with a summary."""

from __future__ import annotations

import argparse
from typing import Any

from wbv_ros.cli.options import output_path

__all__ = ['cmd_demo', 'register']


def cmd_demo(args: argparse.Namespace) -> int:
    """Run the live graph on the simulated rig and print what a user would look at."""
    from wbv_ros.nodes.demo import run_demo
    return run_demo(args)


def register(sub: Any) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser('demo', help='live node graph on a simulated rig, with a summary')
    p.add_argument('--duration', type=float, default=40.0, help='run time [s] (default 40)')
    p.add_argument('--speed', type=float, default=3.0,
                   help='rig time per wall time (default 3: 120 s of data in 40 s)')
    p.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID to use')
    p.add_argument('--json', type=output_path, help='write the summary as JSON')
    p.set_defaults(func=cmd_demo)
