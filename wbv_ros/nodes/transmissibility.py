# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Transmissibility node: platform + body IMUs in, H1 / H2 / coherence out.

The subscription callbacks only read the stamp and append the serialized message to a list
(Python message delivery is the cost, not the numerics); the messages are decoded a block at a
time when they are pushed (a malformed one is dropped and counted then). As soon as every
stream has passed the stamp that completes the next Welch segment, the buffered samples go
into the core pipeline and an update is published, so the latency from a sample's stamp to the
update it completes is the processing time. A slow timer also drains the buffers so they stay
small when no segment is due.
"""

from __future__ import annotations

import struct
import sys
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64MultiArray

from wbv_ros.core import params as P
from wbv_ros.core.errors import DataError
from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
from wbv_ros.nodes.messages import imu_block, status, summary_msg, transmissibility_msgs
from wbv_ros.nodes.mounting import NodeMounting
from wbv_ros.nodes.plotting_msgs import PlotPublishers
from wbv_ros.nodes.runtime import (
    declare,
    DIAGNOSTICS_TOPIC,
    ERROR,
    hardware_id,
    IMU_QOS,
    imu_qos,
    InputGuard,
    make_executor,
    node_kwargs,
    OK,
    spin_node,
    status_name,
    validating_callback,
    values,
    WARN,
)

# IMU_QOS, make_executor and spin_node live in nodes/runtime.py (re-exported for old callers)
__all__ = ['TransmissibilityNode', 'main', 'IMU_QOS', 'make_executor', 'spin_node']

_STAMP = {1: struct.Struct('<iI'), 0: struct.Struct('>iI')}  # CDR byte order -> sec, nanosec
COUNTERS_WARN = ('duplicates', 'out_of_order', 'non_finite', 'saturated', 'breaks',
                 'rate_changes', 'overflow', 'missing', 'jumps_back')


class TransmissibilityNode(Node):
    """Streams transmissibility estimates of the configured body segments."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_transmissibility', **node_kwargs(kwargs))
        declare(self, P.TRANSMISSIBILITY_PARAMS)  # ConfigError (rcl's check): refuse
        self._vals = values(self, P.TRANSMISSIBILITY_PARAMS)
        self.config: PipelineConfig = P.pipeline_config(self._vals)  # ConfigError: refuse
        self.guard = InputGuard(self.get_logger())
        self._heard: dict[str, float] = {}  # stream -> monotonic time of its last message
        prefix = self._vals['output_prefix'].rstrip('/')
        qos = QoSProfile(depth=10)
        self._pubs = {k: self.create_publisher(Float64MultiArray, f'{prefix}/{k}', qos)
                      for k in ('frequency', 'h1', 'h2', 'coherence', 'multiple_coherence')}
        self._summary_pub = self.create_publisher(DiagnosticArray, f'{prefix}/summary', qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos)
        self._plot = PlotPublishers(self, prefix, qos)  # Foxglove / PlotJuggler topics
        self._subs: dict[str, Any] = {}
        self._frames: dict[str, str] = {}  # stream -> frame_id of its first message
        self._last_counters: dict[str, dict[str, float]] = {}
        self._problems: list[str] = []
        self._build(self.config)
        # Mounting: every sample block is rotated into the ISO axes in _drain (ConfigError:
        # refuse to start).
        self.mounting = NodeMounting(
            self, P.TRANSMISSIBILITY_PARAMS, lambda v: ['platform', *v['segments']],
            lambda v: float(v['align.saturation_mps2']))
        self.add_on_set_parameters_callback(
            validating_callback(self, P.TRANSMISSIBILITY_PARAMS, P.pipeline_config))
        self.add_post_set_parameters_callback(self._post_set)
        self._drain_timer = self.create_timer(0.25, self._drain)
        self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                             self._publish_diagnostics)
        self.updates = 0

    # -- set-up ------------------------------------------------------------------------------
    def _build(self, config: PipelineConfig) -> None:
        self.config = config
        self.pipeline = TransmissibilityPipeline(config)
        self._buf: dict[str, list[bytes]] = {s: [] for s in config.streams}
        self._latest: dict[str, int] = {s: -1 for s in config.streams}  # of decoded samples
        self._seen: dict[str, int] = {s: -1 for s in config.streams}  # stamps read on arrival
        self._due: int = 0  # unknown until the grid starts: check on every message
        self._published_segments = -1
        self._last_pub = -float('inf')
        wanted = set(config.streams)
        for name in list(self._subs):
            if name not in wanted:
                self.destroy_subscription(self._subs.pop(name))
        for name in config.streams:
            if name not in self._subs:
                topic = self._vals['platform_topic'] if name == 'platform' else \
                    self._vals['body_topic'].replace('{segment}', name)
                self._subs[name] = self.create_subscription(
                    Imu, topic, self.guard.wrap(name, self._callback(name)), imu_qos(), raw=True,
                    qos_overriding_options=QoSOverridingOptions.with_default_policies())

    def _post_set(self, changes: list[Any]) -> None:
        self._vals = values(self, P.TRANSMISSIBILITY_PARAMS)
        config = P.pipeline_config(self._vals)
        if config != self.config:
            # A new estimator configuration cannot be averaged with the old one: restart.
            self.get_logger().info('configuration changed: transmissibility restarted')
            self._build(config)
        if any(p.name == 'diagnostics_period_s' for p in changes):
            self._diag_timer.cancel()
            self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                                 self._publish_diagnostics)

    # -- hot path ------------------------------------------------------------------------------
    def _callback(self, name: str) -> Callable[[bytes], None]:
        # Raw subscription: only the stamp is read here (it tells when a segment is due); the
        # CDR bytes are decoded a block at a time in _drain, cheaper than per message.
        heard = self._heard

        def cb(raw: bytes) -> None:
            buf = self._buf.get(name)
            if buf is None:
                return  # a stream just removed by a segments change: already queued
            # a message too short for a stamp raises here: the guard counts it
            sec, nsec = _STAMP[raw[1]].unpack_from(raw, 4)
            buf.append(raw)
            heard[name] = time.monotonic()
            t = sec * 1_000_000_000 + nsec
            seen = self._seen
            if t > seen[name]:
                seen[name] = t
            if t >= self._due and min(seen.values()) >= self._due:
                self._drain()
        return cb

    def _drain(self) -> None:
        """Push buffered samples into the pipeline; publish if a new segment is there."""
        new = 0
        for name, buf in self._buf.items():
            if not buf:
                continue
            raws = buf[:]
            buf.clear()
            # Stamps stay integers: float64 would lose the nanoseconds of an epoch stamp.
            batch = imu_block(raws, name, self.guard, self.get_logger())
            if name not in self._frames and batch.frame_id:
                self._frames[name] = batch.frame_id
            t = batch.t_ns
            if t.size == 0:
                continue
            self._latest[name] = max(self._latest[name], int(t.max()))
            acc = self.mounting.apply(name, t, batch.acc)
            try:
                new += self.pipeline.push(name, t, acc)
            except DataError as err:  # never raise out of a callback: report it
                self._report(f'{name}: {err}')
        due = self.pipeline.next_segment_due_ns()
        if due is not None:
            slow = self.pipeline.slowest_rate_hz()
            # Two samples of the slowest stream complete the interpolation stencil.
            self._due = due + int(2.5e9 / slow)
        if new or self.pipeline.n_segments != self._published_segments:
            # Also catches an update held back by publish_period_s.
            self._maybe_publish()

    def _maybe_publish(self) -> None:
        now = time.monotonic()
        if now - self._last_pub < float(self._vals['publish_period_s']):
            return
        seg = self.pipeline.n_segments
        if seg == self._published_segments or not self.pipeline.ready:
            return
        tr = self.pipeline.estimate()
        for key, msg in transmissibility_msgs(tr).items():
            self._pubs[key].publish(msg)
        t_last = max(self._latest.values())
        self._summary_pub.publish(summary_msg(self.pipeline.summaries(tr, all_peaks=False),
                                              self.pipeline.n_averages, t_last,
                                              hardware_id(None, self._summary_pub.topic_name),
                                              self.pipeline.estimate_note()))
        self._plot.publish(tr, t_last, self._vals)
        self._published_segments = seg
        self._last_pub = now
        self.updates += 1

    # -- health --------------------------------------------------------------------------------
    def _report(self, problem: str) -> None:
        self._problems.append(problem)
        self.get_logger().warning(problem, throttle_duration_sec=5.0)

    def _publish_diagnostics(self) -> None:
        self._drain()
        h = self.pipeline.health()
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        now = time.monotonic()
        stale_s = float(self._vals['stale_s'])
        for name, c in h['streams'].items():
            last = self._last_counters.get(name, {})
            c = {**c, 'malformed': self.guard.malformed.get(name, 0)}
            grew = [k for k in (*COUNTERS_WARN, 'malformed') if c.get(k, 0) > last.get(k, 0)]
            level, text = OK, 'ok'
            silent = now - self._heard[name] if name in self._heard else None
            if c['received'] == 0 and not c['malformed']:
                level, text = WARN, 'no data yet'
            elif silent is not None and silent > stale_s:
                level, text = WARN, f'stale: no message for {silent:.1f} s'
            elif grew:
                level, text = WARN, 'bad input: ' + ', '.join(grew)
            gravity = self.mounting.warnings(name)
            if gravity and level == OK:
                level, text = WARN, gravity[0]
            # The topic tells apart graphs whose sensors share frame names (two rigs).
            topic = self._subs[name].topic_name if name in self._subs else name
            msg.status.append(status(status_name(self, name), level, text,
                                     {**c, **self.mounting.values(name), 'topic': topic},
                                     hardware_id(self._frames.get(name), topic)))
            self._last_counters[name] = dict(c)
        level = ERROR if self._problems else OK
        text = '; '.join(self._problems[-3:]) if self._problems else 'ok'
        self._problems.clear()
        note = self.pipeline.estimate_note()
        if note and level == OK:
            level, text = WARN, note
        msg.status.append(status(
            status_name(self, 'estimate'), level, text,
            {'n_averages': h['n_averages'], 'n_segments': h['n_segments'],
             'aligned_samples': h['aligned_samples'],
             'discarded_samples': h['discarded_samples'], 'restarts': h['restarts'],
             'updates': self.updates}, hardware_id(None, self._summary_pub.topic_name)))
        self._diag_pub.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros transmissibility_node``."""
    sys.exit(spin_node(TransmissibilityNode, args, 'wbv_ros transmissibility node'))


if __name__ == '__main__':
    main()
