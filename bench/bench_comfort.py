# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the ISO 2631-1 comfort core: 4 IMUs x 3 axes at 1 kHz (not a test).

Measured per IMU sample (one stamp of all four IMUs, 12 channels):

* every weighting alone (Wb ... Wm, band): streaming :class:`WeightingFilter` over the 12
  channels in live-sized blocks, against ``scipy.signal.sosfilt`` of the same filter over
  the whole record in one batch call;
* the one meter, 4 :class:`ComfortMeter` (seated preset Wd/Wd/Wk + Wf for MSDV, running
  r.m.s., MTVV, VDV, peaks; vectorized across each location's axes), and 4
  :class:`LocationMeter` (timestamps, the shared sample screen and rate tracking on top),
  fed each whole record in one call as ``wbv-ros analyze`` does (the target row: the meter
  <= 1.5x the peer, issue 14), and in the comfort node's pushes (``--push`` samples, 200 =
  its 5 Hz publishing at 1 kHz, ``metrics()`` after each push);
* the peer: one batch ``scipy.signal.sosfilt`` per filter over all the channels it serves
  (8 x Wd, 4 x Wk, 4 x Wf) in one call each - the bare filtering cost a batch tool pays.
  Its absolute cost is printed as the calibration line.

Meters are built outside the timed region (their ~15 ms of filter design and ISO 8041-1
checks is not a streaming cost); every run ends with ``metrics()``. Pushes of a live size are
dominated by the ~0.1-0.3 ms of argument handling of each public ``sosfilt`` call (three per
location and push).

Usage: ``python bench/bench_comfort.py [--seconds 60] [--block 50] [--push 200]
[--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any, Callable

import numpy as np
import scipy
import scipy.signal

from wbv_ros.core.comfort import ComfortMeter, LocationMeter, MeterSettings
from wbv_ros.core.weighting import design_sos, WeightingFilter, WEIGHTINGS

FS = 1000.0
N_IMU = 4


def best_of(fn: Callable[..., Any], repeat: int = 3,
            setup: Callable[[], Any] | None = None) -> float:
    """
    Shortest CPU time of ``repeat`` runs [s] (process time: the cost, robust on a shared box).

    With ``setup``, each run times ``fn(setup())`` without the set-up (fresh meters: their
    construction, ~15 ms of filter design and ISO 8041-1 bandwidth checks, is not part of
    the streaming cost).
    """
    times = []
    for _ in range(repeat):
        arg = setup() if setup is not None else None
        t0 = time.process_time()
        fn() if setup is None else fn(arg)
        times.append(time.process_time() - t0)
    return min(times)


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--seconds', type=float, default=60.0, help='record length [s]')
    ap.add_argument('--block', type=int, default=50, help='samples per live block (50 = 50 ms)')
    ap.add_argument('--push', type=int, default=200,
                    help="samples per comfort-node push (200 = 5 Hz at 1 kHz)")
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--no-filters', action='store_true',
                    help='skip the per-weighting WeightingFilter rows')
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args()
    n = int(args.seconds * FS)
    rng = np.random.default_rng(0)
    acc = 0.5 * rng.standard_normal((n, 3 * N_IMU)) + np.tile([0.0, 0.0, 9.81], N_IMU)
    blocks = range(0, n, args.block)
    rows = []

    for name in () if args.no_filters else WEIGHTINGS:
        sos = design_sos(name, FS)

        def stream(f: WeightingFilter) -> None:
            for k in blocks:
                f.process(acc[k:k + args.block])

        def batch() -> None:
            scipy.signal.sosfilt(sos, acc, axis=0)
        ts = best_of(stream, args.repeat, lambda: WeightingFilter(name, FS, 3 * N_IMU))
        tb = best_of(batch, args.repeat)
        rows.append({'what': f'{name} x 12 channels', 'ns_per_sample': 1e9 * ts / n,
                     'batch_ns_per_sample': 1e9 * tb / n, 'ratio': ts / tb})

    wd, wk, wf = (design_sos(w, FS) for w in ('Wd', 'Wk', 'Wf'))
    xy = [3 * i + a for i in range(N_IMU) for a in (0, 1)]
    z = [3 * i + 2 for i in range(N_IMU)]

    def batch_filters() -> None:
        scipy.signal.sosfilt(wd, acc[:, xy], axis=0)
        scipy.signal.sosfilt(wk, acc[:, z], axis=0)
        scipy.signal.sosfilt(wf, acc[:, z], axis=0)

    cols = [acc[:, 3 * i:3 * i + 3].copy() for i in range(N_IMU)]  # one array per IMU
    t_ns = 10 ** 18 + np.round(np.arange(n) * 1e6).astype(np.int64)
    pushes = range(0, n, args.push)

    def whole(ms: list[ComfortMeter]) -> None:
        for m, a in zip(ms, cols):
            m.update(a)
            m.metrics()

    def whole_located(ms: list[LocationMeter]) -> None:
        for m, a in zip(ms, cols):
            m.push(t_ns, a)
            m.metrics()

    def live(ms: list[ComfortMeter]) -> None:
        for k in pushes:
            for m, a in zip(ms, cols):
                m.update(a[k:k + args.push])
                m.metrics()

    def live_located(ms: list[LocationMeter]) -> None:
        for k in pushes:
            for m, a in zip(ms, cols):
                m.push(t_ns[k:k + args.push], a[k:k + args.push])
                m.metrics()

    def make_meters() -> list[ComfortMeter]:
        return [ComfortMeter(FS) for _ in range(N_IMU)]

    def make_locations() -> list[LocationMeter]:
        return [LocationMeter(f'imu{i}', MeterSettings(fs_hz=FS)) for i in range(N_IMU)]

    tb = best_of(batch_filters, args.repeat)
    variants = (
        ('4 ComfortMeter, whole record (analyze) [target]', whole, make_meters),
        ('4 LocationMeter, whole record (analyze)', whole_located, make_locations),
        (f'4 ComfortMeter, node pushes of {args.push} + metrics()', live, make_meters),
        (f'4 LocationMeter, node pushes of {args.push} + metrics()', live_located,
         make_locations))
    for label, fn, setup in variants:
        ts = best_of(fn, args.repeat, setup)  # type: ignore[arg-type]
        tb = min(tb, best_of(batch_filters, args.repeat))  # the peer, best over the run
        rows.append({'what': label, 'ns_per_sample': 1e9 * ts / n,
                     'batch_ns_per_sample': 1e9 * tb / n, 'ratio': ts / tb})

    print(f'{N_IMU} IMUs x 3 axes at {FS:g} Hz, {args.seconds:g} s, live blocks of '
          f'{args.block} samples; cost per IMU sample (all {3 * N_IMU} channels)')
    print(f"{'':<54}{'stream µs':>10}{'batch µs':>10}{'ratio':>8}{'real-time x':>13}")
    for r in rows:
        print(f"{r['what']:<54}{r['ns_per_sample'] / 1e3:>10.2f}"
              f"{r['batch_ns_per_sample'] / 1e3:>10.2f}{r['ratio']:>8.1f}"
              f"{1e9 / FS / r['ns_per_sample']:>13.0f}")
    print(f'calibration: batch scipy.signal.sosfilt of 8 x Wd, 4 x Wk, 4 x Wf over {n} samples '
          f'= {1e9 * tb / n / 1e3:.3f} µs per IMU stamp (scipy {scipy.__version__}, numpy '
          f'{np.__version__}, OPENBLAS_NUM_THREADS={os.environ.get("OPENBLAS_NUM_THREADS")})')
    target = next(r for r in rows if r['what'].endswith('[target]'))
    print(f"meter / batch sosfilt = {target['ratio']:.2f} (target <= 1.5)")
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({'fs_hz': FS, 'imus': N_IMU, 'seconds': args.seconds,
                       'block': args.block, 'rows': rows}, fh, indent=1)


if __name__ == '__main__':
    main()
