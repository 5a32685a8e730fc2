# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Cost of the Foxglove / PlotJuggler topics per transmissibility update (issue 11).

Workload: the default node (3 segments × 3 axes × 3 inputs = 27 channels, fs 200 Hz, nperseg
1024) on 60 s of the simulated rig; per update, the ``spectrum/…`` polygons (151 points in
0.5–30 Hz) and ``bins/…`` joint states (≤ 100 bins) of every channel, serialized as they go on
the wire. Peer: the same polygons built as rclpy ``Point32`` objects and serialized by rclpy
(what a plain rclpy node would do); reference: the existing array topics of the same update.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from _common import best_of, fmt_mr, Run, table  # noqa: E402


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--repeat', type=int, default=7)
    ap.add_argument('--updates', type=int, default=20, help='updates per repeat')
    ap.add_argument('--json', help='write the results here')
    args = ap.parse_args()
    from geometry_msgs.msg import Point32, PolygonStamped
    from rclpy.serialization import serialize_message

    from wbv_ros.core.params import defaults, TRANSMISSIBILITY_PARAMS
    from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
    from wbv_ros.core.rig import record, RigConfig
    from wbv_ros.nodes.messages import time_msg, transmissibility_msgs
    from wbv_ros.nodes.plotting_msgs import plot_messages
    from wbv_ros.offline.analyze import feed
    from wbv_ros.offline.bag import ImuSeries

    rec = record(RigConfig(seed=1), 60.0, start_ns=10 ** 18)
    pipe = TransmissibilityPipeline(PipelineConfig())
    feed(pipe, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
    tr = pipe.estimate()
    vals = defaults(TRANSMISSIBILITY_PARAMS)
    t_ns = 10 ** 18

    def ours() -> None:
        for _ in range(args.updates):
            for _, joints in plot_messages(tr, t_ns, vals).values():
                serialize_message(joints)  # the polygon is already CDR

    band = (tr.f >= 0.5) & (tr.f <= 30.0)
    f = tr.f[band].tolist()
    mag = np.abs(tr.h1[band])
    coh = tr.coherence[band]
    nf, q, p = tr.h1.shape

    def peer() -> None:
        for _ in range(args.updates):
            for qi in range(q):
                for pi in range(p):
                    m = PolygonStamped()
                    m.header.stamp = time_msg(t_ns)
                    m.header.frame_id = 'head.z/platform.z'
                    m.polygon.points = [Point32(x=a, y=b, z=c) for a, b, c in
                                        zip(f, mag[:, qi, pi].tolist(), coh[:, qi, pi].tolist())]
                    serialize_message(m)

    def arrays() -> None:
        for _ in range(args.updates):
            for m in transmissibility_msgs(tr).values():
                serialize_message(m)

    with Run('bench_plot_topics', args) as run:
        t_ours, _ = best_of(ours, args.repeat)
        t_peer, _ = best_of(peer, args.repeat)
        t_arr, _ = best_of(arrays, args.repeat)
        per = {k: [1e3 * t / args.updates for t in v]
               for k, v in (('ours', t_ours), ('peer', t_peer), ('arrays', t_arr))}
        ratio = min(per['ours']) / min(per['peer'])
        rows = [
            ['spectrum (CDR) + bins (rclpy), 27 channels', fmt_mr(per['ours']),
             f'{min(per["ours"]) / 500 * 100:.2f} %', f'{ratio:.2f}'],
            ['peer: spectrum as rclpy Point32 objects only', fmt_mr(per['peer']),
             f'{min(per["peer"]) / 500 * 100:.2f} %', '1'],
            ['reference: the 5 array topics', fmt_mr(per['arrays']),
             f'{min(per["arrays"]) / 500 * 100:.2f} %', ''],
        ]
        print(f'{q * p} channels, {int(band.sum())} points in 0.5–30 Hz, '
              f'{args.updates} updates per repeat; ms per update (median [min..max]), share of '
              'a core at publish_period_s = 0.5')
        print(table(['what', 'ms / update', 'core at 2 Hz', 'ratio vs peer'], rows))
        run.doc['per_update_ms'] = per
        run.doc['ratio_vs_peer'] = ratio
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(run.doc, fh, indent=1)


if __name__ == '__main__':
    main()
