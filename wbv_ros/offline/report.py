# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Reports: PNG plots and a Markdown/HTML page a person would rather look at than read.

Every file is written to a temporary name and renamed into place, so an interrupted run never
leaves a half-written file.
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path
import sys
from typing import Any, Mapping, Sequence

import numpy as np

from wbv_ros.core.comfort import preset, third_octave_spectrum
from wbv_ros.core.errors import WbvError
from wbv_ros.core.files import atomic_write
from wbv_ros.core.pipeline import AXES
from wbv_ros.core.seat import comfort_history, MeterSettings
from wbv_ros.core.spectral import Transmissibility

AXIS_COLOURS = {'x': '#1f77b4', 'y': '#2ca02c', 'z': '#d62728'}


def write_json(path: Path, doc: Mapping[str, Any]) -> Path:
    """Write JSON atomically (NaN/inf are not JSON: callers pass None); ``-`` is stdout."""
    text = json.dumps(doc, indent=1, allow_nan=False)
    if str(path) == '-':
        sys.__stdout__.write(text + '\n')
        sys.__stdout__.flush()
        return Path('-')
    return atomic_write(path, lambda p: p.write_text(text + '\n'))


def _figure() -> Any:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def plot_segment(tr: Transmissibility, segment: str, path: Path,
                 band_hz: Sequence[float] = (0.5, 20.0),
                 reference: Mapping[tuple[str, str], np.ndarray] | None = None,
                 title: str = '') -> Path:
    """
    |H1|, phase and coherence of one body segment against the platform.

    Same-axis pairs (head.z/platform.z) are drawn solid, with a shaded 95 % confidence band
    on |H1|; cross-axis pairs thin and faint. ``reference`` (e.g. analytic or model) curves
    are drawn dashed.
    """
    plt = _figure()
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True,
                             gridspec_kw={'height_ratios': [2.2, 1.3, 1.0]})
    lo_b, hi_b = tr.magnitude_band()
    sel = (tr.f >= band_hz[0] * 0.8) & (tr.f <= band_hz[1] * 1.25) & (tr.f > 0)
    f = tr.f[sel]
    for j, out in enumerate(tr.output_labels):
        seg, oax = out.split('.')
        if seg != segment:
            continue
        for i, inp in enumerate(tr.input_labels):
            iax = inp.split('.')[1]
            same = iax == oax
            colour = AXIS_COLOURS.get(oax, 'k')
            kw = dict(color=colour, lw=1.6 if same else 0.7, alpha=1.0 if same else 0.35)
            label = f'{out} / {inp}' if same else None
            h = tr.h1[sel, j, i]
            axes[0].plot(f, np.abs(h), label=label, **kw)
            if same:  # cross-axis phase is noise where there is no coupling: leave it out
                axes[1].plot(f, np.degrees(np.angle(h)), **kw)
            axes[2].plot(f, tr.coherence[sel, j, i], **kw)
            if same:
                axes[0].fill_between(f, lo_b[sel, j, i], np.minimum(hi_b[sel, j, i], 1e3),
                                     color=colour, alpha=0.12, lw=0)
                if reference and (out, inp) in reference:
                    ref = reference[(out, inp)]
                    axes[0].plot(f, np.abs(ref[sel]), '--', color=colour, lw=1.0,
                                 label=f'{out} reference')
                    axes[1].plot(f, np.degrees(np.angle(ref[sel])), '--', color=colour,
                                 lw=1.0)
    axes[0].set_ylabel('|H1| (body / platform)')
    axes[0].set_xscale('log')
    axes[0].grid(True, which='both', alpha=0.3)
    axes[0].legend(fontsize=8, loc='upper right')
    axes[1].set_ylabel('phase [deg]')
    axes[1].set_ylim(-185, 185)
    axes[1].grid(True, which='both', alpha=0.3)
    axes[2].set_ylabel('coherence')
    axes[2].set_ylim(0, 1.02)
    axes[2].set_xlabel('frequency [Hz]')
    axes[2].grid(True, which='both', alpha=0.3)
    for ax in axes:
        # Shade what lies outside the analysis band.
        lo_f, hi_f = ax.get_xlim()
        ax.axvspan(lo_f, band_hz[0], color='0.92', zorder=-10)
        ax.axvspan(band_hz[1], hi_f, color='0.92', zorder=-10)
        ax.set_xlim(lo_f, hi_f)
    fig.suptitle(title or f'{segment}: transmissibility from the platform '
                 f'({tr.n_averages:.0f} averages)')
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format='png'))
    plt.close(fig)
    return path


def plot_comfort(acc: np.ndarray, fs: float, settings: MeterSettings, path: Path,
                 title: str, axes: Sequence[str] = AXES) -> Path:
    """
    Running r.m.s. time history (MTVV marked) and VDV growth of one location.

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
    plt = _figure()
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
    plt = _figure()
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
    ax.set_xscale('log')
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


def _num(v: Any, fmt: str = '.3g') -> str:
    return '–' if v is None else format(v, fmt)


def comfort_lines(comfort: Mapping[str, Any]) -> list[str]:
    """Markdown tables of the comfort block: per-axis a_w, VDV, MTVV, label, SEAT."""
    lines = ['## Comfort and exposure (ISO 2631-1)', '',
             '| location | weightings | a_w x | a_w y | a_w z [m/s²] | vector sum | '
             'VDV x | VDV y | VDV z [m/s^1.75] | MTVV x | MTVV y | MTVV z | crest z | '
             'comfort label | A(8) |', '|---|---|---|---|---|---|---|---|---|---|---|---|'
             '---|---|---|']
    for loc, d in comfort.items():
        if d.get('label') is None:
            lines.append(f"| {loc} | – | refused: {d.get('refused', '')} |" + ' |' * 12)
            continue
        w = ','.join(d['weightings'].values())
        h = d.get('health') or {}
        lines.append(
            f"| {loc} | {w} | " + ' | '.join(_num(d['aw'][a]) for a in AXES)
            + f" | {_num(d['vector_sum'])} | " + ' | '.join(_num(d['vdv'][a]) for a in AXES)
            + ' | ' + ' | '.join(_num(d['mtvv'][a]) for a in AXES)
            + f" | {_num(d['crest_factor']['z'])} | {d['label']} | {_num(h.get('a8'))} |")
    body = [(loc, d) for loc, d in comfort.items() if 'seat' in d]
    if body:
        lines += ['', '| location | SEAT a_w x | y | z | SEAT VDV x | y | z | weighted '
                  'transmissibility x | y | z |', '|---|---|---|---|---|---|---|---|---|---|']
        for loc, d in body:
            wt = d.get('weighted_transmissibility') or {}
            lines.append(f'| {loc} | ' + ' | '.join(_num(d['seat']['aw'][a]) for a in AXES)
                         + ' | ' + ' | '.join(_num(d['seat']['vdv'][a]) for a in AXES)
                         + ' | ' + ' | '.join(_num(wt.get(a)) for a in AXES) + ' |')
    lines.append('')
    return lines


def _html(lines: Sequence[str]) -> str:
    """A small Markdown subset (headings, tables, images, paragraphs) to HTML."""
    out, table = [], []

    def flush() -> None:
        if not table:
            return
        rows = [r for r in table if not set(r.replace('|', '').strip()) <= set('-: ')]
        cells = [[html.escape(c.strip().replace('\\|', '|'))
                  for c in re.split(r'(?<!\\)\|', r.strip()[1:-1])] for r in rows]
        out.append('<table border="1" cellspacing="0" cellpadding="3">'
                   + ''.join('<tr>' + ''.join(f'<{"th" if k == 0 else "td"}>{c}'
                                              f'</{"th" if k == 0 else "td"}>' for c in row)
                             + '</tr>' for k, row in enumerate(cells)) + '</table>')
        table.clear()
    for x in lines:
        if x.startswith('|'):
            table.append(x)
            continue
        flush()
        if not x:
            continue
        if x.startswith('!['):
            out.append(f'<img src="{html.escape(x[x.index("(") + 1:-1])}" '
                       'style="max-width:100%">')
        elif x.startswith('#'):
            level = len(x) - len(x.lstrip('#'))
            out.append(f'<h{level}>{html.escape(x.lstrip("#").strip())}</h{level}>')
        else:
            out.append(f'<p>{html.escape(x)}</p>')
    flush()
    return '\n'.join(out)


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
    directory = Path(directory)
    band = (doc.get('config') or {}).get('band_hz', (0.5, 20.0))
    segments = [] if tr is None else \
        list(dict.fromkeys(o.split('.')[0] for o in tr.output_labels))
    files = []
    for seg in segments:
        assert tr is not None
        files.append(plot_segment(tr, seg, directory / f'transmissibility_{seg}.png', band,
                                  reference))
    lines = ['# wbv_ros analysis', '', 'Recordings: ' + ', '.join(
        f'`{r}`' for r in doc['recordings']), '']
    if tr is not None:
        lines += [
            f"Welch: fs {doc['welch']['fs_hz']} Hz, nperseg {doc['welch']['nperseg']}, "
            f"noverlap {doc['welch']['noverlap']}, {doc['welch']['window']} window, "
            f"{doc['welch']['n_averages']:.0f} averages.", '',
            '| output | input | peak [Hz] | peak \\|H1\\| | mean coherence in band |',
            '|---|---|---|---|---|']
        for ch in doc['channels']:
            if ch['output'].split('.')[1] != ch['input'].split('.')[1]:
                continue
            pk = ch['peaks'][0] if ch['peaks'] else None
            lines.append(f"| {ch['output']} | {ch['input']} | "
                         f"{pk['frequency_hz']:.2f} | {pk['magnitude']:.2f} | "
                         if pk else f"| {ch['output']} | {ch['input']} | – | – | ")
            lines[-1] += f"{ch['mean_coherence']:.3f} |" if ch['mean_coherence'] is not None \
                else '– |'
        lines.append('')
        for seg in segments:
            lines.append(f'![{seg}](transmissibility_{seg}.png)')
        lines.append('')
    else:
        lines += ['No body stream: comfort only (no transmissibility channels).', '']
    if doc.get('comfort'):
        lines += comfort_lines(doc['comfort'])
    for tag, loc, acc, fs, settings, axes in comfort_sources:
        title = f'{loc}' + (f' ({tag})' if tag != loc else '')
        try:
            files.append(plot_comfort(acc, fs, settings, directory / f'comfort_{tag}.png',
                                      f'{title}: running r.m.s. and VDV', axes))
            files.append(plot_third_octave(acc, fs, settings,
                                           directory / f'third_octave_{tag}.png',
                                           f'{title}: one-third-octave spectra', axes))
        except WbvError as err:
            lines.append(f'{title}: no comfort plots ({str(err).splitlines()[0]})')
            continue
        lines += [f'![{tag} comfort](comfort_{tag}.png)',
                  f'![{tag} spectra](third_octave_{tag}.png)']
    extra = doc.get('report_sections', [])
    lines.extend(extra)
    md = '\n'.join(lines) + '\n'
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    page = (f'<!doctype html><meta charset="utf-8"><title>wbv_ros analysis</title>'
            f'{_html(lines)}\n')
    files.append(atomic_write(directory / 'index.html', lambda p: p.write_text(page)))
    return files
