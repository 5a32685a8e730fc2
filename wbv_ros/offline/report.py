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
import os
from pathlib import Path
import tempfile
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from wbv_ros.core.spectral import Transmissibility

AXIS_COLOURS = {'x': '#1f77b4', 'y': '#2ca02c', 'z': '#d62728'}


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` then rename ``tmp`` to ``path`` (same directory)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def write_json(path: Path, doc: Mapping[str, Any]) -> Path:
    """Write JSON atomically (NaN/inf are not JSON: callers pass None)."""
    text = json.dumps(doc, indent=1, allow_nan=False)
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
        ax.axvspan(band_hz[0], band_hz[1], color='0.9', zorder=-10)
    fig.suptitle(title or f'{segment}: transmissibility from the platform '
                 f'({tr.n_averages:.0f} averages)')
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format='png'))
    plt.close(fig)
    return path


def write_report(directory: Path, doc: Mapping[str, Any], tr: Transmissibility,
                 reference: Mapping[tuple[str, str], np.ndarray] | None = None) -> list[Path]:
    """
    Write the analysis report: one PNG per body segment and ``index.html`` / ``report.md``.

    Returns
    -------
    list of Path
        Files written.
    """
    directory = Path(directory)
    band = doc.get('config', {}).get('band_hz', (0.5, 20.0))
    segments = list(dict.fromkeys(o.split('.')[0] for o in tr.output_labels))
    files = []
    for seg in segments:
        files.append(plot_segment(tr, seg, directory / f'transmissibility_{seg}.png', band,
                                  reference))
    lines = ['# wbv_ros analysis', '', 'Recordings: ' + ', '.join(
        f'`{r}`' for r in doc['recordings']), '',
        f"Welch: fs {doc['welch']['fs_hz']} Hz, nperseg {doc['welch']['nperseg']}, "
        f"noverlap {doc['welch']['noverlap']}, {doc['welch']['window']} window, "
        f"{doc['welch']['n_averages']:.0f} averages.", '',
        '| output | input | peak [Hz] | peak |H1| | mean coherence in band |',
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
    extra = doc.get('report_sections', [])
    lines.extend(extra)
    md = '\n'.join(lines) + '\n'
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    body = '\n'.join(f'<pre>{html.escape(x)}</pre>' if not x.startswith('![') else
                     f'<img src="{x[x.index("(") + 1:-1]}" style="max-width:100%">'
                     for x in lines if x)
    page = f'<!doctype html><meta charset="utf-8"><title>wbv_ros analysis</title>{body}\n'
    files.append(atomic_write(directory / 'index.html', lambda p: p.write_text(page)))
    return files
