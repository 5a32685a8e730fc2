# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The comfort and transmissibility nodes' own Python work, without DDS (issue 14).

``bench_graph.py`` measures a node's process: message delivery (DDS, the executor's dispatch)
plus the node's own work. This benchmark isolates the second part: the real node object
(``ComfortNode`` / ``TransmissibilityNode``, default parameters, exposure record off) is fed the
serialized ``sensor_msgs/Imu`` of the graph's simulated rig (4 IMUs × ``--rate`` Hz with the
rig's clock offsets, drift and jitter; for the comfort node also 3 predicted streams) through
its real subscription callbacks, in stamp order, and its timers (publish, drain, diagnostics)
are called on the stream's clock at their periods - what one second of the live graph asks of
the node, minus the delivery (the transmissibility node's ``publish_period_s``, a wall-clock
minimum, is 0 here: the data come faster than live). Peer: a bare callback that only keeps
each message (the least a raw subscription callback does), on the same messages in the same
run.

Printed per node: CPU seconds per second of data (% of one core), µs per message, and the
ratio to the bare callback. ``PYTHONPATH=/other/checkout python bench/bench_node_work.py``
measures another checkout's nodes (the script imports ``wbv_ros`` from the path).

    python bench/bench_node_work.py [--seconds 30] [--rate 1000] [--nodes comfort,transmissibility]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import Run, table  # noqa: E402

STREAMS = ('platform', 'head', 'sternum', 'pelvis')


def rig_messages(seconds: float, rate: float, predicted: bool) -> list[tuple[int, str, bytes]]:
    """(stamp, stream, CDR bytes) of the graph's rig, in stamp order."""
    import numpy as np

    from wbv_ros.core.rig import ImuSpec, RigConfig, SimulatedRig
    from wbv_ros.offline.imucodec import encode_many
    cfg = RigConfig(platform=ImuSpec(rate_hz=rate, bias_mps2=(0.02, -0.01, 0.03)),
                    body=(ImuSpec(rate_hz=rate, clock_offset_s=0.00013, drift_ppm=40.0),
                          ImuSpec(rate_hz=rate, clock_offset_s=0.00021, drift_ppm=-25.0),
                          ImuSpec(rate_hz=rate, clock_offset_s=0.00007, drift_ppm=10.0)),
                    seed=0)
    rec = SimulatedRig(cfg, start_ns=time.time_ns()).step(seconds)
    out = []
    for s in STREAMS:
        c = rec[s]
        out += zip(c.t_ns.tolist(), [s] * c.t_ns.size, encode_many(c.t_ns, c.acc, f'{s}_imu'))
        if predicted and s != 'platform':  # a prediction: the body scaled, platform stamps
            p = rec['platform']
            n = min(p.t_ns.size, c.t_ns.size)
            out += zip(p.t_ns[:n].tolist(), [f'predicted/{s}'] * n,
                       encode_many(p.t_ns[:n], 0.9 * np.asarray(c.acc[:n]), f'pred_{s}'))
    out.sort(key=lambda m: (m[0], m[1]))
    return out


def run_node(name: str, msgs: list[tuple[int, str, bytes]]) -> dict[str, Any]:
    """Feed one node; return its CPU time and what it published."""
    import rclpy
    from rclpy.parameter import Parameter
    rclpy.init()
    try:
        if name == 'comfort':
            from wbv_ros.nodes.comfort import ComfortNode
            node = ComfortNode(parameter_overrides=[Parameter('exposure.persist', value=False)])
        else:
            from wbv_ros.nodes.transmissibility import TransmissibilityNode
            # a wall-clock minimum between updates would hold back the fed-faster-than-live
            # segments (live: one every 2.56 s, beyond the 0.5 s default)
            node = TransmissibilityNode(parameter_overrides=[
                Parameter('publish_period_s', value=0.0)])
        cbs = {n: s.callback for n, s in node._subs.items()}
        timers = [[t.timer_period_ns, t.callback] for t in node.timers]
        t0 = msgs[0][0]
        due = [t0 + p for p, _ in timers]
        c0 = time.process_time()
        for stamp, stream, raw in msgs:
            cbs[stream](raw)
            for i, (period, fn) in enumerate(timers):
                if stamp >= due[i]:
                    due[i] += period
                    fn()
        cpu = time.process_time() - c0
        pubs = getattr(node, 'publications', getattr(node, 'updates', 0))
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return {'cpu_s': cpu, 'messages': len(msgs), 'published': pubs}


def run_bare(msgs: list[tuple[int, str, bytes]]) -> float:
    """CPU of a callback that only keeps each message (per stream list + arrival time)."""
    bufs: dict[str, list[bytes]] = {}
    heard: dict[str, float] = {}

    def cb(stream: str, raw: bytes) -> None:
        bufs.setdefault(stream, []).append(raw)
        heard[stream] = time.monotonic()
    c0 = time.process_time()
    for _, stream, raw in msgs:
        cb(stream, raw)
    return time.process_time() - c0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--seconds', type=float, default=30.0, help='seconds of data per node')
    ap.add_argument('--rate', type=float, default=1000.0, help='per-IMU rate [Hz]')
    ap.add_argument('--nodes', default='comfort,transmissibility')
    ap.add_argument('--json', type=Path, help='write the raw results here')
    args = ap.parse_args(argv)
    import wbv_ros
    nodes = [n for n in args.nodes.split(',') if n]
    rows = []
    with Run('bench_node_work', args) as run:
        print(f'# wbv_ros from {Path(wbv_ros.__file__).parent}; {args.seconds:g} s of data, '
              f'{args.rate:g} Hz per IMU', flush=True)
        res = {}
        for name in nodes:
            msgs = rig_messages(args.seconds, args.rate, predicted=name == 'comfort')
            r = run_node(name, msgs)
            r['bare_cpu_s'] = run_bare(msgs)
            res[name] = r
            n = r['messages']
            rows.append([name, n, r['published'], f"{100 * r['cpu_s'] / args.seconds:.1f}",
                         f"{1e6 * r['cpu_s'] / n:.2f}",
                         f"{100 * r['bare_cpu_s'] / args.seconds:.2f}",
                         f"{r['cpu_s'] / r['bare_cpu_s']:.1f}"])
        run.doc['result'] = res
    print(table(['node', 'messages', 'publications', 'CPU % of a core', 'µs / message',
                 'bare callback %', 'ratio to bare'], rows))
    run.write(args.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
