# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The report of ``wbv-ros identify``: one figure per body segment, ``report.md``, ``index.html``.

Each figure shows the measured H1 (thin; dotted: held-out recordings), the identified model
with its 95 % band and the measured coherence; the page (template ``identify.html``) carries
the parameter table and the provenance.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wbv_ros.core.fit import IdentificationResult
from wbv_ros.core.frf import FrfData

__all__ = ['write_report']


def write_report(directory: Path, result: IdentificationResult, records: Sequence[FrfData],
                 holdout: Sequence[FrfData], doc: dict[str, Any]) -> list[Path]:
    """
    Write the identification report: plots, ``report.md`` and ``index.html``.

    One PNG per body segment (measured, identified with its 95 % band, held out), ``report.md``
    and ``index.html`` (template ``identify.html``) with the provenance.

    Parameters
    ----------
    directory : pathlib.Path
        Output directory (exists).
    result : IdentificationResult
        The fit.
    records, holdout : sequence of FrfData
        Recordings fitted and held out.
    doc : dict
        The ``wbv_ros.identification/1`` document (with ``welch`` and ``warnings``).

    Returns
    -------
    list of pathlib.Path
        Files written.
    """
    from wbv_ros.offline.progress import bar
    from wbv_ros.offline.report import atomic_write, provenance, pyplot, write_page
    plt = pyplot()
    files = []
    lo, hi = result.band_hz
    f = np.geomspace(max(lo * 0.8, 0.05), hi * 1.25, 400)
    band = result.confidence_band(f)
    segments = list(dict.fromkeys(o.split('.')[0] for o, _ in result.channels))
    figures = []
    for seg in bar(segments, 'plotting segments'):
        path = _segment_figure(plt, directory, seg, result, records, holdout, f, band)
        files.append(path)
        figures.append({'src': path.name, 'alt': f'{seg} identified',
                        'caption': f'{seg}: measured H1 (thin; dotted: held out), the '
                                   'identified model (bold) with its 95 % band (the only '
                                   'shading), and the measured coherence; dotted verticals: '
                                   'fit band edges.'})
    settings = {'model': doc['model'], 'free': [p['name'] for p in doc['parameters']],
                'band_hz': doc['band_hz'], 'objective': doc['objective'],
                'combine': doc['combine'], 'welch': {k: v for k, v in doc['welch'].items()
                                                     if k != 'n_averages'}}
    prov = provenance(list(result.sources) + [h.source for h in holdout], settings)
    md = _markdown(result, doc, segments, prov)
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    files.append(write_page(directory / 'index.html', 'identify.html',
                            title=f'wbv_ros identification: {result.family}', prov=prov,
                            doc=doc, figures=figures))
    return files


def _segment_figure(plt: Any, directory: Path, seg: str, result: IdentificationResult,
                    records: Sequence[FrfData], holdout: Sequence[FrfData], f: np.ndarray,
                    band: dict[str, Any]) -> Path:
    """Magnitude, phase and coherence of one segment's channels; the PNG written."""
    from wbv_ros.offline.report import atomic_write, band_edges, freq_axis
    lo, hi = result.band_hz
    chans = [(o, i) for o, i in result.channels if o.split('.')[0] == seg]
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True,
                             gridspec_kw={'height_ratios': [2.2, 1.3, 1.0]})
    for n, (out, inp) in enumerate(chans):
        colour = f'C{n}'
        o = result.model.output_labels.index(out)
        i = result.model.input_labels.index(inp)
        _measured_lines(axes, out, inp, colour, records, holdout, lo, hi)
        axes[0].plot(f, np.abs(band['h'][o, i]), color=colour, lw=1.8,
                     label=f'{out}/{inp} identified')
        axes[0].fill_between(f, band['magnitude_lo'][o, i], band['magnitude_hi'][o, i],
                             color=colour, alpha=0.2, lw=0,
                             label=f'{out}/{inp} identified, 95 % band')
        axes[1].plot(f, np.degrees(np.angle(band['h'][o, i])), color=colour, lw=1.8,
                     label=f'{out}/{inp} identified')
    axes[0].set_ylabel('|H| (body / platform)')
    axes[1].set_ylabel('phase [deg]')
    axes[1].set_ylim(-185, 185)
    axes[2].set_ylabel('coherence (measured)')
    axes[2].set_ylim(0, 1.02)
    axes[2].set_xlabel('frequency [Hz]')
    for k, ax in enumerate(axes):
        freq_axis(ax, float(f[0]), float(f[-1]))
        ax.grid(True, which='major', alpha=0.35)
        ax.grid(True, which='minor', alpha=0.12)
        band_edges(ax, (lo, hi), label=k == 0)
        ax.legend(fontsize=7 if k == 0 else 6, loc='upper right' if k != 1 else 'lower left')
    fig.suptitle(f'{seg}: {result.family} identified (shaded: 95 % band of the '
                 'identified model)')
    fig.tight_layout()
    path = directory / f'identify_{seg}.png'
    atomic_write(path, lambda pth: fig.savefig(pth, dpi=110, format='png'))
    plt.close(fig)
    return path


def _measured_lines(axes: Any, out: str, inp: str, colour: str, records: Sequence[FrfData],
                    holdout: Sequence[FrfData], lo: float, hi: float) -> None:
    """Draw the measured H1 and coherence of one channel in every recording (held out dotted)."""
    for k, rec in enumerate(list(records) + list(holdout)):
        if out not in rec.output_labels or inp not in rec.input_labels:
            continue
        q, p = rec.output_labels.index(out), rec.input_labels.index(inp)
        sel = (rec.f >= lo * 0.8) & (rec.f <= hi * 1.25) & (rec.f > 0)
        held = k >= len(records)
        kw = dict(color=colour, lw=0.8, alpha=0.55, ls=':' if held else '-')
        first = k == 0 or (held and k == len(records))
        lab = (f'{out}/{inp} ' + ('held out' if held else 'measured')) if first else None
        axes[0].plot(rec.f[sel], np.abs(rec.h[sel, q, p]), label=lab, **kw)
        axes[1].plot(rec.f[sel], np.degrees(np.angle(rec.h[sel, q, p])), label=lab, **kw)
        axes[2].plot(rec.f[sel], rec.coherence[sel, q, p], label=lab, **kw)


def _markdown(result: IdentificationResult, doc: dict[str, Any], segments: Sequence[str],
              prov: dict[str, Any]) -> str:
    """``report.md``: parameters, held-out check, warnings, figures, provenance."""
    from wbv_ros.offline.report import format_number, provenance_lines
    lo, hi = result.band_hz
    lines = [f'# wbv_ros identification: {result.family}', '',
             'Recordings: ' + ', '.join(f'`{s}`' for s in result.sources), '',
             f'Band {lo:g}-{hi:g} Hz, objective {result.objective}, {result.combine}, '
             f'chi2/residual {result.chi2_per_residual:.3g}, thesis f_obj '
             f'{result.thesis_objective:.4g}, stable: {doc["stable"]}.', '',
             '| parameter | value | se | relative se | unit | determined |',
             '|---|---|---|---|---|---|']
    for p in doc['parameters']:
        rel = '–' if p['relative_se'] is None else f"{100 * p['relative_se']:.2f} %"
        det = 'yes' if p['determined'] else 'no'
        if p.get('at_bound'):
            det += f" (at {p.get('bound') or ''} bound)".replace('at  bound', 'at bound')
        se = format_number(p['se'], '.4g')
        lines.append(f"| {p['name']} | {p['value']:.6g} | {se} | {rel} | {p['unit']} | {det} |")
    if 'holdout' in doc:
        b, a = doc['holdout']['before'], doc['holdout']['after']
        lines += ['', f"Held out ({', '.join(doc['holdout']['recordings'])}): chi2/residual "
                  f"{b['chi2_per_residual']:.3g} with the start model, "
                  f"{a['chi2_per_residual']:.3g} identified."]
    lines += [''] + [f'Warning: {w}' for w in doc.get('warnings', [])]
    lines.append('')
    lines += [f'![{seg}](identify_{seg}.png)' for seg in segments]
    lines += ['', *provenance_lines(prov)]
    return '\n'.join(lines) + '\n'
