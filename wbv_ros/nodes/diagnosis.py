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

from functools import partial
from pathlib import Path
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float64MultiArray

from wbv_ros.core import params as P
from wbv_ros.core.diagnose import LiveMonitor
from wbv_ros.core.errors import ConfigError, ModelError, WbvError
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models import build_model, load_model_file
from wbv_ros.nodes.messages import from_multiarray, status
from wbv_ros.nodes.runtime import (
    declare,
    DIAGNOSTICS_TOPIC,
    guarded_subscription,
    hardware_id,
    InputGuard,
    node_kwargs,
    OK,
    spin_node,
    status_name,
    values,
    WARN,
)

__all__ = ['DiagnosisNode', 'main']


def _model(cfg: P.DiagnosisConfig) -> Any:
    """Build the running model named by the parameters (ConfigError when it cannot be)."""
    try:
        if cfg.model.endswith(('.yaml', '.yml')) or Path(cfg.model).is_file():
            return load_model_file(cfg.model)
        return build_model(cfg.model, cfg.mass_kg if cfg.mass_kg > 0 else None,
                           cfg.height_m if cfg.height_m > 0 else None, cfg.posture or None)
    except (ModelError, WbvError, OSError) as err:
        raise ConfigError(f'model {cfg.model!r}: {err}') from None


class DiagnosisNode(Node):
    """Live mismatch alerts of the running model."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_diagnosis', **node_kwargs(kwargs))
        declare(self, P.DIAGNOSIS_PARAMS)  # every parameter is read-only: no on-set check
        cfg = P.diagnosis_config(values(self, P.DIAGNOSIS_PARAMS))  # ConfigError: refuse
        self.config = cfg
        self.model = _model(cfg)
        self.monitor = LiveMonitor(self.model, cfg.band_hz, cfg.alpha, cfg.min_averages,
                                   cfg.min_coherence)
        self._nperseg = cfg.nperseg
        self._window = cfg.window
        prefix = cfg.input_prefix.rstrip('/')
        qos = QoSProfile(depth=10)
        self.guard = InputGuard(self.get_logger())
        self._latest: dict[str, Any] = {}
        for key in ('frequency', 'h1', 'coherence', 'multiple_coherence'):
            guarded_subscription(self, self.guard, key, Float64MultiArray, f'{prefix}/{key}',
                                 partial(self._latest.__setitem__, key), qos)
        self._summary_sub = guarded_subscription(self, self.guard, 'summary', DiagnosticArray,
                                                 f'{prefix}/summary', self._on_summary, qos)
        self._pub = self.create_publisher(DiagnosticArray, cfg.output_topic, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos)
        self.create_timer(cfg.diagnostics_period_s, self._publish_health)
        self.last: dict[str, Any] | None = None
        self.checks = 0
        self.problems: list[str] = []
        self._malformed_seen = 0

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
        except (WbvError, ValueError, IndexError, np.linalg.LinAlgError) as err:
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
        malformed = sum(self.guard.malformed.values())
        if malformed > self._malformed_seen:
            level, msg = max(level, WARN), self.guard.last_problem
        self._malformed_seen = malformed
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status.append(status(status_name(self, self.model.name), level, msg,
                                 {'checks': self.checks, 'malformed': malformed},
                                 hardware_id(None, self._summary_sub.topic_name)))
        self._diag_pub.publish(arr)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros diagnosis_node``."""
    sys.exit(spin_node(DiagnosisNode, args, 'wbv_ros diagnosis node'))


if __name__ == '__main__':
    main()
