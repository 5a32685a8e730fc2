# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark of ``wbv-ros diagnose``: wall time of one diagnosis of three 90 s bags (not a test).

Three bags of ``supine_planar_rigid`` at 0.5 / 1 / 2 m/s^2 r.m.s. vertical platform
acceleration are written by ``wbv-ros simulate`` (90 s each), then diagnosed together with
``wbv-ros diagnose BAG BAG BAG --model supine_planar_rigid`` and the full candidate library
(time delay, support compliance, wobbling mass per channel, sensor offset, amplitude
softening across the 3 magnitudes): bag reading, alignment, Welch, re-fit, level trend,
candidates, held-out check and JSON, as a user runs it (a separate process, so start-up is
included). Target: < 60 s on one core.

Run: ``OPENBLAS_NUM_THREADS=1 python bench/bench_diagnose.py [--quick] [--repeats N]
[--json P]``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')  # single-core figures, as perf_baselines

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import fmt_mr, Run, table, verdict  # noqa: E402

TARGET_S = 60.0
NAME = 'supine_planar_rigid'
LEVELS = ('0.5', '1.0', '2.0')


def _cli(*argv: str) -> subprocess.CompletedProcess[str]:
    exe = Path(sys.executable).with_name('wbv-ros')
    cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'wbv_ros.cli']
    return subprocess.run(cmd + list(argv), capture_output=True, text=True, check=False)


def make_bags(root: Path, duration: float) -> list[Path]:
    """Three simulated bags at the three magnitudes."""
    bags = []
    for n, rms in enumerate(LEVELS):
        bag = root / f'run{n}'
        r = _cli('simulate', NAME, '--out', str(bag), '--duration', f'{duration:g}',
                 '--seed', str(10 + n), '--rms', f'0,0,{rms}')
        if r.returncode != 0:
            raise RuntimeError(f'simulate failed: {r.stderr.strip()}')
        bags.append(bag)
    return bags


def main(argv: list[str] | None = None) -> int:
    """Command line entry."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='1 repeat instead of 3')
    ap.add_argument('--repeats', type=int, default=None)
    ap.add_argument('--duration', type=float, default=90.0, help='bag length [s]')
    ap.add_argument('--json', type=Path, default=None)
    args = ap.parse_args(argv)
    repeats = args.repeats or (1 if args.quick else 3)
    with Run('bench_diagnose', args) as run, tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        bags = make_bags(root, args.duration)
        t_sim = time.perf_counter() - t0
        times = []
        doc = {}
        for k in range(repeats):
            out = root / f'd{k}.json'
            t0 = time.perf_counter()
            r = _cli('diagnose', *map(str, bags), '--model', NAME, '--json', str(out),
                     '--quiet')
            times.append(time.perf_counter() - t0)
            if r.returncode != 0:
                raise RuntimeError(f'diagnose failed: {r.stderr.strip()}')
            doc = json.loads(out.read_text())
        tried = sorted({c['effect'] for c in doc['candidates']
                        if 'delta_bic' in c['evidence']})
        best = min(times)
        print(table(['bags', 'simulate [s]', 'diagnose [s]', 'target [s]', 'verdict',
                     'candidates fitted', ''],
                    [[f'3 x {args.duration:g} s', f'{t_sim:.1f}', fmt_mr(times, '.1f'),
                      f'{TARGET_S:g}', doc['verdict']['effect'], ', '.join(tried),
                      verdict(best < TARGET_S)]]))
        run.doc['results'] = {'simulate_s': t_sim, 'diagnose_s': times, 'best_s': best,
                              'verdict': doc['verdict']['effect'], 'candidates': tried,
                              'levels_mps2': doc.get('levels_mps2')}
    run.doc['target_s'] = TARGET_S
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
