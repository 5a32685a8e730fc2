# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Validation of ``wbv-ros diagnose`` end to end on bags of the independent truth generator.

Successor of ``validate_diagnosis.py`` (which realizes its truths with the product's own
catalog models and skips bags): every case is simulated by ``bench/truthgen`` (its own
Lagrangian mechanics, each effect a physical element, the sensor realities of a lab
recording), written as rosbag2 bags, and diagnosed by the command line exactly as a user runs
it (``python -m wbv_ros.cli diagnose BAG... --model M --mass --height --json``, one
subprocess per case). Printed: every case (verdict, concealment = the non-centrality left
after the passive re-fit, estimated from the re-fit's chi-square excess
``(chi2 - n) / kappa``; held-out chi2 before/after; wall time), the confusion matrix with
Wilson 95 % intervals per true class, false alarms per control class and per IMU rate,
held-out improvement of the correctly named cases, and accuracy by concealment class
(moderate 25-200, clear > 200).

Run: ``OPENBLAS_NUM_THREADS=1 python bench/validate_diagnosis_bags.py [--quick]
[--duration S] [--only SUBSTR] [--json OUT] [--keep DIR]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from truthgen import cases as C  # noqa: E402
from validate_diagnosis import wilson  # noqa: E402  (one Wilson interval for both suites)

KAPPA = 1.0 + 2.0 * ((4 / 9) ** 2 + (1 / 36) ** 2)      # Hann, 50 % overlap bin correlation
CONTROL_OK = {'none': ('none',), 'unexplained': ('unexplained',)}


def diagnose_cli(truth: dict[str, Any], case: C.Case, out_json: Path,
                 extra: Sequence[str] = (), in_process: bool = False
                 ) -> tuple[dict[str, Any] | None, str, float]:
    """
    Run ``wbv-ros diagnose`` on the case's bags.

    Returns (document or None, last error line, wall s). ``in_process``: call the command line's
    ``main`` here (tests) instead of a subprocess.
    """
    model = truth['model_file'] or case.model
    nper = ['--nperseg', str(_nperseg(truth))] if '--nperseg' not in extra else []
    argv = [sys.executable, '-m', 'wbv_ros.cli', 'diagnose', *truth['bags'],
            '--model', model, '--mass', f"{truth['mass_kg']:.3f}",
            '--height', f"{truth['height_m']:.4f}", '--json', str(out_json), '--quiet',
            '--fs', 'auto', *nper, *extra]
    t0 = time.perf_counter()
    if in_process:
        from wbv_ros.cli import main as cli_main
        try:
            cli_main(argv[3:])
            code = 0
        except SystemExit as ex:
            code = int(ex.code or 0)
        wall = time.perf_counter() - t0
        if code != 0 or not out_json.exists():
            return None, f'exit {code}', wall
        return json.loads(out_json.read_text()), '', wall
    env = dict(os.environ, OPENBLAS_NUM_THREADS='1')
    proc = subprocess.run(argv, capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0 or not out_json.exists():
        return None, (proc.stderr.strip().splitlines() or [f'exit {proc.returncode}'])[-1], wall
    return json.loads(out_json.read_text()), '', wall


def _nperseg(side: dict[str, Any]) -> int:
    """~5 s Welch segments on the slowest stream's grid (what a lab would choose)."""
    return 2 ** int(round(math.log2(5.0 * min(side['rates'].values()))))


def concealment(case: C.Case, side: dict[str, Any]) -> dict[str, float]:
    """
    Compute the non-centrality of the case's effect left after the passive re-fit.

    Research note 4.2: the catalog structure is re-fitted (``identify``, every default parameter
    free) to the *exact* truth transmissibility of each recorded channel, weighted by the
    recording's own noise (its measured relative variance); ``lambda`` is the weighted residual
    left, over the Welch bin correlation, in the channels the model couples plus the whole truth in
    the channels it predicts as zero (``lambda_cross``).
    """
    import dataclasses

    import numpy as np

    from wbv_ros.core.diagnose.cross import predicted_zero
    from wbv_ros.core.errors import WbvError
    from wbv_ros.core.fit import identify, IdentifyOptions
    from wbv_ros.core.models import build_model, load_model_file
    from wbv_ros.offline.fitsetup import recording_frf_halves
    out = {'lambda': math.nan, 'lambda_coupled': math.nan, 'lambda_cross': math.nan}
    try:
        template = load_model_file(side['model_file']) if side['model_file'] else \
            build_model(case.model, side['mass_kg'], side['height_m'])
        vals = _cli_values(side)
        frfs = []
        for j, bag in enumerate(side['bags']):
            full = recording_frf_halves(bag, {}, vals)[0]
            ht = C.truth_frf(case, side, full.f, j)
            h = np.array(full.h, complex)
            for q, o in enumerate(full.output_labels):
                seg, ax = o.split('.')
                for pi, i in enumerate(full.input_labels):
                    h[:, q, pi] = ht[seg][:, 'xyz'.index(ax), 'xyz'.index(i.split('.')[1])]
            frfs.append((full, dataclasses.replace(full, h=h)))
        fs = min(side['rates'].values())
        band = (0.5, min(20.0, 0.45 * fs))
        coupled = [(o, i) for o in template.output_labels for i in template.input_labels
                   if o in frfs[0][0].output_labels and i in frfs[0][0].input_labels]
        try:
            fitted = identify(template, [t for _, t in frfs], IdentifyOptions(
                band_hz=band, channels=coupled, starts=1)).model
        except WbvError as err:        # nothing determined: the nominal (an upper bound)
            fitted = template
            out['refit'] = f'none ({err})'
        lam_c = lam_x = 0.0
        for meas, tru in frfs:
            rows = (meas.f >= band[0]) & (meas.f <= band[1])
            var = meas.relative_variance()
            hm = fitted.frequency_response(meas.f[rows])
            for o, i in coupled:
                q, pi = meas.output_labels.index(o), meas.input_labels.index(i)
                r = np.log(tru.h[rows, q, pi] / hm[template.output_labels.index(o),
                                                   template.input_labels.index(i)])
                v = var[rows, q, pi] / 2.0
                ok = np.isfinite(v) & np.isfinite(r) & (meas.coherence[rows, q, pi] >= 0.3)
                lam_c += float(np.sum(np.abs(r[ok]) ** 2 / v[ok]))
            for o, i in predicted_zero(template, meas, band):
                q, pi = meas.output_labels.index(o), meas.input_labels.index(i)
                v = np.abs(meas.h[rows, q, pi]) ** 2 * var[rows, q, pi] / 2.0
                ok = np.isfinite(v) & (v > 0)
                lam_x += float(np.sum(np.abs(tru.h[rows, q, pi][ok]) ** 2 / v[ok]))
        out.update({'lambda_coupled': lam_c / KAPPA, 'lambda_cross': lam_x / KAPPA,
                    'lambda': (lam_c + lam_x) / KAPPA})
    except (WbvError, ValueError, np.linalg.LinAlgError) as err:
        out['error'] = f'{type(err).__name__}: {err}'
    return out


def _cli_values(side: dict[str, Any]) -> dict[str, Any]:
    """Pipeline values of the suite's diagnose command line (all axes, auto rate)."""
    ns = argparse.Namespace(params_file=None, fs='auto', nperseg=_nperseg(side), overlap=None,
                            window=None, inputs=None, outputs=None, band=None)
    from wbv_ros.cli.options import pipeline_values
    vals = pipeline_values(ns)
    vals['input_axes'] = ['x', 'y', 'z']
    vals['output_axes'] = ['x', 'y', 'z']
    return vals


def run_case(case: C.Case, seed: int, work: Path, duration_s: float,
             extra: Sequence[str] = ()) -> dict[str, Any]:
    """Generate one case, diagnose it through the CLI, summarise."""
    t0 = time.perf_counter()
    truth = C.generate(case, seed, work / case.cid, duration_s)
    gen_s = time.perf_counter() - t0
    doc, err, wall = diagnose_cli(truth, case, work / case.cid / 'diagnosis.json', extra)
    row: dict[str, Any] = {
        'cid': case.cid, 'truth': case.truth, 'expected': case.expected, 'level': case.level,
        'model': case.model, 'kind': case.kind, 'seed': seed, 'rates': truth['rates'],
        'mass_kg': truth['mass_kg'], 'height_m': truth['height_m'], 'control': case.control,
        'generate_s': gen_s, 'diagnose_s': wall}
    conc = concealment(case, truth) if not case.control or case.truth != 'none (clean)' \
        else {'lambda': 0.0}
    row['concealment_detail'] = conc
    if doc is None:
        row.update({'verdict': 'error', 'correct': False, 'summary': err,
                    'concealment': conc['lambda'], 'heldout_before': None,
                    'heldout_after': None, 'evidence': None})
        return row
    fit = doc['fit']
    n = fit.get('n_residuals') or 0
    row['excess_after_refit'] = (fit['before'] - 1.0) * n / KAPPA if n else math.nan
    lam = conc['lambda']
    verdict = doc['verdict']['effect']
    acc = next((c for c in doc['candidates'] if c.get('accepted')), None)
    aspects = sorted({m['aspect'] for m in doc['mismatches']})
    row.update({'verdict': verdict, 'correct': verdict == case.expected,
                'summary': doc['verdict']['summary'], 'concealment': lam,
                'chi2_before': fit['before'], 'chi2_after': fit['after'],
                'heldout_before': fit.get('heldout_before'),
                'heldout_after': fit.get('heldout_after'),
                'evidence': acc['evidence'].get('variant') if acc else None,
                'aspects': aspects})
    return row


def concealment_class(lam: float) -> str:
    """Concealment class of a case from its non-centrality after the re-fit."""
    if not math.isfinite(lam) or lam < 25:
        return 'hard (<25)'
    return 'moderate (25-200)' if lam <= 200 else 'clear (>200)'


def report(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Confusion matrix, accuracies, false alarms per control class and rate, held-out."""
    classes = list(dict.fromkeys(r['truth'] for r in rows))
    verdicts = list(dict.fromkeys([r['expected'] for r in rows] + [r['verdict'] for r in rows]))
    conf = {c: {v: sum(1 for r in rows if r['truth'] == c and r['verdict'] == v)
                for v in verdicts} for c in classes}
    acc = {}
    for c in classes:
        sel = [r for r in rows if r['truth'] == c]
        k = sum(r['correct'] for r in sel)
        acc[c] = {'correct': k, 'n': len(sel), 'wilson95': list(wilson(k, len(sel)))}
    fa_class: dict[str, Any] = {}
    fa_rate: dict[str, Any] = {}
    for r in rows:
        if not r['control']:
            continue
        bad = r['verdict'] not in ('none', 'unexplained')
        for key, table in ((r['truth'], fa_class), (None, fa_rate)):
            if key is None:
                if r['truth'] != 'none (clean)':
                    continue
                key = f"{r['rates']['head']:g} Hz"
            e = table.setdefault(key, {'false_alarms': 0, 'not_none': 0, 'n': 0})
            e['n'] += 1
            e['false_alarms'] += int(bad)
            e['not_none'] += int(r['verdict'] != r['expected'])
    for table in (fa_class, fa_rate):
        for e in table.values():
            e['wilson95'] = list(wilson(e['false_alarms'], e['n']))
    by_conc: dict[str, Any] = {}
    for r in rows:
        if r['control']:
            continue
        cc = concealment_class(r['concealment'])
        e = by_conc.setdefault(cc, {'correct': 0, 'n': 0})
        e['n'] += 1
        e['correct'] += int(r['correct'])
    for e in by_conc.values():
        e['wilson95'] = list(wilson(e['correct'], e['n']))
    gains = [(r['heldout_before'], r['heldout_after']) for r in rows
             if r['correct'] and not r['control'] and r['heldout_before'] is not None
             and r['heldout_after'] is not None]
    return {'classes': classes, 'verdicts': verdicts, 'confusion': conf, 'accuracy': acc,
            'false_alarm_by_class': fa_class, 'false_alarm_clean_by_rate': fa_rate,
            'by_concealment': by_conc,
            'heldout_correct': {'n': len(gains), 'improve': sum(a < b for b, a in gains)},
            'wall_s': {'diagnose_median': sorted(r['diagnose_s'] for r in rows)[len(rows) // 2]
                       if rows else None}}


def print_report(rows: Sequence[dict[str, Any]], rep: dict[str, Any]) -> None:
    """Human-readable tables."""
    print(f"\n{'case':<5} {'truth':<22} {'level':<36} {'verdict':<20} ok  "
          f"{'lambda':>8} {'held-out':>17} rates(p/h) {'t[s]':>5}")
    for r in rows:
        ho = '' if r['heldout_before'] is None else (
            f"{r['heldout_before']:.3g}->{r['heldout_after']:.3g}")
        lam = r['concealment']
        print(f"{r['cid']:<5} {r['truth']:<22} {r['level'][:36]:<36} {r['verdict']:<20} "
              f"{'ok ' if r['correct'] else 'BAD'} {lam:8.0f} {ho:>17} "
              f"{r['rates']['platform']:g}/{r['rates']['head']:g} {r['diagnose_s']:5.1f}")
    vs = rep['verdicts']
    print('\nconfusion (rows: true class; columns: verdict)')
    print(f"{'':<22}" + ''.join(f'{v[:10]:>11}' for v in vs) + '   correct [Wilson 95 %]')
    for c in rep['classes']:
        a = rep['accuracy'][c]
        print(f'{c[:22]:<22}' + ''.join(f"{rep['confusion'][c][v]:>11}" for v in vs)
              + f"   {a['correct']}/{a['n']} [{a['wilson95'][0]:.2f}, {a['wilson95'][1]:.2f}]")
    print('\naccuracy by concealment (effect cases)')
    for k, e in sorted(rep['by_concealment'].items()):
        print(f"  {k:<18} {e['correct']}/{e['n']} [{e['wilson95'][0]:.2f}, "
              f"{e['wilson95'][1]:.2f}]")
    print('\nfalse alarms (a library effect named in a control) per control class')
    for c, e in rep['false_alarm_by_class'].items():
        print(f"  {c:<22} {e['false_alarms']}/{e['n']} [{e['wilson95'][0]:.2f}, "
              f"{e['wilson95'][1]:.2f}]; not the expected verdict: {e['not_none']}")
    print('clean controls per body-IMU rate: false alarms / not none / n')
    for c, e in sorted(rep['false_alarm_clean_by_rate'].items(), key=lambda kv: float(
            kv[0].split()[0])):
        print(f"  {c:<8} {e['false_alarms']} / {e['not_none']} / {e['n']}")
    h = rep['heldout_correct']
    print(f"\nheld-out chi2 falls in {h['improve']} of {h['n']} correctly named effect cases")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true',
                    help='one case per effect class, one clean control per rate')
    ap.add_argument('--duration', type=float, default=60.0, help='record length [s]')
    ap.add_argument('--only', default=None,
                    help='comma-separated case ids, or text in the truth/level of the cases')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--json', type=Path, default=None)
    ap.add_argument('--keep', type=Path, default=None, help='keep the bags in this folder')
    ap.add_argument('--diagnose-args', default='',
                    help='extra arguments of wbv-ros diagnose (quoted, space-separated)')
    args = ap.parse_args(argv)
    cases = C.catalogue(args.quick)
    if args.only:
        want = args.only.split(',')
        cases = [c for c in C.catalogue() if any(w in c.truth or w in c.level or w == c.cid
                                                 for w in want)]
    rows = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix='wbv-suite-') as tmp:
        work = args.keep or Path(tmp)
        for case in cases:
            # the seed follows the case id, so --only reproduces a case of the full suite
            r = run_case(case, args.seed * 1000 + int(case.cid[1:]), work, args.duration,
                         args.diagnose_args.split())
            rows.append(r)
            print(f"# {r['cid']} {r['truth']} | {r['level']}: {r['verdict']} "
                  f"({'ok' if r['correct'] else 'BAD'}, lambda {r['concealment']:.0f}, "
                  f"{r['generate_s']:.1f}+{r['diagnose_s']:.1f} s)", flush=True)
    rep = report(rows)
    print_report(rows, rep)
    print(f'\n{len(rows)} cases in {time.perf_counter() - t0:.0f} s (records '
          f'{args.duration:g} s)')
    if args.json:
        args.json.write_text(json.dumps({'cases': rows, 'report': rep,
                                         'duration_s': args.duration}, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
