# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Reports: PNG plots, an HTML page and ``report.md`` with the same tables.

The HTML page (Jinja2 templates in ``templates/``, shipped as package data) is what a person
would rather look at than read.

Every page ends with its provenance: date, wbv_ros version, command line, input files with
their SHA-256, exposure time and settings. Every file is written to a temporary name and
renamed into place, so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

from datetime import datetime, timezone
import hashlib
import json
import math
from pathlib import Path
import shlex
import sys
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from wbv_ros.core.comfort import comfort_history, MeterSettings, preset, third_octave_spectrum
from wbv_ros.core.errors import WbvError
from wbv_ros.core.files import atomic_write
from wbv_ros.core.pipeline import AXES
from wbv_ros.core.spectral import Transmissibility

__all__ = [
    'additional_methods', 'analysis_settings', 'atomic_write', 'AXIS_COLOURS', 'AXIS_ROWS',
    'band_edges', 'command_line', 'comfort_lines', 'exposure_text', 'format_duration',
    'format_number', 'freq_axis', 'FREQ_TICKS_HZ', 'input_files', 'mounting_text', 'overloaded',
    'plot_comfort', 'plot_segment', 'plot_third_octave', 'provenance', 'provenance_lines',
    'pyplot', 'render_page', 'set_command_line', 'sha256_file', 'write_json', 'write_page',
    'write_report',
]

AXIS_COLOURS = {'x': '#1f77b4', 'y': '#2ca02c', 'z': '#d62728'}


def write_json(path: Path, doc: Mapping[str, Any]) -> Path:
    """Write JSON atomically (NaN/inf are not JSON: callers pass None); ``-`` is stdout."""
    text = json.dumps(doc, indent=1, allow_nan=False)
    if str(path) == '-':
        # The real stdout, also while a progress bar or a test has replaced sys.stdout.
        out = sys.__stdout__ if sys.__stdout__ is not None else sys.stdout
        out.write(text + '\n')
        out.flush()
        return Path('-')
    return atomic_write(path, lambda p: p.write_text(text + '\n'))


def pyplot() -> Any:
    """Return ``matplotlib.pyplot`` on the Agg backend (files only, no display needed)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


FREQ_TICKS_HZ = (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
"""Labelled ticks of logarithmic frequency axes (1-2-5 steps) [Hz]."""


# The old private names, still imported by cli/diagnose.py and cli/identify.py: remove once they
# import pyplot and format_number (test_layers.py's ALLOWED_PRIVATE lists them).
_figure = pyplot


def freq_axis(ax: Any, lo: float, hi: float) -> None:
    """
    Make ``ax`` a logarithmic frequency axis from ``lo`` to ``hi`` [Hz].

    Ticks are labelled 1, 2, 5, 10, 20 Hz (not 10^0, 10^1); minor ticks are unlabelled.
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter
    ax.set_xscale('log')
    ax.set_xlim(lo, hi)
    ticks = [t for t in FREQ_TICKS_HZ if lo * 0.999 <= t <= hi * 1.001]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f'{v:g}'))
    ax.xaxis.set_minor_locator(LogLocator(base=10.0, subs=tuple(range(2, 10))))
    ax.xaxis.set_minor_formatter(NullFormatter())


def band_edges(ax: Any, band_hz: Sequence[float], label: bool = True) -> None:
    """Mark an analysis band by dotted lines (shading is kept for one meaning per plot)."""
    for k, edge in enumerate(band_hz[:2]):
        ax.axvline(edge, color='0.35', lw=0.9, ls=':', zorder=-5,
                   label=f'analysis band {band_hz[0]:g}–{band_hz[1]:g} Hz'
                   if label and k == 0 else None)


# -- provenance ---------------------------------------------------------------------------------
_COMMAND_LINE: list[str] | None = None


def set_command_line(argv: Sequence[str]) -> None:
    """Remember the command line for the provenance (called by ``wbv-ros`` main)."""
    global _COMMAND_LINE
    _COMMAND_LINE = ['wbv-ros', *argv]


def command_line() -> str:
    """Return the command line that produced this report (shell-quoted)."""
    argv = _COMMAND_LINE if _COMMAND_LINE is not None else [Path(sys.argv[0]).name,
                                                            *sys.argv[1:]]
    return shlex.join(str(a) for a in argv)


def sha256_file(path: Path, chunk: int = 1 << 20) -> str:
    """SHA-256 of a file (hex)."""
    h = hashlib.sha256()
    with open(path, 'rb') as fh:
        for block in iter(lambda: fh.read(chunk), b''):
            h.update(block)
    return h.hexdigest()


def input_files(paths: Iterable[str | Path]) -> list[dict[str, Any]]:
    """
    List path, size [bytes] and SHA-256 of every input.

    A file stands for itself, a bag directory is listed file by file (``metadata.yaml``,
    ``*.mcap``, ``*.db3``), in name order.
    """
    out: list[dict[str, Any]] = []
    for item in paths:
        base = str(item).split('#', 1)[0]  # diagnose halves carry '#a' / '#b'
        p = Path(base)
        files = sorted(q for q in p.iterdir() if q.is_file()) if p.is_dir() else [p]
        for q in files:
            if any(row['path'] == str(q) for row in out):
                continue
            try:
                out.append({'path': str(q), 'bytes': q.stat().st_size,
                            'sha256': sha256_file(q), 'note': None})
            except OSError as err:
                out.append({'path': str(q), 'bytes': None, 'sha256': None,
                            'note': f'not readable ({err.strerror or err})'})
    return out


def format_duration(seconds: float | None) -> str:
    """``8 h``, ``2.5 min``, ``141 s``: an exposure time a person reads at a glance."""
    if seconds is None or not math.isfinite(seconds):
        return '–'
    if seconds >= 3600.0:
        return f'{seconds / 3600.0:.3g} h ({seconds:.0f} s)'
    if seconds >= 120.0:
        return f'{seconds / 60.0:.3g} min ({seconds:.0f} s)'
    return f'{seconds:.3g} s'


def _setting_text(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:g}'
    if isinstance(v, (list, tuple)):
        return ', '.join(_setting_text(x) for x in v)
    if isinstance(v, Mapping):
        return '; '.join(f'{k} {_setting_text(x)}' for k, x in v.items())
    return str(v)


def provenance(inputs: Iterable[str | Path], settings: Mapping[str, Any] | None = None,
               exposure: str | None = None) -> dict[str, Any]:
    """
    Collect what the provenance section of every report shows.

    Parameters
    ----------
    inputs : iterable of path
        Recordings (files or bag directories) the report was computed from.
    settings : mapping, optional
        Setting name -> value (flattened one level for the table).
    exposure : str, optional
        Exposure time in words.
    """
    import numpy as np
    import scipy

    import wbv_ros
    rows = []
    for k, v in (settings or {}).items():
        if isinstance(v, Mapping) and v and all(not isinstance(x, Mapping) for x in v.values()):
            rows += [(f'{k}.{kk}', _setting_text(vv)) for kk, vv in v.items()]
        elif v is not None:
            rows.append((k, _setting_text(v)))
    return {'date': datetime.now(timezone.utc).strftime('%Y-%m-%d %H:%M:%S UTC'),
            'version': wbv_ros.__version__, 'command': command_line(),
            'files': input_files(inputs), 'settings': rows, 'exposure': exposure,
            'platform': f'Python {sys.version.split()[0]}, numpy {np.__version__}, '
                        f'scipy {scipy.__version__}'}


def provenance_lines(prov: Mapping[str, Any]) -> list[str]:
    """Render the provenance as Markdown (for ``report.md``)."""
    lines = ['## Provenance', '', f"- date: {prov['date']}",
             f"- wbv_ros version: {prov['version']}", f"- command line: `{prov['command']}`"]
    if prov.get('exposure'):
        lines.append(f"- exposure time: {prov['exposure']}")
    lines += ['', '| file | bytes | SHA-256 |', '|---|---|---|']
    lines += [f"| {f['path']} | {f['bytes']} | {f['sha256'] or f['note']} |"
              for f in prov['files']]
    lines += ['', '| setting | value |', '|---|---|']
    lines += [f'| {k} | {v} |' for k, v in prov['settings']]
    return lines + ['']


# -- HTML -----------------------------------------------------------------------------------------
def format_number(v: Any, fmt: str = '.3g') -> str:
    """Format a table cell: an en dash for None, yes/no for a bool, else ``format(v, fmt)``."""
    if v is None or isinstance(v, bool):
        return '–' if v is None else ('yes' if v else 'no')
    try:
        return format(v, fmt)
    except (TypeError, ValueError):
        return str(v)


_num = format_number  # see _figure


def additional_methods(d: Mapping[str, Any]) -> dict[str, Any]:
    """
    Read the ISO 2631-1 (6.3) "additional methods advised" flag of a comfort entry.

    Reads ``additional_methods`` (``{"advised": bool, "reasons": [str, ...]}``) when the entry
    has it, else ``additional_methods_advised``: the per-criterion booleans
    (``{"crest_factor": {x, y, z}, "mtvv_ratio": ..., "vdv_ratio": ...}``), a flag with a
    reason (``{"advised": bool, "reason": str}``) or a bool beside
    ``additional_methods_reason``. Returns ``{"advised": bool, "reasons": [str, ...]}``.
    """
    am = d.get('additional_methods')
    if not isinstance(am, Mapping) or 'advised' not in am:
        am = d.get('additional_methods_advised')
    if am is None:
        return {'known': False, 'advised': False, 'reasons': []}
    if isinstance(am, bool):
        reason = d.get('additional_methods_reason')
        return {'known': True, 'advised': am, 'reasons': [reason] if reason else []}
    if 'advised' in am:
        reason = am.get('reason') or am.get('reasons')
        reasons = reason if isinstance(reason, list) else ([reason] if reason else [])
        return {'known': True, 'advised': bool(am['advised']), 'reasons': reasons}
    names = {'crest_factor': 'crest factor > 9', 'mtvv_ratio': 'MTVV / a_w > 1.5',
             'vdv_ratio': 'VDV / (a_w T^¼) > 1.75'}
    reasons = []
    for crit, axes in am.items():
        hit = [a for a, v in (axes or {}).items() if v] if isinstance(axes, Mapping) else (
            [] if not axes else [''])
        if hit:
            reasons.append(f"{names.get(crit, crit)} ({', '.join(hit)})".replace(' ()', ''))
    return {'known': True, 'advised': bool(reasons), 'reasons': reasons}


def mounting_text(m: Any) -> str:
    """Describe a sensor's configured mounting in words (``none`` when nothing is rotated)."""
    if not m:
        return 'none'
    if isinstance(m, Mapping):
        return ', '.join(f'{k} {_setting_text(v)}' for k, v in m.items())
    return _setting_text(m)


def overloaded(d: Mapping[str, Any]) -> list[str]:
    """Axes of a comfort entry flagged with an overload (ISO 8041-1)."""
    ov = d.get('overload') or {}
    return [a for a in AXES if ov.get(a)] if isinstance(ov, Mapping) else []


def _environment() -> Any:
    import jinja2
    env = jinja2.Environment(loader=jinja2.PackageLoader('wbv_ros.offline', 'templates'),
                             autoescape=jinja2.select_autoescape(['html']),
                             trim_blocks=True, lstrip_blocks=True,
                             undefined=jinja2.ChainableUndefined)
    env.globals.update(num=format_number, duration=format_duration,
                       additional_methods=additional_methods, overloaded=overloaded,
                       mounting_text=mounting_text)
    return env


def render_page(template: str, **context: Any) -> str:
    """Render one report template (``templates/<template>``) to HTML text."""
    return str(_environment().get_template(template).render(**context))


def write_page(path: Path, template: str, **context: Any) -> Path:
    """Render ``template`` and write it atomically to ``path``."""
    page = render_page(template, **context)
    return atomic_write(path, lambda p: p.write_text(page, encoding='utf-8'))


def plot_segment(tr: Transmissibility, segment: str, path: Path,
                 band_hz: Sequence[float] = (0.5, 20.0),
                 reference: Mapping[tuple[str, str], np.ndarray] | None = None,
                 title: str = '', iso5982: Sequence[tuple[str, str]] = ()) -> Path:
    """
    |H1|, phase and coherence of one body segment against the platform.

    Same-axis pairs (head.z/platform.z) are drawn solid; the only shading is their 95 %
    confidence band on |H1|. Cross-axis pairs are thin and faint; ``reference`` (e.g.
    analytic or model) curves are dashed; the ISO 5982:2001 mean seat-to-head curve is drawn
    (black, dash-dot, 0.5-20 Hz) for the channels in ``iso5982``; the analysis band's edges
    are dotted lines. Every curve style is in a legend.
    """
    from wbv_ros.core.iso5982 import BAND_HZ as ISO_BAND, seat_to_head
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True,
                             gridspec_kw={'height_ratios': [2.2, 1.3, 1.0]})
    lo_b, hi_b = tr.magnitude_band()
    sel = (tr.f >= band_hz[0] * 0.8) & (tr.f <= band_hz[1] * 1.25) & (tr.f > 0)
    f = tr.f[sel]
    cross_labelled = False
    for j, out in enumerate(tr.output_labels):
        seg, oax = out.split('.')
        if seg != segment:
            continue
        for i, inp in enumerate(tr.input_labels):
            iax = inp.split('.')[1]
            same = iax == oax
            colour = AXIS_COLOURS.get(oax, 'k')
            kw = dict(color=colour, lw=1.6 if same else 0.7, alpha=1.0 if same else 0.35)
            if same:
                label = f'{out} / {inp}'
            elif not cross_labelled:
                label, cross_labelled = 'cross-axis pairs (faint, colour of the output)', True
            else:
                label = None
            h = tr.h1[sel, j, i]
            axes[0].plot(f, np.abs(h), label=label, **kw)
            if same:  # cross-axis phase is noise where there is no coupling: leave it out
                axes[1].plot(f, np.degrees(np.angle(h)), label=label, **kw)
            axes[2].plot(f, tr.coherence[sel, j, i], label=label, **kw)
            if same:
                axes[0].fill_between(f, lo_b[sel, j, i], np.minimum(hi_b[sel, j, i], 1e3),
                                     color=colour, alpha=0.15, lw=0,
                                     label=f'{out} 95 % confidence band')
                if reference and (out, inp) in reference:
                    ref = reference[(out, inp)]
                    axes[0].plot(f, np.abs(ref[sel]), '--', color=colour, lw=1.0,
                                 label=f'{out} reference')
                    axes[1].plot(f, np.degrees(np.angle(ref[sel])), '--', color=colour,
                                 lw=1.0, label=f'{out} reference')
                if (out, inp) in iso5982:
                    fi = np.geomspace(ISO_BAND[0], ISO_BAND[1], 300)
                    h_iso = seat_to_head(fi)
                    kw_iso = dict(color='k', lw=1.3, ls='-.',
                                  label='ISO 5982:2001 mean, seated (head.z)')
                    axes[0].plot(fi, np.abs(h_iso), **kw_iso)
                    axes[1].plot(fi, np.degrees(np.angle(h_iso)), **kw_iso)
    axes[0].set_ylabel('|H1| (body / platform)')
    axes[1].set_ylabel('phase [deg]')
    axes[1].set_ylim(-185, 185)
    axes[2].set_ylabel('coherence')
    axes[2].set_ylim(0, 1.02)
    axes[2].set_xlabel('frequency [Hz]')
    for k, ax in enumerate(axes):
        freq_axis(ax, min(float(f[0]), band_hz[0] * 0.8), max(float(f[-1]), band_hz[1] * 1.25))
        ax.grid(True, which='major', alpha=0.35)
        ax.grid(True, which='minor', alpha=0.12)
        band_edges(ax, band_hz)
        ax.legend(fontsize=7 if k == 0 else 6, loc='upper right' if k == 0 else 'best',
                  ncol=1 if k == 0 else 2)
    fig.suptitle(title or f'{segment}: transmissibility from the platform '
                 f'({tr.n_averages:.0f} averages)')
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format='png'))
    plt.close(fig)
    return path


def plot_comfort(acc: np.ndarray, fs: float, settings: MeterSettings, path: Path,
                 title: str, axes: Sequence[str] = AXES) -> Path:
    """
    Plot the running r.m.s. time history (MTVV marked) and VDV growth of one location.

    Parameters
    ----------
    acc : ndarray, shape (n, 3)
        Acceleration, gravity included [m/s²].
    fs : float
        Sample rate [Hz].
    settings : MeterSettings
        Preset and running r.m.s. options (as the metrics were computed).
    path : Path
        PNG to write.
    title : str
        Figure title.
    axes : sequence of str
        Axes to draw.
    """
    plt = pyplot()
    h = comfort_history(acc, fs, settings)
    weightings = preset(settings.posture, settings.location).weightings
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8.0, 6.5), sharex=True)
    for i, a in enumerate(AXES):
        if a not in axes:
            continue
        c = AXIS_COLOURS[a]
        ax1.plot(h['t_s'], h['running_rms'][:, i], color=c, lw=1.1,
                 label=f'{a} ({weightings[i]})')
        ax1.plot([h['mtvv_t_s'][i]], [h['mtvv'][i]], 'v', color=c, ms=8)
        ax1.annotate(f"MTVV {h['mtvv'][i]:.3g}", (h['mtvv_t_s'][i], h['mtvv'][i]),
                     textcoords='offset points', xytext=(4, 6), fontsize=8, color=c)
        ax2.plot(h['t_s'], h['vdv'][:, i], color=c, lw=1.4, label=a)
    ax1.set_ylabel(f'running r.m.s. [m/s²]\n({settings.running}, tau {settings.tau_s:g} s)')
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize=8, loc='upper right')
    ax1.set_ylim(bottom=0)
    ax2.set_ylabel('VDV [m/s^1.75]')
    ax2.set_xlabel('time [s]')
    ax2.grid(True, alpha=0.3)
    ax2.set_ylim(bottom=0)
    fig.suptitle(title)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format='png'))
    plt.close(fig)
    return path


def plot_third_octave(acc: np.ndarray, fs: float, settings: MeterSettings, path: Path,
                      title: str, axes: Sequence[str] = AXES) -> Path:
    """
    One-third-octave band r.m.s. of one location, unweighted (thin) and weighted (bold).

    Parameters
    ----------
    acc, fs, settings, path, title, axes
        As :func:`plot_comfort`.
    """
    plt = pyplot()
    weightings = preset(settings.posture, settings.location).weightings
    fig, ax = plt.subplots(figsize=(8.0, 4.8))
    for i, a in enumerate(AXES):
        if a not in axes:
            continue
        c = AXIS_COLOURS[a]
        raw = third_octave_spectrum(acc[:, i], fs, 0.5, 80.0)
        wtd = third_octave_spectrum(acc[:, i], fs, 0.5, 80.0, weighting=weightings[i])
        ax.step(raw.centre_hz, raw.rms, where='mid', color=c, lw=0.8, alpha=0.5,
                label=f'{a} unweighted')
        ax.step(wtd.centre_hz, wtd.rms, where='mid', color=c, lw=1.8,
                label=f'{a} {weightings[i]}-weighted (total {float(wtd.total()):.3g})')
    freq_axis(ax, 0.4, 100.0)
    ax.set_yscale('log')
    ax.set_xlabel('one-third-octave band centre [Hz]')
    ax.set_ylabel('band r.m.s. [m/s²]')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format='png'))
    plt.close(fig)
    return path


def comfort_lines(comfort: Mapping[str, Any]) -> list[str]:
    """
    Render the comfort block as Markdown tables.

    Per-axis a_w, VDV, MTVV, crest factors, label, A(8) with its exposure time, the
    additional-methods flag, overloads; SEAT.
    """
    lines = ['## Comfort and exposure (ISO 2631-1)', '',
             '| location | weightings | a_w x | a_w y | a_w z [m/s²] | vector sum | '
             'VDV x | VDV y | VDV z [m/s^1.75] | MTVV x | MTVV y | MTVV z | crest x | '
             'crest y | crest z | comfort label | A(8) | exposure | additional methods | '
             'overload |', '|' + '---|' * 20]
    for loc, d in comfort.items():
        if d.get('label') is None:
            lines.append(f"| {loc} | – | refused: {d.get('refused', '')} |" + ' |' * 17)
            continue
        w = ','.join((d.get('weightings') or {}).values())
        h = d.get('health') or {}
        cf = d.get('crest_factor') or {}
        am = additional_methods(d)
        flag = ('advised: ' + '; '.join(am['reasons']) if am['advised'] else 'no') \
            if am['known'] else '–'
        lines.append(
            f"| {loc} | {w} | " + ' | '.join(format_number(d['aw'][a]) for a in AXES)
            + f" | {format_number(d['vector_sum'])} | "
            + ' | '.join(format_number(d['vdv'][a]) for a in AXES)
            + ' | ' + ' | '.join(format_number(d['mtvv'][a]) for a in AXES)
            + ' | ' + ' | '.join(format_number(cf.get(a)) for a in AXES)
            + f" | {d['label']} | {format_number(h.get('a8'))} | "
            f"{format_duration(h.get('exposure_duration_s'))} | {flag} | "
            f"{', '.join(overloaded(d)) or ('no' if d.get('overload') is not None else '–')} |")
    body = [(loc, d) for loc, d in comfort.items() if 'seat' in d]
    if body:
        lines += ['', '| location | SEAT a_w x | y | z | SEAT VDV x | y | z | weighted '
                  'transmissibility x | y | z |', '|---|---|---|---|---|---|---|---|---|---|']
        for loc, d in body:
            wt = d.get('weighted_transmissibility') or {}
            lines.append(f'| {loc} | '
                         + ' | '.join(format_number(d['seat']['aw'][a]) for a in AXES)
                         + ' | ' + ' | '.join(format_number(d['seat']['vdv'][a]) for a in AXES)
                         + ' | ' + ' | '.join(format_number(wt.get(a)) for a in AXES) + ' |')
    lines.append('')
    return lines


AXIS_ROWS = (('a_w (weighted r.m.s.)', 'aw', 'm/s²'), ('VDV', 'vdv', 'm/s^1.75'),
             ('MTVV', 'mtvv', 'm/s²'), ('peak (weighted)', 'peak', 'm/s²'),
             ('crest factor', 'crest_factor', ''), ('MTVV / a_w', 'mtvv_ratio', ''),
             ('VDV / (a_w T^¼)', 'vdv_ratio', ''), ('SEAT from a_w', 'seat.aw', ''),
             ('SEAT from VDV', 'seat.vdv', ''),
             ('weighted transmissibility', 'weighted_transmissibility', ''))
"""Per-axis rows of the comfort tables: label, JSON key (``a.b``: nested), unit."""


def analysis_settings(doc: Mapping[str, Any]) -> dict[str, Any]:
    """Return the settings an analysis report states (Welch, band, posture) from its JSON."""
    w = dict(doc.get('welch') or {})
    w.pop('n_averages', None)
    out: dict[str, Any] = {'welch': w}
    cfg = doc.get('config') or {}
    for key in ('band_hz', 'input_axes', 'output_axes', 'segments'):
        if key in cfg:
            out[key] = cfg[key]
    comfort = (doc.get('comfort') or {}).values()
    postures = {d.get('posture') for d in comfort} - {None}
    if postures:
        out['posture (ISO 2631-1)'] = ', '.join(sorted(postures))
    running = next((d['running_rms'] for d in comfort if d.get('running_rms')), None)
    if running:
        out['running_rms'] = running
    return out


def exposure_text(comfort: Mapping[str, Any]) -> str | None:
    """Exposure time(s) of the comfort block, in words (None without health values)."""
    times: dict[str, list[str]] = {}
    for loc, d in comfort.items():
        t = (d.get('health') or {}).get('exposure_duration_s')
        if t is not None:
            times.setdefault(format_duration(t), []).append(loc)
    if not times:
        return None
    if len(times) == 1:
        return next(iter(times))
    return '; '.join(f"{t} ({', '.join(locs)})" for t, locs in times.items())


def write_report(directory: Path, doc: Mapping[str, Any], tr: Transmissibility | None,
                 reference: Mapping[tuple[str, str], np.ndarray] | None = None,
                 comfort_sources: Sequence[tuple[str, str, np.ndarray, float, MeterSettings,
                                                 Sequence[str]]] = ()) -> list[Path]:
    """
    Write the analysis report: PNGs per body segment and location, ``index.html``/``report.md``.

    Parameters
    ----------
    directory : Path
        Output directory.
    doc : mapping
        The analysis JSON document.
    tr : Transmissibility or None
        Estimate to plot (None: comfort only).
    reference : mapping, optional
        Reference curves per (output, input).
    comfort_sources : sequence of (tag, location, acc, fs, settings, axes)
        Samples behind the comfort block, for the time histories and 1/3-octave spectra;
        ``tag`` is put in the file names (``comfort_<tag>.png``, ``third_octave_<tag>.png``).

    Returns
    -------
    list of Path
        Files written.
    """
    from wbv_ros.offline.progress import bar
    directory = Path(directory)
    band = (doc.get('config') or {}).get('band_hz', (0.5, 20.0))
    segments = [] if tr is None else \
        list(dict.fromkeys(o.split('.')[0] for o in tr.output_labels))
    iso_pairs = [(ch['output'], ch['input']) for ch in doc.get('channels', [])
                 if ch.get('iso5982')]
    files = []
    segment_figures = []
    for seg in bar(segments, 'plotting segments'):
        assert tr is not None
        files.append(plot_segment(tr, seg, directory / f'transmissibility_{seg}.png', band,
                                  reference, iso5982=iso_pairs))
        iso = [o for o, _ in iso_pairs if o.startswith(seg + '.')]
        segment_figures.append({
            'src': f'transmissibility_{seg}.png', 'alt': f'{seg} transmissibility',
            'caption': f'{seg} over the platform: |H1| with its 95 % confidence band (the '
                       'only shading), phase and coherence; faint lines are cross-axis pairs, '
                       'dotted lines the analysis band edges'
                       + ('; dash-dot: the ISO 5982:2001 mean seated seat-to-head curve'
                          if iso else '') + '.'})
    lines = ['# wbv_ros analysis', '', 'Recordings: ' + ', '.join(
        f'`{r}`' for r in doc['recordings']), '']
    channels = []
    welch_line = ''
    if tr is not None:
        w = doc['welch']
        welch_line = (f"Welch: fs {w['fs_hz']:g} Hz, nperseg {w['nperseg']}, noverlap "
                      f"{w['noverlap']}, {w['window']} window, {w['n_averages']:.0f} averages.")
        lines += [welch_line, '',
                  '| output | input | peak [Hz] | peak \\|H1\\| | mean coherence in band | '
                  'ISO 5982 r.m.s. log deviation |', '|---|---|---|---|---|---|']
        for ch in doc['channels']:
            if ch['output'].split('.')[1] != ch['input'].split('.')[1]:
                continue
            pk = ch['peaks'][0] if ch['peaks'] else {}
            iso = ch.get('iso5982')
            channels.append({'output': ch['output'], 'input': ch['input'],
                             'peak_hz': pk.get('frequency_hz'),
                             'peak_magnitude': pk.get('magnitude'),
                             'mean_coherence': ch['mean_coherence'], 'iso': iso})
            lines.append(f"| {ch['output']} | {ch['input']} | "
                         f"{format_number(pk.get('frequency_hz'), '.2f')} | "
                         f"{format_number(pk.get('magnitude'), '.2f')} | "
                         f"{format_number(ch['mean_coherence'], '.3f')} | "
                         f"{format_number(iso['rms_log_deviation'] if iso else None, '.3f')} |")
        lines.append('')
        for ch in channels:
            if ch['iso']:
                lines += [f"ISO 5982:2001 mean seat-to-head ({ch['output']}): r.m.s. log "
                          f"deviation {format_number(ch['iso']['rms_log_deviation'], '.3f')}, "
                          "in domain: "
                          f"{'yes' if ch['iso']['in_domain'] else 'no'}"
                          + ''.join(f'; {x}' for x in ch['iso']['warnings']), '']
        for seg in segments:
            lines.append(f'![{seg}](transmissibility_{seg}.png)')
        lines.append('')
    else:
        lines += ['No body stream: comfort only (no transmissibility channels).', '']
    if doc.get('comfort'):
        lines += comfort_lines(doc['comfort'])
    comfort_figures, comfort_notes = [], []
    for tag, loc, acc, fs, settings, axes in bar(comfort_sources, 'comfort plots'):
        title = f'{loc}' + (f' ({tag})' if tag != loc else '')
        try:
            files.append(plot_comfort(acc, fs, settings, directory / f'comfort_{tag}.png',
                                      f'{title}: running r.m.s. and VDV', axes))
            files.append(plot_third_octave(acc, fs, settings,
                                           directory / f'third_octave_{tag}.png',
                                           f'{title}: one-third-octave spectra', axes))
        except WbvError as err:
            note = f'{title}: no comfort plots ({str(err).splitlines()[0]})'
            lines.append(note)
            comfort_notes.append(note)
            continue
        lines += [f'![{tag} comfort](comfort_{tag}.png)',
                  f'![{tag} spectra](third_octave_{tag}.png)']
        comfort_figures += [
            {'src': f'comfort_{tag}.png', 'alt': f'{tag} comfort',
             'caption': f'{title}: running r.m.s. ({settings.running}, τ {settings.tau_s:g} s) '
                        'with the MTVV marked, and the growth of the VDV.'},
            {'src': f'third_octave_{tag}.png', 'alt': f'{tag} spectra',
             'caption': f'{title}: one-third-octave band r.m.s., unweighted (thin) and '
                        'frequency-weighted (bold).'}]
    extra = list(doc.get('report_sections', []))
    lines.extend(extra)
    prov = provenance(doc['recordings'], analysis_settings(doc),
                      exposure_text(doc.get('comfort') or {}))
    lines += ['', *provenance_lines(prov)]
    md = '\n'.join(lines) + '\n'
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    files.append(write_page(
        directory / 'index.html', 'analyze.html', title='wbv_ros analysis', prov=prov,
        recordings=doc['recordings'], welch_line=welch_line, channels=channels,
        segment_figures=segment_figures, comfort=doc.get('comfort') or {},
        comfort_figures=comfort_figures, comfort_notes=comfort_notes,
        axis_rows=AXIS_ROWS, sensors=doc.get('sensors') or {},
        extra=[x for x in extra if x.strip()]))
    return files
