# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the streaming predictor against scipy's dlsim and lsim (not a test).

Workload: band-limited platform specific force (3 axes, gravity on z) at 1 kHz, fed to
:class:`wbv_ros.core.predict.Predictor` in blocks of 1, 10, 50 and 1000 samples through
``push``, and sample by sample through ``push_sample`` (block ``1s``: the lean live entry
point, plain Python numbers in; the conversion of the record to Python lists and the
collection of every returned row are inside the timed loop), for catalog models of 4 to 34
states. Peers, measured in the same run on the same discrete system and
input: ``scipy.signal.dlsim`` (the discrete recursion, whole record in one call) and
``scipy.signal.lsim`` (the continuous model, foh, whole record), interleaved with the
predictor runs in every repeat (best of each). Every predictor run is checked against dlsim
(max error relative to the output range).

Targets (issue 14): >= 20x dlsim at blocks >= 50, >= 2x dlsim sample by sample (the
``push_sample`` row; the one-sample ``push`` row is shown against the same target).

Usage: ``python bench/bench_predict.py [--seconds 20] [--models a,b] [--clock wall|cpu]
[--json out.json]``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import time

import numpy as np
import scipy.signal

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Run, table, verdict  # noqa: E402
from wbv_ros.core.models import build_model  # noqa: E402
from wbv_ros.core.predict import Predictor, PredictorConfig  # noqa: E402

FS = 1000.0
MODELS = ('seated_headneck_2dof_passive', 'supine_planar_rigid', 'supine_planar_litter',
          'seated_headneck_3d_muscle', 'supine_3d_litter')
BLOCKS = ('1s', 1, 10, 50, 1000)
CLOCK = [time.perf_counter]  # --clock cpu: time.process_time (peers and predictor alike)


def platform(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Stamps [ns] and band-limited platform specific force [m/s²] (n, 3)."""
    rng = np.random.default_rng(seed)
    sos = scipy.signal.butter(4, [0.5, 40.0], btype='bandpass', fs=FS, output='sos')
    acc = scipy.signal.sosfilt(sos, rng.standard_normal((n, 3)), axis=0)
    acc[:, 2] += 9.80665
    t = 1_700_000_000 * 10 ** 9 + np.arange(n, dtype=np.int64) * 1_000_000
    return t, acc


def run_predictor(ss, t, acc, block: int | str) -> tuple[float, np.ndarray]:
    """
    Wall time [s] of pushing the record in ``block``-sample pieces; outputs (n, p).

    ``block='1s'``: every sample through ``push_sample``.
    """
    p = Predictor(ss, PredictorConfig(rate_hz=FS))
    if block == '1s':
        t0 = CLOCK[0]()
        rows = []
        for ti, (x, y, z) in zip(t.tolist(), acc.tolist()):
            rows.append(p.push_sample(ti, x, y, z)[1])
        wall = CLOCK[0]() - t0
        y = np.concatenate(rows)
        cols = [3 * p.segments.index(lab.partition('.')[0]) + 'xyz'.index(lab[-1])
                for lab in ss.output_labels]
        return wall, y[:, cols]
    assert isinstance(block, int)
    outs = []
    t0 = CLOCK[0]()
    for i in range(0, t.size, block):
        outs.append(p.push(t[i:i + block], acc[i:i + block]))
    wall = CLOCK[0]() - t0
    cols = []
    for lab in ss.output_labels:
        seg, _, ax = lab.partition('.')
        cols.append(np.concatenate([o[seg].acc[:, 'xyz'.index(ax)] for o in outs]))
    return wall, np.stack(cols, axis=1)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=20.0, help='record length [s]')
    ap.add_argument('--models', default=','.join(MODELS))
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json', type=Path)
    ap.add_argument('--clock', choices=('wall', 'cpu'), default='wall',
                    help='wall: perf_counter; cpu: process_time of this (single-threaded) '
                    'process, which a busy box disturbs less (every run on the same clock)')
    args = ap.parse_args()
    CLOCK[0] = time.process_time if args.clock == 'cpu' else time.perf_counter
    os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
    n = int(args.seconds * FS)
    t, acc = platform(n)
    rows = []
    with Run('bench_predict', args) as run:
        for name in args.models.split(','):
            ss = build_model(name).state_space()
            p = Predictor(ss, PredictorConfig(rate_hz=FS))
            d = p.discrete
            u = acc[:, p.input_columns]
            x0 = np.linalg.solve(ss.a, -ss.b @ u[0]) - p._disc.g @ u[0]  # noqa: SLF001
            # Peers and predictor interleaved in every repeat, best of each: a load that
            # changes during the run hits them alike (the ratios are what is reported).
            dl, ls = [], []
            walls: dict[int | str, list[float]] = {b: [] for b in BLOCKS}
            err = {b: 0.0 for b in BLOCKS}
            tt = (t - t[0]) * 1e-9
            ref = None
            for rep in range(args.repeat):
                t0 = CLOCK[0]()
                _, ref, _ = scipy.signal.dlsim((d.a, d.b, d.c, d.d, d.dt), u, x0=x0)
                dl.append(CLOCK[0]() - t0)
                if rep < max(1, args.repeat - 1):
                    t0 = CLOCK[0]()
                    scipy.signal.lsim((ss.a, ss.b, ss.c, ss.d), u, tt,
                                      X0=x0 + p._disc.g @ u[0], interp=True)  # noqa: SLF001
                    ls.append(CLOCK[0]() - t0)
                scale = float(np.ptp(ref)) or 1.0
                for block in BLOCKS:
                    wall, y = run_predictor(ss, t, acc, block)
                    walls[block].append(wall)
                    err[block] = max(err[block], float(np.nanmax(np.abs(y - ref))) / scale)
            rate_dl, rate_ls = n / min(dl), n / min(ls)
            for block in BLOCKS:
                rate = n / min(walls[block])
                target = 2.0 if block in (1, '1s') else (20.0 if block >= 50 else None)
                ok = '' if target is None else verdict(rate / rate_dl >= target)
                rows.append([name, ss.nstates, block, f'{rate / 1e3:.0f}k',
                             f'{rate / rate_dl:.2f}', f'{rate / rate_ls:.2f}',
                             f'{err[block]:.1e}', f'{target:g}x {ok}' if target else '-'])
                run.doc.setdefault('rows', []).append(
                    dict(model=name, states=ss.nstates, block=block, samples_per_s=rate,
                         dlsim_samples_per_s=rate_dl, lsim_samples_per_s=rate_ls,
                         max_rel_error=err[block]))
            print(f'# {name}: {ss.nstates} states, dlsim {rate_dl / 1e3:.0f}k samples/s, '
                  f'lsim {rate_ls / 1e3:.0f}k samples/s', flush=True)
    print(table(['model', 'states', 'block', 'predictor samples/s', '× dlsim', '× lsim',
                 'max err / range', 'target'], rows))
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
