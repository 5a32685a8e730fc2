# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Soak: the whole live graph at 4 IMUs × 1 kHz for ``--minutes``, sampled every ``--every`` s.

The graph of ``bench/bench_graph.py`` (the simulated rig at 1 kHz per IMU in its own process;
transmissibility, prediction, comfort, diagnosis and dashboard nodes, each as
``python -m wbv_ros.nodes.<name>``; the bare subscriber/probe), on a claimed ROS_DOMAIN_ID with
localhost discovery. Every ``--every`` seconds after the warm-up, one row:

* **RSS** [MB] of every node (``VmRSS`` of ``/proc/<pid>/status``) — a leak shows as a
  steady rise after the first minutes;
* **CPU** [% of one core] of the nodes in total (utime+stime from ``/proc/<pid>/stat``) over
  the interval;
* **loss**: published (the rig's counts) − received by the bare subscriber, the most of the 4
  IMU topics, cumulative (a few messages in flight at the sampling instant count as lost;
  the final row, taken after the rig has stopped, is exact);
* **latency** median of the predicted samples over the interval (platform stamp → received;
  ``added``: the bare subscriber's receipt of the platform sample → predicted received, i.e.
  without the rig's own lag, ``rig behind``, when the rig process cannot keep up);
* **estimate drift**: the transmissibility summary of the first channel (peak frequency,
  peak magnitude, mean coherence) and the comfort vector sum of the platform, as values and
  relative to the first row — a stationary rig must give stationary estimates.

    python bench/soak.py --minutes 30 [--every 60] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import tempfile
import time
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Run, table  # noqa: E402
from bench_graph import add_graph_args, finish_graph_args, Graph, node_counters, STREAMS  # noqa: E402,E501


def estimates(diag: dict[str, Any]) -> dict[str, float]:
    """Transmissibility summary of the first channel and the platform comfort vector sum."""
    out: dict[str, float] = {}
    summ = diag.get('summary') or {}
    if summ:
        name = sorted(summ)[0]
        out['channel'] = name  # type: ignore[assignment]
        for k in ('peak_frequency_hz', 'peak_magnitude', 'mean_coherence', 'n_averages'):
            out[k] = _num(summ[name].get(k))
    comf = diag.get('comfort') or {}
    for name, vals in comf.items():
        if name.endswith('platform') or name == 'platform':
            out['comfort_vector_sum'] = _num(vals.get('vector_sum'))
    return out


def _num(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    add_graph_args(ap)
    ap.add_argument('--minutes', type=float, default=30.0, help='soak duration [min]')
    ap.add_argument('--every', type=float, default=60.0, help='sampling period [s]')
    ap.add_argument('--warmup', type=float, default=20.0, help='[s] of rig before row 0')
    ap.add_argument('--json', type=Path, help='write every row here')
    args = ap.parse_args(argv)
    finish_graph_args(args)
    rows: list[dict[str, Any]] = []
    with Run('soak', args) as run, tempfile.TemporaryDirectory() as tmp:
        log_dir = Path(args.log_dir) if args.log_dir else Path(tmp)
        log_dir.mkdir(parents=True, exist_ok=True)
        g = Graph(args, log_dir)
        try:
            time.sleep(args.warmup)
            g.bare.json_line()
            t0 = time.monotonic()
            c_prev, w_prev = g.cpu(), t0
            end = t0 + args.minutes * 60.0
            k = 0
            while True:
                k += 1
                last = time.monotonic() + args.every >= end + 1e-6
                time.sleep(max(0.0, min(t0 + k * args.every, end) - time.monotonic()))
                c, w = g.cpu(), time.monotonic()
                pub = g.rig.json_line() or {}
                if last:  # the exact count once the rig has stopped (a starved rig is slow)
                    pub = g.rig.quit(timeout=60.0) or pub
                if last:
                    time.sleep(2.0)
                snap = g.bare.json_line() or {}
                published = pub.get('published', {})
                received = snap.get('received', {})
                loss = {s: published.get(s, 0) - received.get(s, 0) for s in STREAMS}
                cpu = {n: (c[n] - c_prev[n]) / (w - w_prev) for n in c}
                row = {'t_min': (w - t0) / 60.0,
                       'rss_mb': {n: ch.rss_mb() for n, ch in g.nodes.items()},
                       'cpu': cpu, 'nodes_cpu': sum(cpu[n] for n in g.nodes),
                       'published': published, 'received': received, 'loss': loss,
                       'latency_ms': snap.get('lat_predicted_ms', {}),
                       'added_latency_ms': snap.get('lat_added_ms', {}),
                       'rig_behind_s': pub.get('behind_s'),
                       'estimates': estimates(snap.get('diag', {})),
                       'counters': node_counters(snap.get('diag', {})),
                       'foreign_publishers': {k: v for k, v in snap.get('publishers', {}).items()
                                              if v and v != ['bench_rig']},
                       'dead': g.dead() if not last else [n for n in g.dead() if n != 'rig']}
                rows.append(row)
                c_prev, w_prev = c, w
                _print_row(row, rows[0], args)
                if last or row['dead']:
                    break
        finally:
            g.close()
        run.doc['rows'] = rows
    print(summary_table(rows, list(args.nodes)))
    first, lastrow = rows[0], rows[-1]
    growth = {n: lastrow['rss_mb'][n] - first['rss_mb'][n] for n in args.nodes}
    grown = ', '.join(f'{n} {v:+.1f}' for n, v in growth.items())
    print(f'RSS growth first → last row [MB]: {grown}')
    print(f'loss at the end (rig stopped): {lastrow["loss"]}; processes that died: '
          f'{lastrow["dead"] or "none"}')
    run.write(args.json)
    return 0


def _print_row(row: dict[str, Any], first: dict[str, Any], args: argparse.Namespace) -> None:
    e, e0 = row['estimates'], first['estimates']
    print(json.dumps({'t_min': round(row['t_min'], 2), 'nodes_cpu': round(row['nodes_cpu'], 3),
                      'rss_mb': {n: round(v, 1) for n, v in row['rss_mb'].items()},
                      'loss': row['loss'], 'latency_median_ms': row['latency_ms'].get('median'),
                      'added_latency_median_ms': row['added_latency_ms'].get('median'),
                      'rig_behind_s': row['rig_behind_s'],
                      'estimates': e,
                      'drift': {k: _drift(e.get(k), e0.get(k)) for k in e if k != 'channel'},
                      'dead': row['dead'], 'foreign_publishers': row['foreign_publishers']}),
          flush=True)


def _drift(v: Any, v0: Any) -> float:
    v, v0 = _num(v), _num(v0)
    return (v - v0) / abs(v0) if v0 else math.nan


def summary_table(rows: list[dict[str, Any]], nodes: list[str]) -> str:
    """Format the rows as a Markdown table."""
    head = ['t [min]', *(f'{n} RSS MB' for n in nodes), 'nodes CPU %', 'max loss',
            'latency med ms', 'added med ms', 'rig behind s', 'peak Hz', 'peak |H|',
            'coherence', 'comfort a_v']
    out = []
    e0 = rows[0]['estimates']
    for r in rows:
        e = r['estimates']
        lat = r['latency_ms'].get('median')
        add = r['added_latency_ms'].get('median')
        behind = r['rig_behind_s']

        def fmt(key: str, spec: str) -> str:
            v = _num(e.get(key))
            d = _drift(v, e0.get(key))
            return f'{v:{spec}} ({100 * d:+.1f} %)' if math.isfinite(d) else f'{v:{spec}}'
        out.append([f'{r["t_min"]:.1f}', *(f'{r["rss_mb"][n]:.1f}' for n in nodes),
                    f'{100 * r["nodes_cpu"]:.1f}', max(r['loss'].values()),
                    f'{lat:.2f}' if lat is not None else '-',
                    f'{add:.2f}' if add is not None else '-',
                    f'{behind:.3f}' if behind is not None else '-',
                    fmt('peak_frequency_hz', '.3f'),
                    fmt('peak_magnitude', '.3f'), fmt('mean_coherence', '.3f'),
                    fmt('comfort_vector_sum', '.3f')])
    return table(head, out)


if __name__ == '__main__':
    sys.exit(main())
