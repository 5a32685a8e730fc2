# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of ``wbv_ros.core.fit`` against a thesis-style reference (not a test).

For the planar supine (14 parameters) and 3D supine (42 parameters) rigid-support models,
7 simulated subjects (different mass and stature, thesis Table 13 / 17 values as truth) are
recorded on a simulated rig (300 s, 100 Hz, Welch nperseg 512) and identified

* ``ours``: joint fit of the 7 records (each with its subject's anthropometry), coherence-
  weighted complex log residual, log parameters, analytic Jacobian, from a start perturbed
  log-normally (sigma 0.5) around the truth;
* ``ours_ones``: the same from the all-ones start of the reference, with the default start
  strategy (3-D models: the staged fit of the planar sub-models, ``core/fit/start.py``);
* ``ours_ones_no_strategy``: the same without it (``start_strategy='none'``, 4 starts): the
  local minimum of issue 14;
* ``truth``: the reference parameters (the simulation's) evaluated in the same metrics;
* ``reference``: the thesis procedure: geometric mean of the 7 records (Eq. 2.3), the
  nominal subject (81 kg, 1.82 m), the thesis objective (Eq. 4.25 / 5.26), linear design
  variables within the thesis bounds, ``least_squares`` defaults (TRF, 2-point Jacobian) from
  the all-ones start, tolerances 1e-6 as in the thesis;

in the same run. Costs are compared in the reference's own metric (thesis f_obj on the
geometric mean, nominal subject) and in ours (chi2 per residual on the 7 records).
Coverage: per-subject fits, fraction of determined parameters within 2 SE of the truth.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_identify.py [--quick] [--json P]``.
Targets: planar < 5 s, 3D < 60 s (ours), cost no worse than the reference, coverage >= 90 %.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from wbv_ros.core.errors import FitError
from wbv_ros.core.fit import (
    combine_geometric_mean,
    default_free,
    identify,
    IdentifyOptions,
    prediction_error,
)
from wbv_ros.core.fit.synthetic import synthetic_frf
from wbv_ros.core.models import build_model

SUBJECTS = ((62.0, 1.65), (68.0, 1.70), (70.0, 1.72), (75.0, 1.78), (81.0, 1.82),
            (86.0, 1.85), (92.0, 1.88))
#: Thesis upper bounds of the planar design variables (Sec. 4.3.1.3), lower bound 0.001.
PLANAR_UB = {'k1': 1e6, 'k2': 1e6, 'k3': 1e6, 'c1': 5e5, 'c2': 5e5, 'c3': 5e5, 'kt1': 1e6,
             'kt2': 1e6, 'ct1': 5e5, 'ct2': 5e5, 'kr1': 1e6, 'kr2': 1e6, 'cr1': 5e5,
             'cr2': 5e5}


def thesis_bounds(family: str, free: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """Return the thesis' optimisation bounds (Eqs. 4.25 ff. and 5.27/5.28)."""
    if family.startswith('supine_planar'):
        return {k: (1e-3, PLANAR_UB[k]) for k in free}
    return {k: ((1.0, 1e6) if k.startswith('k') else (1e-3, 1e6)) for k in free}


def _timed(fn: Any) -> tuple[Any, float]:
    t0 = time.perf_counter()
    c0 = time.process_time()
    try:
        out = fn()
    except FitError as err:
        out = err.result
    _timed.cpu = time.process_time() - c0  # type: ignore[attr-defined]
    return out, time.perf_counter() - t0


def run(family: str, duration: float, n_subjects: int) -> dict[str, Any]:
    """Benchmark one family; returns the figures."""
    subjects = SUBJECTS[:n_subjects]
    truths = [build_model(family, m, h) for m, h in subjects]
    free = default_free(truths[0])
    t0 = time.perf_counter()
    records = [synthetic_frf(tr, duration, seed=10 + i, source=f'subject{i + 1}')
               for i, tr in enumerate(truths)]
    t_sim = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    start = {k: truths[0].params[k].value * float(np.exp(rng.normal(0.0, 0.5))) for k in free}
    ones = {k: 1.0 for k in free}
    template = build_model(family)

    ours, t_ours = _timed(lambda: identify(template, records, IdentifyOptions(start=start)))
    c_ours = _timed.cpu  # type: ignore[attr-defined]
    ours_ones, t_ones = _timed(lambda: identify(template, records, IdentifyOptions(start=ones)))
    c_ones = _timed.cpu  # type: ignore[attr-defined]
    plain, t_plain = _timed(lambda: identify(template, records, IdentifyOptions(
        start=ones, starts=4, start_strategy='none')))
    c_plain = _timed.cpu  # type: ignore[attr-defined]
    gm = combine_geometric_mean(records)
    ours_gm, t_gm = _timed(lambda: identify(template, gm, IdentifyOptions(start=ones)))
    c_gm = _timed.cpu  # type: ignore[attr-defined]
    ref, t_ref = _timed(lambda: identify(
        template, gm, IdentifyOptions(
            objective='thesis', parametrization='linear', jac='2-point', start=ones,
            bounds=thesis_bounds(family, free), starts=1, tol=1e-6,
            refit_undetermined=False, require_stable=False, start_strategy='none')))
    c_ref = _timed.cpu  # type: ignore[attr-defined]

    def metrics(res: Any) -> dict[str, Any]:
        if res is None:
            return {'failed': True}
        nominal = build_model(family, overrides=res.values)
        th = prediction_error(nominal, gm, welch_kernel=False)['thesis_objective']
        pe = prediction_error(res.model, records)
        chi_gm = prediction_error(nominal, gm)['chi2_per_residual']
        return {'thesis_objective_on_geomean': th, 'chi2_geomean': chi_gm,
                'chi2_per_residual': pe['chi2_per_residual'],
                'nfev': res.nfev, 'undetermined': list(res.undetermined),
                'stable': bool(res.model.stability_report()['stable'])}

    # the reference parameters (catalog values = the simulation's truth of every subject)
    th_truth = prediction_error(build_model(family), gm, welch_kernel=False)['thesis_objective']
    truth_row = {'wall_s': 0.0, 'cpu_s': 0.0, 'nfev': 0, 'undetermined': [], 'stable': True,
                 'thesis_objective_on_geomean': th_truth,
                 'chi2_geomean': prediction_error(build_model(family), gm)['chi2_per_residual'],
                 'chi2_per_residual': float(np.mean([prediction_error(t, r)['chi2_per_residual']
                                                     for t, r in zip(truths, records)]))}

    out: dict[str, Any] = {
        'family': family, 'n_parameters': len(free), 'n_subjects': len(subjects),
        'simulation_s': t_sim,
        'ours': dict(wall_s=t_ours, cpu_s=c_ours, **metrics(ours)),
        'ours_all_ones_start': dict(wall_s=t_ones, cpu_s=c_ones, **metrics(ours_ones)),
        'ours_all_ones_no_strategy': dict(wall_s=t_plain, cpu_s=c_plain, **metrics(plain)),
        'truth': truth_row,
        'ours_geomean_all_ones': dict(wall_s=t_gm, cpu_s=c_gm, **metrics(ours_gm)),
        'reference': dict(wall_s=t_ref, cpu_s=c_ref, **metrics(ref)),
    }
    # coverage: per-subject fits, determined parameters within 2 SE of the truth
    inside = total = 0
    t_cov = time.perf_counter()
    for tr, rec in zip(truths, records):
        res, _ = _timed(lambda: identify(tr, rec, IdentifyOptions(start=start)))
        if res is None:
            continue
        for k in res.free:
            if k in res.undetermined:
                continue
            total += 1
            inside += abs(res.values[k] - tr.params[k].value) <= 2 * res.standard_errors[k]
    out['coverage_2se'] = {'inside': int(inside), 'total': int(total),
                           'fraction': inside / max(total, 1),
                           'wall_s': time.perf_counter() - t_cov}
    return out


def main() -> None:
    """Command line of the benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--quick', action='store_true', help='planar only')
    ap.add_argument('--duration', type=float, default=300.0, help='record length [s]')
    ap.add_argument('--subjects', type=int, default=7)
    ap.add_argument('--json', help='write the figures here')
    args = ap.parse_args()
    fams = ['supine_planar_rigid'] + ([] if args.quick else ['supine_3d_rigid'])
    targets = {'supine_planar_rigid': 5.0, 'supine_3d_rigid': 60.0}
    results = []
    for fam in fams:
        r = run(fam, args.duration, args.subjects)
        results.append(r)
        o, a, ref, cov = r['ours'], r['ours_all_ones_start'], r['reference'], r['coverage_2se']
        g = r['ours_geomean_all_ones']
        print(f"{fam} ({r['n_parameters']} parameters, {r['n_subjects']} subjects; "
              f"simulation {r['simulation_s']:.1f} s)")
        for name, d in (('ours (joint)', o), ('ours, all-ones start', a),
                        ('  ... no start strategy', r['ours_all_ones_no_strategy']),
                        ('ours, geomean, ones', g), ('thesis reference', ref),
                        ('truth parameters', r['truth'])):
            if d.get('failed'):
                print(f'  {name:<22} failed after {d["wall_s"]:.1f} s')
                continue
            print(f"  {name:<22} {d['wall_s']:7.2f} s (cpu {d['cpu_s']:6.2f} s)  nfev "
                  f"{d['nfev']:5d}  thesis f_obj (geomean) "
                  f"{d['thesis_objective_on_geomean']:10.4g}  chi2/res (geomean) "
                  f"{d['chi2_geomean']:9.4g}  chi2/res "
                  f"{d['chi2_per_residual']:10.4g}  undetermined {len(d['undetermined'])}")
        ok_t = o['wall_s'] < targets[fam]
        th_t = r['truth']['thesis_objective_on_geomean']
        if not a.get('failed'):
            ratio = a['thesis_objective_on_geomean'] / th_t
            print(f"  all-ones start: thesis f_obj / truth's = {ratio:.3f} (target <= 1.10: "
                  f"{'met' if ratio <= 1.10 else 'MISSED'}), cpu {a['cpu_s']:.1f} s (target "
                  f"< {targets[fam]:g} s: {'met' if a['cpu_s'] < targets[fam] else 'MISSED'})")
        # like for like: the same data (geometric mean, nominal subject) and start; each
        # method's own cost, evaluated for both
        ok_c = not ref.get('failed') and not g.get('failed') and \
            g['thesis_objective_on_geomean'] <= 1.05 * ref['thesis_objective_on_geomean']
        print(f"  target wall < {targets[fam]:g} s: {'met' if ok_t else 'MISSED'}; thesis f_obj "
              f"(geomean, same start) within 5 % of the reference: "
              f"{'met' if ok_c else 'MISSED'}; within 2 SE: "
              f"{cov['inside']}/{cov['total']} = {100 * cov['fraction']:.1f} % "
              f"({'met' if cov['fraction'] >= 0.9 else 'MISSED'})")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as fh:
            json.dump(results, fh, indent=1, default=float)


if __name__ == '__main__':
    main()
