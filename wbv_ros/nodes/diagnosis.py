# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Diagnosis node: live transmissibility against the running model, mismatch alerts.

Subscribes to the transmissibility node's layout (``<input_prefix>/frequency``, ``h1``,
``coherence``, ``multiple_coherence`` and ``summary``; README "Topics and message layouts")
and checks every update with :class:`wbv_ros.core.diagnose.LiveMonitor` once the estimate has
``min_averages`` averages. Publishes a ``DiagnosticArray`` on ``output_topic`` (one WARN
status per mismatch band: output/input, band, aspect, score; or one OK status) and its own
health on ``/diagnostics``. Naming the missing physics needs the offline
``wbv-ros diagnose``.
"""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64MultiArray

from wbv_ros.core.diagnose import LiveMonitor
from wbv_ros.core.errors import ConfigError, WbvError
from wbv_ros.core.frf import FrfData
from wbv_ros.nodes.messages import from_multiarray, status
from wbv_ros.nodes.runtime import DIAGNOSTICS_TOPIC, hardware_id, node_kwargs, status_name

OK, WARN, ERROR = 0, 1, 2
# Parameters and defaults (config/diagnosis.yaml); topics relative to the node namespace.
DIAGNOSIS_DEFAULTS: dict[str, Any] = {
    'model': 'supine_planar_rigid', 'mass_kg': 0.0, 'height_m': 0.0, 'posture': '',
    'input_prefix': 'transmissibility', 'output_topic': 'diagnosis',
    'band_hz': [0.5, 20.0], 'alpha': 0.01, 'min_averages': 20.0,
    'min_coherence': 0.3, 'nperseg': 512, 'window': 'hann',
    'diagnostics_period_s': 1.0,
}


def _model(spec: str, mass: float, height: float, posture: str) -> Any:
    from pathlib import Path

    from wbv_ros.core.models import build_model, load_model_file
    if spec.endswith(('.yaml', '.yml')) or Path(spec).is_file():
        return load_model_file(spec)
    return build_model(spec, mass if mass > 0 else None, height if height > 0 else None,
                       posture or None)


class DiagnosisNode(Node):
    """Live mismatch alerts of the running model."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_diagnosis', **node_kwargs(kwargs))
        p = DIAGNOSIS_DEFAULTS
        for k, v in p.items():
            self.declare_parameter(k, v)
        val = {k: self.get_parameter(k).value for k in p}
        self.model = _model(str(val['model']), float(val['mass_kg']), float(val['height_m']),
                            str(val['posture']))
        self.monitor = LiveMonitor(self.model, list(val['band_hz']), float(val['alpha']),
                                   float(val['min_averages']), float(val['min_coherence']))
        self._nperseg = int(val['nperseg'])
        self._window = str(val['window'])
        prefix = str(val['input_prefix']).rstrip('/')
        qos = QoSProfile(depth=10)
        self._latest: dict[str, Any] = {}
        for key in ('frequency', 'h1', 'coherence', 'multiple_coherence'):
            self.create_subscription(Float64MultiArray, f'{prefix}/{key}',
                                     lambda msg, key=key: self._latest.__setitem__(key, msg),
                                     qos)
        self._summary_sub = self.create_subscription(DiagnosticArray, f'{prefix}/summary',
                                                     self._on_summary, qos)
        self._pub = self.create_publisher(DiagnosticArray, str(val['output_topic']), qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos)
        self.create_timer(float(val['diagnostics_period_s']), self._publish_health)
        self.last: dict[str, Any] | None = None
        self.checks = 0
        self.problems: list[str] = []

    def _frf(self, summary: DiagnosticArray) -> FrfData | None:
        if not all(k in self._latest for k in ('frequency', 'h1', 'coherence')):
            return None
        names = [st.name for st in summary.status]
        outs = list(dict.fromkeys(n.split('/')[0] for n in names))
        ins = list(dict.fromkeys(n.split('/')[-1] for n in names))
        q, p = len(outs), len(ins)
        f = from_multiarray(self._latest['frequency'])
        h = from_multiarray(self._latest['h1'])
        coh = from_multiarray(self._latest['coherence'])
        if h.shape != (q * p, f.size, 2) or coh.shape != (q * p, f.size):
            return None
        hc = (h[..., 0] + 1j * h[..., 1]).reshape(q, p, f.size).transpose(2, 0, 1)
        cc = coh.reshape(q, p, f.size).transpose(2, 0, 1)
        if p == 1:
            mc = cc[:, :, 0]
        elif 'multiple_coherence' in self._latest:
            mc = from_multiarray(self._latest['multiple_coherence']).T
        else:
            return None
        n_avg = 0.0
        for st in summary.status:
            for kv in st.values:
                if kv.key == 'n_averages':
                    n_avg = float(kv.value)
        if not n_avg > 0:
            return None
        return FrfData(f, hc, cc, mc, n_avg, tuple(ins), tuple(outs), 'live', None,
                       self._window, self._nperseg, self._nperseg // 2)

    def _on_summary(self, msg: DiagnosticArray) -> None:
        try:
            data = self._frf(msg)
            if data is None:
                return
            res = self.monitor.update(data)
        except (WbvError, ValueError, np.linalg.LinAlgError) as err:
            self.problems.append(str(err))
            self.get_logger().warning(f'diagnosis skipped: {err}', throttle_duration_sec=5.0)
            return
        self.checks += 1
        self.last = res
        out = DiagnosticArray()
        out.header.stamp = msg.header.stamp
        name = self.model.name
        if not res['ready']:
            out.status.append(status(f'{name}', OK, 'waiting for averages',
                                     {'n_averages': res['n_averages']}))
        elif not res['mismatches']:
            out.status.append(status(f'{name}', OK, 'model explains the live data',
                                     {'n_averages': res['n_averages'],
                                      'chi2_per_residual': res['chi2_per_residual']}))
        else:
            for m in res['mismatches']:
                out.status.append(status(
                    f"{name}: {m['output']}/{m['input']}", WARN,
                    f"{m['aspect']} mismatch {m['band_hz'][0]:.2f}-{m['band_hz'][1]:.2f} Hz",
                    {'band_lo_hz': m['band_hz'][0], 'band_hi_hz': m['band_hz'][1],
                     'aspect': m['aspect'], 'score': m['score'],
                     'n_averages': res['n_averages']}))
        self._pub.publish(out)

    def _publish_health(self) -> None:
        res = self.last
        level = OK
        msg = 'no transmissibility yet'
        if res is not None:
            if not res['ready']:
                msg = f"waiting for averages ({res['n_averages']:.0f})"
            elif res['mismatches']:
                level = WARN
                msg = f"{len(res['mismatches'])} mismatch band(s): run wbv-ros diagnose"
            else:
                msg = 'model explains the live data'
        if self.problems:
            level = max(level, WARN)
            msg = self.problems[-1]
            self.problems.clear()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status.append(status(status_name(self, self.model.name), level, msg,
                                 {'checks': self.checks},
                                 hardware_id(None, self._summary_sub.topic_name)))
        self._diag_pub.publish(arr)


def main(argv: list[str] | None = None) -> None:
    """Entry point ``diagnosis_node``."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    try:
        node = DiagnosisNode()
    except (ConfigError, WbvError) as err:
        print(f'diagnosis_node: error: {err}', file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
