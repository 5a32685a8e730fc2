// Copyright 2026 wbv_ros contributors
// SPDX-License-Identifier: Apache-2.0
// wbv_ros dashboard: polls api/state and draws it with the vendored uPlot (no CDN, offline).
'use strict';

const wbv = { plots: {}, state: null, spectrum: null, sel: {}, polls: 0 };
window.wbv = wbv;

const $ = (id) => document.getElementById(id);
const LEVEL = ['OK', 'WARN', 'ERROR', 'STALE'];

function fmt(v, digits = 3) {
  if (v === null || v === undefined || typeof v !== 'number' || !isFinite(v)) return '—';
  if (v === 0) return '0';
  const a = Math.abs(v);
  if (a >= 1e5 || a < 1e-3) return v.toExponential(digits - 1);
  return String(Number(v.toPrecision(digits)));
}

function fmtDuration(s) {
  if (s === null || s === undefined || !isFinite(s)) return '—';
  if (s <= 0) return 'reached';
  if (s < 60) return fmt(s) + ' s';
  if (s < 3600) return fmt(s / 60) + ' min';
  return fmt(s / 3600) + ' h';
}

function el(tag, attrs = {}, text = null) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== null) e.textContent = text;
  return e;
}

function numCell(v, key, formatter = fmt) {
  const td = el('td', { class: 'num', 'data-key': key }, formatter(v));
  td.dataset.value = (v === null || v === undefined) ? '' : String(v);
  return td;
}

function levelBadge(level) {
  const l = Math.max(0, Math.min(3, level | 0));
  return el('span', { class: `level l${l}` }, LEVEL[l]);
}

function fillSelect(select, names, current, labels = null) {
  const have = Array.from(select.options).map((o) => o.value);
  const want = names.map(String);
  if (have.join('\u0000') !== want.join('\u0000')) {
    select.textContent = '';
    want.forEach((n, i) => select.appendChild(el('option', { value: n }, labels ? labels[i] : n)));
  }
  if (current !== undefined && current !== null) select.value = String(current);
}

// -- plots ----------------------------------------------------------------------------------
function width(id) {
  return Math.max(300, $(id).clientWidth || 600);
}

function makePlot(id, opts, data) {
  // Frequencies and relative seconds, not dates; the legend shows names only.
  const base = { width: width(id), height: opts.height || 220, legend: { live: false },
    cursor: { points: { show: false } } };
  opts.scales = Object.assign({ x: { time: false } }, opts.scales || {});
  for (const s of opts.series.slice(1)) s.points = { show: false };
  const u = new uPlot(Object.assign(base, opts), data, $(id));
  wbv.plots[id.replace('plot-', '')] = u;
  return u;
}

function bandsHook(u) {
  // The diagnosis' flagged bands (shaded) and the summary's peak (dashed line).
  const s = wbv.spectrum;
  if (!s) return;
  const ctx = u.ctx;
  const { top, height } = u.bbox;
  ctx.save();
  for (const b of s.flagged || []) {
    const x0 = u.valToPos(b.lo, 'x', true);
    const x1 = u.valToPos(b.hi, 'x', true);
    ctx.fillStyle = 'rgba(214, 40, 40, 0.12)';
    ctx.fillRect(Math.min(x0, x1), top, Math.abs(x1 - x0), height);
  }
  if (s.peak !== null && s.peak !== undefined && isFinite(s.peak)) {
    const x = u.valToPos(s.peak, 'x', true);
    ctx.strokeStyle = '#6a4c93';
    ctx.setLineDash([5, 4]);
    ctx.beginPath();
    ctx.moveTo(x, top);
    ctx.lineTo(x, top + height);
    ctx.stroke();
  }
  ctx.restore();
}

function ensureSpectrumPlots() {
  if (wbv.plots.h1) return;
  const axes = (label) => [{ label: 'frequency [Hz]' }, { label }];
  makePlot('plot-h1', {
    height: 260,
    series: [{ label: 'f [Hz]' },
      { label: '95 % band (upper)', stroke: 'rgba(31,119,180,0.35)', width: 1 },
      { label: '95 % band (lower)', stroke: 'rgba(31,119,180,0.35)', width: 1 },
      { label: '|H1| measured', stroke: '#1f77b4', width: 2 },
      { label: '|H| model', stroke: '#ff7f0e', width: 2, dash: [6, 3] }],
    bands: [{ series: [1, 2], fill: 'rgba(31,119,180,0.15)' }],
    axes: axes('|H1| [-]'),
    hooks: { draw: [bandsHook] },
  }, [[], [], [], [], []]);
  makePlot('plot-phase', {
    height: 180,
    series: [{ label: 'f [Hz]' }, { label: 'phase measured [°]', stroke: '#1f77b4', width: 2 },
      { label: 'phase model [°]', stroke: '#ff7f0e', width: 2, dash: [6, 3] }],
    axes: axes('phase [°]'),
    scales: { y: { range: [-180, 180] } },
    hooks: { draw: [bandsHook] },
  }, [[], [], []]);
  makePlot('plot-coherence', {
    height: 180,
    series: [{ label: 'f [Hz]' }, { label: 'coherence', stroke: '#2a9d8f', width: 2 }],
    axes: axes('γ² [-]'),
    scales: { y: { range: [0, 1] } },
    hooks: { draw: [bandsHook] },
  }, [[], []]);
}

function ensurePlot(name, makeOpts, nseries) {
  if (wbv.plots[name]) return wbv.plots[name];
  return makePlot('plot-' + name, makeOpts(), Array.from({ length: nseries }, () => []));
}

// -- rendering --------------------------------------------------------------------------------
function renderSpectra(sp, diagnosis) {
  if (!sp || !sp.ready) {
    $('spectra-info').textContent = sp && sp.error ? sp.error : 'no transmissibility yet';
    return;
  }
  const labels = sp.channels;
  fillSelect($('channel'), labels.map((_, i) => i), sp.channel, labels);
  wbv.sel.channel = sp.channel;
  const name = labels[sp.channel];
  const summ = sp.summary[name] || {};
  if (sp.data) {
    wbv.sel.version = sp.version;
    wbv.sel.have_channel = sp.channel;
    ensureSpectrumPlots();
    const d = sp.data;
    const nul = d.f.map(() => null);
    wbv.plots.h1.setData([d.f, d.hi, d.lo, d.mag, d.model_mag || nul]);
    wbv.plots.phase.setData([d.f, d.phase_deg, d.model_phase_deg || nul]);
    wbv.plots.coherence.setData([d.f, d.coherence]);
  }
  const flagged = ((diagnosis && diagnosis.bands) || []).filter((b) => b.channel === name);
  wbv.spectrum = { peak: summ.peak_frequency_hz, flagged, stamp: sp.stamp, channel: name,
    version: sp.version };
  for (const k of ['h1', 'phase', 'coherence']) if (wbv.plots[k]) wbv.plots[k].redraw(false);
  const info = $('spectra-info');
  info.textContent = '';
  const add = (t) => info.appendChild(document.createTextNode(t));
  const span = (id, v, f = fmt) => {
    const s = el('b', { id, 'data-value': v === null || v === undefined ? '' : String(v) }, f(v));
    info.appendChild(s);
  };
  add(`${name}: peak `);
  span('peak-frequency', summ.peak_frequency_hz);
  add(' Hz, |H1| ');
  span('peak-magnitude', summ.peak_magnitude);
  add(', mean coherence ');
  span('mean-coherence', summ.mean_coherence);
  add(`, ${fmt(sp.n_averages)} averages; model: ${sp.model || 'none'}`
    + (sp.model_error ? ` (${sp.model_error})` : '')
    + (flagged.length ? `; ${flagged.length} flagged band(s) shaded` : ''));
  info.dataset.stamp = sp.stamp;
}

function renderDiagnosis(dg) {
  const ul = $('diagnosis-lines');
  if (!dg) return;
  ul.textContent = '';
  for (const s of dg.status) {
    const li = el('li');
    li.appendChild(levelBadge(s.level));
    const v = s.values || {};
    let text = ` ${s.name}: ${s.message}`;
    if (typeof v.score === 'number') text += ` (score ${fmt(v.score)})`;
    li.appendChild(document.createTextNode(text));
    ul.appendChild(li);
  }
}

function gaugeCell(g) {
  const td = el('td');
  const box = el('div', { class: 'gauge', title: `A(8) ${g.zone}` });
  const cls = g.zone === 'above limit' ? 'limit' : g.zone === 'above action' ? 'action' : 'below';
  const fill = el('div', { class: `fill ${cls}` });
  fill.style.width = `${100 * g.fraction}%`;
  box.appendChild(fill);
  const m1 = el('div', { class: 'mark', title: `action value ${g.action_mps2} m/s²` });
  m1.style.left = `${100 * g.action}%`;
  const m2 = el('div', { class: 'mark limit', title: `limit value ${g.limit_mps2} m/s²` });
  m2.style.left = `${100 * g.limit}%`;
  box.append(m1, m2);
  td.appendChild(box);
  return td;
}

function renderComfort(c) {
  if (!c || !c.ready) return;
  const body = $('comfort-table').tBodies[0];
  body.textContent = '';
  const alarms = {};
  for (const a of c.alarms || []) alarms[a.name] = a;
  for (const s of c.locations) {
    const v = s.values;
    const tr = el('tr', { 'data-location': s.name });
    tr.appendChild(el('td', {}, s.name));
    if (v.vector_sum === undefined) {
      tr.appendChild(el('td', { colspan: '8', class: 'msg muted' }, s.message));
    } else {
      const mt = [v.mtvv_x, v.mtvv_y, v.mtvv_z].filter((x) => typeof x === 'number');
      tr.append(numCell(v.vector_sum, 'vector_sum'), el('td', {}, v.label || ''),
        numCell(v.a8, 'a8'), gaugeCell(s.gauge),
        numCell(v.time_to_eav_s, 'time_to_eav_s', fmtDuration),
        numCell(v.time_to_elv_s, 'time_to_elv_s', fmtDuration),
        numCell(v.vdv_exposure, 'vdv_exposure'),
        numCell(mt.length ? Math.max(...mt) : null, 'mtvv_max'));
    }
    const al = alarms[s.name];
    const td = el('td', { class: 'msg' });
    td.appendChild(levelBadge(al ? al.level : s.level));
    if ((al ? al.level : s.level) > 0) {
      td.appendChild(document.createTextNode(' ' + (al ? al.message : s.message)));
    }
    tr.appendChild(td);
    body.appendChild(tr);
  }
  body.dataset.stamp = c.stamp;
  const names = c.locations.filter((s) => s.values.running_rms_z !== undefined)
    .map((s) => s.name);
  fillSelect($('location'), names, c.location);
  wbv.sel.location = c.location;
  const h = c.history;
  if (!h) return;
  const m = c.mtvv || {};
  $('mtvv-info').textContent = `MTVV x ${fmt(m.x)}, y ${fmt(m.y)}, z ${fmt(m.z)} m/s² (dashed)`;
  const u = ensurePlot('history', () => ({
    height: 200,
    series: [{ label: 't [s]' },
      { label: 'x', stroke: '#e63946', width: 1.5 }, { label: 'y', stroke: '#457b9d', width: 1.5 },
      { label: 'z', stroke: '#2a9d8f', width: 2 },
      { label: 'MTVV x', stroke: '#e63946', dash: [4, 4], width: 1 },
      { label: 'MTVV y', stroke: '#457b9d', dash: [4, 4], width: 1 },
      { label: 'MTVV z', stroke: '#2a9d8f', dash: [4, 4], width: 1 }],
    scales: { x: { time: false } },
    axes: [{ label: 'time before the newest sample [s]' }, { label: 'running r.m.s. [m/s²]' }],
  }), 7);
  const flat = (v) => h.t.map(() => (typeof v === 'number' ? v : null));
  u.setData([h.t, h.running_rms_x, h.running_rms_y, h.running_rms_z, flat(m.x), flat(m.y),
    flat(m.z)]);
}

function renderTrace(t) {
  if (!t || !t.ready) return;
  fillSelect($('segment'), t.segments, t.segment);
  wbv.sel.segment = t.segment;
  wbv.sel.axis = t.axis;
  $('trace-info').textContent = `${t.segment}.${t.axis}: measured (body IMU) and predicted `
    + `(model), platform for reference; block means at the trace rate, last ${fmt(-t.t[0])} s`;
  const u = ensurePlot('trace', () => ({
    height: 220,
    series: [{ label: 't [s]' }, { label: 'platform', stroke: '#999', width: 1 },
      { label: 'measured', stroke: '#1f77b4', width: 2 },
      { label: 'predicted', stroke: '#ff7f0e', width: 2, dash: [6, 3] }],
    scales: { x: { time: false } },
    axes: [{ label: 'time before the newest sample [s]' }, { label: 'acceleration [m/s²]' }],
  }), 4);
  const nul = t.t.map(() => null);
  u.setData([t.t, t.platform || nul, t.measured || nul, t.predicted || nul]);
}

function renderHealth(h) {
  const body = $('health-table').tBodies[0];
  if (!h || !h.length) return;
  body.textContent = '';
  const counters = ['duplicates', 'out_of_order', 'non_finite', 'saturated', 'breaks', 'gaps',
    'rate_changes', 'overflow', 'refusals'];
  for (const s of h) {
    const v = s.values || {};
    const tr = el('tr');
    const bad = counters.filter((k) => typeof v[k] === 'number' && v[k] > 0)
      .map((k) => `${k} ${v[k]}`).join(', ');
    const lvl = el('td');
    lvl.appendChild(levelBadge(s.level));
    tr.append(el('td', {}, s.name), lvl, el('td', { class: 'msg' }, s.message),
      numCell(v.rate_hz, 'rate_hz', (x) => fmt(x, 4)), numCell(v.received, 'received', (x) =>
        (typeof x === 'number' ? String(x) : '—')), el('td', { class: 'msg' }, bad || '—'));
    body.appendChild(tr);
  }
}

function render(s) {
  wbv.state = s;
  $('namespace').textContent = s.namespace || '';
  $('reset').hidden = !s.reset_available;
  $('problem').textContent = s.error ? s.error
    : (s.bad_messages ? `${s.bad_messages} message(s) skipped: ${s.last_problem}` : '');
  if (s.error) return;
  renderSpectra(s.spectra, s.diagnosis);
  renderDiagnosis(s.diagnosis);
  renderComfort(s.comfort);
  renderTrace(s.trace);
  renderHealth(s.health);
  $('updated').textContent = 'updated ' + new Date().toLocaleTimeString();
}

async function poll() {
  let period = 0.5;
  try {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(wbv.sel)) if (v !== undefined && v !== null) q.set(k, v);
    const r = await fetch('api/state?' + q.toString(), { cache: 'no-store' });
    const s = await r.json();
    period = s.refresh_period_s || period;
    render(s);
    wbv.polls += 1;
  } catch (err) {
    $('updated').textContent = 'no connection to the dashboard node (' + err.message + ')';
  } finally {
    setTimeout(poll, period * 1000);
  }
}

function onChoice(key, select, numeric) {
  select.addEventListener('change', () => {
    wbv.sel[key] = numeric ? Number(select.value) : select.value;
    if (key === 'channel') wbv.sel.version = null;
  });
}

onChoice('channel', $('channel'), true);
onChoice('location', $('location'), false);
onChoice('segment', $('segment'), false);
onChoice('axis', $('axis'), false);
$('reset').addEventListener('click', async () => {
  if (!window.confirm('Reset every comfort meter (start a new exposure)?')) return;
  try {
    const r = await fetch('api/reset', { method: 'POST' });
    const j = await r.json();
    $('reset-result').textContent = j.message;
  } catch (err) {
    $('reset-result').textContent = 'reset failed: ' + err.message;
  }
});
window.addEventListener('resize', () => {
  for (const [name, u] of Object.entries(wbv.plots)) {
    u.setSize({ width: width('plot-' + name), height: u.height });
  }
});
poll();
