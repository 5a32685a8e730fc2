# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros analyze``: transmissibility and ISO 2631-1 comfort of recordings, as JSON and a report.

Inputs are bags (rosbag2 sqlite3 / mcap, ROS 1) or plain accelerometer files (CSV / text):
``wbv-ros analyze FILE.csv --fs 500 --columns platform.x,platform.y,platform.z``. A file with
only platform columns gives comfort metrics only (``channels: []``).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
from typing import Any


def _add_pipeline_options(p: argparse.ArgumentParser) -> None:
    p.add_argument('--params-file', type=Path,
                   help='node parameter YAML (/**: ros__parameters:) to take settings from')
    p.add_argument('--fs', default=None,
                   help="grid rate [Hz], or 'auto' (slowest stream's rate); default: from "
                        'the params file, else auto; also the sample rate of plain files '
                        'without a time column')
    p.add_argument('--nperseg', type=int, help='Welch segment length [samples]')
    p.add_argument('--overlap', type=float, help='Welch overlap fraction (default 0.5)')
    p.add_argument('--window', help="Welch window (default 'hann')")
    p.add_argument('--inputs', help='platform axes used as inputs, e.g. z or x,y,z')
    p.add_argument('--outputs', help='body axes used as outputs, e.g. z or x,y,z')
    p.add_argument('--band', help='band for peaks and mean coherence, lo,hi [Hz]')
    p.add_argument('--topic', action='append', default=[], metavar='ROLE=/TOPIC',
                   help='map a role (platform, head, ...) to a bag topic; repeatable')
    p.add_argument('--namespace', default='/wbv', type=namespace_arg, metavar='NS',
                   help='namespace the bag was recorded under: its topics are '
                        'NS/platform/imu and NS/body/<segment>/imu (default /wbv)')
    from wbv_ros.offline.recording import add_mounting_options
    add_mounting_options(p)


def namespace_arg(text: str) -> str:
    """``--namespace``: an absolute ROS namespace, without a trailing slash ('/' = root)."""
    ns = '/' + text.strip().strip('/')
    if not text.startswith('/') or '//' in ns or not all(
            part.replace('_', 'a').isalnum() and not part[0].isdigit()
            for part in ns.split('/')[1:] if part):
        # argparse prints an ArgumentTypeError's text as it is (one line, exit 2).
        raise argparse.ArgumentTypeError(f'{text!r} must be an absolute ROS namespace such as '
                                         '/wbv or /rig2')
    return '' if ns == '/' else ns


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
    """Transmissibility and comfort of recordings (JSON and report)."""
    from wbv_ros.core.seat import MeterSettings
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.bag import parse_topic_overrides
    from wbv_ros.offline.progress import bar, print_written
    from wbv_ros.offline.recording import mounting_note, mounting_options, read_recording
    from wbv_ros.offline.report import write_json, write_report
    overrides = parse_topic_overrides(args.topic)
    vals = _pipeline_values(args)
    settings = MeterSettings(posture=args.posture)
    columns = A.parse_columns(args.columns) if args.columns else None
    file_fs = None if args.fs in (None, 'auto') else _float(args.fs, '--fs')
    results = []
    config = None
    sources = []
    mount_opts = mounting_options(args, vals)
    sensors = {}
    for item in bar(args.bags, 'recordings', unit='rec'):
        path = Path(item)
        # The one place where samples enter: read, gravity check, mounting (ISO axes).
        rec = read_recording(path, overrides, columns, file_fs, mount_opts,
                             args.namespace)
        streams, axes, segments, with_body = rec.streams, rec.axes, rec.segments, rec.with_body
        sensors[str(path)] = rec.sensors
        if not args.quiet:
            for line in rec.warnings:
                print(f'warning: {line}', file=sys.stderr)
        cfg = None
        if with_body:
            cfg = config = A.recording_config(vals, segments, streams)
        results.append(A.analyze_streams(str(path), streams, cfg, settings=settings,
                                         axes=axes))
        if args.report:
            for loc, s in streams.items():
                meter = results[-1].meters[loc]
                if meter.meter is not None:
                    tag = loc if len(args.bags) == 1 else f'{len(results)}_{loc}'
                    sources.append((tag, loc, s.acc, float(meter.fs or 0.0), settings,
                                    axes.get(loc, ('x', 'y', 'z'))))
    tr = A.combine(results)
    welch = {'fs_hz': file_fs, 'nperseg': int(vals['welch.nperseg']),
             'noverlap': int(round(float(vals['welch.overlap']) * int(vals['welch.nperseg']))),
             'window': str(vals['welch.window'])}
    doc = A.analysis_json(results, tr, config, welch=welch)
    _iso5982(doc, results, args.posture, args.mass)
    doc['sensors'] = sensors
    if args.json:
        write_json(args.json, doc)
    if args.report:
        write_report(args.report, doc, tr, comfort_sources=sources)
    if not args.quiet:
        _print_channels(doc)
        _print_comfort(doc)
        if mounting_note(mount_opts):
            print(mounting_note(mount_opts))
    print_written([args.json, args.report], args.quiet)
    return 0


def _iso5982(doc: dict[str, Any], results: Any, posture: str, mass_kg: float | None) -> None:
    """ISO 5982 deviation on the seated head.z / platform.z channel (``channels[].iso5982``)."""
    from wbv_ros.core.iso5982 import annotate_channels, recording_level
    if not doc['channels']:
        return
    level = recording_level([(r.streams['platform'].t_ns, r.streams['platform'].acc[:, 2])
                             for r in results if 'platform' in r.streams])
    annotate_channels(doc['channels'], posture, level, mass_kg,
                      (doc.get('config') or {}).get('band_hz', (0.5, 20.0)))


def _print_comfort(doc: dict[str, Any]) -> None:
    comfort = doc.get('comfort') or {}
    if not comfort:
        return
    print(f"{'location':<16}{'a_w x':>8}{'a_w y':>8}{'a_w z':>8}{'a_v':>8}{'VDV z':>8}"
          f"{'A(8)':>8}  label")
    for loc, d in comfort.items():
        if d.get('label') is None:
            print(f"{loc:<16}  refused: {d.get('refused')}")
            continue

        def n(v: Any) -> str:
            return f'{v:>8.3f}' if v is not None else f"{'-':>8}"
        a8 = (d.get('health') or {}).get('a8')
        print(f"{loc:<16}{n(d['aw']['x'])}{n(d['aw']['y'])}{n(d['aw']['z'])}"
              f"{n(d['vector_sum'])}{n(d['vdv']['z'])}{n(a8)}  {d['label']}")


def _print_channels(doc: dict[str, Any]) -> None:
    w = doc['welch']
    if not doc['channels']:
        print(f"{len(doc['recordings'])} recording(s): no body stream, comfort only")
        return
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


def register(sub: Any) -> None:
    """Add the ``analyze`` subcommand."""
    p = sub.add_parser(
        'analyze', help='transmissibility and comfort of bags or accelerometer files',
        description='Transmissibility (H1, H2, coherence) and ISO 2631-1 comfort metrics of '
        'bags or plain accelerometer files (CSV / text: delimiter comma, tab or blanks, '
        'optional header line).')
    p.add_argument('bags', nargs='+', metavar='BAG|FILE')
    p.add_argument('--columns', metavar='NAMES',
                   help='plain files: one name per column, e.g. t,platform.x,platform.y,'
                        "platform.z (location.axis, 't' = time [s], '-' = skip; write "
                        "--columns=-,... when the first is skipped); without a 't' column "
                        '--fs is the sample rate')
    p.add_argument('--posture', default='seated', choices=('seated', 'standing', 'recumbent'),
                   help='ISO 2631-1 weightings and factors of every location (default seated)')
    p.add_argument('--mass', type=float, metavar='KG',
                   help='subject body mass [kg] (checked against the ISO 5982 domain)')
    p.add_argument('--json', type=Path, help='write wbv_ros.analysis/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_analyze)
