# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
CrossSpectralAccumulator vs one broadcast ``scipy.signal.csd`` call (issue 2, benchmark 1).

Workload: a synthetic record of 3 platform inputs and 9 body outputs (3 IMUs × 3 axes); the
estimate is the 3 × 12 block of input/input and input/output cross-spectra, Hann, 50 %
overlap, constant detrend, density scaling, mean averaging. The accumulator (cumulative
averaging) is fed the record in blocks of ``--blocks`` samples; the peer is ONE broadcast call
``csd(u[:, None, :], z[None, :, :], ...)`` with every argument explicit. Both are timed from
the arrays in memory to the averaged spectra; the agreement of the two estimates is checked.

Target: accumulator at least 2× faster than the broadcast csd.

    python bench/bench_spectral.py [--quick] [--json OUT]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # single-core figures, as perf_baselines

import numpy as np  # noqa: E402
import scipy.signal  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of, fmt_mr, Run, table, verdict  # noqa: E402
from wbv_ros.core.spectral import CrossSpectralAccumulator, WelchConfig  # noqa: E402

TARGET = 2.0


def make_record(fs: float, duration: float, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Band-limited platform noise (3, n) and resonant body responses plus noise (9, n)."""
    rng = np.random.default_rng(seed)
    n = int(round(fs * duration))
    sos = scipy.signal.butter(4, [0.5, min(40.0, 0.4 * fs)], 'bandpass', fs=fs, output='sos')
    u = scipy.signal.sosfilt(sos, rng.standard_normal((3, n)), axis=-1)
    mix = rng.standard_normal((9, 3))
    y = np.empty((9, n))
    for j in range(9):
        f0 = 2.0 + 1.5 * j
        b, a = scipy.signal.iirpeak(f0, Q=2.0 + j % 3, fs=fs)
        y[j] = scipy.signal.lfilter(b, a, mix[j] @ u) + 0.05 * rng.standard_normal(n)
    return u, y


def run_accumulator(cfg: WelchConfig, u: np.ndarray, y: np.ndarray, block: int) -> np.ndarray:
    """Feed (3, n) inputs and (9, n) outputs in blocks; return S (3, 12, nf)."""
    acc = CrossSpectralAccumulator(cfg, 3, 9)
    x, yy = u.T, y.T  # (n, 3), (n, 9): the layout the pipeline pushes
    n = x.shape[0]
    for a in range(0, n, block):
        acc.push(x[a:a + block], yy[a:a + block])
    cs = acc.estimate()
    return np.concatenate([cs.gxx, cs.gxy], axis=2).transpose(1, 2, 0)


def run_csd(cfg: WelchConfig, u: np.ndarray, y: np.ndarray) -> np.ndarray:
    """ONE broadcast csd over the 3 inputs × (3 inputs + 9 outputs); S (3, 12, nf)."""
    z = np.concatenate([u, y], axis=0)  # (12, n)
    _, s = scipy.signal.csd(u[:, None, :], z[None, :, :], fs=cfg.fs, window='hann',
                            nperseg=cfg.nperseg, noverlap=cfg.noverlap, nfft=cfg.nperseg,
                            detrend='constant', return_onesided=True, scaling='density',
                            axis=-1, average='mean')
    return s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='2 repeats instead of 5')
    ap.add_argument('--repeats', type=int, default=None)
    ap.add_argument('--duration', type=float, default=600.0, help='record length [s]')
    ap.add_argument('--rates', default='200,1000', help='sample rates [Hz]')
    ap.add_argument('--npersegs', default='1024,4096')
    ap.add_argument('--blocks', default='1000,100', help='accumulator block sizes [samples]')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    repeats = args.repeats or (2 if args.quick else 5)
    rates = [float(r) for r in args.rates.split(',')]
    npersegs = [int(v) for v in args.npersegs.split(',')]
    blocks = [int(v) for v in args.blocks.split(',')]

    rows, results = [], []
    with Run('bench_spectral', args) as run:
        for fs in rates:
            u, y = make_record(fs, args.duration)
            n = u.shape[1]
            for nperseg in npersegs:
                cfg = WelchConfig(fs=fs, nperseg=nperseg, noverlap=nperseg // 2)
                run_csd(cfg, u[:, :4 * nperseg], y[:, :4 * nperseg])  # warm-up
                t_csd, s_ref = best_of(lambda: run_csd(cfg, u, y), repeats)
                peak = np.max(np.abs(s_ref))
                for block in blocks:
                    t_acc, s_acc = best_of(lambda: run_accumulator(cfg, u, y, block), repeats)
                    err = float(np.max(np.abs(s_acc - s_ref)) / peak)
                    # Auto-spectra of the inputs, elementwise.
                    di = np.stack([s_ref[i, i].real for i in range(3)])
                    da = np.stack([s_acc[i, i].real for i in range(3)])
                    err_auto = float(np.max(np.abs(da - di) / di))
                    ratio = [c / a for c, a in zip(sorted(t_csd), sorted(t_acc))]
                    med_ratio = float(np.median(t_csd) / np.median(t_acc))
                    res = {'fs': fs, 'nperseg': nperseg, 'block': block, 'samples': n,
                           'segments': (n - nperseg) // (nperseg // 2) + 1,
                           't_csd_s': t_csd, 't_acc_s': t_acc, 'ratio_csd_over_acc': med_ratio,
                           'max_abs_err_over_max': err, 'auto_max_rel_err': err_auto}
                    results.append(res)
                    rows.append([
                        f'{fs:g}', nperseg, res['segments'], block,
                        fmt_mr([t * 1e3 for t in t_csd], '.1f'),
                        fmt_mr([t * 1e3 for t in t_acc], '.1f'),
                        f'{n / np.median(t_acc) / 1e6:.2f}',
                        f'{med_ratio:.2f} [{min(ratio):.2f}..{max(ratio):.2f}]',
                        f'{err:.1e}', f'{err_auto:.1e}',
                        verdict(med_ratio >= TARGET and err < 1e-12)])
                    print(f'  fs {fs:g} nperseg {nperseg} block {block}: csd '
                          f'{np.median(t_csd) * 1e3:.1f} ms, acc {np.median(t_acc) * 1e3:.1f} ms,'
                          f' ratio {med_ratio:.2f}', flush=True)
    print()
    print(f'{args.duration:g} s of 3-in x 9-out data; median [min..max] over {repeats} repeats; '
          f'ratio = broadcast csd time / accumulator time (target >= {TARGET:g}); err = max '
          f'|S_acc - S_csd| / max |S_csd| over the 3x12 block; auto = max elementwise rel. '
          'err of the 3 input auto-spectra')
    print(table(['fs Hz', 'nperseg', 'segments', 'block', 'bcast csd ms', 'accumulator ms',
                 'acc Msamples/s', 'ratio csd/acc', 'err', 'auto err', 'target'], rows))
    run.doc['results'] = results
    run.doc['target_ratio'] = TARGET
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
