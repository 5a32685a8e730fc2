# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros diagnose BAG… --model MODEL`` (:mod:`wbv_ros.core.diagnose`).

Where a re-fitted model fails, and which physics is missing. Each bag is analysed whole and
in two time halves (disjoint Welch segments: the held-out data of the 2-fold check); its
vibration magnitude is the vector-sum r.m.s. of the platform acceleration (DC removed), so
bags recorded at different magnitudes test level dependence.
Outputs (JSON, report) are written only after the diagnosis succeeded, each atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, cast

from wbv_ros.cli.options import add_pipeline_options, parse_float

__all__ = ['cmd_diagnose', 'register']


def cmd_diagnose(args: argparse.Namespace) -> int:
    """Diagnose model mismatch in recordings (JSON and report)."""
    from wbv_ros.cli.identify import fit_setup
    from wbv_ros.core.diagnose import diagnose, EFFECTS
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.offline.fitsetup import recording_frf_halves
    from wbv_ros.offline.progress import bar, print_written, Steps
    from wbv_ros.offline.report import write_json
    from wbv_ros.offline.report_diagnose import gravity_evidence, write_report
    template, overrides, vals, band = fit_setup(args)
    # every measured channel is evidence: all platform and body axes (multi-input H1), also
    # those the model predicts as zero (wbv_ros.core.diagnose.cross)
    if not args.inputs:
        vals['input_axes'] = ['x', 'y', 'z']
    if not args.outputs:
        vals['output_axes'] = ['x', 'y', 'z']
    effects = None
    if args.effects:
        effects = [e.strip() for e in args.effects.split(',') if e.strip()]
        bad = [e for e in effects if e not in EFFECTS[2:]]
        if bad:
            raise ConfigError(f'--effects {bad[0]!r}: not an effect ({",".join(EFFECTS[2:])})')
    levels_arg = None
    if args.levels:
        levels_arg = [parse_float(x, '--levels') for x in args.levels.split(',')]
        if len(levels_arg) != len(args.bags) or any(not x > 0 for x in levels_arg):
            raise ConfigError(f'--levels needs one magnitude > 0 per bag ({len(args.bags)})')
    out = [recording_frf_halves(b, overrides, vals)
           for b in bar(args.bags, 'spectra', unit='rec')]
    records = [o[0] for o in out]
    halves = [(o[1], o[2]) for o in out]
    use_halves = None if any(h[0] is None for h in halves) else cast(list[Any], halves)
    levels = levels_arg or [o[3] for o in out]
    with Steps('candidates', 'fit') as steps:
        diag = diagnose(template, records, halves=use_halves, levels=levels, band_hz=band,
                        effects=effects, min_coherence=args.min_coherence,
                        refit=not args.no_refit, seed=args.seed, resampled=True,
                        progress=steps.callback)
    doc = diag.to_dict()
    doc['recordings'] = [str(b) for b in args.bags]
    doc['levels_mps2'] = levels
    doc['sensors'] = {str(b): o[4] for b, o in zip(args.bags, out)}
    doc['gravity_evidence'] = gravity_evidence(doc['sensors'])
    if args.report:
        write_report(Path(args.report), diag, doc, {
            'band_hz': list(band), 'effects': effects or 'all', 'refit': not args.no_refit,
            'min_coherence': args.min_coherence, 'seed': args.seed,
            'welch': {'fs_hz': vals['fs_hz'], 'nperseg': vals['welch.nperseg'],
                      'overlap': vals['welch.overlap'], 'window': vals['welch.window']}})
    if args.json:
        write_json(Path(args.json), doc)
    if not args.quiet:
        _print(doc)
    print_written([args.json, args.report], args.quiet)
    return 0


def _print(doc: dict[str, Any]) -> None:
    v = doc['verdict']
    print(f"{doc['model']}: verdict {v['effect']}")
    print(v['summary'])
    for ev in doc.get('gravity_evidence', []):
        print(f"  gravity: {ev['sensor']} in {ev['recording']} lies {ev['tilt_deg']:.1f} deg "
              f"off z (roll {ev['roll_deg']:.1f}, pitch {ev['pitch_deg']:.1f} deg): evidence "
              'for sensor_offset (give --mounting or --level-from-rest to rotate it)')
    for m in doc['mismatches'][:6]:
        score = '–' if m.get('score') is None else f"{m['score']:.1f}"
        print(f"  mismatch {m['output']}/{m['input']} {m['band_hz'][0]:.2f}-"
              f"{m['band_hz'][1]:.2f} Hz {m['aspect']} (score {score})")
    for c in doc['candidates']:
        ev = c['evidence']
        if 'delta_bic' not in ev:
            continue
        print(f"  candidate {ev.get('variant', c['effect']):<28} "
              f"{'ACCEPTED' if c['accepted'] else 'rejected'}  Delta BIC "
              f"{ev['delta_bic'] if ev['delta_bic'] is not None else float('nan'):9.1f}  "
              f"p_holm {ev.get('p_holm') if ev.get('p_holm') is not None else 1.0:.2g}")
    f = doc['fit']
    ho = '' if f['heldout_before'] is None else (
        f", held out {f['heldout_before']:.3g} -> {f['heldout_after']:.3g}")
    print(f"  {f['metric']}: {f['before']:.3g} -> {f['after']:.3g}{ho}")


def register(sub: Any) -> None:
    """Add the ``diagnose`` subcommand."""
    p = sub.add_parser('diagnose', help='where a re-fitted model fails and which physics is '
                       'missing')
    from wbv_ros.offline.recording import add_columns_option
    p.add_argument('bags', nargs='+', metavar='BAG|FILE')
    p.add_argument('--model', required=True,
                   help='catalog name (wbv-ros model --help) or a model file (.yaml)')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='neutral|flexion|lateral_flexion|rotation (seated)')
    add_columns_option(p)
    p.add_argument('--levels', help='vibration magnitude per bag [m/s^2 rms], comma-separated '
                   '(default: vector-sum rms of the platform acceleration)')
    p.add_argument('--effects', help='candidate effects to try, comma-separated (default all)')
    p.add_argument('--no-refit', action='store_true',
                   help="diagnose the model as given (default: re-fit the structure's own "
                        'parameters first)')
    p.add_argument('--min-coherence', type=float, default=0.3,
                   help='leave out bins below this coherence (default 0.3)')
    p.add_argument('--seed', type=int, default=0, help='seed of the re-fit')
    p.add_argument('--json', type=Path, help='write wbv_ros.diagnosis/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    add_pipeline_options(p)
    p.set_defaults(func=cmd_diagnose)
