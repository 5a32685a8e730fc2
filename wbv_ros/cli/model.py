# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros model NAME``: a model's modes, stability and transmissibility peaks per channel.

NAME is a catalog name or a model file. ``--json`` writes the DESIGN.md layout
(``model``, ``stable``, ``natural_frequencies_hz``, ``channels`` with ``peaks``) plus
``family``, ``subject``, ``modes`` and ``stability``.
"""

from __future__ import annotations

import argparse
from typing import Any

from wbv_ros.cli.options import output_path

__all__ = ['cmd_model', 'model_report', 'register']


def model_report(model: Any) -> dict[str, Any]:
    """
    Build the ``wbv-ros model --json`` document of a built model.

    Returns
    -------
    dict
        ``model_summary(model)`` plus ``family``, ``subject``, ``modes`` (frequency [Hz],
        damping ratio, damped frequency [Hz]) and ``stability`` (JSON-safe part of
        ``stability_report()``).
    """
    from wbv_ros.core.files import json_safe
    from wbv_ros.core.models import model_summary
    doc = model_summary(model)
    rep = model.stability_report()
    doc['family'] = model.family
    doc['subject'] = dict(model.subject)
    doc['modes'] = [{'frequency_hz': md.frequency_hz, 'damping_ratio': md.damping_ratio,
                     'damped_frequency_hz': md.damped_frequency_hz} for md in model.modes()]
    stab = {k: rep[k] for k in ('stable', 'max_pole_real', 'thesis_form_stable',
                                'stiffness_min_eig', 'damping_min_eig', 'notes')}
    if rep.get('realization'):
        r = rep['realization']
        stab['realization'] = {k: r[k] for k in ('method', 'band_hz', 'max_magnitude_error',
                                                 'max_phase_deviation_rad',
                                                 'max_complex_rel_error')}
    if rep.get('delay'):
        stab['delay'] = rep['delay']
    doc['stability'] = json_safe(stab)
    return doc


def cmd_model(args: argparse.Namespace) -> int:
    """Print (and optionally write) a model's modes, stability and peaks."""
    from wbv_ros.core.predict import load_model, parse_overrides
    from wbv_ros.offline.report import write_json
    model = load_model(args.name, args.mass, args.height, args.posture,
                       parse_overrides(args.set))
    doc = model_report(model)
    if args.json:
        write_json(args.json, doc)
    if not args.quiet:
        _print(doc)
    from wbv_ros.offline.progress import print_written
    print_written([args.json], args.quiet)
    return 0


def _print(doc: dict[str, Any]) -> None:
    subj = doc['subject']
    print(f"{doc['model']} ({doc['family']}): subject {subj['mass_kg']:g} kg, "
          f"{subj['height_m']:g} m, {subj['posture']}")
    st = doc['stability']
    verdict = 'stable' if doc['stable'] else 'UNSTABLE (the prediction node refuses it)'
    print(f"stability: {verdict}; max Re(pole) {st['max_pole_real']:.4g} 1/s; "
          f"min eig(K) {st['stiffness_min_eig']:.4g}; thesis form "
          f"{'stable' if st['thesis_form_stable'] else 'unstable'}")
    if 'realization' in st:
        r = st['realization']
        print(f"  realized by {r['method']}: |H| error {r['max_magnitude_error']:.2g}, phase "
              f"deviation up to {r['max_phase_deviation_rad']:.2f} rad in "
              f"{r['band_hz'][0]:g}-{r['band_hz'][1]:g} Hz")
    for note in st['notes']:
        print(f'  note: {note}')
    print('modes:')
    for md in doc['modes']:
        print(f"  {md['frequency_hz']:8.3f} Hz  zeta {md['damping_ratio']:7.3f}")
    print('transmissibility peaks, 0.5-20 Hz (largest first):')
    for ch in doc['channels']:
        peaks = ', '.join(f"{p['frequency_hz']:.2f} Hz / {p['magnitude']:.3f}"
                          for p in ch['peaks'][:4]) or 'none'
        print(f"  {ch['output'] + ' / ' + ch['input']:<26} {peaks}")


def register(sub: Any) -> None:
    """Add the ``model`` subcommand."""
    p = sub.add_parser('model', help="a model's modes, stability and transmissibility peaks")
    p.add_argument('name', metavar='NAME', help='catalog name or model file')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='seated posture: neutral, flexion, lateral_flexion, '
                   'rotation')
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='override a model parameter or option; repeatable')
    p.add_argument('--json', type=output_path, help='write the result as JSON here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    p.set_defaults(func=cmd_model)
