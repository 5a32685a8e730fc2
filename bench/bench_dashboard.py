# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
What the dashboard costs, in one run (issue 11, target).

The live graph at 4 IMUs × 1 kHz with and without ``dashboard_node`` and one connected
headless browser.

Processes on one host (Fast DDS, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``):

* **publisher**: bench_node's paced loop, 4 ``sensor_msgs/Imu`` topics at ``--rate`` Hz;
* **graph**: transmissibility (``fs_hz`` = rate), prediction (default model), comfort and
  diagnosis nodes, each ``python -m`` / ``main()`` with ``-r __ns:=/wbv``;
* window **A** (``--window`` s after ``--warmup``): the graph alone;
* then ``dashboard_node`` starts and a headless Chromium (Debian's, through Playwright) opens
  the page; after it has drawn data, window **B** of the same length.

CPU is utime+stime of each process (all threads) from ``/proc/<pid>/stat`` over each window;
the browser's is the sum over all its processes. On a busy machine the publisher gets a different
share of the CPU in each window, so every node's CPU is also taken per message it received
(the transmissibility node's ``received`` counters on ``/diagnostics``: the same topics for every
node; platform messages for the prediction node; rate from the first to the last report inside
the window). "The dashboard adds" = the dashboard process in B plus the prediction node's extra
cost per platform message in B over A times its message rate in B (its measured-vs-predicted trace
runs only while the dashboard listens). Target: ≤ 10 % of one core.
The trace's cost is also measured alone first (publisher + prediction node, ``--trace-window``):
the full graph saturates a 2-core box and hides a few per cent. The ratio compares the whole
server side (graph + dashboard) in B with the graph in A, per message. The browser is the client
(often on another machine); its CPU is shown, not counted.

    python bench/bench_dashboard.py [--window 20] [--json OUT]
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from typing import Any
import urllib.request

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import proc_cpu_s, Run, table, verdict  # noqa: E402
from bench_node import Reader, stop  # noqa: E402

TARGET_CORE_FRAC = 0.10
CHROMIUM = os.environ.get('WBV_CHROMIUM', '/usr/bin/chromium')
CHROMIUM_FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                  '--disable-background-networking', '--disable-component-update',
                  '--disable-sync']


def descendants(pid: int) -> list[int]:
    """``pid`` and every process below it (from /proc)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                text = f.read()
        except OSError:
            continue
        ppid = int(text[text.rindex(')') + 2:].split()[1])
        children.setdefault(ppid, []).append(int(entry))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(children.get(p, []))
    return out


def cpu_of(pids: list[int]) -> float:
    """Sum utime+stime [s] of the processes that still exist."""
    total = 0.0
    for p in pids:
        try:
            total += proc_cpu_s(p)
        except (OSError, ValueError, IndexError):
            pass
    return total


# Which /diagnostics statuses count a node's received messages (name prefix → 'received').
STREAMS = ('platform', 'head', 'sternum', 'pelvis')
# The transmissibility node's counters stand for all: every node subscribes to the same
# topics, and on a saturated machine the others' 1 s diagnostics timers fall far behind.
NODE_STATUS = {'transmissibility': ('/wbv/wbv_transmissibility: ', STREAMS),
               'prediction': ('/wbv/wbv_transmissibility: ', ('platform',)),
               'comfort': ('/wbv/wbv_transmissibility: ', STREAMS)}


class Counts:
    """The graph's ``received`` counters from /diagnostics, with arrival times."""

    def __init__(self) -> None:
        self.seen: dict[str, list[tuple[float, float]]] = {}
        self._stop = False
        self._thread: Any = None

    def start(self) -> None:
        import threading

        from diagnostic_msgs.msg import DiagnosticArray
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        rclpy.init()
        self.node = rclpy.create_node('bench_dashboard_probe')

        def on_diag(msg: Any) -> None:
            now = time.monotonic()
            for st in msg.status:
                for kv in st.values:
                    if kv.key == 'received':
                        self.seen.setdefault(st.name, []).append((now, float(kv.value)))
        self.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 100)
        ex = SingleThreadedExecutor()
        ex.add_node(self.node)

        def spin() -> None:
            while not self._stop:
                ex.spin_once(timeout_sec=0.1)
        self._thread = threading.Thread(target=spin, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        import rclpy
        self._stop = True
        if self._thread is not None:
            self._thread.join(2)
            self.node.destroy_node()
            rclpy.try_shutdown()

    def subscribe_trace(self) -> None:
        """Listen to the prediction node's trace (what the dashboard does)."""
        from std_msgs.msg import Float64MultiArray
        self.traces = 0

        def on_trace(msg: Any) -> None:
            self.traces += 1
        self.trace_sub = self.node.create_subscription(Float64MultiArray, '/wbv/predicted/trace',
                                                       on_trace, 10)

    def rate(self, node: str, t0: float, t1: float,
             status: tuple[str, tuple[str, ...]] | None = None) -> float:
        """Messages per second the node received between t0 and t1 (sum of its streams)."""
        prefix, names = status or NODE_STATUS[node]
        total = 0.0
        for name in names:
            pts = [p for p in self.seen.get(prefix + name, []) if t0 <= p[0] <= t1]
            if len(pts) >= 2 and pts[-1][0] > pts[0][0]:
                total += (pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0])
        return total


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def trace_part(args: argparse.Namespace, spawn: Any, procs: dict[str, subprocess.Popen],
               readers: dict[str, Reader], counts: Counts, py: str) -> dict[str, Any]:
    """
    Measure the prediction node's trace cost alone.

    Publisher + prediction node, CPU per platform
    message without (A0) and with a subscriber on ``predicted/trace``: every segment measured
    (B0, ``trace_segments`` = '') and only the one a page shows (C0, ``trace_segments`` =
    head, what the dashboard sets).

    Isolated because the full graph saturates a 2-core machine, which hides a few per cent.
    """
    spawn('prediction', [py, '-m', 'wbv_ros.nodes.prediction', '--ros-args', '-r',
                         '__ns:=/wbv'])
    spawn('publisher', [py, str(Path(__file__).parent / 'bench_node.py'), '_pub', '--rate',
                        str(args.rate), '--duration', str(args.warmup + 2 * args.window + 60),
                        '--subscribers', '0', '--wait', '90'], stdout=True)
    status = ('/wbv/wbv_prediction: ', ('model',))
    deadline = time.monotonic() + 100
    while not counts.seen.get(status[0] + 'model') or \
            counts.seen[status[0] + 'model'][-1][1] <= 0:
        if time.monotonic() > deadline:
            raise RuntimeError('prediction node received nothing')
        time.sleep(0.2)
    time.sleep(args.warmup)
    out: dict[str, Any] = {}
    for name in ('A0', 'B0', 'C0'):
        if name == 'B0':
            counts.subscribe_trace()
            time.sleep(3.0)  # the node notices the subscriber at its next trace period
        if name == 'C0':
            from rclpy.parameter import Parameter
            from rclpy.parameter_client import AsyncParameterClient
            client = AsyncParameterClient(counts.node, '/wbv/wbv_prediction')
            client.wait_for_services(10.0)
            fut = client.set_parameters([Parameter('trace_segments', value='head')])
            deadline = time.monotonic() + 10
            while not fut.done() and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(3.0)
        pid = procs['prediction'].pid
        c0, t0 = proc_cpu_s(pid), time.monotonic()
        time.sleep(args.window)
        c1, t1 = proc_cpu_s(pid), time.monotonic()
        rate = counts.rate('prediction', t0, t1, status)
        out[name] = {'cpu': (c1 - c0) / (t1 - t0), 'msgs_per_s': rate,
                     'us_per_msg': (c1 - c0) / (t1 - t0) / rate * 1e6 if rate else math.nan}
        print(f'# trace part {name}: {out[name]}', flush=True)
    out['traces_received'] = counts.traces
    for k in ('B0', 'C0'):
        out[f'cost_{k}'] = max(out[k]['us_per_msg'] - out['A0']['us_per_msg'], 0.0) * 1e-6 \
            * out[k]['msgs_per_s']
    out['cost'] = out['cost_C0']  # what the dashboard asks for
    counts.node.destroy_subscription(counts.trace_sub)
    for name in ('publisher', 'prediction'):
        stop(procs.pop(name))
    readers.pop('publisher', None)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--window', type=float, default=20.0, help='each measuring window [s]')
    ap.add_argument('--warmup', type=float, default=8.0, help='[s] before window A')
    ap.add_argument('--rate', type=float, default=1000.0, help='per-IMU rate [Hz]')
    ap.add_argument('--domain-id', type=int, default=int(os.environ.get('BENCH_DOMAIN_ID', 72)))
    ap.add_argument('--trace-window', type=float, default=10.0,
                    help='windows of the isolated trace-cost part [s] (0 = skip it)')
    ap.add_argument('--keep-logs', action='store_true')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    log_dir = Path(tempfile.mkdtemp(prefix='wbv-bench-dashboard-'))
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id), ROS_LOG_DIR=str(log_dir),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    py = sys.executable
    ns = ['-r', '__ns:=/wbv']
    graph_cmds = {
        'transmissibility': [py, '-m', 'wbv_ros.nodes.transmissibility', '--ros-args', *ns,
                             '-p', f'fs_hz:={args.rate:.1f}'],
        'prediction': [py, '-m', 'wbv_ros.nodes.prediction', '--ros-args', *ns],
        'comfort': [py, '-m', 'wbv_ros.nodes.comfort', '--ros-args', *ns],
        'diagnosis': [py, '-c', 'from wbv_ros.nodes.diagnosis import main; main()',
                      '--ros-args', *ns, '-p', 'nperseg:=1024'],
    }
    port = free_port()
    # The publisher runs long enough for a slow dashboard/browser start; it is stopped at the end.
    total = args.warmup + 2 * args.window + 240.0
    procs: dict[str, subprocess.Popen] = {}
    readers: dict[str, Reader] = {}

    def spawn(name: str, cmd: list[str], stdout: bool = False) -> None:
        procs[name] = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL,
                                       stdout=subprocess.PIPE if stdout else subprocess.DEVNULL,
                                       stderr=open(log_dir / f'{name}.err', 'w'), text=True)
        if stdout:
            readers[name] = Reader(procs[name])

    res: dict[str, Any] = {}
    os.environ.update(ROS_DOMAIN_ID=str(args.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                      ROS_LOG_DIR=str(log_dir))
    counts = Counts()
    with Run('bench_dashboard', args) as run:
        pw = browser = None
        try:
            counts.start()
            if args.trace_window > 0:
                window_s = args.window
                args.window = args.trace_window
                res['trace'] = trace_part(args, spawn, procs, readers, counts, py)
                args.window = window_s
            for name, cmd in graph_cmds.items():
                spawn(name, cmd)
            spawn('publisher', [py, str(Path(__file__).parent / 'bench_node.py'), '_pub',
                                '--rate', str(args.rate), '--duration', str(total),
                                '--subscribers', '2', '--wait', '90'], stdout=True)
            deadline = time.monotonic() + 100
            while readers['publisher'].find('START') is None:
                if procs['publisher'].poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f'publisher did not start: '
                                       f'{readers["publisher"].lines}; logs in {log_dir}')
                time.sleep(0.1)
            time.sleep(args.warmup)
            graph = list(procs)

            def window() -> dict[str, float]:
                pids = {k: [procs[k].pid] for k in procs}
                if browser is not None:
                    pids['browser'] = descendants(browser_pid)
                c0 = {k: cpu_of(v) for k, v in pids.items()}
                t0 = time.monotonic()
                time.sleep(args.window)
                t1 = time.monotonic()
                out = {k: (cpu_of(v) - c0[k]) / (t1 - t0) for k, v in pids.items()}
                for k in NODE_STATUS:
                    out[f'{k}_msgs_per_s'] = counts.rate(k, t0, t1)
                return out
            print(f'# publishing; window A after {args.warmup:g} s', flush=True)
            res['A'] = window()
            print(f'# window A (graph alone): {res["A"]}', flush=True)

            spawn('dashboard', [py, '-m', 'wbv_ros.nodes.dashboard', '--ros-args',
                                '-p', f'port:={port}'])
            url = f'http://127.0.0.1:{port}/'
            deadline = time.monotonic() + 60
            while True:
                try:
                    urllib.request.urlopen(url, timeout=2).read()
                    break
                except OSError:
                    if time.monotonic() > deadline or procs['dashboard'].poll() is not None:
                        raise RuntimeError(f'dashboard did not serve {url}; logs in {log_dir}')
                    time.sleep(0.2)
            from playwright.sync_api import sync_playwright
            pw = sync_playwright().start()
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                         args=CHROMIUM_FLAGS)
            # Playwright's driver (a node process) is this process's child; Chromium is its.
            browser_pid = [p for p in descendants(os.getpid())
                           if p != os.getpid() and p not in {q.pid for q in procs.values()}][0]
            page = browser.new_page(viewport={'width': 1280, 'height': 1000})
            page.goto(url)
            t_open = time.monotonic()
            try:
                page.wait_for_function('() => window.wbv && window.wbv.state && '
                                       'window.wbv.state.spectra.ready && '
                                       'window.wbv.state.comfort.ready && window.wbv.polls > 3',
                                       timeout=60_000)
            except Exception:  # noqa: BLE001 -- measure anyway, say what the page had
                pass
            shown = page.evaluate('() => window.wbv && window.wbv.state ? {'
                                  'spectra: window.wbv.state.spectra.ready, '
                                  'comfort: window.wbv.state.comfort.ready, '
                                  'trace: window.wbv.state.trace.ready, '
                                  'polls: window.wbv.polls} : null')
            res['page_before_B'] = shown
            health = page.evaluate('() => (window.wbv.state.health || []).map('
                                   's => `${s.name}: ${s.message}`)')
            print('# /diagnostics as the page shows it:\n#   ' + '\n#   '.join(health),
                  flush=True)
            dead = [k for k, p in procs.items() if p.poll() is not None]
            res['dead_before_B'] = dead
            print(f'# page after {time.monotonic() - t_open:.1f} s: {shown}; processes ended: '
                  f'{dead or "none"}', flush=True)
            res['B'] = window()
            res['polls_in_B'] = page.evaluate('window.wbv.polls')
            print(f'# window B (graph + dashboard + browser): {res["B"]}', flush=True)
        finally:
            if browser is not None:
                browser.close()
            if pw is not None:
                pw.stop()
            counts.stop()
            for p in procs.values():
                stop(p)
            if args.keep_logs:
                print(f'# logs in {log_dir}')
            else:
                shutil.rmtree(log_dir, ignore_errors=True)
    a, b = res['A'], res['B']

    def per_msg(w: dict[str, float], k: str) -> float:
        r = w.get(f'{k}_msgs_per_s', 0.0)
        return w[k] / r * 1e6 if r > 0 else float('nan')
    rows = []
    for name in [*graph, 'dashboard', 'browser']:
        ca, cb = a.get(name), b.get(name)
        pm = [f'{per_msg(w, name):.1f}' if name in NODE_STATUS else '-' for w in (a, b)]
        rates = [f"{w.get(f'{name}_msgs_per_s', 0):.0f}" if name in NODE_STATUS else '-'
                 for w in (a, b)]
        rows.append([name, '-' if ca is None else f'{100 * ca:.1f}',
                     '-' if cb is None else f'{100 * cb:.1f}', f'{rates[0]} / {rates[1]}',
                     f'{pm[0]} / {pm[1]}'])
    graph_a = sum(a[k] for k in graph)
    graph_b = sum(b[k] for k in graph)
    trace_in_graph = max(per_msg(b, 'prediction') - per_msg(a, 'prediction'), 0.0) * 1e-6 \
        * b['prediction_msgs_per_s']
    trace = res['trace']['cost'] if 'trace' in res else trace_in_graph
    added = b['dashboard'] + trace
    # Per message: the graph's CPU in B scaled to A's platform rate, plus the dashboard.
    scale = a['prediction_msgs_per_s'] / b['prediction_msgs_per_s'] \
        if b['prediction_msgs_per_s'] > 0 else float('nan')
    ratio = (graph_b * scale + b['dashboard']) / graph_a
    rows.append(['graph total', f'{100 * graph_a:.1f}', f'{100 * graph_b:.1f}', '', ''])
    print()
    print(f'4 Imu topics x {args.rate:g} Hz; windows of {args.window:g} s; CPU = utime+stime / '
          'wall, % of one core; A = graph alone, B = graph + dashboard_node + one headless '
          'Chromium on the page; msg/s and µs/msg from each node\'s received counters on '
          '/diagnostics (A / B)')
    print(table(['process', 'A: CPU %', 'B: CPU %', 'msg/s A / B', 'µs/msg A / B'], rows))
    print(f'dashboard adds {100 * added:.1f} % of a core (dashboard process '
          f'{100 * b["dashboard"]:.1f} % + prediction trace {100 * trace:.1f} % measured alone; '
          f'in the saturated graph {100 * trace_in_graph:.1f} %): target <= '
          f'{100 * TARGET_CORE_FRAC:g} % -> {verdict(added <= TARGET_CORE_FRAC)}; '
          f'server side B / graph A (per platform message) = {ratio:.3f}; browser (client, not '
          f'counted) {100 * b.get("browser", float("nan")):.1f} %; page before B '
          f'{res.get("page_before_B")}')
    if 'trace' in res:
        t = res['trace']
        print(f"prediction node alone (publisher + node), µs per platform message: no trace "
              f"{t['A0']['us_per_msg']:.0f}, trace of every segment {t['B0']['us_per_msg']:.0f} "
              f"(+{100 * t['cost_B0']:.1f} % of a core), trace of the page's segment "
              f"{t['C0']['us_per_msg']:.0f} (+{100 * t['cost_C0']:.1f} %); "
              f"{t['traces_received']} trace messages received")
    run.doc['results'] = {**res, 'added_core_frac': added, 'ratio': ratio}
    run.doc['target_core_frac'] = TARGET_CORE_FRAC
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
