# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
A live node vs a bare rclpy subscriber, across processes (issue 2, benchmark 2; issue 14).

``--node transmissibility`` (default) runs the transmissibility node on 4 IMU topics;
``--node prediction`` runs the prediction node (``--model``, default the 34-state
``supine_3d_litter``, at its default ``latency_s``) on the platform IMU alone, or with
``--trace`` on all 4 with a trace listener (what the dashboard makes it do: the body IMUs are
subscribed while ``predicted/trace`` has a subscriber). For the prediction node the probe
subscribes to every predicted topic (like the comfort node) and its latency is
``predicted/<first segment>`` receive time - platform ``header.stamp``; "msg" in the µs/msg
columns is an input IMU message; its target is ≤ 10 % of a core (issue 14).

Four processes on one host (Fast DDS, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``):

* **publisher**: a paced Python loop publishing 4 ``sensor_msgs/Imu`` topics (platform, head,
  sternum, pelvis) at ``--rate`` Hz each, ``header.stamp`` = time of publish, synthetic
  accelerations (band-limited platform noise, resonant body responses, gravity on z);
* **node**: the real node, ``python -m wbv_ros.nodes.transmissibility --executor E --ros-args
  -p fs_hz:=RATE -p publish_period_s:=...``;
* **bare**: a bare rclpy subscriber on the same 4 topics with the same QoS (the node's
  ``IMU_QOS``) and the same executor (``make_executor(E)``); its callback only counts;
* **probe** (this process): subscribes to ``/wbv/transmissibility/summary`` (latency =
  receive time − ``header.stamp``, nothing subtracted) and ``/diagnostics`` (the node's
  ``received`` per stream).

Node and bare run at the same time on the same messages. CPU is utime+stime of each process
(all threads, DDS included) from ``/proc/<pid>/stat`` over the window after a warm-up. Messages
in the window: each process's own per-stream count, snapshotted at the window edges (the
driver writes a line to the child's stdin; a thread there prints the counters). For the node
that is the aligner's ``received`` plus the samples still buffered by the callbacks, the
figure it reports on /diagnostics. Loss over the whole run: published − received, from the
counts after the publisher has finished.

Targets: no loss; node ≤ 50 % of one core; node CPU per message ≤ 1.3 × bare; median latency
≤ 2 ms.

    python bench/bench_node.py [--quick] [--executor events,single] [--json OUT]
    python bench/bench_node.py --node prediction [--trace] [--window 20] [--executor events]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import proc_cpu_s, Run, table, verdict  # noqa: E402

STREAMS = ('platform', 'head', 'sternum', 'pelvis')
TOPICS = {'platform': '/wbv/platform/imu', **{s: f'/wbv/body/{s}/imu' for s in STREAMS[1:]}}
SUMMARY = '/wbv/transmissibility/summary'
TARGETS = {'cpu_frac': 0.50, 'ratio': 1.3, 'latency_median_ms': 2.0}
# The prediction node (issue 14): ≤ 10 % of a core; the latency bound is the graph's 5 ms.
PREDICTION_TARGETS = {'cpu_frac': 0.10, 'ratio': math.inf, 'latency_median_ms': 5.0}
TRACE = '/wbv/predicted/trace'


def serve_snapshots(snapshot: Any) -> None:
    """
    Print ``snapshot()`` as one JSON line for every line read from stdin (a daemon thread).

    A thread, not a signal handler: ``EventsExecutor.spin()`` runs in C++ and Python signal
    handlers only run when the main thread next executes Python code.
    """
    def loop() -> None:
        for _ in sys.stdin:
            print(json.dumps(snapshot()), flush=True)

    threading.Thread(target=loop, daemon=True).start()


def _spin_for() -> Any:
    """``runtime.spin_for``; ``spin_once`` with a tree from before it (a before/after run)."""
    try:
        from wbv_ros.nodes.runtime import spin_for
        return spin_for
    except ImportError:
        return lambda ex, timeout: ex.spin_once(timeout_sec=timeout)


# -- child: publisher ---------------------------------------------------------------------------
def child_pub(args: argparse.Namespace) -> int:
    import numpy as np
    import rclpy
    from sensor_msgs.msg import Imu
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_spectral import make_record
    from wbv_ros.nodes.runtime import IMU_QOS

    rate = args.rate
    n = int(math.ceil(args.duration * rate)) + 1
    u, y = make_record(rate, min(args.duration, 120.0) + 1.0, seed=7)
    data = np.concatenate([u, y], axis=0)  # (12, m) platform, head, sternum, pelvis
    data[2::3] += 9.81
    streams = args.streams.split(',')
    rows = [data[3 * STREAMS.index(s):3 * STREAMS.index(s) + 3].T.tolist() for s in streams]
    m = data.shape[1]
    rclpy.init()
    node = rclpy.create_node('bench_imu_publisher')
    pubs, msgs = [], []
    for s in streams:
        pubs.append(node.create_publisher(Imu, TOPICS[s], IMU_QOS))
        msg = Imu()
        msg.header.frame_id = f'{s}_imu'
        msg.orientation_covariance[0] = -1.0
        msgs.append(msg)
    deadline = time.monotonic() + args.wait
    while any(p.get_subscription_count() < args.subscribers for p in pubs):
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'subscribers not matched',
                              'counts': [p.get_subscription_count() for p in pubs]}),
                  flush=True)
            return 3
        time.sleep(0.05)
    time.sleep(1.0)  # let the readers finish matching
    print('START', time.monotonic(), flush=True)
    period = 1.0 / rate
    due = args.stamp == 'due'
    period_ns = round(1e9 / rate)
    t_start = time.monotonic()
    t_wall0 = time.time_ns()
    sent = 0
    late_max = 0.0
    time_ns = time.time_ns
    for k in range(n):
        t_due = t_start + k * period
        now = time.monotonic()
        if now < t_due:
            wait = t_due - now
            if wait > 0.0003:
                time.sleep(wait - 0.0002)
            while time.monotonic() < t_due:
                pass
        else:
            late_max = max(late_max, now - t_due)
        j = k % m
        t_stamp = t_wall0 + k * period_ns
        for i in range(len(streams)):
            msg = msgs[i]
            # 'due': the sampling instant of a driver's clock (the prediction node sees a
            # regular stream); 'publish': the time of publish (latency from the publish call).
            t = t_stamp if due else time_ns()
            st = msg.header.stamp
            st.sec, st.nanosec = divmod(t, 1_000_000_000)
            a = msg.linear_acceleration
            a.x, a.y, a.z = rows[i][j]
            pubs[i].publish(msg)
        sent += 1
    elapsed = time.monotonic() - t_start
    print(json.dumps({'published_per_topic': sent, 'elapsed_s': elapsed,
                      'late_max_s': late_max}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


# -- child: bare subscriber ---------------------------------------------------------------------
def child_bare(args: argparse.Namespace) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import Imu

    from wbv_ros.nodes.runtime import IMU_QOS, make_executor
    spin_for = _spin_for()

    streams = args.streams.split(',')
    counts = [0] * len(streams)
    serve_snapshots(lambda: {'t': time.monotonic(), 'received': dict(zip(streams, counts))})
    rclpy.init()
    node = rclpy.create_node('bench_bare_subscriber')

    def make_cb(i: int) -> Any:
        def cb(msg: Imu) -> None:
            counts[i] += 1
        return cb

    # --raw: the serialized message (what the prediction node takes), else an Imu object.
    subs = [node.create_subscription(Imu, TOPICS[s], make_cb(i), IMU_QOS, raw=args.raw)
            for i, s in enumerate(streams)]
    executor = make_executor(args.executor)
    executor.add_node(node)
    print('READY', type(executor).__name__, flush=True)
    try:
        # Driven like the node (spin_node): spin_for in a loop.
        while rclpy.ok():
            spin_for(executor, 0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        del subs
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


# -- child: the node ------------------------------------------------------------------------------
def child_node(argv: list[str]) -> int:
    """
    Run the real node through ``spin_node`` (what ``main()`` runs), plus a counter snapshot hook.

    On a line on stdin it prints its per-stream 'received' count (the aligner's counter plus
    samples the callbacks buffered but not yet pushed) as one JSON line: the node publishes the
    same counters on /diagnostics, but only from a timer, and timers do not fire under
    ``EventsExecutor.spin()`` with these rclpy wheels (see bench/README.md).
    """
    from wbv_ros.nodes import transmissibility as T

    holder: list[Any] = []

    def factory() -> Any:
        holder.append(T.TransmissibilityNode())
        return holder[0]

    def snapshot() -> dict[str, Any]:
        if not holder:
            return {}
        n = holder[0]
        h = n.pipeline.health()
        rec = {s: int(c['received']) + len(n._buf.get(s, ())) for s, c in h['streams'].items()}
        return {'t': time.monotonic(), 'received': rec, 'updates': n.updates,
                'counters': h['streams'], 'n_segments': h['n_segments']}

    serve_snapshots(snapshot)
    return T.spin_node(factory, ['transmissibility_node'] + argv, 'bench node')


def child_prediction(argv: list[str]) -> int:
    """
    Run the real prediction node through ``spin_node`` plus a counter snapshot hook.

    'received' per stream: the predictor's received count plus the platform samples still
    buffered; with a trace, the body messages the trace buffered since its last period are
    not counted (they are cleared every ``trace_period_s``), so only the platform count is
    exact and the body counts come from the bare subscriber.
    """
    from wbv_ros.nodes import prediction as P

    holder: list[Any] = []

    def factory() -> Any:
        holder.append(P.PredictionNode())
        return holder[0]

    def snapshot() -> dict[str, Any]:
        if not holder:
            return {}
        n = holder[0]
        c = n.predictor.counters
        rec = {'platform': int(c.received) + len(n._buf)}
        return {'t': time.monotonic(), 'received': rec, 'updates': n.published,
                'counters': {'platform': c.as_dict()}, 'trace': n._trace is not None}

    serve_snapshots(snapshot)
    return P.spin_node(factory, ['prediction_node'] + argv, 'bench prediction node')


# -- driver -------------------------------------------------------------------------------------
class Reader(threading.Thread):
    """Collects a child's stdout lines."""

    def __init__(self, proc: subprocess.Popen) -> None:
        super().__init__(daemon=True)
        self.proc = proc
        self.lines: list[str] = []
        self.start()

    def run(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def find(self, prefix: str) -> str | None:
        for line in self.lines:
            if line.startswith(prefix):
                return line
        return None

    def last_json(self) -> dict[str, Any] | None:
        for line in reversed(self.lines):
            if line.startswith('{'):
                try:
                    return json.loads(line)
                except ValueError:
                    pass
        return None


def stop(proc: subprocess.Popen, timeout: float = 3.0) -> None:
    """SIGINT, then SIGKILL, of one child by its pid."""
    if proc.poll() is not None:
        return
    try:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def percentile(values: list[float], q: float) -> float:
    if not values:
        return math.nan
    v = sorted(values)
    k = (len(v) - 1) * q
    lo = int(math.floor(k))
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def run_once(args: argparse.Namespace, executor: str, log_dir: Path) -> dict[str, Any]:
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64MultiArray

    from wbv_ros.nodes.messages import imu_sample
    from wbv_ros.nodes.runtime import IMU_QOS, make_executor
    spin_for = _spin_for()

    predicting = args.node == 'prediction'
    streams = list(STREAMS) if not predicting or args.trace else ['platform']
    segments: tuple[str, ...] = ()
    if predicting:
        from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params
        vals = {p.name: p.default for p in PREDICTION_PARAMS}
        vals['model'] = args.model
        segments = predictor_from_params(vals).segments

    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=str(log_dir),
               PYTHONUNBUFFERED='1')
    me = [sys.executable, str(Path(__file__).resolve())]
    total = args.warmup + args.window + args.tail
    procs: dict[str, subprocess.Popen] = {}
    readers: dict[str, Reader] = {}

    def spawn(name: str, cmd: list[str]) -> None:
        procs[name] = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                       stdin=subprocess.PIPE,
                                       stderr=open(log_dir / f'{name}.err', 'w'), text=True)
        readers[name] = Reader(procs[name])

    def poke(*names: str) -> None:
        for name in names:
            stdin = procs[name].stdin
            assert stdin is not None
            stdin.write('\n')
            stdin.flush()

    os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_LOG_DIR'] = str(log_dir)
    rclpy.init()
    probe = rclpy.create_node('bench_probe')
    lat_ms: list[tuple[float, float]] = []
    diag: dict[str, list[tuple[float, int]]] = {s: [] for s in STREAMS}
    predicted: dict[str, int] = {s: 0 for s in segments}
    traces = [0]
    last_diag: dict[str, dict[str, str]] = {}

    def on_summary(msg: DiagnosticArray) -> None:
        t = time.time_ns()
        st = msg.header.stamp
        lat_ms.append((time.monotonic(), (t - (st.sec * 1_000_000_000 + st.nanosec)) / 1e6))

    def on_diag(msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            name = status.name.rsplit(': ', 1)[-1]
            if name in diag:
                kv = {v.key: v.value for v in status.values}
                last_diag[name] = kv
                diag[name].append((now, int(kv.get('received', '0'))))

    def on_predicted(seg: str) -> Any:
        first = seg == segments[0]

        def cb(raw: bytes) -> None:
            predicted[seg] += 1
            if first:
                t = time.time_ns()
                lat_ms.append((time.monotonic(), (t - imu_sample(raw)[0]) / 1e6))
        return cb

    for seg in segments:  # every predicted topic, like the comfort node
        probe.create_subscription(Imu, f'/wbv/predicted/{seg}/imu', on_predicted(seg),
                                  IMU_QOS, raw=True)
    if predicting and args.trace:  # a trace listener, like the dashboard
        probe.create_subscription(Float64MultiArray, TRACE,
                                  lambda m: traces.__setitem__(0, traces[0] + 1), 10)
    probe.create_subscription(DiagnosticArray, SUMMARY, on_summary, QoSProfile(depth=10))
    probe.create_subscription(DiagnosticArray, '/diagnostics', on_diag, QoSProfile(depth=10))
    # The probe takes 3000 predicted msg/s in the prediction case: the cheaper executor.
    ex = make_executor('events') if predicting else SingleThreadedExecutor()
    ex.add_node(probe)

    def spin_until(t_end: float) -> None:
        while time.monotonic() < t_end:
            spin_for(ex, min(0.05, max(0.0, t_end - time.monotonic())))

    out: dict[str, Any] = {'executor': executor}
    try:
        if predicting:
            node_cmd = me + ['_prediction', '--executor', executor, '--ros-args',
                             '-p', f'model:={args.model}']
            if args.latency_s is not None:
                node_cmd += ['-p', f'latency_s:={float(args.latency_s)!r}']
        else:
            node_cmd = me + ['_node', '--executor', executor, '--ros-args',
                             '-p', f'fs_hz:={args.rate:.1f}',
                             '-p', f'publish_period_s:={args.publish_period}']
        spawn('node', node_cmd)
        bare_cmd = me + ['_bare', '--executor', executor, '--streams', ','.join(streams)]
        spawn('bare', bare_cmd + (['--raw'] if predicting else []))
        spawn('pub', me + ['_pub', '--rate', str(args.rate), '--duration', str(total),
                           '--subscribers', '2', '--wait', '30',
                           '--streams', ','.join(streams),
                           '--stamp', 'due' if predicting else 'publish'])
        deadline = time.monotonic() + 40
        while readers['pub'].find('START') is None:
            if procs['pub'].poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'publisher did not start: {readers["pub"].lines}; see '
                                   f'{log_dir}')
            spin_for(ex, 0.05)
        t_start = float(readers['pub'].find('START').split()[1])  # type: ignore[union-attr]
        spin_until(t_start + args.warmup)
        pids = {k: procs[k].pid for k in ('node', 'bare', 'pub')}
        t0 = time.monotonic()
        c0 = {k: proc_cpu_s(p) for k, p in pids.items()}
        poke('bare', 'node')
        spin_until(t0 + args.window)
        t1 = time.monotonic()
        c1 = {k: proc_cpu_s(p) for k, p in pids.items()}
        poke('bare', 'node')
        wall = t1 - t0
        # Let the publisher finish, then collect the final counters (two diagnostics periods).
        try:
            while procs['pub'].poll() is None and time.monotonic() < t_start + total + 10:
                spin_for(ex, 0.05)
        finally:
            stop(procs['pub'])
        spin_until(time.monotonic() + 2.5)
        poke('bare', 'node')
        spin_until(time.monotonic() + 0.5)
        readers['pub'].join(2)
        pub = readers['pub'].last_json() or {}
        published = int(pub.get('published_per_topic', 0))

        snaps = {}
        for name in ('node', 'bare'):
            snaps[name] = [json.loads(x) for x in readers[name].lines if x.startswith('{')]
            if len(snaps[name]) < 3:
                raise RuntimeError(f'{name} gave {len(snaps[name])} of 3 counter snapshots; '
                                   f'see {log_dir} (--keep-logs)')
        node_snaps = snaps['node']

        def in_window(name: str) -> int:
            a, b = snaps[name][0]['received'], snaps[name][1]['received']
            return sum(b.values()) - sum(a.values())
        node_win, bare_win = in_window('node'), in_window('bare')
        # The prediction node counts its platform stream only (the trace's body messages are
        # consumed every trace period): loss per stream where the node counts it.
        node_recv = {s: int(node_snaps[-1]['received'][s]) for s in streams
                     if s in node_snaps[-1]['received']}
        bare_recv = {s: int(snaps['bare'][-1]['received'].get(s, 0)) for s in streams}
        if predicting:
            # Node "messages in the window": every input message the bare one got there.
            node_win = bare_win if args.trace else node_win
        lat = [v for t, v in lat_ms if t0 <= t <= t1]
        res = {
            'executor': executor, 'bare_executor': readers['bare'].find('READY'),
            'window_s': wall, 'published_per_topic': published,
            'offered_msgs_per_s': len(streams) * args.rate,
            'pub_late_max_s': pub.get('late_max_s'),
            'node_cpu_frac': (c1['node'] - c0['node']) / wall,
            'bare_cpu_frac': (c1['bare'] - c0['bare']) / wall,
            'pub_cpu_frac': (c1['pub'] - c0['pub']) / wall,
            'node_msgs_window': node_win, 'bare_msgs_window': bare_win,
            'node_received': node_recv, 'bare_received': bare_recv,
            'node_lost': sum(published - v for v in node_recv.values()),
            'bare_lost': sum(published - v for v in bare_recv.values()),
            'latency_ms': lat, 'latency_all_ms': [v for _, v in lat_ms],
            'node_counters': node_snaps[-1]['counters'], 'node_updates':
                node_snaps[-1]['updates'], 'diagnostics_msgs_seen': len(diag['platform']),
            'predicted_received': dict(predicted), 'trace_msgs': traces[0],
            'node_trace_active': node_snaps[-1].get('trace'),
        }
        res['node_us_per_msg'] = (c1['node'] - c0['node']) / node_win * 1e6 if node_win else \
            math.nan
        res['bare_us_per_msg'] = (c1['bare'] - c0['bare']) / bare_win * 1e6 if bare_win else \
            math.nan
        res['ratio'] = res['node_us_per_msg'] / res['bare_us_per_msg']
        res['latency_median_ms'] = percentile(lat, 0.5)
        res['latency_p99_ms'] = percentile(lat, 0.99)
        out = res
    finally:
        for name in ('pub', 'bare', 'node'):
            if name in procs:
                stop(procs[name])
        ex.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown()
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == '_node':
        return child_node(argv[1:])
    if argv and argv[0] == '_prediction':
        return child_prediction(argv[1:])
    if argv and argv[0] in ('_pub', '_bare'):
        ap = argparse.ArgumentParser()
        ap.add_argument('--rate', type=float, default=1000.0)
        ap.add_argument('--duration', type=float, default=10.0)
        ap.add_argument('--subscribers', type=int, default=2)
        ap.add_argument('--wait', type=float, default=30.0)
        ap.add_argument('--executor', default='events')
        ap.add_argument('--streams', default=','.join(STREAMS))
        ap.add_argument('--raw', action='store_true')
        ap.add_argument('--stamp', choices=('publish', 'due'), default='publish')
        a = ap.parse_args(argv[1:])
        return child_pub(a) if argv[0] == '_pub' else child_bare(a)

    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='10 s window instead of 60 s')
    ap.add_argument('--window', type=float, default=None, help='measuring window [s]')
    ap.add_argument('--warmup', type=float, default=5.0, help='[s] before the window')
    ap.add_argument('--tail', type=float, default=1.0, help='[s] published after the window')
    ap.add_argument('--rate', type=float, default=1000.0, help='per-IMU rate [Hz]')
    ap.add_argument('--executor', default='events',
                    help="comma list of 'events' and/or 'single' (node and bare alike)")
    ap.add_argument('--publish-period', type=float, default=0.5,
                    help="node's publish_period_s (its default 0.5)")
    ap.add_argument('--node', choices=('transmissibility', 'prediction'),
                    default='transmissibility', help='the node measured')
    ap.add_argument('--model', default='supine_3d_litter', help='prediction model')
    ap.add_argument('--latency-s', type=float, default=None,
                    help="the prediction node's latency_s (default: the node's default)")
    ap.add_argument('--trace', action='store_true',
                    help='prediction: also the 3 body IMUs and a trace listener (the dashboard)')
    ap.add_argument('--domain-id', type=int, default=os.environ.get('BENCH_DOMAIN_ID'),
                    help="ROS_DOMAIN_ID (default: claimed from the tests' allocator)")
    ap.add_argument('--keep-logs', action='store_true')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    if args.window is None:
        args.window = 10.0 if args.quick else 60.0
    if args.domain_id is None:  # a free domain, held by this process for the run
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
        from conftest import claim_domains
        args.domain_id = claim_domains(1)
    args.domain_id = int(args.domain_id)
    log_dir = Path(tempfile.mkdtemp(prefix='wbv-bench-node-'))
    rows, results = [], []
    targets = PREDICTION_TARGETS if args.node == 'prediction' else TARGETS
    try:
        with Run('bench_node', args) as run:
            for executor in args.executor.split(','):
                r = run_once(args, executor.strip(), log_dir)
                results.append(r)
                ok_loss = r['node_lost'] == 0 and r['bare_lost'] == 0
                rows.append([
                    r['executor'], f"{r['offered_msgs_per_s']:g}", f"{r['window_s']:.1f}",
                    f"{r['node_msgs_window'] / r['window_s']:.0f} / "
                    f"{r['bare_msgs_window'] / r['window_s']:.0f}",
                    f"{r['node_lost']} / {r['bare_lost']}",
                    f"{100 * r['node_cpu_frac']:.1f} / {100 * r['bare_cpu_frac']:.1f}",
                    f"{r['node_us_per_msg']:.1f} / {r['bare_us_per_msg']:.1f}",
                    f"{r['ratio']:.2f}",
                    f"{r['latency_median_ms']:.2f} / {r['latency_p99_ms']:.2f} "
                    f"(n={len(r['latency_ms'])})",
                    f"{100 * r['pub_cpu_frac']:.0f}",
                    ', '.join([
                        f"loss {verdict(ok_loss)}",
                        f"cpu {verdict(r['node_cpu_frac'] <= targets['cpu_frac'])}",
                        *([] if math.isinf(targets['ratio']) else
                          [f"ratio {verdict(r['ratio'] <= targets['ratio'])}"]),
                        'latency ' + verdict(r['latency_median_ms']
                                             <= targets['latency_median_ms'])])])
                print(f"  {executor}: node {100 * r['node_cpu_frac']:.1f} % "
                      f"({r['node_us_per_msg']:.1f} µs/msg), bare "
                      f"{100 * r['bare_cpu_frac']:.1f} % ({r['bare_us_per_msg']:.1f} µs/msg), "
                      f"latency median {r['latency_median_ms']:.2f} ms", flush=True)
                c = r['node_counters'].get('platform', {})
                print('  node platform counters: ' + ', '.join(
                    f'{k}={v}' for k, v in c.items() if k != 'rate_hz')
                    + f"; updates {r['node_updates']}; /diagnostics messages seen "
                    f"{r['diagnostics_msgs_seen']}", flush=True)
                if args.node == 'prediction':
                    print(f"  predicted received by the probe: {r['predicted_received']}; "
                          f"trace messages {r['trace_msgs']} (trace active in the node: "
                          f"{r['node_trace_active']})", flush=True)
    finally:
        if args.keep_logs:
            print(f'# logs in {log_dir}')
        else:
            shutil.rmtree(log_dir, ignore_errors=True)
    print()
    if args.node == 'prediction':
        lat = 'default latency_s' if args.latency_s is None else f'latency_s {args.latency_s:g}'
        print(f'prediction node ({args.model}, {lat}) on '
              f'{"4 Imu topics + a trace listener" if args.trace else "the platform Imu"} x '
              f'{args.rate:g} Hz across processes, window {args.window:g} s after '
              f'{args.warmup:g} s warm-up; "a / b" = node / bare raw subscriber on the same '
              'topics (same executor, QoS, messages, time); CPU = utime+stime of the process '
              '(all threads) / wall; ratio = node µs/msg / bare µs/msg (per input message); '
              'latency = predicted/<first segment> receive time - platform header.stamp '
              '(target median <= 5 ms); node target <= 10 % of a core, no loss')
    else:
        print(f'4 Imu topics x {args.rate:g} Hz across processes, window {args.window:g} s '
              f'after {args.warmup:g} s warm-up; "a / b" = node / bare subscriber (same '
              'executor, same QoS, same messages, same time); CPU = utime+stime of the process '
              '(all threads) / wall; ratio = node µs/msg / bare µs/msg (target <= 1.3); '
              'latency = summary receive time - header.stamp (target median <= 2 ms); node '
              'target <= 50 % of a core, no loss')
    print(table(['executor', 'offered msg/s', 'window s', 'recv msg/s', 'lost (whole run)',
                 'CPU %', 'CPU µs/msg', 'ratio', 'latency median / p99 ms', 'pub CPU %',
                 'targets'], rows))
    run.doc['results'] = results
    run.doc['targets'] = targets
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
