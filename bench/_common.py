# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Helpers shared by the benchmarks: calibration, load, timing, CPU of a process, tables, JSON.

Every benchmark prints the machine calibration line of ``perf_baselines.md``
(``python -m timeit -n 200 "sum(i*i for i in range(10000))"``) before and after its run, and
the number of busy cores seen over the run, so that figures from a loaded or a different
machine can be judged and scaled.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import platform
import statistics
import sys
import time
import timeit
from typing import Any, Callable, Sequence

CLK_TCK = os.sysconf('SC_CLK_TCK')


def calibration_us(repeat: int = 5) -> float:
    """Best of ``repeat`` × 200 loops of ``sum(i*i for i in range(10000))`` [µs per loop]."""
    t = timeit.repeat('sum(i*i for i in range(10000))', number=200, repeat=repeat)
    return min(t) / 200 * 1e6


def cpu_times_s() -> tuple[float, float]:
    """(busy, total) jiffies of all cores from /proc/stat, in seconds."""
    with open('/proc/stat') as f:
        parts = f.readline().split()[1:]
    vals = [int(v) for v in parts]
    idle = vals[3] + vals[4]  # idle + iowait
    total = sum(vals[:8])
    return (total - idle) / CLK_TCK, total / CLK_TCK


class MachineLoad:
    """Busy cores of the whole machine between :meth:`start` and :meth:`stop`."""

    def start(self) -> 'MachineLoad':
        self._b0, self._t0 = cpu_times_s()
        self._w0 = time.monotonic()
        self.loadavg0 = os.getloadavg()[0]
        return self

    def stop(self) -> float:
        b1, _ = cpu_times_s()
        wall = time.monotonic() - self._w0
        self.busy_cores = (b1 - self._b0) / wall if wall > 0 else float('nan')
        self.loadavg1 = os.getloadavg()[0]
        return self.busy_cores


def proc_cpu_s(pid: int) -> float:
    """Utime + stime of a process (all its threads) from /proc/<pid>/stat [s]."""
    with open(f'/proc/{pid}/stat') as f:
        text = f.read()
    fields = text[text.rindex(')') + 2:].split()
    # fields[0] is the state (field 3 of proc(5)); utime/stime are fields 14/15.
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def median_range(values: Sequence[float]) -> tuple[float, float, float]:
    """(median, min, max)."""
    return statistics.median(values), min(values), max(values)


def fmt_mr(values: Sequence[float], spec: str = '.3g') -> str:
    """``median [min..max]`` (just the value for one repeat)."""
    med, lo, hi = median_range(values)
    if len(values) == 1:
        return format(med, spec)
    return f'{med:{spec}} [{lo:{spec}}..{hi:{spec}}]'


def best_of(fn: Callable[[], Any], repeats: int) -> tuple[list[float], Any]:
    """Wall times [s] of ``repeats`` calls of ``fn`` and the last result."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """Format ``rows`` under ``headers`` as a Markdown table."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in cells)) if cells else len(h)
              for i, h in enumerate(headers)]
    line = '| ' + ' | '.join(h.ljust(w) for h, w in zip(headers, widths)) + ' |'
    sep = '|' + '|'.join('-' * (w + 2) for w in widths) + '|'
    body = ['| ' + ' | '.join(c.ljust(w) for c, w in zip(r, widths)) + ' |' for r in cells]
    return '\n'.join([line, sep, *body])


def verdict(ok: bool) -> str:
    """'ok' or 'MISSED'."""
    return 'ok' if ok else 'MISSED'


def environment() -> dict[str, Any]:
    """Versions and settings that the figures depend on."""
    import numpy
    import scipy
    return {
        'python': sys.version.split()[0], 'numpy': numpy.__version__,
        'scipy': scipy.__version__, 'machine': platform.machine(),
        'cpus': os.cpu_count(), 'OPENBLAS_NUM_THREADS': os.environ.get('OPENBLAS_NUM_THREADS'),
        'time': time.strftime('%Y-%m-%d %H:%M:%S %Z'),
    }


class Run:
    """Calibration + machine load around a benchmark, and the JSON document it writes."""

    def __init__(self, name: str, args: Any) -> None:
        self.doc: dict[str, Any] = {'bench': name, 'args': vars(args), 'env': environment()}
        self.name = name

    def __enter__(self) -> 'Run':
        self.doc['calibration_us_before'] = calibration_us()
        self.load = MachineLoad().start()
        print(f'# {self.name}: calibration {self.doc["calibration_us_before"]:.0f} µs per '
              f'loop (perf_baselines.md: 695-703), load average {self.load.loadavg0:.2f}',
              flush=True)
        return self

    def __exit__(self, *exc: Any) -> None:
        busy = self.load.stop()
        self.doc['machine_busy_cores'] = busy
        self.doc['calibration_us_after'] = calibration_us()
        print(f'# calibration after {self.doc["calibration_us_after"]:.0f} µs; whole machine '
              f'busy {busy:.2f} of {os.cpu_count()} cores during the run '
              f'(load average {self.load.loadavg1:.2f})', flush=True)

    def write(self, path: Path | None) -> None:
        if path is None:
            return
        path = Path(path)
        tmp = path.with_suffix(path.suffix + '.tmp')
        tmp.write_text(json.dumps(self.doc, indent=1, default=str) + '\n')
        tmp.replace(path)
        print(f'# wrote {path}')
