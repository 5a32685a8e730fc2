# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Validation of ``wbv_ros.core.diagnose`` on recordings from its own generator (not a test).

The generator is a code path separate from the diagnosis and from
``core.fit.synthetic``: each truth model (catalog model with one hidden effect) is
realized as a :class:`~wbv_ros.core.models.statespace.StateSpace`, discretised (bilinear at
4 kHz: no half-sample delay of a zero-order hold; response error < 4e-4 below 20 Hz, far
below the H1 noise), a delay applied exactly as a whole-sample shift of the body response,
simulated on band-limited Gaussian platform noise (4th-order Butterworth 0.3-25 Hz, 5 s
settling dropped), decimated to 100 Hz (the same zero-phase FIR on platform and body, so the
transmissibility is unchanged), given white sensor noise, and pushed through the streaming
Welch core :class:`~wbv_ros.core.spectral.CrossSpectralAccumulator` for the whole record and
for its two time halves (held-out check). The diagnosis always gets the plain catalog
structure.

Cases (true effect -> expected verdict), each at 2-3 concealment levels:

- ``time_delay``: delay 3 / 7 / 15 ms on the body response;
- ``wobbling_mass``: 0.5 / 1 / 2 kg on the sternum, tuned to 6 Hz (``add_wobbling_mass``);
- ``support_compliance``: the catalog's ``supine_planar_litter`` with ``litter_form=series``
  (board mass on the Table 14 springs, independent of the diagnosis' support element), board
  springs x1 / x4 / x16 (board mode moves up out of the band);
- ``sensor_offset``: head IMU tilted 2 / 4 / 8 deg (a head.x channel = sin(tilt) head.z);
- ``amplitude_softening``: 3 runs at 0.5 / 1 / 2 m/s^2, stiffness and damping
  ~ a^-beta with beta 0.02 / 0.05 / 0.1;
- ``muscle``: ``seated_headneck_1dof_muscle`` diagnosed as ``..._passive``, sensor noise
  0.05 / 0.1 / 0.2 m/s^2;
- controls: ``none`` (clean), ``none`` with wrong passive values only (truth's stiffnesses
  x1.3, dampings x0.8: the re-fit must absorb them), ``unexplained`` for effects outside the
  library (head sensor gain error +5 %, a notch at 8 Hz on the sternum channel).

Concealment of each case is quantified by what is left after the passive re-fit: the
chi-square excess ``(chi2_base - n) / kappa`` (an estimate of the non-centrality) and the
global adequacy z of the diagnosis.

Output: a confusion matrix (rows true effect, columns verdict), per-class accuracy with Wilson
95 % intervals, the false-alarm rate per control class, and the held-out chi2/residual before
and after on correctly named cases.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/validate_diagnosis.py [--quick] [--json OUT]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np
import scipy.signal

from wbv_ros.core.diagnose import diagnose
from wbv_ros.core.diagnose.effects import add_wobbling_mass
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel
from wbv_ros.core.models.statespace import simulate
from wbv_ros.core.models.supine import TABLE14
from wbv_ros.core.spectral import CrossSpectralAccumulator, transmissibility, WelchConfig

FS = 100.0
FS_SIM = 4000.0
SUPINE = 'supine_planar_rigid'
SEATED = 'seated_headneck_1dof'
CONTROLS = ('none', 'none (wrong passive)', 'unexplained (gain)', 'unexplained (notch)')
_STIFF = ('N/m', 'N m/rad')
_DAMP = ('N s/m', 'N m s/rad')


# ---------------------------------------------------------------------------------- generator
def record(truth: BiodynamicModel, duration_s: float, seed: int, *,
           inputs: Sequence[str] | None = None, input_rms: float = 1.0,
           noise: float = 0.3, settle_s: float = 5.0
           ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], tuple[str, ...]]:
    """
    Platform and body accelerations of ``truth`` on band-limited random vibration.

    Parameters
    ----------
    truth : BiodynamicModel
        Model simulated (its realized state space; ``delay_s`` as an exact shift of the
        body response, a multiple of 1 / 4 kHz).
    duration_s : float
        Recorded length [s].
    seed : int
        Random seed.
    inputs : sequence of str, optional
        Excited platform axes (default all inputs of ``truth``).
    input_rms : float
        Platform acceleration r.m.s. per excited axis [m/s^2].
    noise : float
        White sensor noise r.m.s. on the body channels [m/s^2] (platform: 1 % of it).
    settle_s : float
        Simulated and dropped first [s].

    Returns
    -------
    (u, y, input_labels, output_labels)
        Recorded at 100 Hz.
    """
    rng = np.random.default_rng(seed)
    ss = truth.state_space(delay=False)
    ins = tuple(inputs or ss.input_labels)
    dec = int(FS_SIM / FS)
    n = int(round((duration_s + settle_s) * FS_SIM))
    sos = scipy.signal.butter(4, (0.3, 25.0), btype='bandpass', fs=FS_SIM, output='sos')
    u_all = np.zeros((n, ss.ninputs))
    for lab in ins:
        w = scipy.signal.sosfiltfilt(sos, rng.standard_normal(n))
        u_all[:, ss.input_labels.index(lab)] = w * input_rms / np.std(w)
    y_all = simulate(ss.discretize(FS_SIM, method='bilinear'), u_all)
    lag = int(round(truth.delay_s * FS_SIM))
    if lag > 0:
        # exact delay of the body response: y = S_u u + (relative part) delayed
        feed = u_all @ truth.s_u.T
        rel = y_all - feed
        y_all = feed + np.vstack([np.zeros((lag, rel.shape[1])), rel[:-lag]])
    keep = int(settle_s * FS_SIM)
    u_d = scipy.signal.decimate(u_all[keep:], dec, ftype='fir', axis=0, zero_phase=True)
    y_d = scipy.signal.decimate(y_all[keep:], dec, ftype='fir', axis=0, zero_phase=True)
    cols = [ss.input_labels.index(lab) for lab in ins]
    u = u_d[:, cols] + 0.01 * noise * rng.standard_normal((u_d.shape[0], len(cols)))
    y = y_d + noise * rng.standard_normal(y_d.shape)
    return u, y, ins, tuple(ss.output_labels)


def welch_halves(u: np.ndarray, y: np.ndarray, ins: Sequence[str], outs: Sequence[str],
                 nperseg: int, source: str, subject: dict[str, Any] | None = None
                 ) -> tuple[FrfData, tuple[FrfData, FrfData]]:
    """
    H1 / coherence of a record and of its two time halves through the streaming Welch core.

    Returns
    -------
    (full, (first_half, second_half))
    """
    cfg = WelchConfig(fs=FS, nperseg=nperseg, noverlap=nperseg // 2)
    half = u.shape[0] // 2
    out = []
    for sl, tag in ((slice(None), ''), (slice(0, half), '#a'), (slice(half, None), '#b')):
        acc = CrossSpectralAccumulator(cfg, u.shape[1], y.shape[1])
        acc.push(u[sl], y[sl])
        tr = transmissibility(acc.estimate(), tuple(ins), tuple(outs))
        out.append(FrfData.from_transmissibility(tr, source=source + tag, subject=subject,
                                                 welch=cfg))
    return out[0], (out[1], out[2])


# ---------------------------------------------------------------------------------- cases
@dataclass
class Case:
    """One validation case: truth, the structure diagnosed, the expected verdict."""

    truth_class: str
    expected: str
    level: str
    model: str
    make: Callable[[int], tuple[list[FrfData], list[tuple[FrfData, FrfData]],
                                list[float] | None]]
    result: dict[str, Any] = field(default_factory=dict)


def _scaled(name: str, kf: float, cf: float) -> BiodynamicModel:
    base = build_model(name)
    ov = {k: p.value * (kf if p.unit in _STIFF else cf) for k, p in base.params.items()
          if not p.derived and p.unit in _STIFF + _DAMP}
    return build_model(name, overrides=ov)


def _single(truth: BiodynamicModel, duration: float, nperseg: int, tag: str, *,
            noise: float = 0.3, inputs: Sequence[str] | None = None,
            post: Callable[[np.ndarray, np.ndarray, tuple[str, ...]],
                           tuple[np.ndarray, tuple[str, ...]]] | None = None
            ) -> Callable[[int], tuple[list[FrfData], list[tuple[FrfData, FrfData]], None]]:
    def make(seed: int) -> tuple[list[FrfData], list[tuple[FrfData, FrfData]], None]:
        u, y, ins, outs = record(truth, duration, seed, inputs=inputs, noise=noise)
        if post is not None:
            y, outs = post(y, np.random.default_rng(seed + 1000), outs)
        full, halves = welch_halves(u, y, ins, outs, nperseg, f'{tag}:{seed}', truth.subject)
        return [full], [halves], None
    return make


def _tilt(deg: float, noise: float) -> Callable[..., tuple[np.ndarray, tuple[str, ...]]]:
    def post(y: np.ndarray, rng: np.random.Generator,
             outs: tuple[str, ...]) -> tuple[np.ndarray, tuple[str, ...]]:
        hx = math.sin(math.radians(deg)) * y[:, outs.index('head.z')]
        return (np.column_stack([y, hx + noise * rng.standard_normal(len(hx))]),
                outs + ('head.x',))
    return post


def _gain(factor: float) -> Callable[..., tuple[np.ndarray, tuple[str, ...]]]:
    def post(y: np.ndarray, rng: np.random.Generator,
             outs: tuple[str, ...]) -> tuple[np.ndarray, tuple[str, ...]]:
        y = y.copy()
        y[:, outs.index('head.z')] *= factor
        return y, outs
    return post


def _notch(f0: float, q: float) -> Callable[..., tuple[np.ndarray, tuple[str, ...]]]:
    def post(y: np.ndarray, rng: np.random.Generator,
             outs: tuple[str, ...]) -> tuple[np.ndarray, tuple[str, ...]]:
        b, a = scipy.signal.iirnotch(f0, q, fs=FS)
        y = y.copy()
        k = outs.index('sternum.z')
        y[:, k] = scipy.signal.lfilter(b, a, y[:, k])
        return y, outs
    return post


def _softening(beta: float, duration: float, nperseg: int
               ) -> Callable[[int], tuple[list[FrfData], list[tuple[FrfData, FrfData]],
                                          list[float]]]:
    levels = [0.5, 1.0, 2.0]

    def make(seed: int) -> tuple[list[FrfData], list[tuple[FrfData, FrfData]], list[float]]:
        recs, halves = [], []
        for j, a in enumerate(levels):
            truth = _scaled(SUPINE, a ** -beta, a ** -beta)
            u, y, ins, outs = record(truth, duration, 10 * seed + j, input_rms=a,
                                     noise=0.3 * a)
            full, h = welch_halves(u, y, ins, outs, nperseg, f'soft{beta}@{a}:{seed}')
            recs.append(full)
            halves.append(h)
        return recs, halves, levels
    return make


def cases(quick: bool, duration: float, nperseg: int) -> list[Case]:
    """List the validation cases (``quick``: one concealment level per class, the middle one)."""
    base = build_model(SUPINE)
    out: list[Case] = []

    def add(cls: str, exp: str, lev: str, model: str, make: Callable[..., Any]) -> None:
        out.append(Case(cls, exp, lev, model, make))

    for d in (0.003, 0.007, 0.015):
        add('time_delay', 'time_delay', f'{1e3 * d:g} ms', SUPINE, _single(
            build_model(SUPINE, overrides={'delay_s': d}), duration, nperseg, f'delay{d}'))
    w = 2 * math.pi * 6.0
    for mw in (0.5, 1.0, 2.0):
        add('wobbling_mass', 'wobbling_mass', f'{mw:g} kg', SUPINE, _single(
            add_wobbling_mass(base, 'sternum.z', mw, mw * w * w, 2 * 0.2 * mw * w),
            duration, nperseg, f'wobble{mw}', noise=0.15))
    for s in (1.0, 4.0, 16.0):
        ov: dict[str, Any] = {'litter_form': 'series'}
        ov.update({f'kb{i}': s * TABLE14[f'kb{i}'] for i in (1, 2, 3)})
        add('support_compliance', 'support_compliance', f'k_b x{s:g}', SUPINE, _single(
            build_model('supine_planar_litter', overrides=ov), duration, nperseg,
            f'litter{s}'))
    for deg in (2.0, 4.0, 8.0):
        add('sensor_offset', 'sensor_offset', f'tilt {deg:g} deg', SUPINE, _single(
            base, duration, nperseg, f'tilt{deg}', post=_tilt(deg, 0.3)))
    for beta in (0.02, 0.05, 0.1):
        add('amplitude_softening', 'amplitude_softening', f'beta {beta:g}', SUPINE,
            _softening(beta, duration, nperseg))
    for nz in (0.05, 0.1, 0.2):
        add('muscle', 'muscle', f'noise {nz:g}', f'{SEATED}_passive', _single(
            build_model(f'{SEATED}_muscle'), duration, nperseg, f'muscle{nz}', noise=nz,
            inputs=('platform.x',)))
    # controls
    for k in range(3):
        add('none', 'none', f'clean #{k}', SUPINE, _single(base, duration, nperseg, 'clean'))
    for k in range(2):
        add('none (wrong passive)', 'none', f'k x1.3, c x0.8 #{k}', SUPINE, _single(
            _scaled(SUPINE, 1.3, 0.8), duration, nperseg, 'wrongpassive'))
    for g in (1.05, 1.1):
        add('unexplained (gain)', 'unexplained', f'head gain x{g:g}', SUPINE, _single(
            base, duration, nperseg, f'gain{g}', post=_gain(g)))
    for q in (3.0, 8.0):
        add('unexplained (notch)', 'unexplained', f'8 Hz notch Q {q:g}', SUPINE, _single(
            base, duration, nperseg, f'notch{q}', post=_notch(8.0, q)))
    if quick:
        keep, seen = [], {}
        for c in out:
            seen[c.truth_class] = seen.get(c.truth_class, 0) + 1
            n_cls = sum(1 for x in out if x.truth_class == c.truth_class)
            if seen[c.truth_class] == (n_cls + 1) // 2:
                keep.append(c)
        out = keep
    return out


# ---------------------------------------------------------------------------------- run
def run_case(case: Case, seed: int) -> dict[str, Any]:
    """Generate, diagnose, summarise one case."""
    t0 = time.perf_counter()
    recs, halves, levels = case.make(seed)
    t1 = time.perf_counter()
    try:
        d = diagnose(case.model, recs, halves=halves, levels=levels)
    except Exception as err:  # noqa: B902 - a crash is a result of the validation too
        return {'truth': case.truth_class, 'expected': case.expected, 'level': case.level,
                'model': case.model, 'seed': seed, 'verdict': 'error', 'correct': False,
                'chi2_before': math.nan, 'chi2_after': math.nan, 'heldout_before': None,
                'heldout_after': None, 'concealment_excess': math.nan, 'adequacy_z': None,
                'generate_s': t1 - t0, 'diagnose_s': time.perf_counter() - t1,
                'summary': f'{type(err).__name__}: {err}'}
    t2 = time.perf_counter()
    fit = d.fit
    n = fit.get('n_residuals') or 0
    kappa = 1.0 + 2.0 * sum(r * r for r in (4 / 9, 1 / 36))    # Hann, 50 % overlap
    excess = (fit['before'] - 1.0) * n / kappa
    return {'truth': case.truth_class, 'expected': case.expected, 'level': case.level,
            'model': case.model, 'seed': seed, 'verdict': d.effect,
            'correct': d.effect == case.expected,
            'chi2_before': fit['before'], 'chi2_after': fit['after'],
            'heldout_before': fit['heldout_before'], 'heldout_after': fit['heldout_after'],
            'concealment_excess': excess, 'adequacy_z': fit.get('global_adequacy_z'),
            'generate_s': t1 - t0, 'diagnose_s': t2 - t1, 'summary': d.summary}


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a proportion k/n."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    den = 1.0 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def report(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Confusion matrix, accuracies with Wilson intervals, false alarms, held-out gains."""
    classes = list(dict.fromkeys(r['truth'] for r in rows))
    verdicts = list(dict.fromkeys([r['expected'] for r in rows] + [r['verdict'] for r in rows]))
    conf = {c: {v: sum(1 for r in rows if r['truth'] == c and r['verdict'] == v)
                for v in verdicts} for c in classes}
    acc = {}
    for c in classes:
        sel = [r for r in rows if r['truth'] == c]
        k = sum(r['correct'] for r in sel)
        lo, hi = wilson(k, len(sel))
        acc[c] = {'correct': k, 'n': len(sel), 'accuracy': k / len(sel), 'wilson95': [lo, hi]}
    false_alarm = {}
    for c in classes:
        if c not in CONTROLS:
            continue
        sel = [r for r in rows if r['truth'] == c]
        # a false alarm: a physical effect named where none of the library is present
        k = sum(r['verdict'] not in ('none', 'unexplained') for r in sel)
        false_alarm[c] = {'false_alarms': k, 'n': len(sel), 'rate': k / len(sel),
                          'wilson95': list(wilson(k, len(sel)))}
    gains = [(r['heldout_before'], r['heldout_after']) for r in rows
             if r['correct'] and r['expected'] not in ('none', 'unexplained')
             and r['heldout_before'] is not None and r['heldout_after'] is not None]
    return {'classes': classes, 'verdicts': verdicts, 'confusion': conf, 'accuracy': acc,
            'false_alarm': false_alarm,
            'heldout_correct': {'n': len(gains),
                                'median_before': float(np.median([g[0] for g in gains]))
                                if gains else None,
                                'median_after': float(np.median([g[1] for g in gains]))
                                if gains else None,
                                'all_improve': all(b > a for b, a in gains)}}


def _print(rows: Sequence[dict[str, Any]], rep: dict[str, Any]) -> None:
    for r in rows:
        ho = '' if r['heldout_before'] is None else (
            f" held-out {r['heldout_before']:.3g}->{r['heldout_after']:.3g}")
        print(f"{r['truth']:<22} {r['level']:<20} -> {r['verdict']:<20} "
              f"{'ok ' if r['correct'] else 'BAD'} excess {r['concealment_excess']:9.1f} "
              f"chi2 {r['chi2_before']:.3g}->{r['chi2_after']:.3g}{ho} "
              f"({r['diagnose_s']:.1f} s)")
    vs = rep['verdicts']
    short = {v: v[:11] for v in vs}
    print('\nconfusion (rows true effect, columns verdict)')
    print(f"{'':<22}" + ''.join(f'{short[v]:>12}' for v in vs) + '   accuracy [Wilson 95 %]')
    for c in rep['classes']:
        a = rep['accuracy'][c]
        print(f'{c:<22}' + ''.join(f"{rep['confusion'][c][v]:>12}" for v in vs)
              + f"   {a['correct']}/{a['n']} [{a['wilson95'][0]:.2f}, {a['wilson95'][1]:.2f}]")
    print('\nfalse alarms (a library effect named) per control class')
    for c, fa in rep['false_alarm'].items():
        print(f"  {c:<22} {fa['false_alarms']}/{fa['n']} = {fa['rate']:.2f} "
              f"[{fa['wilson95'][0]:.2f}, {fa['wilson95'][1]:.2f}]")
    h = rep['heldout_correct']
    if h['n']:
        print(f"\nheld-out chi2/residual on {h['n']} correctly named cases: median "
              f"{h['median_before']:.3g} -> {h['median_after']:.3g}; all improve: "
              f"{h['all_improve']}")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line entry."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='one level per class, 60 s records')
    ap.add_argument('--duration', type=float, default=None, help='record length [s]')
    ap.add_argument('--nperseg', type=int, default=256)
    ap.add_argument('--seeds', type=int, default=1, help='repeats per case')
    ap.add_argument('--json', type=Path, default=None)
    args = ap.parse_args(argv)
    duration = args.duration or (60.0 if args.quick else 120.0)
    rows = []
    t0 = time.perf_counter()
    for case in cases(args.quick, duration, args.nperseg):
        for s in range(args.seeds):
            rows.append(run_case(case, 1 + s + 17 * len(rows)))
            r = rows[-1]
            print(f"# {r['truth']} {r['level']}: {r['verdict']} ({r['diagnose_s']:.1f} s)",
                  flush=True)
    rep = report(rows)
    _print(rows, rep)
    print(f'\n{len(rows)} diagnoses in {time.perf_counter() - t0:.0f} s')
    if args.json:
        args.json.write_text(json.dumps({'cases': rows, 'report': rep,
                                         'duration_s': duration, 'nperseg': args.nperseg},
                                        indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
