# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros simulate``: synthetic recordings (the simulated rig, offline)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def cmd_simulate(args: argparse.Namespace) -> int:
    """Write a recording of the simulated rig."""
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.rig import record, RigConfig
    from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag
    if args.name != 'rig':
        raise ConfigError(f'unknown simulation {args.name!r}; available: rig')
    if not args.duration > 0:
        raise ConfigError(f'--duration {args.duration} must be > 0 s')
    cfg = RigConfig(segments=tuple(args.segments.split(',')), seed=args.seed)
    rec = record(cfg, args.duration, start_ns=int(args.start * 1e9))
    topics = default_topics(cfg.segments)
    streams = {topics[n]: ImuSeries(c.t_ns, c.acc, f'{n}_imu') for n, c in rec.items()}
    write_imu_bag(args.out, streams, storage=args.storage, overwrite=args.overwrite)
    n = sum(c.t_ns.size for c in rec.values())
    print(f'wrote {args.out} ({args.storage}): {n} Imu messages, {args.duration:g} s, '
          f'topics {", ".join(streams)}')
    return 0


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser('simulate', help='write a recording of the simulated rig')
    p.add_argument('name', nargs='?', default='rig', help="what to simulate (default 'rig')")
    p.add_argument('--out', type=Path, required=True, help='bag directory to create')
    p.add_argument('--duration', type=float, default=60.0, help='length [s] (default 60)')
    p.add_argument('--storage', choices=('sqlite3', 'mcap'), default='mcap')
    p.add_argument('--segments', default='head,sternum,pelvis', help='body IMUs')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--start', type=float, default=1.7e9, help='stamp of t = 0 [s]')
    p.add_argument('--overwrite', action='store_true')
    p.set_defaults(func=cmd_simulate)
