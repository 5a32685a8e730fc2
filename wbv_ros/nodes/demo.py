# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros demo``: the live node graph on the simulated rig, and what a user would look at.

The simulated rig node publishes platform and body IMUs over DDS; the transmissibility node
subscribes and publishes H1 updates; a monitor subscribes to those updates. At the end the
measured peaks are printed beside the rig's analytic ones.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from typing import Any

import numpy as np

from wbv_ros.core.pipeline import analytic_peaks


def run_demo(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit code."""
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    import rclpy
    import rclpy.parameter
    from diagnostic_msgs.msg import DiagnosticArray

    from wbv_ros.nodes.rig import SimulatedRigNode
    from wbv_ros.nodes.transmissibility import make_executor, TransmissibilityNode

    rclpy.init(args=None)
    nodes: list[Any] = []
    try:
        tn = TransmissibilityNode()
        rig = SimulatedRigNode(parameter_overrides=[
            rclpy.parameter.Parameter('speed', value=float(args.speed))])
        monitor = rclpy.create_node('wbv_demo_monitor')
        nodes = [tn, rig, monitor]
        updates: list[Any] = []
        diags: list[Any] = []
        monitor.create_subscription(DiagnosticArray, '/wbv/transmissibility/summary',
                                    updates.append, 10)
        monitor.create_subscription(DiagnosticArray, '/diagnostics', diags.append, 10)
        ex = make_executor('events')
        for n in nodes:
            ex.add_node(n)
        print(f'wbv-ros demo: simulated rig → transmissibility node over DDS for '
              f'{args.duration:g} s (rig time x{args.speed:g}) ...', flush=True)
        t0 = time.monotonic()
        next_print = t0 + 10.0
        while time.monotonic() - t0 < args.duration:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() >= next_print and updates:
                print(f'  {time.monotonic() - t0:5.1f} s: {len(updates)} updates received, '
                      f'{tn.pipeline.n_averages:.0f} averages', flush=True)
                next_print += 10.0
        tn._drain()
        summary = _summary(tn, rig, updates)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    _print(summary)
    if args.json:
        from wbv_ros.offline.report import write_json
        write_json(args.json, summary)
    return 0


def _summary(tn: Any, rig: Any, updates: list[Any]) -> dict[str, Any]:
    tr = tn.pipeline.estimate()
    f_fine = np.linspace(0.3, 25.0, 5000)
    truth = rig.rig_config.transmissibility(f_fine)
    rows = []
    for s in tn.pipeline.summaries(tr):
        if (s.output, s.input) not in truth:
            continue
        ref = analytic_peaks(f_fine, truth[(s.output, s.input)], tn.config.band_hz)
        r = ref[0] if ref else None
        rows.append({
            'output': s.output, 'input': s.input,
            'peak_frequency_hz': s.peak_frequency_hz, 'peak_magnitude': s.peak_magnitude,
            'analytic_frequency_hz': r.frequency_hz if r else None,
            'analytic_magnitude': r.magnitude if r else None,
            'frequency_error': (s.peak_frequency_hz / r.frequency_hz - 1) if r else None,
            'magnitude_error': (s.peak_magnitude / r.magnitude - 1) if r else None,
            'mean_coherence': s.mean_coherence})
    h = tn.pipeline.health()
    return {'n_averages': tr.n_averages, 'updates_received': len(updates),
            'messages_published': rig.published, 'channels': rows, 'health': h}


def _print(s: dict[str, Any]) -> None:
    print()
    print(f"Transmissibility of the simulated rig ({s['n_averages']:.0f} averages, "
          f"{s['updates_received']} live updates, {s['messages_published']} IMU messages)")
    print(f"{'channel':<24}{'measured':>17}{'analytic':>17}{'Δf':>7}{'Δ|H|':>7}{'coh':>6}")
    worst = 0.0
    for r in s['channels']:
        m = f"{r['peak_frequency_hz']:5.2f} Hz {r['peak_magnitude']:5.2f}"
        a = f"{r['analytic_frequency_hz']:5.2f} Hz {r['analytic_magnitude']:5.2f}"
        df, dm = 100 * r['frequency_error'], 100 * r['magnitude_error']
        worst = max(worst, abs(df), abs(dm))
        print(f"{r['output'] + ' / ' + r['input']:<24}{m:>17}{a:>17}{df:>6.1f}%{dm:>6.1f}%"
              f"{r['mean_coherence']:>6.2f}")
    print()
    print('Stream health:')
    for name, c in s['health']['streams'].items():
        bad = {k: v for k, v in c.items() if k not in ('received', 'accepted', 'rate_hz')
               and v}
        rate = c['rate_hz']
        print(f"  {name:<9} {c['received']:>7} samples at "
              f"{rate if math.isfinite(rate) else float('nan'):7.2f} Hz  "
              f"{json.dumps(bad) if bad else 'no problems'}")
    print()
    print(f'Largest peak deviation from the analytic transmissibility: {worst:.1f} %')
