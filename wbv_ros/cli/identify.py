# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros identify``: fit a catalog model's parameters to recordings.

The spectral work of each recording (read, align, streaming Welch H1) runs in its own process
(``concurrent.futures.ProcessPoolExecutor``) or, with ``--scheduler ADDRESS``, on a
dask.distributed cluster (optional extra ``wbv_ros[dask]``); the fit itself
(``wbv_ros.core.fit``) runs here. Outputs (model file, JSON, report) are written only
after the fit succeeded, each atomically.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
import sys
from typing import Any, Sequence

from wbv_ros.cli.options import add_pipeline_options, parse_float, pipeline_values

__all__ = ['CHI2_WARN', 'cmd_identify', 'fit_setup', 'fit_warnings', 'register']


def fit_setup(args: argparse.Namespace) -> tuple[Any, Any, dict[str, Any],
                                                 tuple[float, float]]:
    """
    Model template, recording source, pipeline values and band of ``identify`` and ``diagnose``.

    The source (:class:`~wbv_ros.offline.recording.RecordingSource`) reads bags and plain
    files (``--topic``, ``--columns``, ``--fs``) and applies the mountings as ``analyze`` does.
    The Welch axes default to the model's input and output axes; ``--band`` is lo,hi [Hz].
    """
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.fit import resolve_model
    from wbv_ros.offline.fitsetup import model_axes
    from wbv_ros.offline.recording import recording_source
    template = resolve_model(args.model, args.mass, args.height, args.posture)
    vals = pipeline_values(args)
    overrides = recording_source(args, vals)
    model_axes(vals, template, bool(args.inputs), bool(args.outputs))
    band = (0.5, 20.0)
    if args.band:
        parts = [parse_float(b, '--band') for b in args.band.split(',')]
        if len(parts) != 2:
            raise ConfigError(f'--band {args.band!r} must be lo,hi')
        band = (parts[0], parts[1])
    return template, overrides, vals, band


def cmd_identify(args: argparse.Namespace) -> int:
    """Identify model parameters from recordings (model file, JSON, report)."""
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.files import json_safe
    from wbv_ros.core.fit import identify, IdentifyOptions, prediction_error
    from wbv_ros.core.models import save_model_file
    from wbv_ros.offline.fitsetup import spectra
    from wbv_ros.offline.progress import print_written, Steps
    from wbv_ros.offline.report import atomic_write, write_json
    from wbv_ros.offline.report_identify import write_report
    from wbv_ros.offline.subject import with_subjects
    template, overrides, vals, band = fit_setup(args)
    free = [p.strip() for p in args.free.split(',') if p.strip()] if args.free else None
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers} must be >= 1')
    starts: int | str = 'auto' if args.starts == 'auto' else _int(args.starts, '--starts')
    records = spectra(args.bags, overrides, vals, args.scheduler, args.workers)
    holdout = spectra(args.holdout, overrides, vals, args.scheduler, args.workers)
    # per-bag subject (issue 14): sidecar or --subject, else the template's
    both = with_subjects(records + holdout, list(args.bags) + list(args.holdout), args.subject)
    records, holdout = both[:len(records)], both[len(records):]
    with Steps('fit (starts)', 'start') as steps:
        result = identify(template, records, IdentifyOptions(
            free=free, band_hz=band, combine=args.combine, objective=args.objective,
            min_coherence=args.min_coherence, starts=starts, seed=args.seed,
            bounds=_bounds(args.bound) or None, progress=steps.callback))
    doc = result.to_dict()
    doc['warnings'] = fit_warnings(result, args)
    doc['welch'] = {'fs_hz': vals['fs_hz'], 'nperseg': vals['welch.nperseg'],
                    'overlap': vals['welch.overlap'], 'window': vals['welch.window'],
                    'n_averages': [r.n_averages for r in records]}
    if holdout:
        before = prediction_error(template, holdout, band, channels=list(result.channels),
                                  min_coherence=args.min_coherence)
        after = prediction_error(result.model, holdout, band, channels=list(result.channels),
                                 min_coherence=args.min_coherence)
        doc['holdout'] = {'recordings': [h.source for h in holdout], 'before': before,
                          'after': after}
    text_model = None
    if args.out:
        import tempfile
        # render first (into a scratch file) so a failure leaves nothing behind
        with tempfile.TemporaryDirectory() as tmp:
            scratch = Path(tmp) / 'model.yaml'
            save_model_file(result.model, scratch)
            text_model = scratch.read_text(encoding='utf-8')
    if args.report:
        write_report(Path(args.report), result, records, holdout, doc)
    if args.json:
        write_json(Path(args.json), json_safe(doc))
    if text_model is not None:
        atomic_write(Path(args.out), lambda p: p.write_text(text_model, encoding='utf-8'))
    if not args.quiet:
        _print(result, doc)
    else:
        for line in doc['warnings']:
            print(f'warning: {line}', file=sys.stderr)
    print_written([args.out, args.json, args.report], args.quiet)
    return 0


def _bounds(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``--bound NAME=LO,HI`` items (in the parameter's unit)."""
    from wbv_ros.core.errors import ConfigError
    out = {}
    for item in items:
        name, sep, rest = item.partition('=')
        parts = rest.split(',')
        if not sep or not name or len(parts) != 2:
            raise ConfigError(f'--bound {item!r} must be NAME=LO,HI')
        lo, hi = (parse_float(x, '--bound') for x in parts)
        if not lo < hi:
            raise ConfigError(f'--bound {item!r}: LO must be below HI')
        out[name.strip()] = (lo, hi)
    return out


def _int(text: str, name: str) -> int:
    from wbv_ros.core.errors import ConfigError
    try:
        return int(text)
    except ValueError:
        raise ConfigError(f"{name} {text!r} must be an integer or 'auto'") from None


def _print(result: Any, doc: dict[str, Any]) -> None:
    print(f'{result.family}: {len(result.sources)} recording(s), band '
          f'{result.band_hz[0]:g}-{result.band_hz[1]:g} Hz, {len(result.channels)} channel(s), '
          f'chi2/residual {result.chi2_per_residual:.3g}, {result.elapsed_s:.2f} s')
    print(f"{'parameter':<10}{'value':>14}{'se':>12}{'rel se':>9}  unit")
    for p in doc['parameters']:
        se = '–' if p['se'] is None else f"{p['se']:.4g}"
        rel = '–' if p['relative_se'] is None else (
            '>999%' if p['relative_se'] > 9.99 else f"{100 * p['relative_se']:.1f}%")
        flag = '' if p['determined'] else '  (not determined: start kept)'
        if p.get('at_bound'):
            flag += '  (at bound' + (f": {p['bound']} {p['bound_value']:.4g} {p['unit']}"
                                     if p.get('bound_value') is not None else '') + ')'
        print(f"{p['name']:<10}{p['value']:>14.6g}{se:>12}{rel:>9}  {p['unit']}{flag}")
    for k, v in doc['derived'].items():
        se = '–' if v['se'] is None else f"{v['se']:.3g}"
        print(f"{k:<10}{v['value']:>14.6g}{se:>12}           (derived)")
    if 'holdout' in doc:
        b, a = doc['holdout']['before'], doc['holdout']['after']
        print(f"held out: chi2/residual {b['chi2_per_residual']:.3g} (start) -> "
              f"{a['chi2_per_residual']:.3g} (identified)")
    for line in doc.get('warnings', []):
        print(f'warning: {line}', file=sys.stderr)


CHI2_WARN = 3.0
"""chi2/residual above which a fit does not explain the data within the noise."""


def fit_warnings(result: Any, args: argparse.Namespace) -> list[str]:
    """One line per thing a user must know about the fit: bounds hit, a poor fit."""
    out = []
    for name, side in result.bound_sides().items():
        unit = result.model.params[name].unit if name in result.model.params else ''
        where = '' if side['bound'] is None else f" ({side['side']} bound {side['bound']:.4g} " \
            f'{unit})'
        out.append(f'{name} ended at its bound{where}: the bound, not the data, sets it '
                   '(widen the band, free fewer parameters or check the model)')
    chi2 = result.chi2_per_residual
    if math.isfinite(chi2) and chi2 > CHI2_WARN:
        out.append(f'chi2/residual {chi2:.3g} > {CHI2_WARN:g}: {result.family} does not explain '
                   'the data within the noise; find which physics is missing with wbv-ros '
                   f"diagnose {' '.join(args.bags)} --model {args.model}")
    return out


def register(sub: Any) -> None:
    """Add the ``identify`` subcommand."""
    from wbv_ros.offline.recording import add_columns_option
    p = sub.add_parser('identify', help='fit model parameters to recordings (model file out)')
    p.add_argument('bags', nargs='+', metavar='BAG|FILE')
    p.add_argument('--model', required=True,
                   help='catalog name (wbv-ros model --help) or a model file (.yaml)')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='neutral|flexion|lateral_flexion|rotation (seated)')
    p.add_argument('--subject', action='append', default=[], metavar='BAG=MASS,HEIGHT',
                   help="one recording's subject (kg, m), so each recording is fitted with "
                        'its own anthropometry; default: a sidecar BAG/subject.yaml or '
                        'BAG.subject.yaml (mass_kg, height_m), else --mass/--height; '
                        'repeatable')
    add_columns_option(p)
    p.add_argument('--free', help='parameters to fit, comma-separated (default: the '
                   "structure's stiffness/damping; litter models: the litter only)")
    p.add_argument('--bound', action='append', default=[], metavar='NAME=LO,HI',
                   help="search range of a free parameter in its unit (default: the "
                        'physiological range of its unit); repeatable')
    p.add_argument('--objective', choices=('log', 'thesis'), default='log',
                   help='coherence-weighted complex log residual (default) or the thesis '
                        'f_obj (Eq. 4.25)')
    p.add_argument('--combine', choices=('joint', 'geometric_mean'), default='joint',
                   help='fit all recordings jointly (default) or their geometric mean '
                        '(thesis Eq. 2.3)')
    p.add_argument('--min-coherence', type=float, default=0.3,
                   help='leave out bins below this coherence (default 0.3)')
    p.add_argument('--starts', default='auto', help="multi-start count (default 'auto')")
    p.add_argument('--seed', type=int, default=0, help='seed of the multi-start jitter')
    p.add_argument('--out', type=Path, help='write the identified model file here')
    p.add_argument('--json', type=Path, help='write wbv_ros.identification/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--holdout', action='append', default=[], metavar='BAG',
                   help='recording not used in the fit, to check the prediction; repeatable')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run the per-recording spectra on a dask.distributed scheduler '
                        "(needs the extra wbv_ros[dask])")
    p.add_argument('--workers', type=int, help='local worker processes (default: CPUs)')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    add_pipeline_options(p)
    p.set_defaults(func=cmd_identify)
