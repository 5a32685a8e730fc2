# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros analyze`` throughput vs reading the same bag with rosbags alone (issue 2, bench 3).

The bag is made by ``wbv-ros simulate --duration D`` (simulated rig: platform + head, sternum,
pelvis IMUs) in sqlite3 and mcap, in a temporary directory deleted afterwards. Timed, each in
this process after one untimed run (warm page cache, modules imported):

* **analyze**: the ``wbv-ros analyze BAG --quiet`` command run in-process (argument parsing,
  topic discovery, ``--fs auto``, bag reading, alignment, Welch, transmissibility, summary);
* **read**: ``wbv_ros.offline.bag.read_imu_streams`` of every Imu topic (opening the bag, the
  bulk read and the vectorized decode: the part of analyze that is bag reading);
* **iterate**: ``for _ in reader.messages(): pass`` with ``rosbags.highlevel.AnyReader``;
* **full deser**: the same loop calling ``reader.deserialize(raw, conn.msgtype)``.

Throughput = Imu messages in the bag / wall time. Targets: analyze / iterate >= 0.5 and
analyze / full deser >= 4 (issue 14); read / iterate is printed to show what is left of
analyze's time once the bag is read (alignment, Welch, the comfort meters).

    python bench/bench_analyze.py [--quick] [--json OUT]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import sys
import tempfile

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of, fmt_mr, Run, table, verdict  # noqa: E402

TARGET_ITER = 0.5
TARGET_DESER = 4.0


def make_bag(out: Path, duration: float, storage: str) -> None:
    from wbv_ros.cli import build_parser
    args = build_parser().parse_args(['simulate', '--out', str(out), '--duration',
                                      str(duration), '--storage', storage])
    args.func(args)


def open_reader(path: Path):  # type: ignore[no-untyped-def]
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
    reader.open()
    return reader


def iterate(path: Path) -> int:
    reader = open_reader(path)
    try:
        n = 0
        for _ in reader.messages():
            n += 1
        return n
    finally:
        reader.close()


def full_deser(path: Path) -> int:
    reader = open_reader(path)
    try:
        n = 0
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n += 1
        return n
    finally:
        reader.close()


def read(path: Path) -> int:
    from wbv_ros.offline.bag import IMU_TYPE, read_imu_streams
    streams = read_imu_streams(path, lambda types: {t: t for t, kind in types.items()
                                                    if kind == IMU_TYPE})
    return sum(s.t_ns.size for s in streams.values())


def analyze(path: Path, extra: list[str]) -> int:
    from wbv_ros.cli import build_parser
    args = build_parser().parse_args(['analyze', str(path), '--quiet', *extra])
    return int(args.func(args))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='120 s bag, 2 repeats')
    ap.add_argument('--duration', type=float, default=None, help='bag length [s] (600)')
    ap.add_argument('--repeats', type=int, default=None, help='(3)')
    ap.add_argument('--storages', default='sqlite3,mcap')
    ap.add_argument('--analyze-args', default='',
                    help="extra analyze options, e.g. '--fs 200' (default: none, i.e. auto)")
    ap.add_argument('--full-deser-repeats', type=int, default=1,
                    help='repeats of the slow full deserialization (1)')
    ap.add_argument('--tmp', type=Path, default=None, help='where to put the bags (/tmp)')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    duration = args.duration or (120.0 if args.quick else 600.0)
    repeats = args.repeats or (2 if args.quick else 3)
    extra = args.analyze_args.split()
    work = Path(tempfile.mkdtemp(prefix='wbv-bench-analyze-', dir=args.tmp))
    rows, results = [], []
    try:
        with Run('bench_analyze', args) as run:
            for storage in args.storages.split(','):
                bag = work / f'rig_{storage}'
                make_bag(bag, duration, storage)
                size = sum(f.stat().st_size for f in bag.rglob('*') if f.is_file())
                # One untimed run of each first: the page cache, and the imports (rosbags for
                # iterate; scipy.signal, the comfort and report modules for analyze: without
                # this, the first storage's analyze carried ~0.3 s of imports the second's
                # and iterate's timings did not).
                n = iterate(bag)
                assert analyze(bag, extra) == 0
                t_it, _ = best_of(lambda: iterate(bag), repeats)
                t_an, code = best_of(lambda: analyze(bag, extra), repeats)
                assert code == 0
                t_rd, n_rd = best_of(lambda: read(bag), repeats)
                assert n_rd == n
                t_fd, n_fd = best_of(lambda: full_deser(bag), args.full_deser_repeats)
                assert n_fd == n
                med = {k: sorted(v)[len(v) // 2] for k, v in
                       (('iterate', t_it), ('analyze', t_an), ('deser', t_fd), ('read', t_rd))}
                r_it = med['iterate'] / med['analyze']
                r_rd = med['iterate'] / med['read']
                r_fd = med['deser'] / med['analyze']
                res = {'storage': storage, 'messages': n, 'bytes': size, 'duration_s': duration,
                       't_iterate_s': t_it, 't_analyze_s': t_an, 't_full_deser_s': t_fd,
                       't_read_s': t_rd, 'ratio_analyze_over_iterate': r_it,
                       'ratio_read_over_iterate': r_rd, 'ratio_analyze_over_deser': r_fd}
                results.append(res)
                rows.append([
                    storage, n, f'{size / 1e6:.1f}',
                    fmt_mr([n / t / 1e3 for t in t_an], '.1f'),
                    fmt_mr([n / t / 1e3 for t in t_rd], '.1f'),
                    fmt_mr([n / t / 1e3 for t in t_it], '.1f'),
                    fmt_mr([n / t / 1e3 for t in t_fd], '.1f'),
                    f'{med["analyze"]:.2f} / {med["read"]:.2f} / {med["iterate"]:.2f} / '
                    f'{med["deser"]:.2f}',
                    f'{r_it:.2f} ({verdict(r_it >= TARGET_ITER)})', f'{r_rd:.2f}',
                    f'{r_fd:.1f} ({verdict(r_fd >= TARGET_DESER)})'])
                print(f'  {storage}: analyze {n / med["analyze"] / 1e3:.1f} k msg/s, read '
                      f'{n / med["read"] / 1e3:.1f}, iterate '
                      f'{n / med["iterate"] / 1e3:.1f}, full deser {n / med["deser"] / 1e3:.1f}',
                      flush=True)
                shutil.rmtree(bag)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print()
    print(f'wbv-ros simulate --duration {duration:g} (4 IMUs); k msg/s as median [min..max] over '
          f'{repeats} repeats ({args.full_deser_repeats} for full deser); ratios are throughput '
          f'ratios, analyze/iterate (target >= {TARGET_ITER:g}) and analyze/full deser (target '
          f'>= {TARGET_DESER:g}); analyze options: {" ".join(extra) or "(defaults, --fs auto)"}')
    print(table(['storage', 'messages', 'MB', 'analyze k msg/s', 'read k msg/s',
                 'iterate k msg/s', 'full deser k msg/s', 'seconds an / rd / it / deser',
                 'analyze/iterate', 'read/iterate', 'analyze/full deser'], rows))
    run.doc['results'] = results
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
