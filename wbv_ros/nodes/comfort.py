# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Comfort node: ISO 2631-1 comfort and exposure metrics of every IMU location, live.

Each location - the platform, every body segment and, when published, every predicted
segment (``/wbv/predicted/<segment>/imu``) - has its own
:class:`~wbv_ros.core.comfort.LocationMeter` running at that sensor's own rate, measured from
``header.stamp``. Body locations also get SEAT ratios against the platform and, optionally,
the weighted transmissibility from their own aligner + Welch pipeline.

The subscription callbacks only append ``(stamp, x, y, z)`` to a list; a timer every
``publish_period_s`` pushes the buffers through the core and publishes:

* ``/wbv/comfort`` (``diagnostic_msgs/DiagnosticArray``): one status per location, name =
  location (``platform``, ``head``, ``predicted/head``), level = alarm level, values as in
  :func:`wbv_ros.core.comfort.location_values`;
* ``/wbv/comfort/<location>/<metric>`` (``std_msgs/Float64``) for each metric listed in
  ``float_topics`` (publishers appear with the location's first metrics);
* ``/wbv/comfort/alarms`` (``diagnostic_msgs/DiagnosticArray``): the person's exposure
  alarms, one status per metered location (name = location, level OK / WARN for the EU
  action value or the comfort warning threshold / ERROR for the limit value or the comfort
  error threshold), every ``diagnostics_period_s``;
* ``/diagnostics``: the graph's health only - per location the stream health (rate,
  counters, refusal reason), every ``diagnostics_period_s``. An uncomfortable ride on a
  healthy graph is OK there: the alarms are not system faults.

Names are relative to the node's namespace (``/wbv`` by default).

``~/reset`` (``std_srvs/Trigger``, offered only with ``reset_enabled: true``) starts a new
exposure: every meter, SEAT, spectrum and the exposure record are cleared (so is any change of
a meter parameter, posture or segments).

One IMU is enough: with ``segments: []`` only the platform is metered. A prediction whose
model leaves an axis out (NaN on it) is metered on its finite axes; ``axes`` says which.

Exposure across restarts (``exposure.persist``, default on): every ``exposure.state_period_s``
and at shutdown the partial exposures of the shift are written atomically to
``exposure.state_file`` (:mod:`wbv_ros.core.exposure_record`); a restarted node reads them back
(validated: a corrupt record is reported on ``/diagnostics`` and ignored) and publishes the
daily values combined from every part (``A(8) = sqrt(sum a_i**2 T_i / 8 h)``, ``VDV = (sum
VDV_i**4)**0.25``).
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from wbv_ros.core import params as P
from wbv_ros.core.align import LossCounter
from wbv_ros.core.comfort import (
    alarm,
    combine_metrics,
    ComfortConfig,
    ComfortMetrics,
    exposure_values,
    location_values,
    LocationMeter,
)
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.exposure_record import read_record, record_doc, RecordError, write_record
from wbv_ros.core.pipeline import TransmissibilityPipeline
from wbv_ros.core.seat import InputSpectrum, seat_values, weighted_transmissibilities
from wbv_ros.nodes.messages import imu_block, status, time_msg
from wbv_ros.nodes.mounting import NodeMounting
from wbv_ros.nodes.runtime import (
    ALARMS_SUFFIX,
    declare,
    DIAGNOSTICS_TOPIC,
    ERROR,
    hardware_id,
    imu_qos,
    InputGuard,
    node_kwargs,
    OK,
    spin_node,
    status_name,
    validating_callback,
    values,
    WARN,
)
from wbv_ros.offline.imucodec import ImuBatch

__all__ = ['ALARM_KEYS', 'ComfortNode', 'COUNTERS_WARN', 'main', 'PIPELINE_MAX_WAIT_S',
           'PLATFORM']

PLATFORM = 'platform'
COUNTERS_WARN = ('duplicates', 'out_of_order', 'non_finite', 'malformed', 'missing')
_REBUILD_FIELDS = ('meter', 'segments', 'predicted', 'transmissibility')
ALARM_KEYS = ('label', 'vector_sum', 'a8', 'exposure_reference_s', 'time_to_eav_s',
              'time_to_elv_s', 'vdv_exposure', 'time_to_vdv_eav_s', 'time_to_vdv_elv_s',
              'eav_exceeded', 'elv_exceeded')


PIPELINE_MAX_WAIT_S = 1.0
"""Longest the spectral pipelines wait for samples when no Welch segment can be due [s]."""


class _Location:
    """One metered location: its meter, input buffer and (body) spectral pipeline."""

    def __init__(self, name: str, config: ComfortConfig, body: bool) -> None:
        self.name = name
        # a model may predict only some axes (NaN on the others): meter the finite ones
        self.meter = LocationMeter(name, config.meter,
                                   absent_axes_allowed=name.startswith('predicted/'))
        self.previous: list[ComfortMetrics] = []  # partial exposures before this run
        self.buf: list[bytes] = []  # serialized Imu, decoded in blocks by drain
        self.body = body
        self.pipeline: TransmissibilityPipeline | None = None
        self.spectrum: InputSpectrum | None = None
        # weighted transmissibility of the current estimate: recomputed only when a Welch
        # segment has been averaged (every nperseg / 2 grid samples), not every publish
        self.weighted: tuple[tuple[int, int, tuple[str, str, str]], dict[str, float]] | None \
            = None
        # (stream, stamps, acc) not yet pushed into the pipeline, and since when (monotonic)
        self.pending: list[tuple[str, np.ndarray, np.ndarray]] = []
        self.pending_since = 0.0
        if body and config.transmissibility is not None:
            self.pipeline = TransmissibilityPipeline(config.transmissibility)
            self.spectrum = InputSpectrum(self.pipeline)
        self.level = OK
        self.reasons: list[str] = []
        self.last_counters: dict[str, float] = {}
        self.values: dict[str, Any] | None = None
        self.frame_id = ''  # header.frame_id of the stream's first message

    def reset(self) -> None:
        self.meter.reset()
        self.previous = []
        self.buf.clear()
        self.pending.clear()
        if self.pipeline is not None and self.spectrum is not None:
            self.pipeline.reset()
            self.spectrum.reset()
        self.weighted = None
        self.level, self.reasons, self.values = OK, [], None


class ComfortNode(Node):
    """Publishes ISO 2631-1 comfort / exposure metrics of the platform and body IMUs."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('wbv_comfort', **node_kwargs(kwargs))
        declare(self, P.COMFORT_PARAMS)  # ConfigError (rcl's check): refuse
        self._vals = values(self, P.COMFORT_PARAMS)
        self.config: ComfortConfig = P.comfort_config(self._vals)  # ConfigError: refuse
        self.guard = InputGuard(self.get_logger())
        self._heard: dict[str, float] = {}  # location -> monotonic time of its last message
        self._loss: dict[str, LossCounter] = {}  # location -> samples missing in its stamps
        self._newest: dict[str, int] = {}  # location -> newest stamp drained [ns]
        self._prefix = str(self._vals['output_prefix']).rstrip('/')
        qos = QoSProfile(depth=10)
        self._comfort_pub = self.create_publisher(DiagnosticArray, self._prefix, qos)
        self._alarm_pub = self.create_publisher(DiagnosticArray,
                                                f'{self._prefix}/{ALARMS_SUFFIX}', qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos)
        self._float_pubs: dict[str, Any] = {}
        self._subs: dict[str, Any] = {}
        self.locations: dict[str, _Location] = {}
        self._problems: list[str] = []
        self.publications = 0
        self.resets = 0
        self._record_note: tuple[int, str] | None = None  # (level, text) for /diagnostics
        self.state_path = self._state_path()
        self._build()
        # Mounting: measured (not predicted) blocks are rotated into the ISO axes in drain.
        self.mounting = NodeMounting(self, P.COMFORT_PARAMS,
                                     lambda v: [PLATFORM, *v['segments']],
                                     lambda v: float(v.get('saturation_mps2', 156.9)))
        self._load_record()
        self.add_on_set_parameters_callback(
            validating_callback(self, P.COMFORT_PARAMS, P.comfort_config))
        self.add_post_set_parameters_callback(self._post_set)
        self._reset_srv = self.create_service(Trigger, '~/reset', self._on_reset) \
            if self.config.reset_enabled else None
        self._state_timer = self.create_timer(self.config.state_period_s, self.save_record) \
            if self.state_path is not None else None
        self._pub_timer = self.create_timer(float(self._vals['publish_period_s']),
                                            self.publish_metrics)
        self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                             self.publish_diagnostics)

    # -- exposure record -----------------------------------------------------------------------
    def _state_path(self) -> Path | None:
        if not self.config.persist:
            return None
        if self.config.state_file:
            return Path(os.path.expanduser(self.config.state_file))
        home = Path(os.environ.get('ROS_HOME') or Path.home() / '.ros')
        name = self.get_fully_qualified_name().strip('/').replace('/', '_')
        return home / 'wbv_ros' / f'{name}_exposure.json'

    def _load_record(self) -> None:
        """Continue the shift from the record (a bad record is reported, never fatal)."""
        if self.state_path is None:
            return

        def preset_of(name: str) -> Any:
            return self.config.meter.meter_preset() if name in self.locations else None
        try:
            parts, note = read_record(self.state_path, preset_of, time.time(),
                                      self.config.max_age_s)
        except (RecordError, ConfigError) as err:
            kept = self.state_path.with_name(self.state_path.name + '.corrupt')
            try:  # keep the evidence; the node writes a fresh record
                os.replace(self.state_path, kept)
                where = f' (kept as {kept})'
            except OSError:
                where = ''
            # a lost part of the shift stays visible (WARN) until the next reset
            self._record_note = (WARN, f'{err}; ignored{where}, a new exposure started')
            self.get_logger().warning(self._record_note[1])
            return
        for name, ms in parts.items():
            self.locations[name].previous = ms
        if note:
            self._record_note = (OK, note)
            self.get_logger().info(note)

    def exposure_parts(self, loc: _Location) -> list[ComfortMetrics]:
        """Partial exposures of a location: the previous runs' and this run's."""
        m = loc.meter.metrics()
        return loc.previous + ([m] if m is not None else [])

    def save_record(self) -> None:
        """Write the exposure record now (atomically; a failure is reported)."""
        if self.state_path is None:
            return
        parts = {name: self.exposure_parts(loc) for name, loc in self.locations.items()}
        if not any(parts.values()) and not self.state_path.exists():
            return
        try:
            write_record(self.state_path, record_doc(parts, time.time()))
        except (OSError, ValueError) as err:
            self._report(f'exposure record {self.state_path}: cannot write it ({err})')

    def destroy_node(self) -> None:
        """Write the exposure record a last time, then destroy the node."""
        if self.state_path is not None:
            self.drain()
            self.save_record()
        super().destroy_node()

    # -- set-up --------------------------------------------------------------------------------
    def _topic(self, name: str) -> str:
        if name == PLATFORM:
            return str(self._vals['platform_topic'])
        if name.startswith('predicted/'):
            return str(self._vals['predicted_topic']).replace('{segment}',
                                                              name.split('/', 1)[1])
        return str(self._vals['body_topic']).replace('{segment}', name)

    def _wanted(self) -> list[str]:
        names = [PLATFORM, *self.config.segments]
        if self.config.predicted:
            names += [f'predicted/{s}' for s in self.config.segments]
        return names

    def _build(self) -> None:
        """(Re)create every location and the subscriptions: a new measurement."""
        wanted = self._wanted()
        self.locations = {n: _Location(n, self.config, n != PLATFORM) for n in wanted}
        self._newest.clear()
        for name in list(self._subs):
            if name not in wanted:
                self.destroy_subscription(self._subs.pop(name))
        for name in wanted:
            if name not in self._subs:
                # raw: a malformed message fails in the guarded callback, not the executor
                self._subs[name] = self.create_subscription(
                    Imu, self._topic(name), self.guard.wrap(name, self._callback(name)),
                    imu_qos(), raw=True,
                    qos_overriding_options=QoSOverridingOptions.with_default_policies())

    def _post_set(self, changes: list[Any]) -> None:
        self._vals = values(self, P.COMFORT_PARAMS)
        config = P.comfort_config(self._vals)
        rebuild = any(getattr(config, f) != getattr(self.config, f) for f in _REBUILD_FIELDS)
        self.config = config
        if rebuild:
            self.get_logger().info('metering configuration changed: exposure restarted')
            self._build()
        names = {p.name for p in changes}
        if 'publish_period_s' in names:
            self._pub_timer.cancel()
            self._pub_timer = self.create_timer(float(self._vals['publish_period_s']),
                                                self.publish_metrics)
        if 'exposure.state_period_s' in names and self._state_timer is not None:
            self._state_timer.cancel()
            self._state_timer = self.create_timer(self.config.state_period_s, self.save_record)
        if 'diagnostics_period_s' in names:
            self._diag_timer.cancel()
            self._diag_timer = self.create_timer(float(self._vals['diagnostics_period_s']),
                                                 self.publish_diagnostics)

    def reset(self) -> None:
        """Start a new exposure: clear every meter, SEAT, spectrum and the record."""
        for loc in self.locations.values():
            loc.reset()
        self._newest.clear()
        self.resets += 1
        self._record_note = None
        self.save_record()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        self.reset()
        response.success = True
        response.message = (f'exposure reset ({len(self.locations)} locations); '
                            f'reset #{self.resets}')
        self.get_logger().info(response.message)
        return response

    # -- hot path ------------------------------------------------------------------------------
    def _callback(self, name: str) -> Callable[[bytes], None]:
        # Raw subscription: the CDR bytes are kept and decoded a block at a time in drain (a
        # malformed message is dropped and counted there).
        heard = self._heard

        def cb(raw: bytes) -> None:
            loc = self.locations.get(name)
            if loc is None:
                return  # a location just removed by a segments change: already queued
            loc.buf.append(raw)
            heard[name] = time.monotonic()
        return cb

    def _decode(self, name: str, loc: _Location) -> ImuBatch:
        buf = loc.buf
        loc.buf = []
        batch = imu_block(buf, name, self.guard, self.get_logger())
        if not loc.frame_id and batch.frame_id:
            loc.frame_id = batch.frame_id
        return batch

    def drain(self) -> None:
        """Push the buffered samples through the meters and pipelines."""
        arrays: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for name, loc in self.locations.items():
            if not loc.buf:
                continue
            batch = self._decode(name, loc)
            t, acc = batch.t_ns, batch.acc
            if t.size == 0:
                continue
            newest = int(t.max())
            if newest > self._newest.get(name, newest - 1):
                self._newest[name] = newest
            if not name.startswith('predicted/'):  # predictions are in ISO axes already
                acc = self.mounting.apply(name, t, acc)
            arrays[name] = (t, acc)
            self._loss.setdefault(name, LossCounter()).push(t)  # samples lost on the way
            try:
                loc.meter.push(t, acc)
            except DataError as err:  # never raise out of a callback: report it
                self._report(f'{name}: {err}')
        plat = arrays.get(PLATFORM)
        now = time.monotonic()
        for name, loc in self.locations.items():
            if loc.pipeline is None or loc.spectrum is None:
                continue
            if loc.meter.counters.received == 0:
                continue  # a stream that never came (e.g. no prediction): do not buffer
            if not loc.pending:
                loc.pending_since = now
            if plat is not None:
                loc.pending.append((PLATFORM, *plat))
            if name in arrays:
                loc.pending.append(('body', *arrays[name]))
            if loc.pending and (self._segment_possible(name, loc.pipeline)
                                or now - loc.pending_since >= PIPELINE_MAX_WAIT_S):
                self._feed(name, loc)

    def _segment_possible(self, name: str, pipeline: TransmissibilityPipeline) -> bool:
        """
        Whether the pending samples may complete a Welch segment (else they can wait).

        The segment's last grid sample is emitted only once both streams have a stamp past
        it, so while either stream's newest stamp is before it the estimate cannot change: the
        aligner and the accumulator give the same result for any block split, and pushing
        later only saves their per-push cost (about one push per segment instead of one per
        publish period). Only a rate-change restart is seen up to PIPELINE_MAX_WAIT_S later.
        """
        due = pipeline.next_segment_due_ns()
        if due is None:
            return True
        newest = min(self._newest.get(PLATFORM, 0), self._newest.get(name, 0))
        return newest >= due - 1_000_000  # 1 ms: far beyond the rounding of the due stamp

    def _feed(self, name: str, loc: _Location) -> None:
        """Push a location's pending samples (one block per stream) into its pipeline."""
        assert loc.pipeline is not None and loc.spectrum is not None
        pending, loc.pending = loc.pending, []
        try:
            for stream in (PLATFORM, 'body'):
                parts = [(t, a) for s, t, a in pending if s == stream]
                if len(parts) == 1:
                    loc.pipeline.push(stream, *parts[0])
                elif parts:
                    loc.pipeline.push(stream, np.concatenate([p[0] for p in parts]),
                                      np.concatenate([p[1] for p in parts]))
            loc.spectrum.sync()
        except DataError as err:
            self._report(f'{name} transmissibility: {err}')

    def _weighted(self, loc: _Location, weightings: tuple[str, str, str]
                  ) -> dict[str, float] | None:
        if loc.pipeline is None or loc.spectrum is None or not loc.pipeline.ready \
                or not loc.spectrum.ready:
            return None
        key = (loc.pipeline.version, loc.spectrum.version, weightings)
        if loc.weighted is None or loc.weighted[0] != key:
            tr = loc.pipeline.estimate()
            wt = weighted_transmissibilities(tr, loc.spectrum.gxx(),
                                             dict(zip(('x', 'y', 'z'), weightings)))
            loc.weighted = key, {k.split('.')[-1]: v for k, v in wt.items()}
        return dict(loc.weighted[1])

    def update_metrics(self) -> None:
        """Drain, then recompute every location's values and alarm level."""
        self.drain()
        cfg = self.config
        combined: dict[str, ComfortMetrics | None] = {}
        for name, loc in self.locations.items():
            parts = self.exposure_parts(loc)
            # every partial exposure of the shift, projected to the daily time if given
            combined[name] = combine_metrics(parts, cfg.daily_duration_s) if parts else None
        plat_m = combined[PLATFORM]
        for name, loc in self.locations.items():
            m = combined[name]
            if m is None:
                loc.values = None
                loc.level, loc.reasons = (ERROR, [loc.meter.status()]) \
                    if loc.meter.refused else (OK, [])
                continue
            exposure = exposure_values(m, cfg.exposure_reference_s)
            seat = seat_values(m, plat_m) if loc.body and plat_m is not None else None
            weighted = self._weighted(loc, m.preset.weightings) if loc.body else None
            vals = location_values(m, exposure, seat, weighted, loc.meter.axes)
            vals['samples'] = loc.meter.counters.accepted
            vals['exposure_duration_s'] = m.health.exposure_duration_s \
                if m.health is not None else float('nan')
            vals['exposure_parts'] = m.parts
            level, why = alarm(m, exposure, cfg.comfort_warn_mps2, cfg.comfort_error_mps2)
            if level > loc.level:
                # one call site per severity: rclpy refuses a site whose severity changes
                if level == ERROR:
                    self.get_logger().error(f'{name}: ' + '; '.join(why))
                else:
                    self.get_logger().warning(f'{name}: ' + '; '.join(why))
            loc.values, loc.level, loc.reasons = vals, level, why

    def publish_metrics(self) -> None:
        """Publish ``/wbv/comfort`` and the Float64 topics."""
        self.update_metrics()
        msg = DiagnosticArray()
        stamps = [loc.meter.t_last_ns for loc in self.locations.values()
                  if loc.meter.t_last_ns is not None]
        if not stamps:
            return
        msg.header.stamp = time_msg(max(stamps))
        for name, loc in self.locations.items():
            silent = self.silent_s(name)
            if loc.values is not None and silent is not None:
                # Frozen values are not current: say so, and keep them off the Float64 topics.
                msg.status.append(status(name, WARN, f'stale: no message for {silent:.1f} s; '
                                         'values are those of the last sample',
                                         {**loc.values, 'stale': 'yes'},
                                         self._hardware_id(name)))
                continue
            if loc.values is None:
                if loc.meter.counters.received == 0 and name.startswith('predicted/'):
                    continue
                msg.status.append(status(name, loc.level, loc.meter.status(),
                                         {'samples': loc.meter.counters.accepted},
                                         self._hardware_id(name)))
                continue
            text = '; '.join(loc.reasons) if loc.reasons else loc.values['label']
            if loc.values['overload'] != 'no':
                text += f"; overload {loc.values['overload']} (ISO 8041-1): values marked"
            if loc.meter.absent_axes:
                text += (f"; metering {loc.values['axes'] or 'no axis'} (no "
                         f"{', '.join(loc.meter.absent_axes)} in the prediction)")
            msg.status.append(status(name, loc.level, text, loc.values,
                                     self._hardware_id(name)))
            for key in self.config.float_topics:
                v = loc.values.get(key)
                if v is None:
                    continue
                topic = f'{self._prefix}/{name}/{key}'
                pub = self._float_pubs.get(topic)
                if pub is None:
                    pub = self._float_pubs[topic] = self.create_publisher(
                        Float64, topic, QoSProfile(depth=10))
                pub.publish(Float64(data=float(v)))
        self._comfort_pub.publish(msg)
        self.publications += 1

    # -- health --------------------------------------------------------------------------------
    def _report(self, problem: str) -> None:
        self._problems.append(problem)
        self.get_logger().warning(problem, throttle_duration_sec=5.0)

    def silent_s(self, name: str) -> float | None:
        """Seconds since location ``name``'s last message when over ``stale_s``, else None."""
        heard = self._heard.get(name)
        if heard is None:
            return None
        silent = time.monotonic() - heard
        return silent if silent > float(self._vals['stale_s']) else None

    def _hardware_id(self, name: str) -> str:
        sub = self._subs.get(name)
        return hardware_id(self.locations[name].frame_id,
                           sub.topic_name if sub is not None else self._topic(name))

    def publish_diagnostics(self) -> None:
        """Stream health on ``/diagnostics``, then the exposure alarms (``publish_alarms``)."""
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for name, loc in self.locations.items():
            loss = self._loss.get(name)
            c = {**loc.meter.counters.as_dict(), 'malformed': self.guard.malformed.get(name, 0),
                 'missing': loss.missing if loss is not None else 0}
            if c['received'] == 0 and name.startswith('predicted/') and not c['malformed']:
                continue
            grew = [k for k in COUNTERS_WARN if c.get(k, 0) > loc.last_counters.get(k, 0)]
            loc.last_counters = dict(c)
            silent = self.silent_s(name)
            # Health only: the person's exposure (loc.level) goes on the alarms topic.
            level, text = OK, loc.meter.status()
            if loc.meter.refused:
                level = ERROR
            elif c['received'] == 0:
                level, text = WARN, 'no data yet'
            elif silent is not None:
                level, text = WARN, f'stale: no message for {silent:.1f} s'
            elif c['accepted'] == 0:
                level, text = WARN, (f"every sample dropped ({c['non_finite']} non-finite, "
                                     f"{c['saturated']} clipped)")
            elif grew:
                level, text = WARN, 'bad input: ' + ', '.join(grew)
            if level == OK and not name.startswith('predicted/'):
                gravity = self.mounting.warnings(name)
                if gravity:
                    level, text = WARN, gravity[0]
            info: dict[str, Any] = dict(c)
            if not name.startswith('predicted/'):
                info.update(self.mounting.values(name))
            info['rate_hz'] = loc.meter.fs if loc.meter.fs is not None else float('nan')
            sub = self._subs.get(name)
            info['topic'] = sub.topic_name if sub is not None else self._topic(name)
            if loc.values is not None:  # the sensor rate limits the weighting band
                info['reduced_bandwidth'] = loc.values['reduced_bandwidth']
            msg.status.append(status(status_name(self, name), level, text, info,
                                     self._hardware_id(name)))
        level = ERROR if self._problems else OK
        text = '; '.join(self._problems[-3:]) if self._problems else 'ok'
        self._problems.clear()
        if self._record_note is not None:
            level = max(level, self._record_note[0])
            text = self._record_note[1] if text == 'ok' else f'{text}; {self._record_note[1]}'
        msg.status.append(status(status_name(self, 'node'), level, text,
                                 {'publications': self.publications, 'resets': self.resets,
                                  'exposure_record': str(self.state_path or 'off')},
                                 hardware_id(None, self._comfort_pub.topic_name)))
        self._diag_pub.publish(msg)
        self.publish_alarms()

    def publish_alarms(self) -> None:
        """
        Publish the exposure alarms on ``<output_prefix>/alarms``: one status per metered location.

        Level OK, WARN (EU action value, comfort warning threshold) or ERROR (EU limit value,
        comfort error threshold); message = the reasons, or 'no alarm'.
        """
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for name, loc in self.locations.items():
            if loc.values is None:
                continue  # nothing metered yet (or refused: /diagnostics says why)
            info = {k: loc.values[k] for k in ALARM_KEYS if k in loc.values}
            info['comfort_warn_mps2'] = self.config.comfort_warn_mps2
            info['comfort_error_mps2'] = self.config.comfort_error_mps2
            text = '; '.join(loc.reasons) if loc.reasons else 'no alarm'
            msg.status.append(status(name, loc.level, text, info, self._hardware_id(name)))
        self._alarm_pub.publish(msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros comfort_node``."""
    sys.exit(spin_node(ComfortNode, args, 'wbv_ros comfort node'))


if __name__ == '__main__':
    main()
