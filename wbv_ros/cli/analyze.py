# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros analyze``: transmissibility and ISO 2631-1 comfort of recordings, as JSON and a report.

Inputs are bags (rosbag2 sqlite3 / mcap, ROS 1) or plain accelerometer files (CSV / text):
``wbv-ros analyze FILE.csv --fs 500 --columns platform.x,platform.y,platform.z``. A file with
only platform columns gives comfort metrics only (``channels: []``); so does a bag with one IMU
(``--topic platform=/imu/data_raw``).

Daily exposure: ``--exposure-hours H`` is the daily exposure time the recordings stand for
(one number: the total, shared in proportion to the recordings' durations; ``H1,H2,...``: one
per recording); the partial exposures are combined as ISO 2631-1 / 2002/44/EC do
(:func:`wbv_ros.core.comfort.combine_metrics`). ``--params-file`` takes a ROS parameter file
with the transmissibility node's and the comfort node's sections, each validated by its
node's own validator.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
from typing import Any

from wbv_ros.cli.options import (  # noqa: F401
    add_pipeline_options,
    COMFORT_NODE,
    namespace_arg,
    node_values,
    output_path,
    parse_float,
    TRANSMISSIBILITY_NODE,
)

__all__ = ['cmd_analyze', 'register']


def _exposure_s(args: argparse.Namespace, comfort: dict[str, Any]) -> float | list[float] | None:
    """Daily exposure time(s) [s] from --exposure-hours, else exposure.daily_duration_s."""
    from wbv_ros.core.errors import ConfigError
    if args.exposure_hours is None:
        daily = float(comfort['exposure.daily_duration_s'])
        return daily if daily > 0 else None
    hours = [parse_float(h, '--exposure-hours') for h in str(args.exposure_hours).split(',')]
    if not all(math.isfinite(h) and 0.0 < h <= 24.0 for h in hours):
        raise ConfigError(f'--exposure-hours {args.exposure_hours}: each value must be within '
                          '(0, 24] h')
    if len(hours) == 1:
        return 3600.0 * hours[0]
    if len(hours) != len(args.bags):
        raise ConfigError(f'--exposure-hours gives {len(hours)} values for {len(args.bags)} '
                          'recordings: give one total or one per recording')
    if sum(hours) > 24.0:
        raise ConfigError(f'--exposure-hours {args.exposure_hours}: more than 24 h in total')
    return [3600.0 * h for h in hours]


def cmd_analyze(args: argparse.Namespace) -> int:
    """Transmissibility and comfort of recordings (JSON and report)."""
    import dataclasses

    from wbv_ros.core.align import screen_samples
    from wbv_ros.core.params import comfort_config
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.bag import parse_topic_overrides
    from wbv_ros.offline.progress import bar, print_written
    from wbv_ros.offline.recording import mounting_note, mounting_options, read_recording
    from wbv_ros.offline.report import write_json, write_report
    overrides = parse_topic_overrides(args.topic)
    vals, comfort_vals = node_values(args)
    settings = comfort_config(comfort_vals).meter  # the comfort node's own validator
    if args.posture is not None:
        settings = dataclasses.replace(settings, posture=args.posture, location=None)
    exposure = _exposure_s(args, comfort_vals)
    columns = A.parse_columns(args.columns) if args.columns else None
    file_fs = None if args.fs in (None, 'auto') else parse_float(args.fs, '--fs')
    results = []
    config = None
    sources = []
    mvals = dict(vals)
    if not mvals.get('mounting') and comfort_vals.get('mounting'):
        mvals['mounting'] = comfort_vals['mounting']  # a comfort-only parameter file
    mount_opts = mounting_options(args, mvals)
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
        if not with_body and not args.quiet:
            print(f'{path}: no transmissibility: {_why_no_channels(streams)}')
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
                    # the plots show the samples the meter used (the same screen)
                    kept = screen_samples(loc, s.t_ns, s.acc, None,
                                          settings.saturation_mps2).v
                    sources.append((tag, loc, kept, float(meter.fs or 0.0), settings,
                                    axes.get(loc, ('x', 'y', 'z'))))
    notes = A.few_averages(results)
    tr = A.combine(results, notes)
    welch = {'fs_hz': file_fs, 'nperseg': int(vals['welch.nperseg']),
             'noverlap': int(round(float(vals['welch.overlap']) * int(vals['welch.nperseg']))),
             'window': str(vals['welch.window'])}
    doc = A.analysis_json(results, tr, config, welch=welch, exposure_s=exposure)
    _iso5982(doc, results, settings.posture, args.mass)
    doc['sensors'] = sensors
    doc['warnings'] = notes
    if not args.quiet:
        for line in notes:
            print(f'warning: {line}', file=sys.stderr)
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


def _why_no_channels(streams: dict[str, Any]) -> str:
    """One line: why a recording gives no transmissibility channels."""
    names = ', '.join(streams) or 'none'
    if 'platform' not in streams:
        return ('it needs a platform IMU and a body IMU; this recording has body only '
                f'({names}): comfort and exposure of each')
    return ('it needs a platform IMU and a body IMU; this recording has the platform only: '
            'comfort and exposure only')


def _hours(seconds: float | None) -> str:
    if seconds is None:
        return '-'
    if seconds >= 3600.0:
        return f'{seconds / 3600.0:.3g} h'
    return f'{seconds / 60.0:.3g} min' if seconds >= 60.0 else f'{seconds:.3g} s'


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
    """Print the comfort table: values, exposure time next to A(8), overload (*) and flags."""
    comfort = doc.get('comfort') or {}
    if not comfort:
        return
    print(f"{'location':<16}{'a_w x':>8}{'a_w y':>8}{'a_w z':>8}{'a_v':>8}{'VDV z':>8}"
          f"{'A(8)':>8} {'T_exp':<9}{'CF x':>6}{'CF y':>6}{'CF z':>6}  label")
    notes = []
    for loc, d in comfort.items():
        if d.get('label') is None:
            print(f"{loc:<16}  refused: {d.get('refused')}")
            continue
        over = d.get('overload') or {}
        any_over = any(over.values())

        def n(v: Any, axis: str | None = None, width: int = 8, fmt: str = '.3f') -> str:
            # '*': computed over an overload (ISO 8041-1)
            mark = '*' if (over.get(axis) if axis else any_over) else ' '
            return f'{v:>{width - 1}{fmt}}{mark}' if v is not None else f"{'-':>{width - 1}} "
        h = d.get('health') or {}
        t_exp = _hours(h.get('exposure_duration_s')) if h else ''
        cf = d.get('crest_factor') or {}
        print(f"{loc:<16}{n(d['aw']['x'], 'x')}{n(d['aw']['y'], 'y')}{n(d['aw']['z'], 'z')}"
              f"{n(d['vector_sum'])}{n(d['vdv']['z'], 'z')}{n(h.get('a8'))} {t_exp:<9}"
              f"{n(cf.get('x'), 'x', 6, '.1f')}{n(cf.get('y'), 'y', 6, '.1f')}"
              f"{n(cf.get('z'), 'z', 6, '.1f')}  {d['label']}")
        if any_over:
            axes = ','.join(a for a, o in over.items() if o)
            counts = d.get('overload_samples') or {}
            k = sum(int(counts.get(a, 0)) for a in over if over[a])
            notes.append(f'{loc}: overload on {axes} (ISO 8041-1): {k} sample(s) at the '
                         'clipping level left out; values marked * were computed over it')
        reasons = (d.get('additional_methods') or {}).get('reasons') or []
        if reasons:
            notes.append(f'{loc}: ISO 2631-1 additional methods advised (6.3): '
                         + '; '.join(reasons))
        if h.get('eav_exceeded'):
            what = 'limit' if h.get('elv_exceeded') else 'action'
            notes.append(f"{loc}: exposure {what} value exceeded (A(8) {h.get('a8', 0):.3g} "
                         f"m/s², VDV {h.get('vdv_exposure', 0):.3g} m/s^1.75 over {t_exp})")
    for line in notes:
        print(line)


def _print_channels(doc: dict[str, Any]) -> None:
    w = doc['welch']
    if not doc['channels']:
        return  # each recording said why (no platform + body pair)
    print(f"{len(doc['recordings'])} recording(s), fs {w['fs_hz']:g} Hz, nperseg "
          f"{w['nperseg']}, {w['n_averages']:.0f} averages")
    print(f"{'output':<12}{'input':<13}{'peak Hz':>9}{'|H1|':>8}{'coh':>7}")
    for ch in doc['channels']:
        if ch['output'].split('.')[1] != ch['input'].split('.')[1] and \
                len(doc['channels']) > 9:
            continue
        pk = ch['peaks'][0] if ch['peaks'] else {'frequency_hz': None, 'magnitude': None}

        def num(v: float | None, width: int, digits: int) -> str:
            # '-' where there is no estimate (the warnings say why), never 'nan'
            ok = v is not None and math.isfinite(v)
            return f'{v:>{width}.{digits}f}' if ok else f"{'-':>{width}}"
        print(f"{ch['output']:<12}{ch['input']:<13}{num(pk['frequency_hz'], 9, 2)}"
              f"{num(pk['magnitude'], 8, 2)}{num(ch['mean_coherence'], 7, 3)}")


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
    p.add_argument('--posture', default=None, choices=('seated', 'standing', 'recumbent'),
                   help='ISO 2631-1 weightings and factors of every location (default: the '
                        "params file's comfort posture, else seated)")
    p.add_argument('--exposure-hours', metavar='H[,H...]',
                   help='daily exposure time for A(8) and the VDV exposure [h]: one value = '
                        'the total the recordings stand for (shared in proportion to their '
                        'durations), or one value per recording; default: the recordings\' '
                        'own durations')
    p.add_argument('--mass', type=float, metavar='KG',
                   help='subject body mass [kg] (checked against the ISO 5982 domain)')
    p.add_argument('--json', type=output_path, help='write wbv_ros.analysis/1 JSON here')
    p.add_argument('--report', type=output_path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    add_pipeline_options(p)
    p.set_defaults(func=cmd_analyze)
