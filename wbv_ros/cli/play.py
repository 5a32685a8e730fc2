# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros play BAG``: publish a bag into the live graph, with /clock."""

from __future__ import annotations

import argparse
from typing import Any

from wbv_ros.cli.options import namespace_arg

__all__ = ['cmd_play', 'register']


def cmd_play(args: argparse.Namespace) -> int:
    """Publish a bag into the live graph."""
    from wbv_ros.nodes.player import play
    return play(args)


def register(sub: Any) -> None:
    """Add the ``play`` subcommand."""
    p = sub.add_parser('play', help='publish a bag into the live graph (with /clock)')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    p.add_argument('--loop', action='store_true',
                   help='play again and again on one continuing time axis (each pass shifted '
                        'by the bag span in /clock and in header stamps)')
    p.add_argument('--keep-stamps', action='store_true',
                   help='with --loop: republish the recorded stamps in every pass, as '
                        '"ros2 bag play --loop" does (the nodes drop the later passes)')
    p.add_argument('--remap', action='append', default=[], metavar='FROM=TO',
                   help='publish bag topic FROM on TO; repeatable')
    p.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                   help='wait up to S seconds for every topic to have a subscriber')
    p.add_argument('--clock-hz', type=float, default=100.0, help='/clock rate (0: none)')
    p.add_argument('--reliable', action='store_true',
                   help='reliable QoS (default best effort, like sensor drivers)')
    p.add_argument('--namespace', default='/wbv', type=namespace_arg, metavar='NS',
                   help='namespace the bag was recorded under (default /wbv): its topics '
                        "are published relative to the player's namespace, /wbv unless "
                        'moved by a trailing --ros-args -r __ns:=/rig2')
    p.set_defaults(func=cmd_play)
