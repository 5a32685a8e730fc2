# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of the ISO 2631-1 comfort core: 4 IMUs x 3 axes at 1 kHz (not a test).

Measured per IMU sample (one stamp of all four IMUs, 12 channels):

* every weighting alone (Wb ... Wm, band): streaming :class:`WeightingFilter` over the 12
  channels in live-sized blocks, against ``scipy.signal.sosfilt`` of the same filter over
  the whole record in one batch call;
* the full meters: 4 :class:`ComfortMeter` (seated preset Wd/Wd/Wk + Wf for MSDV, running
  r.m.s., MTVV, VDV, peaks; ``metrics()`` per block or at the node's 5 Hz) - the per-meter
  "before" figure - and 4 :class:`LocationMeter` (timestamps and bad-sample checks on top;
  rate given), against one batch ``sosfilt`` per filter over all the channels it serves
  (8 x Wd, 4 x Wk, 4 x Wf) in one call each - the bare filtering cost a batch tool pays;
* one :class:`ComfortBank` of the 4 locations (one filter call per weighting and block for
  all channels, vectorized sums), processing every block as it comes (``batch_samples=1``)
  or collecting 1000 samples first (the default; ``metrics_all()`` processes what waits),
  against the same peer.

Meters are built outside the timed region (their ~15 ms of filter design and ISO 8041-1
checks is not a streaming cost); every bank run ends with ``metrics_all()``.

Usage: ``python bench/bench_comfort.py [--seconds 60] [--block 50] [--json out.json]``.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any, Callable

import numpy as np
import scipy.signal

from wbv_ros.core.comfort import ComfortBank, ComfortMeter
from wbv_ros.core.seat import LocationMeter, MeterSettings
from wbv_ros.core.weighting import design_sos, WEIGHTINGS, WeightingFilter

FS = 1000.0
N_IMU = 4


def best_of(fn: Callable[..., Any], repeat: int = 3,
            setup: Callable[[], Any] | None = None) -> float:
    """
    Shortest wall time of ``repeat`` runs [s].

    With ``setup``, each run times ``fn(setup())`` without the set-up (fresh meters: their
    construction, ~15 ms of filter design and ISO 8041-1 bandwidth checks, is not part of
    the streaming cost).
    """
    times = []
    for _ in range(repeat):
        arg = setup() if setup is not None else None
        t0 = time.perf_counter()
        fn() if setup is None else fn(arg)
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

    every = max(1, int(round(0.2 * FS / args.block)))  # the node's 5 Hz publishing

    def meters(every_blocks: int) -> Callable[[list[ComfortMeter]], None]:
        def run(ms: list[ComfortMeter]) -> None:
            for j, k in enumerate(blocks):
                for i, m in enumerate(ms):
                    m.update(acc[k:k + args.block, 3 * i:3 * i + 3])
                    if j % every_blocks == 0:
                        m.metrics()
        return run

    def bank(every_blocks: int) -> Callable[[ComfortBank], None]:
        def run(b: ComfortBank) -> None:
            for j, k in enumerate(blocks):
                b.update(acc[k:k + args.block])
                if every_blocks and j % every_blocks == 0:
                    b.metrics_all()
            b.metrics_all()  # the final values (processes what still waits)
        return run

    t_ns = 10 ** 18 + np.round(np.arange(n) * 1e6).astype(np.int64)

    def location_meters(ms: list[LocationMeter]) -> None:
        for k in blocks:
            for i, m in enumerate(ms):
                m.push(t_ns[k:k + args.block], acc[k:k + args.block, 3 * i:3 * i + 3])
                m.metrics()

    def make_meters() -> list[ComfortMeter]:
        return [ComfortMeter(FS) for _ in range(N_IMU)]

    def make_locations() -> list[LocationMeter]:
        return [LocationMeter(f'imu{i}', MeterSettings(fs_hz=FS)) for i in range(N_IMU)]

    def make_bank(batch: int) -> Callable[[], ComfortBank]:
        return lambda: ComfortBank(FS, N_IMU, batch_samples=batch)

    tb = best_of(batch_filters, args.repeat)
    variants = (
        ('4 ComfortMeter (metrics() per block)', meters(1), make_meters),
        ('4 ComfortMeter (metrics() at 5 Hz, as the node)', meters(every), make_meters),
        ('4 LocationMeter (stamps + metrics() per block)', location_meters, make_locations),
        ('ComfortBank of 4, batch 1 (metrics_all() per block)', bank(1), make_bank(1)),
        ('ComfortBank of 4, batch 1 (metrics_all() at 5 Hz)', bank(every), make_bank(1)),
        ('ComfortBank of 4, batch 1 (update only)', bank(0), make_bank(1)),
        ('ComfortBank of 4, batch 1000 (metrics_all() 5 Hz)', bank(every), make_bank(1000)),
        ('ComfortBank of 4, batch 1000 (update only)', bank(0), make_bank(1000)))
    for label, fn, setup in variants:
        ts = best_of(fn, args.repeat, setup)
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
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump({'fs_hz': FS, 'imus': N_IMU, 'seconds': args.seconds,
                       'block': args.block, 'rows': rows}, fh, indent=1)


if __name__ == '__main__':
    main()
