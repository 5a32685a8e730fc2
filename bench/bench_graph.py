# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The whole live graph at 4 IMUs × 1 kHz, one process per node, against a bare subscriber.

Processes on one host (a claimed ROS_DOMAIN_ID, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``):

* **rig**: the simulated rig (``wbv_ros.core.rig.SimulatedRig``: platform + head, sternum,
  pelvis at ``--rate`` Hz each, with the rig's clock offsets, drift and jitter): 10 s of it
  generated at start and repeated (the stamps advance by 10 s a round), published sample by
  sample as ``sensor_msgs/Imu`` on ``/wbv/platform/imu`` and
  ``/wbv/body/<segment>/imu``. The rig node itself runs its IMUs at their 200–400 Hz
  defaults, hence this process. Stamps are the sampling instants on the system clock (the rig
  starts at ``time.time_ns()``; the ROS clock of every node without ``use_sim_time`` is that
  clock too) and a sample goes out as soon as the clock has passed its stamp, so
  receive time − stamp is the real latency (``rig behind``: how late the rig sent its last
  sample, when the process is held up);
* **nodes**, each as a user runs it: ``python -m wbv_ros.nodes.<name> --ros-args -p ...`` for
  transmissibility, prediction (``model:=--model``, ``latency_s:=--latency-s``), comfort,
  diagnosis and the dashboard (``port:=0``);
* **bare**: a bare rclpy subscriber (the nodes' ``IMU_QOS``, raw messages, the nodes'
  executor) on the same 4 IMU topics and the predicted topics; its callback reads the stamp
  and the receive time. It is also the probe: per-topic counts, latency of the predicted
  samples (``predicted/<first segment>/imu``: receive time − platform stamp, and receive time
  − the bare receive time of the same platform stamp), /diagnostics.

CPU is utime+stime of each process (all threads, DDS included) from ``/proc/<pid>/stat`` over
the window after a warm-up. Loss per topic over the whole run: published (the rig's counts)
− received by the bare subscriber, after the rig has stopped; each node's own input counters
from /diagnostics are printed beside them.

Targets (issue 14): total of the nodes ≤ 100 % of one core, no loss, predicted-sample
latency median ≤ 5 ms; the prediction node ≤ 10 % of a core (34-state ``supine_3d_litter``).

    python bench/bench_graph.py [--window 30] [--model supine_3d_litter] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import proc_cpu_s, Run, table, verdict  # noqa: E402

BENCH = Path(__file__).resolve()
REPO = BENCH.parent.parent
STREAMS = ('platform', 'head', 'sternum', 'pelvis')
TOPICS = {'platform': '/wbv/platform/imu', **{s: f'/wbv/body/{s}/imu' for s in STREAMS[1:]}}
LOOP_S = 10.0
NODES = ('transmissibility', 'prediction', 'comfort', 'diagnosis', 'dashboard')
TARGETS = {'total_cpu': 1.00, 'prediction_cpu': 0.10, 'latency_median_ms': 5.0}


# ---------------------------------------------------------------------------- children
def serve_snapshots(snapshot: Any) -> threading.Event:
    """Print ``snapshot()`` as a JSON line per stdin line; the event is set on 'quit'/EOF."""
    done = threading.Event()

    def loop() -> None:
        for line in sys.stdin:
            if line.strip() == 'quit':
                break
            print(json.dumps(snapshot()), flush=True)
        done.set()
    threading.Thread(target=loop, daemon=True).start()
    return done


def child_rig(args: argparse.Namespace) -> int:
    """Run the simulated rig at ``args.rate`` Hz per IMU, stepped and published every 1 ms."""
    import rclpy
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Imu

    from wbv_ros.core.rig import ImuSpec, RigConfig, SimulatedRig
    from wbv_ros.nodes.messages import imu_msg

    rate = args.rate
    cfg = RigConfig(platform=ImuSpec(rate_hz=rate, bias_mps2=(0.02, -0.01, 0.03)),
                    body=(ImuSpec(rate_hz=rate, clock_offset_s=0.00013, drift_ppm=40.0),
                          ImuSpec(rate_hz=rate, clock_offset_s=0.00021, drift_ppm=-25.0),
                          ImuSpec(rate_hz=rate, clock_offset_s=0.00007, drift_ppm=10.0)),
                    seed=args.seed)
    rclpy.init()
    node = rclpy.create_node('bench_rig')
    pubs = {s: node.create_publisher(Imu, TOPICS[s], QoSProfile(depth=200)) for s in STREAMS}
    msgs = {s: imu_msg(0, (0.0, 0.0, 0.0), f'{s}_imu') for s in STREAMS}
    published = {s: 0 for s in STREAMS}
    behind = [0.0]
    done = serve_snapshots(lambda: {'published': dict(published), 'behind_s': behind[0]})
    # LOOP_S of the rig generated once, then repeated (stamps advance by LOOP_S a round):
    # SimulatedRig costs milliseconds per millisecond of 4 IMUs, which a loaded 2-core box
    # cannot give in real time beside the graph; publishing is what the graph sees.
    rig = SimulatedRig(cfg, start_ns=0)
    rec = {name: list(zip(c.t_ns.tolist(), c.acc.tolist()))
           for name, c in rig.step(LOOP_S).items()}
    loop_ns = round(LOOP_S * 1e9)
    print(json.dumps({'ready': True}), flush=True)
    start = time.time_ns()
    pos = {s: 0 for s in STREAMS}
    rounds = {s: 0 for s in STREAMS}
    while not done.is_set():
        now = time.time_ns()
        nxt = None
        for name in STREAMS:
            q, pub, m = rec[name], pubs[name], msgs[name]
            st, la = m.header.stamp, m.linear_acceleration
            i, base = pos[name], start + rounds[name] * loop_ns
            n0 = published[name]
            while True:
                if i == len(q):
                    i, rounds[name] = 0, rounds[name] + 1
                    base += loop_ns
                t = base + q[i][0]
                if t > now:
                    break
                (la.x, la.y, la.z) = q[i][1]
                st.sec, st.nanosec = t // 1_000_000_000, t % 1_000_000_000
                pub.publish(m)
                published[name] += 1
                i += 1
                last = t
            if published[name] > n0:
                behind[0] = (now - last) * 1e-9
            pos[name] = i
            nxt = t if nxt is None else min(nxt, t)
        time.sleep(max(0.0, (nxt - time.time_ns()) * 1e-9))
    print(json.dumps({'published': published}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _stats_ms(values: list[int]) -> dict[str, float]:
    if not values:
        return {'n': 0}
    v = sorted(values)
    pick = lambda q: v[min(len(v) - 1, int(q * len(v)))] * 1e-6  # noqa: E731
    return {'n': len(v), 'median': statistics.median(v) * 1e-6, 'p95': pick(0.95),
            'p99': pick(0.99), 'max': v[-1] * 1e-6}


def _values(st: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}


def child_bare(args: argparse.Namespace) -> int:
    """Bare subscriber and probe: counts, stamps and receive times; /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from sensor_msgs.msg import Imu

    from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params
    from wbv_ros.nodes.messages import imu_sample
    from wbv_ros.nodes.runtime import IMU_QOS, make_executor

    vals = {p.name: p.default for p in PREDICTION_PARAMS}
    vals['model'] = args.model
    segs = predictor_from_params(vals).segments
    rclpy.init()
    node = rclpy.create_node('bench_bare')
    lock = threading.Lock()
    counts: dict[str, int] = {}
    plat_recv: dict[int, int] = {}
    lat_plat: list[int] = []
    lat_pred: list[int] = []
    lat_added: list[int] = []
    diag: dict[str, dict[str, Any]] = {}
    topics = dict(TOPICS, **{f'predicted/{s}': f'/wbv/predicted/{s}/imu' for s in segs})
    probe = f'predicted/{segs[0]}'
    now_ns = time.time_ns

    last: dict[str, int] = {}
    stale: dict[str, int] = {}

    def fresh(name: str, s: int) -> bool:
        # Only increasing stamps count as received: a duplicate or an old message is
        # counted apart (it would hide a loss).
        if s <= last[name]:
            stale[name] += 1
            return False
        last[name] = s
        counts[name] += 1
        return True

    def make_cb(name: str) -> Any:
        counts[name] = stale[name] = last[name] = 0
        if name == 'platform':
            def cb(raw: bytes) -> None:
                t = now_ns()
                s = imu_sample(raw)[0]
                if fresh(name, s):
                    plat_recv[s] = t
                    lat_plat.append(t - s)
        elif name == probe:
            def cb(raw: bytes) -> None:
                t = now_ns()
                s = imu_sample(raw)[0]
                if fresh(name, s):
                    lat_pred.append(t - s)
                    r = plat_recv.pop(s, None)
                    if r is not None:
                        lat_added.append(t - r)
        else:
            def cb(raw: bytes) -> None:
                fresh(name, imu_sample(raw)[0])
        return cb

    subs = [node.create_subscription(Imu, topic, make_cb(name), IMU_QOS, raw=True)
            for name, topic in topics.items()]

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            diag[st.name] = {'level': int.from_bytes(st.level, 'little')
                             if isinstance(st.level, bytes) else int(st.level),
                             'message': st.message, **_values(st)}
    subs.append(node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50))
    for topic, key in (('/wbv/transmissibility/summary', 'summary'),
                       ('/wbv/comfort', 'comfort')):
        def on_arr(msg: DiagnosticArray, key: str = key) -> None:
            diag[key] = {st.name: _values(st) for st in msg.status}
        subs.append(node.create_subscription(DiagnosticArray, topic, on_arr, 10))

    def snapshot() -> dict[str, Any]:
        with lock:
            out = {'received': dict(counts), 'stale': dict(stale),
                   'lat_platform_ms': _stats_ms(lat_plat),
                   'lat_predicted_ms': _stats_ms(lat_pred), 'lat_added_ms': _stats_ms(lat_added),
                   'diag': json.loads(json.dumps(diag, default=str)),
                   # Who publishes the rig's topics: anything but bench_rig spoils the counts.
                   'publishers': {name: sorted(i.node_name for i in
                                               node.get_publishers_info_by_topic(topic))
                                  for name, topic in TOPICS.items()}}
            lat_plat.clear()
            lat_pred.clear()
            lat_added.clear()
            # Platform samples never predicted (e.g. held at start-up) must not pile up.
            if len(plat_recv) > 20000:
                for s in sorted(plat_recv)[:-10000]:
                    del plat_recv[s]
        return out
    done = serve_snapshots(snapshot)
    ex = make_executor(args.executor)
    ex.add_node(node)
    print(json.dumps({'ready': True}), flush=True)
    while not done.is_set():
        with lock:
            # spin_once under the lock (the snapshot thread reads between calls). Loss of
            # 6-7 % showed in 4 of 7 runs on 2026-12-17 with either spin_once or spin_for
            # here, in the nodes too (bench/README.md): not this loop's doing.
            ex.spin_once(timeout_sec=0.05)
    print(json.dumps(snapshot()), flush=True)
    return 0


# ---------------------------------------------------------------------------- driver side
class Child:
    """A child process with a line-based snapshot protocol (stdin → one JSON line)."""

    def __init__(self, name: str, cmd: list[str], env: dict[str, str], log_dir: Path) -> None:
        self.name = name
        self.log = open(log_dir / f'{name}.log', 'w')
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.log, text=True, env=env, cwd=REPO)
        self.lines: list[str] = []
        self._cond = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line)
                self._cond.notify_all()

    def json_line(self, timeout: float = 10.0) -> dict[str, Any] | None:
        """Ask for a snapshot; the next JSON line printed."""
        with self._cond:
            n = len(self.lines)
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write('\n')
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            return None
        return self.wait_json(n, timeout)

    def wait_json(self, after: int, timeout: float) -> dict[str, Any] | None:
        end = time.monotonic() + timeout
        with self._cond:
            while True:
                for line in self.lines[after:]:
                    if line.startswith('{'):
                        after += 1
                        return json.loads(line)
                    after += 1
                left = end - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)

    def quit(self, timeout: float = 10.0) -> dict[str, Any] | None:
        with self._cond:
            n = len(self.lines)
        try:
            assert self.proc.stdin is not None
            self.proc.stdin.write('quit\n')
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass
        return self.wait_json(n, timeout)

    def cpu_s(self) -> float:
        return proc_cpu_s(self.proc.pid)

    def rss_mb(self) -> float:
        try:
            with open(f'/proc/{self.proc.pid}/status') as f:
                for line in f:
                    if line.startswith('VmRSS:'):
                        return int(line.split()[1]) / 1024.0
        except OSError:
            pass
        return float('nan')


def stop(proc: subprocess.Popen, timeout: float = 5.0) -> None:
    """SIGINT, then SIGKILL after ``timeout`` (only this process, by its pid)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def claim_domain() -> int:
    """Claim a free ROS_DOMAIN_ID from the tests' lock-file allocator (held by this process)."""
    sys.path.insert(0, str(REPO / 'test'))
    from conftest import claim_domains  # noqa: E402
    return claim_domains(1)


class Graph:
    """Rig, nodes and the bare subscriber as child processes."""

    def __init__(self, args: argparse.Namespace, log_dir: Path) -> None:
        self.args = args
        env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', OPENBLAS_NUM_THREADS='1',
                   PYTHONUNBUFFERED='1', PYTHONPATH=str(REPO) + os.pathsep
                   + os.environ.get('PYTHONPATH', ''))
        env.pop('ROS_LOCALHOST_ONLY', None)
        py = sys.executable
        common = ['--rate', str(args.rate), '--model', args.model, '--executor', args.executor]
        self.nodes: dict[str, Child] = {}
        self.bare = Child('bare', [py, str(BENCH), '--child', 'bare', *common], env, log_dir)
        params = {
            'transmissibility': [],
            'prediction': ['-p', f'model:={args.model}', '-p', f'latency_s:={args.latency_s}'],
            'comfort': [],
            'diagnosis': [],
            'dashboard': ['-p', 'port:=0'],
        }
        for name in args.nodes:
            cmd = [py, '-m', f'wbv_ros.nodes.{name}']
            if name != 'diagnosis' and name != 'dashboard':
                cmd += ['--executor', args.executor]
            self.nodes[name] = Child(name, [*cmd, '--ros-args', *params[name]], env, log_dir)
        self.bare.wait_json(0, 120.0)
        time.sleep(args.startup)
        foreign = {k: v for k, v in (self.bare.json_line() or {}).get('publishers', {}).items()
                   if v}
        if foreign:
            self.close()
            raise RuntimeError(f'domain {args.domain_id} is in use: publishers {foreign}')
        self.rig = Child('rig', [py, str(BENCH), '--child', 'rig', *common,
                                 '--seed', str(args.seed)], env, log_dir)
        if self.rig.wait_json(0, 600.0) is None:  # the rig's signal is generated first
            raise RuntimeError(f'the rig did not start (log in {log_dir})')

    def children(self) -> dict[str, Child]:
        rig = {'rig': self.rig} if hasattr(self, 'rig') else {}
        return {**self.nodes, 'bare': self.bare, **rig}

    def dead(self) -> list[str]:
        return [n for n, c in self.children().items() if c.proc.poll() is not None]

    def cpu(self) -> dict[str, float]:
        out = {}
        for name, c in self.children().items():
            try:
                out[name] = c.cpu_s()
            except OSError:
                out[name] = float('nan')
        return out

    def close(self) -> None:
        for c in self.children().values():
            try:
                c.proc.stdin.close()  # type: ignore[union-attr]
            except OSError:
                pass
            stop(c.proc)
            c.log.close()


def node_counters(diag: dict[str, Any]) -> dict[str, str]:
    """Input counters the nodes report on /diagnostics (received, lost, overflow, ...)."""
    out = {}
    for name, vals in diag.items():
        if name in ('summary', 'comfort') or not isinstance(vals, dict):
            continue
        for k, v in vals.items():
            if any(w in k for w in ('received', 'overflow', 'lost', 'dropped', 'gaps',
                                    'breaks', 'malformed')):
                out[f'{name}: {k}'] = v
    return out


def run_graph(args: argparse.Namespace, log_dir: Path) -> dict[str, Any]:
    g = Graph(args, log_dir)
    try:
        time.sleep(args.warmup)
        if g.dead():
            raise RuntimeError(f'died during warm-up: {g.dead()} (logs in {log_dir})')
        g.bare.json_line()  # resets the latency lists: the window's figures only
        c0, w0 = g.cpu(), time.monotonic()
        time.sleep(args.window)
        c1, w1 = g.cpu(), time.monotonic()
        snap = g.bare.json_line() or {}
        rig_last = g.rig.json_line() or {}
        if g.dead():
            raise RuntimeError(f'died: {g.dead()} (logs in {log_dir})')
        final_rig = g.rig.quit() or rig_last
        time.sleep(2.0 + args.latency_s)
        end = g.bare.json_line() or {}
        time.sleep(1.5)  # one more /diagnostics period: the nodes' final counts
        end_diag = (g.bare.json_line() or end).get('diag', {})
        dead = [n for n in g.dead() if n != 'rig']
        pubs = {k: v for k, v in snap.get('publishers', {}).items() if v != ['bench_rig']}
    finally:
        g.close()
    wall = w1 - w0
    cpu = {n: (c1[n] - c0[n]) / wall for n in c0}
    published = final_rig.get('published', {})
    received = end.get('received', {})
    loss = {s: published.get(s, 0) - received.get(s, 0) for s in STREAMS}
    return dict(cpu=cpu, wall_s=wall, loss=loss, published=published, received=received,
                stale=end.get('stale', {}),
                latency=snap, node_counters=node_counters(end_diag), rig_behind_s=rig_last.get(
                    'behind_s'), dead=dead, diag=end_diag, foreign_publishers=pubs)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if '--child' in argv:
        ap = argparse.ArgumentParser()
        ap.add_argument('--child', choices=('rig', 'bare'))
        ap.add_argument('--rate', type=float, default=1000.0)
        ap.add_argument('--model', default='supine_3d_litter')
        ap.add_argument('--executor', default='events')
        ap.add_argument('--seed', type=int, default=0)
        a = ap.parse_args(argv)
        return child_rig(a) if a.child == 'rig' else child_bare(a)
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    add_graph_args(ap)
    ap.add_argument('--window', type=float, default=30.0, help='measuring window [s]')
    ap.add_argument('--warmup', type=float, default=12.0, help='[s] of rig before the window')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    finish_graph_args(args)
    with Run('bench_graph', args) as run, tempfile.TemporaryDirectory() as tmp:
        log_dir = Path(args.log_dir) if args.log_dir else Path(tmp)
        log_dir.mkdir(parents=True, exist_ok=True)
        res = run_graph(args, log_dir)
        run.doc['result'] = {k: v for k, v in res.items() if not k.startswith('_')}
    cpu = res['cpu']
    total = sum(cpu[n] for n in args.nodes)
    rows = [[n, f'{100 * cpu[n]:.1f}'] for n in args.nodes]
    rows.append(['**nodes total**', f'{100 * total:.1f}'])
    rows.append(['bare subscriber (4 IMU + predicted topics)', f'{100 * cpu["bare"]:.1f}'])
    rows.append(['rig (publisher, not counted)', f'{100 * cpu["rig"]:.1f}'])
    print(f'# {args.rate:g} Hz × 4 IMUs, prediction model {args.model}, latency_s '
          f'{args.latency_s:g}, executor {args.executor}, window {res["wall_s"]:.1f} s, '
          f'domain {args.domain_id}')
    print(table(['process', 'CPU % of one core'], rows))
    stale = res['stale']
    lrows = [[s, res['published'].get(s, 0), res['received'].get(s, 0), stale.get(s, 0),
              res['loss'][s]] for s in STREAMS]
    for k, v in res['received'].items():
        if k.startswith('predicted/'):
            lrows.append([k, '(node)', v, stale.get(k, 0), '-'])
    print(table(['topic', 'published', 'received (bare)', 'duplicate/old', 'lost'], lrows))
    for k, v in sorted(res['node_counters'].items()):
        print(f'  {k} = {v}')
    lat = res['latency']
    lat_rows = []
    for key, label in (('lat_platform_ms', 'platform stamp → bare receives it'),
                       ('lat_predicted_ms', 'platform stamp → predicted sample received'),
                       ('lat_added_ms', 'bare receives platform → predicted received')):
        s = lat.get(key, {})
        lat_rows.append([label, s.get('n', 0)] + [f'{s[q]:.2f}' if q in s else '-'
                                                  for q in ('median', 'p95', 'p99', 'max')])
    print(table(['latency [ms]', 'n', 'median', 'p95', 'p99', 'max'], lat_rows))
    med = lat.get('lat_predicted_ms', {}).get('median', float('nan'))
    lost = sum(max(0, v) for v in res['loss'].values())
    pred = cpu.get('prediction', float('nan'))
    print(f'targets: nodes total {100 * total:.1f} % ≤ 100 % {verdict(total <= 1.0)}; '
          f'loss {lost} = 0 {verdict(lost == 0)}; predicted latency median {med:.2f} ms ≤ 5 '
          f'{verdict(med <= 5.0)}; prediction node {100 * pred:.1f} % ≤ 10 % '
          f'{verdict(pred <= 0.10)}')
    if res['dead']:
        print(f'processes that died: {res["dead"]}')
    if res['foreign_publishers']:
        print(f'WARNING: other publishers on the rig topics (counts spoilt): '
              f'{res["foreign_publishers"]}')
    run.write(args.json)
    return 0


def add_graph_args(ap: argparse.ArgumentParser) -> None:
    """Options shared with bench/soak.py."""
    ap.add_argument('--rate', type=float, default=1000.0, help='per-IMU rate [Hz]')
    ap.add_argument('--model', default='supine_3d_litter', help='prediction model')
    ap.add_argument('--latency-s', type=float, default=0.005,
                    help="prediction node's latency_s (its default)")
    ap.add_argument('--executor', default='events', choices=('events', 'single'))
    ap.add_argument('--nodes', default=','.join(NODES), help='nodes to run, comma separated')
    ap.add_argument('--startup', type=float, default=6.0,
                    help='[s] for the nodes to start before the rig')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--domain-id', type=int, default=None,
                    help='ROS_DOMAIN_ID (default: claimed from the tests\' allocator)')
    ap.add_argument('--log-dir', default='', help='keep the processes\' stderr here')


def finish_graph_args(args: argparse.Namespace) -> None:
    args.nodes = tuple(n for n in args.nodes.split(',') if n)
    unknown = set(args.nodes) - set(NODES)
    if unknown:
        raise SystemExit(f'unknown nodes: {sorted(unknown)}')
    if args.domain_id is None:
        args.domain_id = claim_domain()


if __name__ == '__main__':
    sys.exit(main())
