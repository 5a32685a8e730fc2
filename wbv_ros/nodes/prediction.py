# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Prediction node: platform IMU in, model-predicted body IMUs out.

A thin adapter around :class:`wbv_ros.core.predict.Predictor`: the subscription only
buffers platform messages; what has arrived is predicted in one step every ``latency_s``
(default 5 ms: one block of ~5 samples at 1 kHz instead of five single-sample steps, so the
per-step cost is shared), or at once when ``batch`` messages are waiting (``latency_s`` = 0:
each message as it arrives). The predictions do not depend on the batching (the predictor's
decisions depend on the samples only). Each predicted sample goes out on
``/wbv/predicted/<segment>/imu`` with the stamp of the platform sample it came from. The
subscription takes the serialized message and reads only the stamp and the linear
acceleration out of the CDR bytes (about 4x cheaper than building an ``Imu`` object). The model
is chosen by parameters (catalog name or model file, subject, overrides) and can be swapped
at run time; a change that names an unknown or unstable model is refused with the reason
and the running model stays.

While something subscribes to ``trace_topic`` (the dashboard), the node also publishes the
measured-vs-predicted trace: block means at ``trace_rate_hz`` (default 50 Hz) of the platform,
the measured body IMUs (``body_topic``, subscribed only then; only ``trace_segments`` when
set) and the predictions, every ``trace_period_s`` as one ``Float64MultiArray`` with dims
``[sample, column]``; the column dimension's label lists the columns,
``t,platform.x,platform.y,platform.z,head.x,...,predicted/head.z`` (``t`` = bin centre [s],
accelerations [m/s²], NaN where a stream had no sample in the bin). README "prediction_node".
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from wbv_ros.core.dashboard import TraceDecimator
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.predict import PREDICTION_PARAMS, Predictor, predictor_from_params
from wbv_ros.nodes.messages import imu_sample, multiarray, status
from wbv_ros.nodes.mounting import NodeMounting
from wbv_ros.nodes.runtime import (
    declare,
    DIAGNOSTICS_TOPIC,
    hardware_id,
    imu_frame_id,
    imu_qos,
    InputGuard,
    node_kwargs,
    OK,
    spin_node,
    status_name,
    values,
    WARN,
)
from wbv_ros.offline.imucodec import ImuMessage, ImuTemplate

__all__ = ['COUNTERS_WARN', 'main', 'MODEL_KEYS', 'predicted_template', 'PredictionNode']

MODEL_KEYS = ('model', 'mass_kg', 'height_m', 'posture', 'set', 'method', 'rate_window',
              'rate_tolerance', 'gap_factor')
COUNTERS_WARN = ('duplicates', 'out_of_order', 'non_finite', 'saturated', 'gaps',
                 'rate_changes')


class PredictionNode(Node):
    """Publishes the model-predicted acceleration of each body segment the model has."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_prediction', **node_kwargs(kwargs))
        declare(self, PREDICTION_PARAMS)
        self._vals = values(self, PREDICTION_PARAMS)
        self.predictor: Predictor = predictor_from_params(self._vals)  # ConfigError: refuse
        self._pub_qos = QoSProfile(depth=200)
        self._pubs: dict[str, Any] = {}
        self._make_publishers()
        # Mounting of the platform IMU: its samples are rotated into the ISO axes in _drain.
        self.mounting = NodeMounting(self, PREDICTION_PARAMS, lambda v: ['platform'])
        self._buf: list[tuple[int, float, float, float]] = []
        # Platform samples of the lean path (latency_s = 0) not yet given to the gravity tracker.
        self._track_buf: list[tuple[int, float, float, float]] = []
        self._platform_frame = ''
        self.guard = InputGuard(self.get_logger())  # malformed messages: dropped, counted
        self._malformed_seen = 0
        self._sub = self.create_subscription(
            Imu, self._vals['platform_topic'], self.guard.wrap('platform', self._on_raw),
            imu_qos(), raw=True,
            qos_overriding_options=QoSOverridingOptions.with_default_policies())
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                               QoSProfile(depth=10))
        self._candidate: Predictor | None = None
        self._refusals: list[str] = []
        self._last_counters: dict[str, float] = {}
        self.swaps = 0
        self.published = 0
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)
        self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                             self._publish_diagnostics)
        self._batch_timer: Any = None
        self._make_batch_timer()
        self._trace: _Trace | None = None
        self._trace_pub = self.create_publisher(Float64MultiArray, self._vals['trace_topic'],
                                                QoSProfile(depth=10))
        if float(self._vals['trace_rate_hz']) > 0:
            self.create_timer(float(self._vals['trace_period_s']), self._publish_trace)
        self.get_logger().info(f'model {self.predictor.model_name}: predicting '
                               f'{", ".join(self.predictor.segments)}')

    # -- model ---------------------------------------------------------------------------------
    def _make_publishers(self) -> None:
        pattern = self._vals['predicted_topic']
        wanted = set(self.predictor.segments)
        for seg in list(self._pubs):
            if seg not in wanted:
                self.destroy_publisher(self._pubs.pop(seg))
        for seg in self.predictor.segments:
            if seg not in self._pubs:
                self._pubs[seg] = self.create_publisher(
                    Imu, pattern.replace('{segment}', seg), self._pub_qos)
        self._templates = {seg: predicted_template(seg) for seg in self._pubs}

    def _on_set(self, changes: list[Any]) -> SetParametersResult:
        pending = {p.name: p.value for p in changes}
        self._candidate = None
        if not any(k in MODEL_KEYS for k in pending):
            return SetParametersResult(successful=True)
        vals = values(self, PREDICTION_PARAMS, pending)
        try:
            # The measured rate carries over: the new model starts without a hold.
            self._candidate = predictor_from_params(vals, rate_hz=self.predictor.rate_hz)
        except ConfigError as err:
            reason = f'refused: {err}'
            self._refusals.append(reason)
            self.get_logger().warning(reason)
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _post_set(self, changes: list[Any]) -> None:
        self._vals = values(self, PREDICTION_PARAMS)
        if self._candidate is not None:
            self._drain()
            self.predictor, self._candidate = self._candidate, None
            self._make_publishers()
            self._last_counters = {}
            self.swaps += 1
            self.get_logger().info(f'model swapped to {self.predictor.model_name}: predicting '
                                   f'{", ".join(self.predictor.segments)}')
        if any(p.name == 'trace_segments' for p in changes):
            self._drop_trace()  # rebuilt with the new body subscriptions at the next period
        if any(p.name == 'latency_s' for p in changes):
            self._drain()
            self._make_batch_timer()
        if any(p.name == 'diagnostics_period_s' for p in changes):
            self._diag_timer.cancel()
            self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                                 self._publish_diagnostics)

    # -- hot path ------------------------------------------------------------------------------
    def _make_batch_timer(self) -> None:
        """Create the timer that predicts what has arrived every ``latency_s`` (none for 0)."""
        if self._batch_timer is not None:
            self.destroy_timer(self._batch_timer)
            self._batch_timer = None
        latency = float(self._vals['latency_s'])
        self._batch_now = latency <= 0.0
        if not self._batch_now:
            self._batch_timer = self.create_timer(latency, self._drain)

    def _on_raw(self, raw: bytes) -> None:
        smp = imu_sample(raw)
        if not self._platform_frame:
            self._platform_frame = imu_frame_id(raw)
        if self._trace is not None:
            self._trace.buf['platform'].append(smp)
        if self._batch_now and not self._buf:
            self._predict_one(smp)
            return
        self._buf.append(smp)
        if self._batch_now or len(self._buf) >= self._vals['batch']:
            self._drain()

    def _predict_one(self, smp: tuple[int, float, float, float]) -> None:
        """
        Predict one platform sample as it arrives (``latency_s`` = 0): the lean path.

        ``Predictor.push_sample`` (one product for a regular sample) instead of a block push;
        the gravity tracker gets the samples in blocks (:meth:`_track`), which it does not
        use for the rotation, so the predictions equal the batched path's.
        """
        t, x, y, z = smp
        self._track_buf.append(smp)
        if len(self._track_buf) >= 256:
            self._track()
        if self.mounting.rotates('platform'):
            x, y, z = self.mounting.rotate('platform', np.array([[x, y, z]]))[0].tolist()
        ts, rows = self.predictor.push_sample(t, x, y, z)
        if ts:
            self._publish_rows(ts, rows)

    def _track(self) -> None:
        """Feed the platform samples of the lean path to the gravity tracker."""
        if self._track_buf:
            buf, self._track_buf = self._track_buf, []
            # Stamps stay integers (float64 would round an epoch stamp).
            t = np.fromiter((b[0] for b in buf), np.int64, len(buf))
            self.mounting.track('platform', t, np.array([b[1:] for b in buf]))

    def _publish_rows(self, ts: list[int], rows: np.ndarray) -> None:
        """Publish :meth:`Predictor.push_sample`'s rows (segment ``i`` in columns 3i..3i+2)."""
        t_ns = np.array(ts, dtype=np.int64)
        for i, seg in enumerate(self.predictor.segments):
            self._publish(seg, t_ns, rows[:, 3 * i:3 * i + 3])

    def _publish(self, seg: str, t_ns: np.ndarray, acc: np.ndarray) -> None:
        """Publish one segment's predicted samples (and keep them for the trace)."""
        if self._trace is not None and seg in self._trace.pred:
            self._trace.pred[seg].append((t_ns, acc))
        # Serialized bytes from the segment's template (publish() of bytes sends them as they
        # are): no Imu object is built or converted per sample.
        publish, pack = self._pubs[seg].publish, self._templates[seg].pack
        for t, (x, y, z) in zip(t_ns.tolist(), acc.tolist()):
            publish(pack(t, x, y, z))
        self.published += t_ns.size

    def _drain(self) -> None:
        """Predict the buffered platform samples and publish the predictions."""
        if not self._buf:
            return
        self._track()  # the lean path's samples first: the tracker sees them in order
        buf, self._buf = self._buf, []
        arr = np.array(buf)
        t = np.array([b[0] for b in buf], dtype=np.int64)
        out = self.predictor.push(t, self.mounting.apply('platform', t, arr[:, 1:]))
        for seg, blk in out.items():
            if blk.t_ns.size:
                self._publish(seg, blk.t_ns, blk.acc)

    # -- trace (dashboard) ----------------------------------------------------------------------
    def _drop_trace(self) -> None:
        if self._trace is not None:
            for sub in self._trace.subs:
                self.destroy_subscription(sub)
            self._trace = None

    def _publish_trace(self) -> None:
        """Start/stop the trace with its subscribers; publish the bins that are complete."""
        wanted = self._trace_pub.get_subscription_count() > 0
        segs = tuple(self.predictor.segments)
        chosen = {s.strip() for s in str(self._vals['trace_segments']).split(',') if s.strip()}
        measured = tuple(s for s in segs if not chosen or s in chosen)
        if self._trace is not None and (not wanted or self._trace.segments != segs
                                        or self._trace.measured != measured):
            self._drop_trace()
        if not wanted:
            return
        if self._trace is None:
            self._trace = _Trace(segs, measured, float(self._vals['trace_rate_hz']))
            for seg in measured:
                # The callback is the list's append itself (no Python frame per 1 kHz message);
                # the bytes are decoded at the trace period, a malformed one dropped there.
                self._trace.subs.append(self.create_subscription(
                    Imu, self._vals['body_topic'].replace('{segment}', seg),
                    self._trace.buf[seg].append, imu_qos(), raw=True,
                    qos_overriding_options=QoSOverridingOptions.with_default_policies()))
            return
        rows = self._trace.rows()
        if rows.size:
            self._trace_pub.publish(multiarray(rows, ['sample', self._trace.label]))

    # -- health --------------------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        self._drain()
        self._track()
        p = self.predictor
        st = p.status()
        c = p.counters
        grew = [k for k in COUNTERS_WARN if st[k] > self._last_counters.get(k, 0)]
        self._last_counters = {k: st[k] for k in COUNTERS_WARN}
        rate = p.rate_hz
        if c.received == 0:
            level, text = WARN, f'{p.model_name}: waiting for platform samples'
        elif not math.isfinite(rate):
            level, text = OK, f'{p.model_name}: measuring the platform rate'
        else:
            level, text = OK, f'{p.model_name} at {rate:.2f} Hz ({p.config.method}), stable'
        if grew:
            level, text = WARN, f'{text}; platform input: {", ".join(grew)}'
        malformed = sum(self.guard.malformed.values())
        if malformed > self._malformed_seen:
            level, text = WARN, f'{text}; {self.guard.last_problem}'
        self._malformed_seen = malformed
        if self._refusals:
            level, text = WARN, f'{text}; {self._refusals[-1]}'
        gravity = self.mounting.warnings('platform')
        if gravity:
            level, text = WARN, f'{text}; {gravity[0]}'
        st.update(self.mounting.values('platform'))
        st.update(swaps=self.swaps, published=self.published, malformed=malformed,
                  segments=','.join(p.segments), refusals=len(self._refusals))
        self._refusals.clear()
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        # The model's input is the platform sensor: its frame identifies the hardware.
        st['topic'] = self._sub.topic_name  # tells graphs apart on a shared /diagnostics
        msg.status.append(status(status_name(self, 'model'), level, text, st,
                                 hardware_id(self._platform_frame, self._sub.topic_name)))
        self._diag_pub.publish(msg)


class _Trace:
    """Buffers of the trace (platform, measured and predicted segments) and its decimator."""

    def __init__(self, segments: tuple[str, ...], measured: tuple[str, ...],
                 rate_hz: float) -> None:
        self.segments, self.measured = segments, measured
        streams = ('platform', *measured, *(f'predicted/{s}' for s in segments))
        self.decimator = TraceDecimator(streams, rate_hz)
        self.label = ','.join(['t', *self.decimator.columns])
        # Raw body messages and platform samples as they come; predicted blocks as arrays.
        self.buf: dict[str, list[Any]] = {s: [] for s in ('platform', *measured)}
        self.pred: dict[str, list[tuple[Any, Any]]] = {s: [] for s in segments}
        self.subs: list[Any] = []

    def rows(self) -> np.ndarray:
        d = self.decimator
        for name, buf in self.buf.items():
            if buf:
                # Cleared in place: the body subscriptions append to these very lists.
                got = [b if isinstance(b, tuple) else _sample_or_none(b) for b in buf]
                smp = [b for b in got if b is not None]  # a malformed body message: dropped
                buf.clear()
                if not smp:
                    continue
                # Stamps stay integers (float64 would round an epoch stamp).
                d.push(name, np.fromiter((b[0] for b in smp), np.int64, len(smp)),
                       np.array([b[1:] for b in smp], dtype=np.float64))
        for seg, blocks in self.pred.items():
            if blocks:
                self.pred[seg] = []
                d.push(f'predicted/{seg}', np.concatenate([b[0] for b in blocks]),
                       np.concatenate([b[1] for b in blocks]))
        return d.pop()


def _sample_or_none(raw: bytes) -> tuple[int, float, float, float] | None:
    """:func:`imu_sample`, or None for a message that cannot be parsed (trace only)."""
    try:
        return imu_sample(raw)
    except Exception:  # noqa: BLE001 -- any participant may send anything
        return None


def predicted_template(segment: str) -> ImuTemplate:
    """
    Serialize the Imu of one segment's predictions once, to re-stamp per sample.

    Frame ``<segment>_imu``; no orientation or angular velocity estimate (REP-145:
    ``orientation_covariance[0]`` = ``angular_velocity_covariance[0]`` = -1); zero
    linear-acceleration covariance (unknown).
    """
    unknown = (-1.0,) + (0.0,) * 8
    return ImuTemplate(ImuMessage(0, f'{segment}_imu', orientation_covariance=unknown,
                                  angular_velocity_covariance=unknown))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros prediction_node``."""
    sys.exit(spin_node(PredictionNode, args, 'wbv_ros prediction node'))


if __name__ == '__main__':
    main()
