# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Coverage-guided fuzzing of the input readers with atheris (libFuzzer), for a bounded time.

Targets (each takes the fuzzer's bytes; a *finding* is any exception other than a one-line
:class:`~wbv_ros.core.errors.WbvError`, or a broken invariant of the result):

``csv``
    :func:`wbv_ros.offline.analyze.read_accel_file` on the bytes as a file (the first byte
    picks the column map and the sample rate): stamps strictly increasing, values finite.
``model``
    :func:`wbv_ros.core.models.load_model_file` on the bytes as a model file.
``params``
    :func:`wbv_ros.core.params.load_node_params` on the bytes as a ROS parameter file, then
    both nodes' validators (:func:`~wbv_ros.core.params.pipeline_config`,
    :func:`~wbv_ros.core.params.comfort_config`).
``bag``
    :func:`wbv_ros.offline.bag.read_imu_streams` on a rosbag2 sqlite3 bag whose Imu message
    payloads are the bytes (cut into up to four messages).

Usage: ``python bench/fuzz.py [--seconds 30] [--targets csv,model,params,bag]``: each target
runs in its own process for that long and one line per target gives executions, executions
per second and findings (the crashing input is kept under ``--artifacts``). The same targets
run under hypothesis in test/test_fuzz.py (fast, in the test suite). Needs ``atheris``
(``pip install atheris``; in the test extra).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import shutil
import sqlite3
import subprocess
import sys
import tempfile
import time
from typing import Callable

REPO = Path(__file__).resolve().parents[1]
TARGETS = ('csv', 'model', 'params', 'bag')

_COLUMNS = (None, 't,platform.x,platform.y,platform.z', 'platform.x,platform.y,platform.z',
            't,platform.z,head.z', '-,t,platform.x', 't,head.x,head.y,head.z,platform.z')
_RATES = (None, 100.0, 1e-300, 1e300, float('nan'), 0.0, -5.0, 1e9, 2e9)


def _one_line(err: Exception) -> None:
    """Refuse a multi-line error: the command prints its error as its only stderr line."""
    if '\n' in str(err).strip():
        raise AssertionError(f'multi-line error: {err!r}')


def csv_target(data: bytes, work: Path) -> None:
    """Read ``data[1:]`` as a plain accelerometer file; ``data[0]`` picks columns and rate."""
    import numpy as np

    from wbv_ros.core.errors import WbvError
    from wbv_ros.offline.analyze import read_accel_file
    sel = data[0] if data else 0
    columns, fs = _COLUMNS[sel % len(_COLUMNS)], _RATES[(sel // 8) % len(_RATES)]
    f = work / 'fuzz.csv'
    f.write_bytes(data[1:])
    try:
        out = read_accel_file(f, columns, fs)
    except WbvError as err:
        _one_line(err)
        return
    for name, s in out.streams.items():
        t = np.asarray(s.t_ns)
        assert t.dtype == np.int64 and t.size >= 2, name
        assert np.all(np.diff(t) > 0), f'{name}: stamps not strictly increasing'
        assert np.all(np.isfinite(s.acc)) and s.acc.shape == (t.size, 3), name


def model_target(data: bytes, work: Path) -> None:
    """Load ``data`` as a model file."""
    from wbv_ros.core.errors import WbvError
    from wbv_ros.core.models import load_model_file
    f = work / 'fuzz_model.yaml'
    f.write_bytes(data)
    try:
        load_model_file(f)
    except WbvError as err:
        _one_line(err)


def params_target(data: bytes, work: Path) -> None:
    """Load ``data`` as a parameter file and validate it with both nodes' validators."""
    from wbv_ros.core.errors import WbvError
    from wbv_ros.core.params import COMFORT_PARAMS, load_node_params, TRANSMISSIBILITY_PARAMS
    f = work / 'fuzz_params.yaml'
    f.write_bytes(data)
    try:
        by_node, _ = load_node_params(f, {'wbv_transmissibility': TRANSMISSIBILITY_PARAMS,
                                          'wbv_comfort': COMFORT_PARAMS})
        params_values_target(by_node['wbv_transmissibility'], by_node['wbv_comfort'])
    except WbvError as err:
        _one_line(err)


def params_values_target(trans: dict, comfort: dict) -> None:  # type: ignore[type-arg]
    """Both validators on parameter values: a config object or a one-line ConfigError."""
    from wbv_ros.core.errors import WbvError
    from wbv_ros.core.params import comfort_config, pipeline_config
    for check, vals in ((pipeline_config, trans), (comfort_config, comfort)):
        try:
            check(vals)
        except WbvError as err:
            _one_line(err)


class BagTemplate:
    """
    A small rosbag2 sqlite3 bag (one Imu topic, ``n`` messages) to put payloads into.

    The payloads are replaced in place: an SQL UPDATE is far quicker than writing a bag per
    input.
    """

    def __init__(self, work: Path, n: int = 4) -> None:
        import numpy as np

        from wbv_ros.offline.bag import ImuSeries, write_imu_bag
        self.path = work / 'fuzz_bag'
        if self.path.exists():
            shutil.rmtree(self.path)
        t = 1_700_000_000 * 10 ** 9 + np.arange(n, dtype=np.int64) * 5_000_000
        write_imu_bag(self.path, {'/wbv/platform/imu': ImuSeries(t, np.zeros((n, 3)), 'imu')})
        self.db = next(self.path.glob('*.db3'))
        self.n = n

    def read(self, payloads: list[bytes]) -> None:
        """Put ``payloads`` into the messages (in order) and read the bag back."""
        from wbv_ros.core.errors import WbvError
        from wbv_ros.offline.bag import read_imu_streams
        con = sqlite3.connect(self.db)
        try:
            for i in range(self.n):
                con.execute('UPDATE messages SET data = ? WHERE id = ?',
                            (payloads[i % len(payloads)] if payloads else b'', i + 1))
            con.commit()
        finally:
            con.close()
        try:
            out = read_imu_streams(self.path, {'platform': '/wbv/platform/imu'})
        except WbvError as err:
            _one_line(err)
            return
        s = out['platform']
        assert s.t_ns.shape == (self.n,) and s.acc.shape == (self.n, 3)


def split_payloads(data: bytes, parts: int = 4) -> list[bytes]:
    """Cut ``data`` into up to ``parts`` payloads (the first byte of each is its length)."""
    out, pos = [], 0
    while pos < len(data) and len(out) < parts:
        n = data[pos]
        out.append(data[pos + 1:pos + 1 + n * 2])
        pos += 1 + n * 2
    return out


def _target(name: str, work: Path) -> Callable[[bytes], None]:
    if name == 'bag':
        bag = BagTemplate(work)
        return lambda data: bag.read(split_payloads(data))
    fn = {'csv': csv_target, 'model': model_target, 'params': params_target}[name]
    return lambda data: fn(data, work)


def _run_one(name: str, seconds: int, artifacts: Path) -> None:
    """Run atheris on one target until ``seconds`` pass or a finding (the child process)."""
    import atheris
    with atheris.instrument_imports(include=['wbv_ros']):
        import wbv_ros.core.models  # noqa: F401
        import wbv_ros.core.params  # noqa: F401
        import wbv_ros.offline.analyze  # noqa: F401
        import wbv_ros.offline.bag  # noqa: F401
    import traceback
    work = Path(tempfile.mkdtemp(prefix=f'wbv_fuzz_{name}_'))
    inner = _target(name, work)

    def target(data: bytes) -> None:
        try:
            inner(data)
        except Exception:
            traceback.print_exc()  # the finding, readable in the summary
            sys.stderr.write(f'FINDING: {traceback.format_exc().strip().splitlines()[-1]}\n')
            sys.stderr.flush()
            raise
    artifacts.mkdir(parents=True, exist_ok=True)
    atheris.Setup([sys.argv[0], f'-max_total_time={seconds}', '-rss_limit_mb=1024',
                   '-timeout=10', f'-artifact_prefix={artifacts}/{name}-', '-print_final_stats=1'],
                  target)
    atheris.Fuzz()


def main() -> int:
    """Run every target for a bounded time and print one line of figures per target."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=int, default=30, help='time per target [s]')
    ap.add_argument('--targets', default=','.join(TARGETS))
    ap.add_argument('--artifacts', type=Path, default=Path(tempfile.gettempdir()) / 'wbv_fuzz',
                    help='where crashing inputs are kept')
    ap.add_argument('--child', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _run_one(args.child, args.seconds, args.artifacts)
        return 0
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO), os.environ.get('PYTHONPATH', '')]), OPENBLAS_NUM_THREADS='1')
    findings = 0
    for name in args.targets.split(','):
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, __file__, '--child', name, '--seconds',
                            str(args.seconds), '--artifacts', str(args.artifacts)],
                           capture_output=True, text=True, env=env,
                           timeout=args.seconds * 3 + 120)
        wall = time.monotonic() - t0
        runs = re.findall(r'stat::number_of_executed_units:\s*(\d+)', r.stderr)
        cov = re.findall(r'cov: (\d+)', r.stderr)
        crashed = r.returncode != 0
        findings += crashed
        line = (f'{name:<7} {int(runs[-1]) if runs else 0:>8} executions in {wall:6.1f} s '
                f'({(int(runs[-1]) if runs else 0) / max(wall, 1e-9):8.1f}/s), coverage '
                f'{cov[-1] if cov else "?":>5}, findings {int(crashed)}')
        print(line, flush=True)
        if crashed:
            found = [ln for ln in r.stderr.splitlines() if ln.startswith('FINDING: ')]
            where = [ln.strip() for ln in r.stderr.splitlines()
                     if ln.strip().startswith('File "') and 'wbv_ros' in ln]
            print(f'    {found[-1] if found else r.stderr.strip().splitlines()[-1:]}'
                  f'{" at " + where[-1] if where else ""}', flush=True)
    return 1 if findings else 0


if __name__ == '__main__':
    sys.exit(main())
