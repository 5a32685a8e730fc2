# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Dashboard node: the live graph in a web browser (``http://127.0.0.1:8765/``).

Two halves that share one lock-protected :class:`LiveState`:

* the rclpy side (an executor spinning in its own thread) subscribes to the relative topics of
  its namespace (default ``/wbv``): ``transmissibility/{frequency,h1,coherence,
  multiple_coherence,summary}``, ``comfort``, ``comfort/alarms``, ``diagnosis``,
  ``predicted/trace`` and ``/diagnostics``; callbacks only convert and store the newest
  message (a bad message is counted and reported, never raised);
* the aiohttp side (the asyncio loop in the main thread) serves the page, its vendored uPlot
  and ``/api/state`` (JSON polled by the page every ``refresh_period_s``); the JSON is built
  from a copy of the state taken under the lock, so a slow or vanished browser never holds up
  the ROS callbacks.

Read-only by default: ``/api/reset`` calls the comfort node's ``~/reset`` service only while
that service exists (the comfort node offers it when its reset is enabled), and the page
shows the button only then. Plot times are message stamps, so ``wbv-ros play`` of a bag (sim
time) looks the same as a live rig.
"""

from __future__ import annotations

import asyncio
import copy
from functools import partial
import json
import math
from pathlib import Path
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

from wbv_ros.core.dashboard import (
    channel_names,
    DASHBOARD_PARAMS,
    finite,
    gauge,
    History,
    json_safe,
    model_response,
    spectrum_view,
)
from wbv_ros.core.errors import ConfigError, WbvError
from wbv_ros.nodes.messages import from_multiarray, stamp_ns
from wbv_ros.nodes.runtime import (
    declare,
    DEFAULT_NAMESPACE,
    deserializing,
    DIAGNOSTICS_TOPIC,
    spin_node,
    values,
)

__all__ = ['BAD_COUNTERS', 'CONTENT', 'DashboardNode', 'HEALTH_STALE_S', 'HISTORY_COLUMNS',
           'LiveState', 'main', 'make_app', 'MODEL_KEYS', 'serve', 'View', 'WEB']

WEB = Path(__file__).resolve().parent / 'web'
MODEL_KEYS = ('model', 'mass_kg', 'height_m', 'posture', 'set')
HISTORY_COLUMNS = ('running_rms_x', 'running_rms_y', 'running_rms_z')
BAD_COUNTERS = ('duplicates', 'out_of_order', 'non_finite', 'saturated', 'breaks', 'gaps',
                'rate_changes', 'overflow', 'refusals')
HEALTH_STALE_S = 15.0  # a /diagnostics status not repeated for this long is dropped
CONTENT = {'.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css',
           '.svg': 'image/svg+xml', '.md': 'text/markdown', '.txt': 'text/plain'}


def _parse(text: str) -> Any:
    """Parse a DiagnosticStatus value: float when it is one, else the text."""
    try:
        return float(text)
    except ValueError:
        return text


def _stamp_text(stamp: Any) -> str:
    """``sec.nanosec`` as text: exact (a JavaScript number cannot hold epoch nanoseconds)."""
    return f'{int(stamp.sec)}.{int(stamp.nanosec):09d}'


def _statuses(msg: DiagnosticArray) -> list[dict[str, Any]]:
    out = []
    for st in msg.status:
        level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
        out.append({'name': st.name, 'level': int(level), 'message': st.message,
                    'hardware_id': st.hardware_id,
                    'values': {kv.key: _parse(kv.value) for kv in st.values}})
    return out


def _in_namespace(s: dict[str, Any], ns: str) -> bool:
    """
    Whether a ``/diagnostics`` status belongs to the graph in namespace ``ns`` ('/wbv/').

    Status names are ``node: task`` (diagnostic_updater style, no namespace), so the graph is
    told by the status' ``topic`` value, else by a ``hardware_id`` that is a topic (a frame
    name tells nothing: such a status is kept).
    """
    topic = s['values'].get('topic')
    if isinstance(topic, str) and topic.startswith('/'):
        return topic.startswith(ns)
    hw = str(s['hardware_id'])
    if '/' in hw:
        return ('/' + hw.lstrip('/')).startswith(ns)
    return not s['name'].startswith('/') or s['name'].startswith(ns)


class LiveState:
    """The newest data of every topic (guarded by ``lock``; plain Python and numpy)."""

    def __init__(self, history_s: float, trace_window_s: float) -> None:
        self.lock = threading.Lock()
        self.history_s = history_s
        self.trace_window_s = trace_window_s
        self.arrays: dict[str, np.ndarray] = {}
        self.spectrum_version = 0
        self.summary: dict[str, Any] | None = None
        self.comfort: dict[str, Any] | None = None
        self.histories: dict[str, History] = {}
        self.alarms: dict[str, Any] | None = None
        self.diagnosis: dict[str, Any] | None = None
        self.trace_columns: list[str] = []
        self.trace_rows = np.empty((0, 0))
        self.health: dict[str, tuple[float, dict[str, Any]]] = {}
        self.bad_messages = 0
        self.last_problem = ''
        self.model: dict[str, Any] = {'spec': None, 'source': '', 'error': ''}


class DashboardNode(Node):
    """Subscribes to the live topics of its namespace and keeps :attr:`state` current."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault('namespace', DEFAULT_NAMESPACE)
        super().__init__('wbv_dashboard', **kwargs)
        declare(self, DASHBOARD_PARAMS)
        self.vals = values(self, DASHBOARD_PARAMS)
        if not self.vals['host']:
            raise ConfigError('host must not be empty')
        self.state = LiveState(float(self.vals['history_s']), float(self.vals['trace_window_s']))
        qos = QoSProfile(depth=10)
        prefix = str(self.vals['transmissibility_prefix']).rstrip('/')
        # raw subscriptions: a malformed message fails in the guarded callback (counted),
        # not in the executor's deserialization (which would end the spin thread)
        for key in ('frequency', 'h1', 'coherence', 'multiple_coherence'):
            self.create_subscription(
                Float64MultiArray, f'{prefix}/{key}',
                self._guard(deserializing(Float64MultiArray, partial(self._on_array, key))),
                qos, raw=True)
        subs = ((f'{prefix}/summary', self._on_summary),
                (self.vals['comfort_topic'], self._on_comfort),
                (self.vals['alarms_topic'], self._on_alarms),
                (self.vals['diagnosis_topic'], self._on_diagnosis),
                (DIAGNOSTICS_TOPIC, self._on_diagnostics))
        for topic, cb in subs:
            self.create_subscription(DiagnosticArray, topic,
                                     self._guard(deserializing(DiagnosticArray, cb)),
                                     QoSProfile(depth=50), raw=True)
        self.create_subscription(Float64MultiArray, self.vals['trace_topic'],
                                 self._guard(deserializing(Float64MultiArray, self._on_trace)),
                                 qos, raw=True)
        self.reset_client = self.create_client(Trigger,
                                               f"{self.vals['comfort_node']}/reset")
        self._param_client = AsyncParameterClient(self, str(self.vals['prediction_node']))
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._url_pub = self.create_publisher(String, 'dashboard/url', latched)
        # Wall-clock timer: under sim time a paused bag must not stop the model look-up.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(3.0, self._guard(self._ask_model), clock=self._steady)
        self._ask_model()
        self.url = ''
        self._trace_asked = ('', -1e9)

    # -- rclpy side --------------------------------------------------------------------------
    def _guard(self, fn: Any) -> Any:
        """Wrap a callback: a malformed message is counted and reported, never raised."""
        def cb(*args: Any) -> None:
            try:
                fn(*args)
            except Exception as err:  # noqa: BLE001 -- a bad message must not end the node
                with self.state.lock:
                    self.state.bad_messages += 1
                    self.state.last_problem = f'{type(err).__name__}: {err}'
                self.get_logger().warning(f'message skipped: {err}', throttle_duration_sec=5.0)
        return cb

    def publish_url(self, url: str) -> None:
        """Log the page's address and publish it (transient local) on ``dashboard/url``."""
        self.url = url
        self.get_logger().info(f'dashboard at {url}')
        self._url_pub.publish(String(data=url))

    def _on_array(self, key: str, msg: Float64MultiArray) -> None:
        arr = from_multiarray(msg)
        with self.state.lock:
            self.state.arrays[key] = arr
            if key == 'h1':
                self.state.spectrum_version += 1

    def _on_summary(self, msg: DiagnosticArray) -> None:
        sts = _statuses(msg)
        names, p = channel_names(s['name'] for s in sts)
        summ = {'stamp': _stamp_text(msg.header.stamp), 'channels': names, 'n_inputs': p,
                'status': {s['name']: s['values'] for s in sts}}
        n = [s['values'].get('n_averages') for s in sts]
        summ['n_averages'] = float(n[0]) if n and isinstance(n[0], float) else math.nan
        with self.state.lock:
            self.state.summary = summ

    def _on_comfort(self, msg: DiagnosticArray) -> None:
        sts = _statuses(msg)
        t_s = stamp_ns(msg.header.stamp) / 1e9
        st = self.state
        with st.lock:
            st.comfort = {'stamp': _stamp_text(msg.header.stamp), 't_s': t_s, 'locations': sts}
            for s in sts:
                vals = s['values']
                if not isinstance(vals.get('running_rms_z'), float):
                    continue
                h = st.histories.get(s['name'])
                if h is None:
                    h = st.histories[s['name']] = History(HISTORY_COLUMNS, st.history_s)
                h.append(t_s, vals)

    def _on_alarms(self, msg: DiagnosticArray) -> None:
        with self.state.lock:
            self.state.alarms = {'stamp': _stamp_text(msg.header.stamp),
                                 'status': _statuses(msg)}

    def _on_diagnosis(self, msg: DiagnosticArray) -> None:
        sts = _statuses(msg)
        bands = []
        for s in sts:
            v = s['values']
            if isinstance(v.get('band_lo_hz'), float) and isinstance(v.get('band_hi_hz'), float):
                bands.append({'channel': s['name'].rsplit(': ', 1)[-1], 'lo': v['band_lo_hz'],
                              'hi': v['band_hi_hz'], 'aspect': v.get('aspect', ''),
                              'score': v.get('score')})
        with self.state.lock:
            self.state.diagnosis = {'stamp': _stamp_text(msg.header.stamp), 'status': sts,
                                    'bands': bands, 'received': time.time()}

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        ns = self.get_namespace().rstrip('/') + '/'
        now = time.monotonic()
        keep = []
        for s in _statuses(msg):
            # /diagnostics is shared by every graph of the domain: keep this namespace's.
            if _in_namespace(s, ns):
                keep.append(s)
        with self.state.lock:
            for s in keep:
                self.state.health[s['name']] = (now, s)

    def _on_trace(self, msg: Float64MultiArray) -> None:
        dims = msg.layout.dim
        if len(dims) != 2:
            raise WbvError(f'trace: {len(dims)} dims, expected [sample, column]')
        columns = dims[1].label.split(',')
        rows = from_multiarray(msg)
        if rows.shape[1] != len(columns) or columns[0] != 't':
            raise WbvError(f'trace: {rows.shape[1]} columns for labels {columns[:3]}...')
        st = self.state
        with st.lock:
            old = st.trace_rows
            back = bool(old.size and rows.size and rows[0, 0] < old[-1, 0] - 5.0)
            if columns != st.trace_columns or back:
                old = np.empty((0, len(columns)))  # new layout, or time went back
            both = np.vstack([old, rows]) if old.size else rows
            if not both.size:
                return
            st.trace_rows = both[both[:, 0] >= both[-1, 0] - st.trace_window_s]
            st.trace_columns = columns

    def _ask_model(self) -> None:
        spec = str(self.get_parameter('model').value)
        if spec:
            with self.state.lock:
                self.state.model.update(spec=(spec, 0.0, 0.0, '', ''), source='parameter')
            return
        if not self._param_client.services_are_ready():
            return
        fut = self._param_client.get_parameters(list(MODEL_KEYS))
        fut.add_done_callback(self._guard(self._got_model))

    def _got_model(self, fut: Any) -> None:
        res = fut.result()
        if res is None or len(res.values) != len(MODEL_KEYS):
            return
        v = res.values
        spec = (v[0].string_value, v[1].double_value, v[2].double_value, v[3].string_value,
                v[4].string_value)
        if spec[0]:
            with self.state.lock:
                self.state.model.update(spec=spec, source=str(self.vals['prediction_node']))

    # -- web side ----------------------------------------------------------------------------
    def want_trace(self, segment: str, measured: set[str]) -> None:
        """Ask the prediction node to trace only ``segment`` (unless it already does)."""
        if not self.vals['trace_follow_page'] or not segment or measured == {segment}:
            return
        seg, t = self._trace_asked
        if seg == segment and time.monotonic() - t < 3.0:
            return  # asked already: give it time (a node that restarted is asked again)
        if not self._param_client.services_are_ready():
            return
        self._trace_asked = (segment, time.monotonic())
        self._param_client.set_parameters([Parameter('trace_segments', value=segment)])

    def reset_available(self) -> bool:
        """Tell whether the comfort node's ``~/reset`` service exists."""
        return bool(self.reset_client.service_is_ready())


class View:
    """Builds the page's JSON from snapshots of the state (the aiohttp side)."""

    def __init__(self, node: DashboardNode) -> None:
        self.node = node
        self.state = node.state
        self._model_key: Any = None
        self._model: dict[str, Any] = {}
        self._model_error = ''
        self._reset_seen = (0.0, False)

    def snapshot(self, location: str = '') -> dict[str, Any]:
        """Copy the state (the r.m.s. history of ``location`` or of the first body)."""
        st = self.state
        with st.lock:
            if location not in st.histories:
                body = [n for n in st.histories if n != 'platform']
                location = body[0] if body else next(iter(st.histories), '')
            hist = st.histories.get(location)
            snap = {
                'location': location, 'history': hist.as_dict() if hist else None,
                'arrays': dict(st.arrays), 'version': st.spectrum_version,
                'summary': copy.deepcopy(st.summary), 'comfort': copy.deepcopy(st.comfort),
                'alarms': copy.deepcopy(st.alarms), 'diagnosis': copy.deepcopy(st.diagnosis),
                'trace_columns': list(st.trace_columns), 'trace_rows': st.trace_rows.copy(),
                'health': [s for t, s in st.health.values()
                           if time.monotonic() - t < HEALTH_STALE_S],
                'bad_messages': st.bad_messages, 'last_problem': st.last_problem,
                'model': dict(st.model),
            }
        return snap

    def _model_curves(self, spec: Any, f: np.ndarray, channels: list[str]) -> dict[str, Any]:
        key = (spec, f.size, float(f[0]) if f.size else 0.0, float(f[-1]) if f.size else 0.0,
               tuple(channels))
        if key != self._model_key:
            self._model_key, self._model, self._model_error = key, {}, ''
            if spec is not None:
                from wbv_ros.core.predict import parse_overrides, prediction_system
                try:
                    system = prediction_system(spec[0], spec[1] or None, spec[2] or None,
                                               spec[3] or None, parse_overrides(spec[4]))
                    self._model = model_response(system, f, channels)
                except (WbvError, ValueError) as err:
                    self._model_error = f'model {spec[0]!r}: {err}'
        return self._model

    def reset_available(self) -> bool:
        """Tell whether the comfort node's reset service exists (asked at most once a second)."""
        t, ok = self._reset_seen
        if time.monotonic() - t > 1.0:
            ok = self.node.reset_available()
            self._reset_seen = (time.monotonic(), ok)
        return ok

    def state_json(self, q: dict[str, str]) -> dict[str, Any]:
        """Build the page's data; ``q``: channel, version (the page's), location, segment, axis."""
        snap = self.snapshot(q.get('location') or '')
        out: dict[str, Any] = {'namespace': self.node.get_namespace(), 'url': self.node.url,
                               'reset_available': self.reset_available(),
                               'refresh_period_s': float(self.node.vals['refresh_period_s']),
                               'bad_messages': snap['bad_messages'],
                               'last_problem': snap['last_problem']}
        out['spectra'] = self._spectra(snap, q)
        out['diagnosis'] = snap['diagnosis']
        out['comfort'] = self._comfort(snap, q)
        out['trace'] = self._trace(snap, q)
        out['health'] = sorted(snap['health'], key=lambda s: s['name'])
        return out

    def _spectra(self, snap: dict[str, Any], q: dict[str, str]) -> dict[str, Any]:
        summ, arrays = snap['summary'], snap['arrays']
        spec = snap['model']['spec']
        out: dict[str, Any] = {'version': snap['version'], 'ready': False,
                               'model': spec[0] if spec else '',
                               'model_source': snap['model']['source']}
        if summ is None or not all(k in arrays for k in ('frequency', 'h1', 'coherence')):
            return out
        channels = summ['channels']
        out.update(channels=channels, stamp=summ['stamp'], n_averages=summ['n_averages'],
                   summary={c: {k: finite(v) for k, v in s.items()}
                            for c, s in summ['status'].items()})
        try:
            k = int(q.get('channel', -1))
        except ValueError:
            k = -1
        if not 0 <= k < len(channels):
            vertical = [i for i, c in enumerate(channels) if c.endswith('.z/platform.z')]
            k = vertical[0] if vertical else 0
        out['channel'] = k
        if q.get('version') == str(snap['version']) and q.get('have_channel') == str(k):
            out['ready'] = True
            out['unchanged'] = True
            return out
        f = arrays['frequency']
        try:
            view = spectrum_view(f, arrays['h1'], arrays['coherence'], summ['n_averages'], k,
                                 summ['n_inputs'], arrays.get('multiple_coherence'),
                                 float(self.node.vals['confidence']))
        except WbvError as err:
            out['error'] = str(err)
            return out
        data = {'f': finite(f, 8)}
        data.update({name: finite(v, 5) for name, v in view.items()})
        model = self._model_curves(spec, f, channels).get(channels[k])
        if model is not None:
            data['model_mag'] = finite(np.abs(model), 5)
            data['model_phase_deg'] = finite(np.degrees(np.angle(model)), 5)
        out['model_error'] = self._model_error
        out['data'] = data
        out['ready'] = True
        return out

    def _comfort(self, snap: dict[str, Any], q: dict[str, str]) -> dict[str, Any]:
        c = snap['comfort']
        alarms = snap['alarms']
        out: dict[str, Any] = {'ready': c is not None,
                               'alarms': alarms['status'] if alarms else None}
        if c is None:
            return out
        locs = []
        for s in c['locations']:
            v = s['values']
            a8 = v.get('a8')
            s = dict(s)
            s['values'] = {k: finite(x) for k, x in v.items()}
            s['gauge'] = gauge(a8 if isinstance(a8, float) else math.nan)
            locs.append(s)
        loc, hist = snap['location'], snap['history']
        if hist is not None and hist['t']:
            t_last = hist['t'][-1]
            hist['t'] = [t - t_last for t in hist['t']]
        mtvv = {}
        for s in locs:
            if s['name'] == loc:
                mtvv = {a: s['values'].get(f'mtvv_{a}') for a in 'xyz'}
        out.update(stamp=c['stamp'], locations=locs, location=loc, history=hist, mtvv=mtvv)
        return out

    def _trace(self, snap: dict[str, Any], q: dict[str, str]) -> dict[str, Any]:
        cols, rows = snap['trace_columns'], snap['trace_rows']
        if not cols or not rows.size:
            return {'ready': False}
        # Every predicted segment can be shown; the measured ones are those traced now.
        segments = [c[len('predicted/'):-2] for c in cols[1:]
                    if c.startswith('predicted/') and c.endswith('.z')]
        measured = {c[:-2] for c in cols[1:] if c.endswith('.z') and c[:-2] != 'platform'
                    and not c.startswith('predicted/')}
        seg = q['segment'] if q.get('segment') in segments else \
            (segments[0] if segments else '')
        self.node.want_trace(seg, measured)
        axis = q.get('axis') if q.get('axis') in ('x', 'y', 'z') else 'z'
        t = rows[:, 0] - rows[-1, 0]
        out: dict[str, Any] = {'ready': True, 'segments': segments, 'segment': seg,
                               'axis': axis, 't': finite(t, 6)}
        for key, col in (('platform', f'platform.{axis}'), ('measured', f'{seg}.{axis}'),
                         ('predicted', f'predicted/{seg}.{axis}')):
            out[key] = finite(rows[:, cols.index(col)], 5) if col in cols else None
        return out


# -- aiohttp --------------------------------------------------------------------------------
def make_app(node: DashboardNode) -> Any:
    """Build the aiohttp application: the page, static files, ``/api/state``, ``/api/reset``."""
    from aiohttp import web
    view = View(node)

    def static(name: str) -> Any:
        path = WEB / name

        async def handler(request: web.Request) -> web.StreamResponse:
            return web.FileResponse(path, headers={
                'Content-Type': CONTENT.get(path.suffix, 'application/octet-stream'),
                'Cache-Control': 'no-cache'})
        return handler

    async def state(request: web.Request) -> web.Response:
        try:
            # Values parsed from status texts may be NaN or inf: JSON has neither.
            text = json.dumps(json_safe(view.state_json(dict(request.query))),
                              allow_nan=False, separators=(',', ':'))
        except Exception as err:  # noqa: BLE001 -- report it on the page, keep serving
            node.get_logger().warning(f'state: {err}', throttle_duration_sec=5.0)
            text = json.dumps({'error': f'{type(err).__name__}: {err}'})
        return web.Response(text=text, content_type='application/json',
                            headers={'Cache-Control': 'no-store'})

    async def reset(request: web.Request) -> web.Response:
        if not node.reset_available():
            return web.json_response({'success': False, 'message': 'reset is not enabled on '
                                      'the comfort node (read-only dashboard)'}, status=403)
        fut = node.reset_client.call_async(Trigger.Request())
        deadline = time.monotonic() + 5.0
        while not fut.done() and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        if not fut.done():
            fut.cancel()
            return web.json_response({'success': False, 'message': 'no answer in 5 s'},
                                     status=504)
        try:
            res = fut.result()
        except Exception as err:  # noqa: BLE001 -- the service failed: say so, keep serving
            return web.json_response({'success': False, 'message': f'reset failed: {err}'},
                                     status=502)
        if res.success:
            with node.state.lock:
                for h in node.state.histories.values():
                    h.clear()
        return web.json_response({'success': bool(res.success), 'message': res.message})

    app = web.Application()
    app.router.add_get('/', static('index.html'))
    app.router.add_get('/favicon.ico', static('favicon.svg'))
    for path in sorted(WEB.rglob('*')):
        if path.is_file():
            rel = path.relative_to(WEB).as_posix()
            app.router.add_get(f'/{rel}', static(rel))
    app.router.add_get('/api/state', state)
    app.router.add_post('/api/reset', reset)
    return app


async def serve(node: DashboardNode, spinning: threading.Thread) -> None:
    """Run the web server until rclpy shuts down (Ctrl-C, SIGTERM) or the spin thread ends."""
    from aiohttp import web
    runner = web.AppRunner(make_app(node), access_log=None)
    await runner.setup()
    host, port = str(node.vals['host']), int(node.vals['port'])
    site = web.TCPSite(runner, host, port)
    try:
        await site.start()
    except OSError as err:
        await runner.cleanup()
        raise ConfigError(f'cannot listen on {host}:{port}: {err.strerror or err}') from err
    bound = runner.addresses[0]
    shown = f'[{bound[0]}]' if ':' in str(bound[0]) else bound[0]
    node.publish_url(f'http://{shown}:{bound[1]}/')
    try:
        while rclpy.ok(context=node.context) and spinning.is_alive():
            await asyncio.sleep(0.2)
    finally:
        await runner.cleanup()


def _serve(node: DashboardNode, spinning: threading.Thread) -> None:
    # The asyncio loop (web) in the main thread; spin_node spins the ROS side in its own.
    asyncio.run(serve(node, spinning))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run wbv_ros dashboard_node``."""
    sys.exit(spin_node(DashboardNode, args, 'wbv_ros dashboard node', executor='single',
                       serve=_serve))


if __name__ == '__main__':
    main()
