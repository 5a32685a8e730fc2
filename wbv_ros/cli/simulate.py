# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros simulate NAME --out BAG``: synthetic recordings from the simulated rig, offline.

NAME is ``rig`` (the rig's seated chain, the default), a catalog model or a model file; the
rig then uses that model as the body (``wbv_ros.core.rig``): band-limited random platform
excitation, per-IMU rates, clocks, stamp jitter, noise, bias and gravity.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from wbv_ros.cli.options import output_path

__all__ = ['cmd_simulate', 'MAX_DURATION_S', 'register']

MAX_DURATION_S = 3600.0


def cmd_simulate(args: argparse.Namespace) -> int:
    """Write a recording of the simulated rig with the named body model."""
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.predict import parse_overrides, prediction_system, RIG_MODEL
    from wbv_ros.core.rig import CHAIN, model_segments, record, RigConfig
    from wbv_ros.offline.bag import check_replaceable_bag, default_topics, ImuSeries, write_imu_bag
    # Bounded: the whole recording is simulated in memory (≈ 100 MB per hour of 4 IMUs).
    if not 0 < args.duration <= MAX_DURATION_S:
        raise ConfigError(f'--duration {args.duration} must be in (0, {MAX_DURATION_S:g}] s')
    if not (math.isfinite(args.start) and 0 <= args.start < 4e9):
        raise ConfigError(f'--start {args.start} must be a finite time in [0, 4e9) s')
    if args.out.exists() or args.out.is_symlink():
        if not args.overwrite:
            raise ConfigError(f'--out {args.out} exists (pass --overwrite to replace it)')
        check_replaceable_bag(args.out)  # before the work: never remove what is not a bag
    model = None
    subject = args.mass is not None or args.height is not None or args.posture or args.set
    if args.name != RIG_MODEL or subject:
        model = prediction_system(args.name, args.mass, args.height, args.posture,
                                  parse_overrides(args.set))
    have = CHAIN[::-1] if model is None else model_segments(model)
    if args.segments:
        segments = tuple(s.strip() for s in args.segments.split(',') if s.strip())
        bad = [s for s in segments if s not in have]
        if bad:
            raise ConfigError(f'--segments {",".join(bad)}: not a segment of {args.name} '
                              f'({",".join(have)})')
    else:
        segments = tuple(have)
    rms_x, rms_y, rms_z = _floats(args.rms, '--rms', 3)  # exactly 3: _floats checks it
    rms = (rms_x, rms_y, rms_z)
    cfg = RigConfig(segments=segments, seed=args.seed, rms_mps2=rms, model=model)
    rec = record(cfg, args.duration, start_ns=int(args.start * 1e9))
    topics = default_topics(cfg.segments)
    streams = {topics[n]: ImuSeries(c.t_ns, c.acc, f'{n}_imu') for n, c in rec.items()}
    write_imu_bag(args.out, streams, storage=args.storage, overwrite=args.overwrite)
    n = sum(c.t_ns.size for c in rec.values())
    print(f'wrote {args.out} ({args.storage}): {args.name} body, {n} Imu messages, '
          f'{args.duration:g} s, topics {", ".join(streams)}')
    return 0


def _floats(text: str, name: str, count: int) -> tuple[float, ...]:
    from wbv_ros.core.errors import ConfigError
    try:
        vals = tuple(float(x) for x in text.split(','))
    except ValueError:
        raise ConfigError(f'{name} {text!r} must be {count} numbers separated by commas') \
            from None
    if len(vals) != count or any(not v >= 0 for v in vals):
        raise ConfigError(f'{name} {text!r} must be {count} numbers >= 0 separated by commas')
    return vals


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    p = sub.add_parser('simulate', help='write a synthetic recording from a model')
    p.add_argument('name', nargs='?', default='rig', metavar='NAME',
                   help="body model: 'rig' (the simulated rig's seated chain, default), a "
                        'catalog name or a model file')
    p.add_argument('--out', type=output_path, required=True, help='bag directory to create')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='seated posture: neutral, flexion, lateral_flexion, '
                   'rotation')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a model parameter or option; repeatable')
    p.add_argument('--duration', type=float, default=60.0, help='length [s] (default 60)')
    p.add_argument('--storage', choices=('sqlite3', 'mcap'), default='mcap')
    p.add_argument('--segments', default='',
                   help="body IMUs, e.g. head,sternum (default: every segment of the model)")
    p.add_argument('--rms', default='0.5,0.5,1.0',
                   help='platform acceleration r.m.s. x,y,z [m/s^2] (default 0.5,0.5,1.0)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--start', type=float, default=1.7e9, help='stamp of t = 0 [s]')
    p.add_argument('--overwrite', action='store_true')
    p.set_defaults(func=cmd_simulate)
