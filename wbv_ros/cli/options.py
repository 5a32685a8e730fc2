# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Command-line options shared by several ``wbv-ros`` commands (pipeline settings, numbers)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from wbv_ros.offline.recording import parse_float

__all__ = ['add_pipeline_options', 'COMFORT_NODE', 'namespace_arg', 'node_values', 'output_path',
           'parse_float', 'pipeline_values', 'TRANSMISSIBILITY_NODE']


def add_pipeline_options(p: argparse.ArgumentParser) -> None:
    """Add the pipeline options of analyze, identify and diagnose (``--fs``, Welch, topics)."""
    p.add_argument('--params-file', type=Path,
                   help='node parameter YAML (/**: or wbv_transmissibility: / wbv_comfort: '
                        'sections with ros__parameters) to take settings from')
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


TRANSMISSIBILITY_NODE = 'wbv_transmissibility'
COMFORT_NODE = 'wbv_comfort'


def node_values(args: argparse.Namespace) -> tuple[dict[str, Any], dict[str, Any]]:
    """Transmissibility and comfort parameter values (defaults, params file, options)."""
    from wbv_ros.core.params import (
        COMFORT_PARAMS,
        defaults,
        load_node_params,
        TRANSMISSIBILITY_PARAMS,
    )
    tables = {TRANSMISSIBILITY_NODE: TRANSMISSIBILITY_PARAMS, COMFORT_NODE: COMFORT_PARAMS}
    if args.params_file:
        by_node, notes = load_node_params(args.params_file, tables)
        for note in notes:
            if not args.quiet:
                print(f'note: {note}')
        vals, comfort = by_node[TRANSMISSIBILITY_NODE], by_node[COMFORT_NODE]
    else:
        vals, comfort = defaults(TRANSMISSIBILITY_PARAMS), defaults(COMFORT_PARAMS)
        vals['fs_hz'] = 'auto'
    return pipeline_values(args, vals), comfort


def pipeline_values(args: argparse.Namespace, vals: dict[str, Any] | None = None
                    ) -> dict[str, Any]:
    """Transmissibility values with the command-line options applied (identify, diagnose)."""
    if vals is None:
        vals = node_values(args)[0]
    if args.fs is not None:
        vals['fs_hz'] = args.fs if args.fs == 'auto' else parse_float(args.fs, '--fs')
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
    from wbv_ros.core.params import check_band
    if args.band is not None:
        parts = args.band.split(',')
        nums = [parse_float(b, '--band') for b in parts] if len(parts) == 2 else parts
        vals['band_hz'] = list(check_band(nums, f'--band {args.band}'))
    else:  # from a params file (or the default): refused here even when no pipeline runs
        src = f'{args.params_file}: ' if getattr(args, 'params_file', None) else ''
        check_band(vals['band_hz'], f"{src}band_hz={vals['band_hz']!r}")
    return vals


def output_path(text: str) -> Path:
    """Parse an output path option (``--json``, ``--report``, ``--out``): refused when empty."""
    if not text.strip():
        # argparse prints it as one line with exit 2 (Path('') would mean '.')
        raise argparse.ArgumentTypeError('empty output path')
    return Path(text)
