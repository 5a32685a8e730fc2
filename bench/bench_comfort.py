# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the ISO 2631-1 comfort core: 4 IMUs x 3 axes at 1 kHz (not a test).

Measured per IMU sample (one stamp of all four IMUs, 12 channels):

* every weighting alone (Wb ... Wm, band): streaming :class:`WeightingFilter` over the 12
  channels in live-sized blocks, against ``scipy.signal.sosfilt`` of the same filter over
  the whole record in one batch call;
* the full meters: 4 :class:`ComfortMeter` (seated preset Wd/Wd/Wk + Wf for MSDV, running
  r.m.s., MTVV, VDV, peaks; ``metrics()`` once per block) and 4 :class:`LocationMeter`
  (timestamps, rate measurement, bad-sample checks on top), against one batch ``sosfilt``
  per filter over all the channels it serves (8 x Wd, 4 x Wk, 4 x Wf) - the bare filtering
  cost a batch tool pays.

Usage: ``python bench/bench_comfort.py [--seconds 60] [--block 50] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any, Callable

import numpy as np
import scipy.signal

from wbv_ros.core.comfort import ComfortMeter
from wbv_ros.core.seat import LocationMeter, MeterSettings
from wbv_ros.core.weighting import design_sos, WEIGHTINGS, WeightingFilter

FS = 1000.0
N_IMU = 4


def best_of(fn: Callable[[], Any], repeat: int = 3) -> float:
    """Shortest wall time of ``repeat`` runs [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--seconds', type=float, default=60.0, help='record length [s]')
    ap.add_argument('--block', type=int, default=50, help='samples per live block (50 = 50 ms)')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args()
    n = int(args.seconds * FS)
    rng = np.random.default_rng(0)
    acc = 0.5 * rng.standard_normal((n, 3 * N_IMU)) + np.tile([0.0, 0.0, 9.81], N_IMU)
    blocks = range(0, n, args.block)
    rows = []

    for name in WEIGHTINGS:
        sos = design_sos(name, FS)

        def stream() -> None:
            f = WeightingFilter(name, FS, 3 * N_IMU)
            for k in blocks:
                f.process(acc[k:k + args.block])

        def batch() -> None:
            scipy.signal.sosfilt(sos, acc, axis=0)
        ts, tb = best_of(stream, args.repeat), best_of(batch, args.repeat)
        rows.append({'what': f'{name} x 12 channels', 'ns_per_sample': 1e9 * ts / n,
                     'batch_ns_per_sample': 1e9 * tb / n, 'ratio': ts / tb})

    wd, wk, wf = (design_sos(w, FS) for w in ('Wd', 'Wk', 'Wf'))
    xy = [3 * i + a for i in range(N_IMU) for a in (0, 1)]
    z = [3 * i + 2 for i in range(N_IMU)]

    def batch_filters() -> None:
        scipy.signal.sosfilt(wd, acc[:, xy], axis=0)
        scipy.signal.sosfilt(wk, acc[:, z], axis=0)
        scipy.signal.sosfilt(wf, acc[:, z], axis=0)

    def meters() -> None:
        ms = [ComfortMeter(FS) for _ in range(N_IMU)]
        for k in blocks:
            for i, m in enumerate(ms):
                m.update(acc[k:k + args.block, 3 * i:3 * i + 3])
                m.metrics()

    every = max(1, int(round(0.2 * FS / args.block)))  # the node's 5 Hz publishing

    def meters_5hz() -> None:
        ms = [ComfortMeter(FS) for _ in range(N_IMU)]
        for j, k in enumerate(blocks):
            for i, m in enumerate(ms):
                m.update(acc[k:k + args.block, 3 * i:3 * i + 3])
                if j % every == 0:
                    m.metrics()

    t_ns = 10 ** 18 + np.round(np.arange(n) * 1e6).astype(np.int64)

    def location_meters() -> None:
        ms = [LocationMeter(f'imu{i}', MeterSettings()) for i in range(N_IMU)]
        for k in blocks:
            for i, m in enumerate(ms):
                m.push(t_ns[k:k + args.block], acc[k:k + args.block, 3 * i:3 * i + 3])
                m.metrics()

    tb = best_of(batch_filters, args.repeat)
    for label, fn in (('4 ComfortMeter (all metrics, metrics() per block)', meters),
                      ('4 ComfortMeter (metrics() at 5 Hz, as the node)', meters_5hz),
                      ('4 LocationMeter (stamps + all metrics)', location_meters)):
        ts = best_of(fn, args.repeat)
        rows.append({'what': label, 'ns_per_sample': 1e9 * ts / n,
                     'batch_ns_per_sample': 1e9 * tb / n, 'ratio': ts / tb})

    print(f'{N_IMU} IMUs x 3 axes at {FS:g} Hz, {args.seconds:g} s, live blocks of '
          f'{args.block} samples; cost per IMU sample (all {3 * N_IMU} channels)')
    print(f"{'':<52}{'stream µs':>10}{'batch µs':>10}{'ratio':>8}{'real-time x':>13}")
    for r in rows:
        print(f"{r['what']:<52}{r['ns_per_sample'] / 1e3:>10.2f}"
              f"{r['batch_ns_per_sample'] / 1e3:>10.2f}{r['ratio']:>8.1f}"
              f"{1e9 / FS / r['ns_per_sample']:>13.0f}")
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({'fs_hz': FS, 'imus': N_IMU, 'seconds': args.seconds,
                       'block': args.block, 'rows': rows}, fh, indent=1)


if __name__ == '__main__':
    main()
