# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The dashboard: its core helpers against independent references, and the page in a real
browser (headless Debian chromium via Playwright) on a live simulated graph over DDS.

``WBV_SCREENSHOT=docs/dashboard.png python -m pytest test/test_dashboard.py`` also writes the
README picture.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import re
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from conftest import claim_domains, dds_env, REPO
from wbv_ros.core.dashboard import (
    finite,
    gauge,
    History,
    model_response,
    spectrum_view,
    TraceDecimator,
)

DOMAIN = claim_domains()
WEB = REPO / 'wbv_ros' / 'nodes' / 'web'


# -- core (no DDS) ------------------------------------------------------------------------------
def test_trace_decimator_gives_the_block_means_of_each_stream():
    rng = np.random.default_rng(1)
    t0 = 1_700_000_000 * 10 ** 9 + 3_000_000  # not on a bin edge
    fast = t0 + np.arange(1000) * 1_000_000  # 1 kHz
    slow = t0 + 400_000 + np.arange(400) * 2_500_000  # 400 Hz, other phase
    a_fast, a_slow = rng.standard_normal((1000, 3)), rng.standard_normal((400, 3))
    d = TraceDecimator(['platform', 'head'], 50.0)
    # Pushed in ragged pieces, interleaved: the result must not depend on it.
    out = []
    for lo, hi in ((0, 137), (137, 600), (600, 1000)):
        d.push('platform', fast[lo:hi], a_fast[lo:hi])
        d.push('head', slow[lo * 2 // 5:hi * 2 // 5], a_slow[lo * 2 // 5:hi * 2 // 5])
        out.append(d.pop())
    rows = np.vstack(out)
    assert rows.shape == (50, 7)  # 1 s touches 51 bins; the last (incomplete) is held back
    assert d.columns == ['platform.x', 'platform.y', 'platform.z',
                         'head.x', 'head.y', 'head.z']
    bin_ns = 20_000_000
    for stamps, acc, col in ((fast, a_fast, 1), (slow, a_slow, 4)):
        b = stamps // bin_ns
        for r in rows:
            k = int(round(r[0] * 1e9 / bin_ns - 0.5))
            sel = b == k
            assert np.allclose(r[col:col + 3], acc[sel].mean(axis=0), rtol=0, atol=1e-12)
    # The last bin (not complete) is held back; times are bin centres.
    assert rows[-1, 0] * 1e9 < min(fast[-1], slow[-1])
    assert np.allclose(np.diff(rows[:, 0]), 0.02, rtol=0, atol=1e-6)  # float epoch s


def test_trace_decimator_does_not_wait_forever_for_a_silent_stream():
    d = TraceDecimator(['platform', 'head'], 50.0, max_lag_s=1.0)
    t = np.arange(3000) * 1_000_000
    d.push('platform', t, np.ones((3000, 3)))
    d.push('head', t[:10], np.ones((10, 3)))
    rows = d.pop()
    assert rows.shape[0] == 99  # newest 2.999 s − 1 s lag: the bins complete by 1.999 s
    assert np.isnan(rows[5:, 4:]).all() and np.isfinite(rows[:, 1:4]).all()


def test_spectrum_view_band_is_the_estimators_band():
    from wbv_ros.core.spectral import Transmissibility
    rng = np.random.default_rng(2)
    nf, q, p = 33, 2, 1
    h = rng.standard_normal((nf, q, p)) + 1j * rng.standard_normal((nf, q, p))
    coh = rng.uniform(0.2, 0.99, (nf, q, p))
    tr = Transmissibility(np.linspace(0, 16, nf), h, h, coh, coh[:, :, 0], 12.0)
    lo, hi = tr.magnitude_band(0.95)
    rows = np.ascontiguousarray(h.transpose(1, 2, 0)).reshape(q * p, nf)
    h1 = rows.view(np.float64).reshape(q * p, nf, 2)
    for c in range(q):
        v = spectrum_view(tr.f, h1, coh.transpose(1, 2, 0).reshape(q, nf), 12.0, c, p)
        assert np.allclose(v['lo'], lo[:, c, 0]) and np.allclose(v['hi'], hi[:, c, 0])
        assert np.allclose(v['mag'], np.abs(h[:, c, 0]))
        assert np.allclose(v['phase_deg'], np.degrees(np.angle(h[:, c, 0])))


def test_model_response_of_the_rig_chain_is_its_closed_form():
    from wbv_ros.core.rig import chain_state_space, RigConfig
    f = np.linspace(0.5, 30, 50)
    chans = ['head.z/platform.z', 'pelvis.x/platform.x', 'head.z/platform.x', 'nope.z/platform.z']
    got = model_response(chain_state_space(), f, chans)
    assert list(got) == chans[:3]
    closed = RigConfig(segments=('head', 'pelvis')).transmissibility(f)  # closed form
    assert np.allclose(got['head.z/platform.z'], closed[('head.z', 'platform.z')], rtol=1e-9)
    assert np.allclose(got['pelvis.x/platform.x'], closed[('pelvis.x', 'platform.x')],
                       rtol=1e-9)
    assert np.allclose(got['head.z/platform.x'], 0.0)  # axes decoupled


def test_helpers_are_json_safe_and_bounded():
    assert json.dumps(finite([1.0, math.nan, math.inf, -2.5]), allow_nan=False) == \
        '[1.0, null, null, -2.5]'
    assert finite(123456.0, 3) == 123000.0 and finite(0.0012345, 2) == 0.0012
    g = gauge(0.8)
    assert g['zone'] == 'above action' and math.isclose(g['action'], 0.5 / 1.725)
    assert gauge(1.2)['zone'] == 'above limit' and gauge(math.nan)['zone'] == 'no data'
    h = History(['v'], span_s=100.0, max_points=50)
    for k in range(1000):
        h.append(k * 0.5, {'v': float(k)})
    assert len(h.t) <= 50 and h.t[-1] == 499.5 and h.t[0] >= 399.5


def test_entry_point_package_data_and_vendored_uplot():
    text = (REPO / 'setup.py').read_text()
    assert "'dashboard_node = wbv_ros.nodes.dashboard:main'" in text
    assert "'nodes/web/*.*', 'nodes/web/vendor/uplot/*'" in text
    readme = (WEB / 'vendor' / 'uplot' / 'README.md').read_text()
    version = re.search(r'^version: (\S+)$', readme, re.M).group(1)
    js = (WEB / 'vendor' / 'uplot' / 'uPlot.iife.min.js').read_text()
    assert js.startswith(f'/*! https://github.com/leeoniya/uPlot (v{version}) */')
    assert 'MIT License' in (WEB / 'vendor' / 'uplot' / 'LICENSE').read_text()
    page = (WEB / 'index.html').read_text()
    for src in re.findall(r'(?:src|href)="([^"]+)"', page):
        assert not src.startswith(('http:', 'https:', '//')), f'{src}: no CDN, works offline'
        assert (WEB / src).is_file(), src


# -- live graph + browser -----------------------------------------------------------------------
# The rig's seated chain (closed form, a clear resonance) is what the prediction node runs;
# the diagnosis checks a catalog head-neck model against it, so it flags bands to shade.
PREDICTION_MODEL = 'rig'
DIAGNOSIS_MODEL = 'seated_headneck_1dof_passive'


def _graph(ros) -> list:
    """The simulated rig and the nodes, in this process (real rclpy nodes on DDS)."""
    from rclpy.parameter import Parameter as P

    from wbv_ros.nodes.comfort import ComfortNode
    from wbv_ros.nodes.diagnosis import DiagnosisNode
    from wbv_ros.nodes.prediction import PredictionNode
    from wbv_ros.nodes.rig import SimulatedRigNode
    from wbv_ros.nodes.transmissibility import TransmissibilityNode
    kw = {'context': ros, 'namespace': '/wbv'}
    head = P('segments', value=['head'])
    return [
        SimulatedRigNode(**kw, parameter_overrides=[head]),
        TransmissibilityNode(**kw, parameter_overrides=[head, P('welch.nperseg', value=256)]),
        ComfortNode(**kw, parameter_overrides=[head, P('predicted', value=True),
                                               P('publish_period_s', value=0.5),
                                               P('reset_enabled', value=True)]),
        PredictionNode(**kw, parameter_overrides=[P('model', value=PREDICTION_MODEL)]),
        DiagnosisNode(**kw, parameter_overrides=[P('model', value=DIAGNOSIS_MODEL),
                                                 P('nperseg', value=256),
                                                 P('min_averages', value=3.0)]),
    ]


@pytest.mark.dds
def test_dashboard_page_shows_the_live_topics(ros, page, tmp_path):
    rclpy = pytest.importorskip('rclpy')
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
    from std_srvs.srv import Trigger

    # The dashboard as its own process (its real entry point); the graph and the probe here.
    env = dict(dds_env(DOMAIN), ROS_LOG_DIR=str(tmp_path), PYTHONUNBUFFERED='1')
    err = tmp_path / 'dashboard.err'
    dash = subprocess.Popen([sys.executable, '-m', 'wbv_ros.nodes.dashboard', '--ros-args',
                             '-p', 'port:=0', '-p', 'refresh_period_s:=0.3'],
                            env=env, stdout=subprocess.DEVNULL, stderr=open(err, 'w'))
    nodes = _graph(ros)
    node = rclpy.create_node('test_dashboard_probe', context=ros)
    ex = EventsExecutor(context=ros)  # ≈2-3x cheaper per message than the single one
    for n in (*nodes, node):
        ex.add_node(n)
    lock = threading.Lock()
    summaries: dict[str, DiagnosticArray] = {}
    comforts: dict[str, DiagnosticArray] = {}
    urls: list[str] = []

    def keep(store):
        def cb(msg):
            with lock:
                st = msg.header.stamp
                store[f'{st.sec}.{st.nanosec:09d}'] = msg
        return cb
    q = QoSProfile(depth=50)
    node.create_subscription(DiagnosticArray, '/wbv/transmissibility/summary', keep(summaries), q)
    node.create_subscription(DiagnosticArray, '/wbv/comfort', keep(comforts), q)
    node.create_subscription(String, '/wbv/dashboard/url', lambda m: urls.append(m.data),
                             QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    bad_pub = node.create_publisher(Float64MultiArray, '/wbv/predicted/trace', q)
    reset = node.create_client(Trigger, '/wbv/wbv_comfort/reset')
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()

    def logs() -> str:
        return err.read_text()[-3000:]
    try:
        deadline = time.monotonic() + 60  # a loaded machine starts a Python process slowly
        while not urls and time.monotonic() < deadline:
            assert dash.poll() is None, logs()
            time.sleep(0.1)
        assert urls and urls[0].startswith('http://127.0.0.1:'), logs()
        page.goto(urls[0])
        page.wait_for_function(
            "() => document.querySelector('#peak-frequency')"
            " && document.querySelector('#comfort-table td[data-key=a8]')"
            " && document.querySelector('#comfort-table td[data-key=a8]').dataset.value"
            " && window.wbv.state.trace.ready && window.wbv.state.diagnosis"
            # the model curve: the prediction node's parameters are fetched asynchronously
            " && window.wbv.plots.h1 && window.wbv.plots.h1.data[4].some(Number.isFinite)",
            timeout=25_000)
        shot = os.environ.get('WBV_SCREENSHOT')
        if shot:  # the README picture: a few seconds of r.m.s. history first
            page.set_viewport_size({'width': 1280, 'height': 1000})
            page.wait_for_function('() => (window.wbv.state.comfort.history || {t: []})'
                                   '.t.length >= 12', timeout=20_000)
            page.screenshot(path=str(REPO / shot), full_page=True)
        # One bad message: counted and reported, the node keeps serving.
        bad = Float64MultiArray()
        bad.layout.dim = [MultiArrayDimension(label='sample', size=1, stride=1)]
        bad.data = [1.0]
        bad_pub.publish(bad)
        page.wait_for_function('() => window.wbv.state.bad_messages >= 1', timeout=10_000)
        page.wait_for_function(f'() => window.wbv.polls > {page.evaluate("wbv.polls") + 2}',
                               timeout=10_000)
        # The trace fills at its own pace (2 s windows of 50 Hz means): wait for both curves
        # rather than read it once (a loaded box delays the first windows).
        page.wait_for_function(
            "() => { const t = window.wbv.state.trace;"
            " const n = a => (a || []).filter(Number.isFinite).length;"
            " return t && n(t.measured) > 20 && n(t.predicted) > 20; }", timeout=30_000)

        # Freeze what the page shows (read it all in one go), then compare with the topics.
        shown = page.evaluate("""() => {
            const info = document.querySelector('#spectra-info');
            const peak = document.querySelector('#peak-frequency');
            const body = document.querySelector('#comfort-table tbody');
            const rows = {};
            for (const tr of body.querySelectorAll('tr[data-location]')) {
                const cells = {};
                for (const td of tr.querySelectorAll('td[data-key]'))
                    cells[td.dataset.key] = [td.dataset.value, td.textContent];
                rows[tr.dataset.location] = cells;
            }
            const u = window.wbv.plots.h1;
            const ch = document.querySelector('#channel');
            return {stamp: info.dataset.stamp, peak: [peak.dataset.value, peak.textContent],
                    channel: ch.options[ch.selectedIndex].text, f: Array.from(u.data[0]),
                    mag: Array.from(u.data[3]), model: Array.from(u.data[4]),
                    comfort_stamp: body.dataset.stamp, rows,
                    trace: window.wbv.state.trace, reset_hidden:
                    document.querySelector('#reset').hidden};
        }""")
        time.sleep(0.3)  # let the probe catch up with the last messages
        with lock:
            summ, comf = summaries.get(shown['stamp']), comforts.get(shown['comfort_stamp'])
        assert summ is not None, (shown['stamp'], list(summaries)[-3:])
        assert comf is not None, (shown['comfort_stamp'], list(comforts)[-3:])
        assert shown['channel'] == 'head.z/platform.z'
        st = {s.name: {kv.key: kv.value for kv in s.values} for s in summ.status}
        peak = float(st['head.z/platform.z']['peak_frequency_hz'])
        assert float(shown['peak'][0]) == peak
        assert math.isclose(float(shown['peak'][1]), peak, rel_tol=5e-3)
        # The plotted |H1| peaks where the topic says: its largest local maximum inside
        # band_hz (the summary's definition; it refines the bin by a parabola, so within one
        # bin; the plot may also be one update newer than the summary).
        f, mag = np.array(shown['f']), np.array(shown['mag'], dtype=float)
        k = np.arange(1, f.size - 1)
        inner = (f[k - 1] >= 0.5) & (f[k + 1] <= 20.0)
        local = k[inner & (mag[k] > mag[k - 1]) & (mag[k] >= mag[k + 1])]
        f_plot = f[local[np.argmax(mag[local])]]
        assert abs(f_plot - peak) <= 1.01 * (f[1] - f[0]), (f_plot, peak)
        assert np.isfinite(np.array(shown['model'], dtype=float)).sum() > 10  # model curve
        # Comfort numbers per location: exact values behind the cells, and the text.
        locs = {s.name: {kv.key: kv.value for kv in s.values} for s in comf.status}
        assert {'platform', 'head'} <= set(shown['rows'])
        for name, cells in shown['rows'].items():
            for key in ('vector_sum', 'a8', 'time_to_eav_s', 'time_to_elv_s', 'vdv_exposure'):
                want = float(locs[name][key])
                value, text = cells[key]
                if not math.isfinite(want):
                    assert value == '' and text == '—'
                    continue
                assert float(value) == want, (name, key)
                if key == 'time_to_eav_s':
                    scale = {'s': 1, 'min': 60, 'h': 3600}[text.split()[-1]]
                    assert math.isclose(float(text.split()[0]) * scale, want, rel_tol=5e-3)
                elif not key.startswith('time'):
                    assert math.isclose(float(text), want, rel_tol=5e-3), (name, key, text)
        # The measured-vs-predicted trace reached the page with both curves.
        tr = shown['trace']
        assert tr['segment'] == 'head' and tr['axis'] == 'z'
        meas = np.array(tr['measured'], dtype=float)
        pred = np.array(tr['predicted'], dtype=float)
        assert np.isfinite(meas).sum() > 20 and np.isfinite(pred).sum() > 20
        # ... and the prediction node traces only the measured segment the page shows.
        assert nodes[3].get_parameter('trace_segments').value == 'head'
        assert [c for c in tr.get('segments', [])] == ['head', 'sternum', 'pelvis']
        assert abs(np.nanmean(meas) - 9.81) < 1.0 and abs(np.nanmean(pred) - 9.81) < 1.0
        # Reset offered exactly when the comfort node's ~/reset exists.
        available = reset.wait_for_service(timeout_sec=1.0)
        assert shown['reset_hidden'] is (not available)
        status = page.evaluate("() => fetch('api/reset', {method: 'POST'})"
                               ".then(r => r.status)")
        assert status == (200 if available else 403)
        health = page.inner_text('#health-table')
        assert 'wbv_transmissibility: platform' in health
        assert page.errors == [], (page.errors, logs())
        assert dash.poll() is None, logs()
    finally:
        dash.terminate()
        try:
            dash.wait(10)
        except subprocess.TimeoutExpired:
            dash.kill()
        stop.set()
        spinner.join(2)
        for n in (*nodes, node):
            n.destroy_node()
    # The dashboard ends cleanly on SIGTERM (rclpy's handler, then the web server stops).
    assert dash.returncode == 0, logs()


def test_dashboard_refuses_a_port_in_use():
    import socket
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        port = s.getsockname()[1]
        env = dict(dds_env(DOMAIN), ROS_LOG_DIR=str(Path(os.environ.get('TMPDIR', '/tmp'))))
        r = subprocess.run([sys.executable, '-m', 'wbv_ros.nodes.dashboard', '--ros-args',
                            '-p', f'port:={port}'], env=env, capture_output=True, text=True,
                           timeout=60)
    assert r.returncode == 2
    assert f'cannot listen on 127.0.0.1:{port}' in r.stderr.strip().splitlines()[-1]


def _get_state(url: str) -> dict:
    import urllib.request
    with urllib.request.urlopen(url + 'api/state', timeout=5) as r:
        return json.loads(r.read())


@pytest.mark.dds
def test_dashboard_follows_wbv_ros_play_of_a_bag_on_sim_time(ros, tmp_path):
    """``wbv-ros play`` (publishing /clock) → nodes and dashboard with use_sim_time."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter as P
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String

    from wbv_ros.nodes.comfort import ComfortNode
    from wbv_ros.nodes.transmissibility import TransmissibilityNode

    env = dict(dds_env(DOMAIN), ROS_LOG_DIR=str(tmp_path))
    err = tmp_path / 'dashboard.err'
    dash = subprocess.Popen([sys.executable, '-m', 'wbv_ros.nodes.dashboard', '--ros-args',
                             '-p', 'port:=0', '-p', 'use_sim_time:=true'],
                            env=env, stdout=subprocess.DEVNULL, stderr=open(err, 'w'))
    sim = P('use_sim_time', value=True)
    head = P('segments', value=['head'])
    kw = {'context': ros, 'namespace': '/wbv'}
    nodes = [TransmissibilityNode(**kw, parameter_overrides=[sim, head,
                                                             P('welch.nperseg', value=256)]),
             ComfortNode(**kw, parameter_overrides=[sim, head, P('predicted', value=False),
                                                    P('publish_period_s', value=0.5)])]
    probe = rclpy.create_node('test_dashboard_play_probe', context=ros)
    urls: list[str] = []
    probe.create_subscription(String, '/wbv/dashboard/url', lambda m: urls.append(m.data),
                              QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    ex = EventsExecutor(context=ros)
    for n in (*nodes, probe):
        ex.add_node(n)
    player = None
    try:
        deadline = time.monotonic() + 60
        while not urls and time.monotonic() < deadline and dash.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        assert urls, err.read_text()[-2000:]
        player = subprocess.Popen(
            [sys.executable, '-m', 'wbv_ros.cli', 'play', str(REPO / 'bags' / 'rig_head_mcap'),
             '--wait-subscribers', '20', '--clock-hz', '50'], env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        state: dict = {}
        deadline = time.monotonic() + 40
        next_poll = 0.0
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() < next_poll:
                continue
            next_poll = time.monotonic() + 0.5
            state = _get_state(urls[0])
            if state['spectra'].get('ready') and state['comfort'].get('ready'):
                break
        assert state['spectra'].get('ready') and state['comfort'].get('ready'), state
        # Stamps are the bag's (2023-11-14), not the wall clock's: sim time throughout.
        for stamp in (state['spectra']['stamp'], state['comfort']['stamp']):
            assert 1_700_000_000 <= float(stamp) <= 1_700_000_011
        assert nodes[1].get_clock().now().nanoseconds < 1_700_000_011 * 10 ** 9
        assert state['spectra']['channels'][-1] == 'head.z/platform.z'
        assert dash.poll() is None
    finally:
        if player is not None and player.poll() is None:
            player.kill()
        dash.terminate()
        try:
            dash.wait(10)
        except subprocess.TimeoutExpired:
            dash.kill()
        for n in (*nodes, probe):
            n.destroy_node()
