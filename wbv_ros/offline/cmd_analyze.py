# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros analyze``: transmissibility (and more) of recordings, as JSON and a report."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any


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


def register(sub: Any) -> None:
    """Add the ``analyze`` subcommand."""
    p = sub.add_parser('analyze', help='transmissibility of bags (JSON, report)')
    p.add_argument('bags', nargs='+', metavar='BAG')
    p.add_argument('--json', type=Path, help='write wbv_ros.analysis/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_analyze)
