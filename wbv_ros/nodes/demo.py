# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros demo``: the live node graph on the simulated rig, and what a user would look at.

The simulated rig node publishes platform and body IMUs over DDS; the transmissibility node
subscribes and publishes H1 updates; the prediction node (running the rig's own model)
subscribes to the platform IMU and publishes the predicted body IMUs; a monitor subscribes to
the updates and the predictions. At the end the measured peaks are printed beside the rig's
analytic ones, and the measured body accelerations beside the predicted ones (r.m.s. of each
and of their difference, after removing DC, aligned on their stamps). The measured samples are
taken from the rig node in-process: exactly what it published.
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

__all__ = ['check_demo_options', 'run_demo']


def check_demo_options(args: argparse.Namespace) -> None:
    """
    Refuse a speed or duration the graph cannot run, before any node starts.

    The speed range is the rig node's own ``speed`` parameter range (rclpy would refuse
    it with a traceback from inside the node's constructor).

    Raises
    ------
    ConfigError
        ``--speed`` outside the rig's range, ``--duration`` not finite or not in (0, 1 day].
    """
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.nodes.rig import RIG_PARAMS
    speed = next(p for p in RIG_PARAMS if p.name == 'speed')
    if not (math.isfinite(args.speed) and speed.lo <= args.speed <= speed.hi):
        raise ConfigError(f'--speed {args.speed:g} must be within [{speed.lo:g}, '
                          f'{speed.hi:g}] (rig time per wall time)')
    if not (math.isfinite(args.duration) and 0.0 < args.duration <= 86400.0):
        raise ConfigError(f'--duration {args.duration:g} must be within (0, 86400] s')
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise ConfigError(f'--domain-id {args.domain_id} must be within [0, 232]')


def run_demo(args: argparse.Namespace) -> int:
    """Run the demo; returns the exit code."""
    check_demo_options(args)
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    import rclpy.parameter
    from sensor_msgs.msg import Imu

    from wbv_ros.core.predict import RIG_MODEL
    from wbv_ros.nodes.comfort import ComfortNode
    from wbv_ros.nodes.messages import imu_sample
    from wbv_ros.nodes.prediction import PredictionNode
    from wbv_ros.nodes.rig import SimulatedRigNode
    from wbv_ros.nodes.runtime import DEFAULT_NAMESPACE, DIAGNOSTICS_TOPIC, imu_qos, make_executor
    from wbv_ros.nodes.transmissibility import TransmissibilityNode

    rclpy.init(args=None)
    nodes: list[Any] = []
    try:
        tn = TransmissibilityNode()
        rig = SimulatedRigNode(parameter_overrides=[
            rclpy.parameter.Parameter('speed', value=float(args.speed))])
        # The prediction node runs the rig's body model (the chain: model 'rig').
        pn = PredictionNode(parameter_overrides=[
            rclpy.parameter.Parameter('model', value=RIG_MODEL)])
        # a demo is not a shift: no exposure record carried from one demo to the next
        cn = ComfortNode(parameter_overrides=[
            rclpy.parameter.Parameter('exposure.persist', value=False)])
        monitor = rclpy.create_node('wbv_demo_monitor', namespace=DEFAULT_NAMESPACE)
        nodes = [tn, rig, pn, cn, monitor]
        updates: list[Any] = []
        diags: list[Any] = []
        monitor.create_subscription(DiagnosticArray, 'transmissibility/summary',
                                    updates.append, 10)
        monitor.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, 10)
        comfort: list[Any] = []
        monitor.create_subscription(DiagnosticArray, 'comfort', comfort.append, 10)
        measured: dict[str, list[Any]] = {s: [] for s in rig.rig_config.segments}
        predicted: dict[str, list[tuple[int, float, float, float]]] = \
            {s: [] for s in pn.predictor.segments if s in measured}

        def tap(name: str, chunk: Any) -> None:
            if name in measured:
                measured[name].append(chunk)
        rig.taps.append(tap)
        for seg, rows in predicted.items():
            def on_pred(raw: bytes, rows: list[Any] = rows) -> None:
                rows.append(imu_sample(raw))
            monitor.create_subscription(Imu, f'predicted/{seg}/imu', on_pred, imu_qos(),
                                        raw=True)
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
        summary['prediction'] = _prediction_summary(pn, measured, predicted)
        summary['comfort'] = _comfort_summary(comfort)
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
    _print(summary)
    _print_comfort(summary['comfort'])
    if args.json:
        from wbv_ros.offline.progress import print_written
        from wbv_ros.offline.report import write_json
        write_json(args.json, summary)
        print_written([args.json])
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
    if 'prediction' in s:
        _print_prediction(s['prediction'])


def _prediction_summary(pn: Any, measured: dict[str, list[Any]],
                        predicted: dict[str, list[tuple[int, float, float, float]]]
                        ) -> dict[str, Any]:
    """Measured vs predicted body acceleration r.m.s. per segment and axis (DC removed)."""
    from wbv_ros.core.align import AlignConfig, AlignedBlock, StreamAligner
    p = pn.predictor
    fs = p.rate_hz if math.isfinite(p.rate_hz) else 200.0
    rows = []
    for seg, pred in predicted.items():
        if not pred or not measured[seg]:
            continue
        # The whole record goes in at once: no lag limit.
        al = StreamAligner(AlignConfig(fs=round(fs), max_lag_s=1e6),
                           ('measured', 'predicted'))
        al.push('measured', np.concatenate([c.t_ns for c in measured[seg]]),
                np.concatenate([c.acc for c in measured[seg]]))
        arr = np.array(pred)
        # Axes the model does not predict are NaN: the aligner would drop those samples.
        al.push('predicted', arr[:, 0].astype(np.int64), np.nan_to_num(arr[:, 1:], nan=0.0))
        blocks = [b.values for b in al.pull() if isinstance(b, AlignedBlock)]
        if not blocks:
            continue
        vals = np.concatenate(blocks)
        for ai, ax in enumerate('xyz'):
            if ax not in p.axes[seg]:
                continue
            m = vals[:, ai] - vals[:, ai].mean()
            q = vals[:, 3 + ai] - vals[:, 3 + ai].mean()
            rm, rq, rd = (float(np.sqrt(np.mean(v * v))) for v in (m, q, m - q))
            rows.append({'output': f'{seg}.{ax}', 'measured_rms': rm, 'predicted_rms': rq,
                         'residual_rms': rd, 'relative_residual': rd / rm if rm else None,
                         'n_samples': int(m.size)})
    return {'model': p.model_name, 'rate_hz': p.rate_hz, 'method': p.config.method,
            'channels': rows, 'published': pn.published, 'counters': p.counters.as_dict()}


def _print_prediction(pr: dict[str, Any]) -> None:
    print()
    n = max((r['n_samples'] for r in pr['channels']), default=0)
    c = pr['counters']
    print(f"Measured vs predicted body acceleration (model {pr['model']!r}, "
          f"{pr['rate_hz']:.2f} Hz {pr['method']}, {n} aligned samples, DC removed; "
          f"{pr['published']} predicted IMU messages, resets {c['resets']}, gaps "
          f"{c['gaps']}, rate changes {c['rate_changes']})")
    print(f"{'channel':<12}{'measured':>10}{'predicted':>11}{'residual':>10}{'rel':>8}"
          '   [m/s² r.m.s.]')
    worst = 0.0
    for r in pr['channels']:
        rel = 100 * (r['relative_residual'] or 0.0)
        worst = max(worst, rel)
        print(f"{r['output']:<12}{r['measured_rms']:>10.4f}{r['predicted_rms']:>11.4f}"
              f"{r['residual_rms']:>10.4f}{rel:>7.1f}%")
    print(f'Largest residual relative to the measured r.m.s.: {worst:.1f} %')


def _comfort_summary(msgs: list[Any]) -> dict[str, dict[str, str]]:
    """Return the last ``/wbv/comfort`` message received over DDS, as {location: {key: value}}."""
    if not msgs:
        return {}
    return {st.name: {kv.key: kv.value for kv in st.values} for st in msgs[-1].status}


def _flags(kv: dict[str, str]) -> str:
    """Format the flags of one /wbv/comfort status: overload and the additional-methods advice."""
    parts = []
    if kv.get('overload', 'no') != 'no':
        parts.append(f"overload {kv['overload']}")
    advised = kv.get('additional_methods_advised', 'no')
    if advised not in ('no', ''):  # e.g. 'mtvv_ratio_x,crest_factor_z'
        reasons = kv.get('additional_methods_reasons', '')
        parts.append('additional methods: ' + (reasons if reasons not in ('', 'none')
                                               else advised))
    return '; '.join(parts)


def _print_comfort(c: dict[str, dict[str, str]]) -> None:
    print()
    if not c:
        print('No /wbv/comfort message received.')
        return
    print('ISO 2631-1 comfort (seated; last /wbv/comfort message):')
    print(f"{'location':<18}{'a_w x':>8}{'a_w y':>8}{'a_w z':>8}{'a_v':>8}{'VDV z':>8}  "
          f"{'label':<22}flags")

    def num(v: str | None) -> str:
        try:
            return f'{float(v):8.3f}' if v not in (None, '', 'nan') else f"{'–':>8}"
        except ValueError:
            return f"{'–':>8}"
    for loc, kv in c.items():
        flags = _flags(kv)
        print(f"{loc:<18}{num(kv.get('aw_x'))}{num(kv.get('aw_y'))}{num(kv.get('aw_z'))}"
              f"{num(kv.get('vector_sum'))}{num(kv.get('vdv_z'))}  {kv.get('label', ''):<22}"
              f'{flags}')
