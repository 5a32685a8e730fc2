# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The ``wbv-ros`` command line.

Every subcommand exits 0 on success and 2 on bad input with one line naming the problem;
outputs are written atomically.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
from typing import Any, NoReturn, Sequence

from wbv_ros.core.errors import WbvError


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {message}\n')


def _add_pipeline_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('--params-file', type=Path,
                   help='node parameter YAML (/**: ros__parameters:) to take settings from')
    p.add_argument('--fs', default=None,
                   help="grid rate [Hz], or 'auto' (slowest stream's rate); default: from "
                        'the params file, else auto')
    p.add_argument('--nperseg', type=int, help='Welch segment length [samples]')
    p.add_argument('--overlap', type=float, help='Welch overlap fraction (default 0.5)')
    p.add_argument('--window', help="Welch window (default 'hann')")
    p.add_argument('--inputs', help='platform axes used as inputs, e.g. z or x,y,z')
    p.add_argument('--outputs', help='body axes used as outputs, e.g. z or x,y,z')
    p.add_argument('--band', help='band for peaks and mean coherence, lo,hi [Hz]')
    p.add_argument('--topic', action='append', default=[], metavar='ROLE=/TOPIC',
                   help='map a role (platform, head, ...) to a bag topic; repeatable')


def _pipeline_values(args: argparse.Namespace) -> dict[str, Any]:
    from wbv_ros.core.params import defaults, load_params_file, TRANSMISSIBILITY_PARAMS
    if args.params_file:
        vals = load_params_file(args.params_file, TRANSMISSIBILITY_PARAMS,
                                ('wbv_transmissibility',))
    else:
        vals = defaults(TRANSMISSIBILITY_PARAMS)
        vals['fs_hz'] = 'auto'
    if args.fs is not None:
        vals['fs_hz'] = args.fs if args.fs == 'auto' else _float(args.fs, '--fs')
    if args.nperseg is not None:
        vals['welch.nperseg'] = args.nperseg
    if args.overlap is not None:
        vals['welch.overlap'] = args.overlap
    if args.window:
        vals['welch.window'] = args.window
    if args.inputs:
        vals['input_axes'] = args.inputs.split(',')
    if args.outputs:
        vals['output_axes'] = args.outputs.split(',')
    if args.band:
        vals['band_hz'] = [_float(b, '--band') for b in args.band.split(',')]
    return vals


def _float(text: str, name: str) -> float:
    from wbv_ros.core.errors import ConfigError
    try:
        return float(text)
    except ValueError:
        raise ConfigError(f'{name} {text!r} is not a number') from None


def cmd_analyze(args: argparse.Namespace) -> int:
    """Transmissibility of recordings (JSON and report)."""
    from wbv_ros.core.params import pipeline_config
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.bag import parse_topic_overrides, read_imu_streams
    from wbv_ros.offline.report import write_json, write_report
    overrides = parse_topic_overrides(args.topic)
    vals = _pipeline_values(args)
    results = []
    config = None
    for bag in args.bags:
        segments, topics = A.discover_segments(Path(bag), overrides)
        v = dict(vals, segments=segments)
        if v['fs_hz'] == 'auto':
            v['fs_hz'] = A.auto_fs(read_imu_streams(Path(bag), topics))
            hi = min(float(v['band_hz'][1]), 0.45 * v['fs_hz'])
            v['band_hz'] = [float(v['band_hz'][0]), hi]
        config = pipeline_config(v)
        results.append(A.analyze_recording(Path(bag), topics, config))
    assert config is not None
    tr = A.combine(results)
    doc = A.analysis_json(results, tr, config)
    if args.json:
        write_json(args.json, doc)
    if args.report:
        write_report(args.report, doc, tr)
    if not args.quiet:
        _print_channels(doc)
    return 0


def _print_channels(doc: dict[str, Any]) -> None:
    w = doc['welch']
    print(f"{len(doc['recordings'])} recording(s), fs {w['fs_hz']:g} Hz, nperseg "
          f"{w['nperseg']}, {w['n_averages']:.0f} averages")
    print(f"{'output':<12}{'input':<13}{'peak Hz':>9}{'|H1|':>8}{'coh':>7}")
    for ch in doc['channels']:
        if ch['output'].split('.')[1] != ch['input'].split('.')[1] and \
                len(doc['channels']) > 9:
            continue
        pk = ch['peaks'][0] if ch['peaks'] else {'frequency_hz': math.nan,
                                                 'magnitude': math.nan}
        coh = ch['mean_coherence'] if ch['mean_coherence'] is not None else math.nan
        print(f"{ch['output']:<12}{ch['input']:<13}{pk['frequency_hz']:>9.2f}"
              f"{pk['magnitude']:>8.2f}{coh:>7.3f}")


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


def cmd_play(args: argparse.Namespace) -> int:
    """Publish a bag into the live graph."""
    from wbv_ros.nodes.player import play
    return play(args)


def cmd_demo(args: argparse.Namespace) -> int:
    """Run the live graph on the simulated rig and print what a user would look at."""
    from wbv_ros.nodes.demo import run_demo
    return run_demo(args)


def build_parser() -> argparse.ArgumentParser:
    """The ``wbv-ros`` argument parser."""
    parser = _Parser(prog='wbv-ros', description='Whole-body-vibration monitoring: live '
                     'nodes, bag replay and analysis.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)

    p = sub.add_parser('demo', help='live node graph on a simulated rig, with a summary')
    p.add_argument('--duration', type=float, default=40.0, help='run time [s] (default 40)')
    p.add_argument('--speed', type=float, default=3.0,
                   help='rig time per wall time (default 3: 120 s of data in 40 s)')
    p.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID to use')
    p.add_argument('--json', type=Path, help='write the summary as JSON')
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser('analyze', help='transmissibility of bags (JSON, report)')
    p.add_argument('bags', nargs='+', metavar='BAG')
    p.add_argument('--json', type=Path, help='write wbv_ros.analysis/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser('play', help='publish a bag into the live graph (with /clock)')
    p.add_argument('bag', metavar='BAG')
    p.add_argument('--rate', type=float, default=1.0, help='speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='play again and again')
    p.add_argument('--remap', action='append', default=[], metavar='FROM=TO',
                   help='publish bag topic FROM on TO; repeatable')
    p.add_argument('--wait-subscribers', type=float, default=0.0, metavar='S',
                   help='wait up to S seconds for every topic to have a subscriber')
    p.add_argument('--clock-hz', type=float, default=100.0, help='/clock rate (0: none)')
    p.add_argument('--reliable', action='store_true',
                   help='reliable QoS (default best effort, like sensor drivers)')
    p.set_defaults(func=cmd_play)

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
    for module in _command_modules():
        module.register(sub)
    return parser


def _command_modules() -> list[Any]:
    """
    Further subcommands: every ``wbv_ros.offline.cmd_*`` module with a ``register(sub)``.

    ``register`` adds its parser(s) to ``sub`` and sets ``func``; a module may also replace a
    parser registered above by the same name (``simulate`` of catalog models, say).
    """
    import importlib
    import pkgutil

    import wbv_ros.offline as pkg
    names = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__)
                   if m.name.startswith('cmd_'))
    return [importlib.import_module(f'wbv_ros.offline.{n}') for n in names]


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point of ``wbv-ros``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except WbvError as err:
        msg = str(err).splitlines()[0] if str(err) else type(err).__name__
        print(f'wbv-ros {args.command}: error: {msg}', file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code = 130
    sys.exit(code)


if __name__ == '__main__':
    main()
