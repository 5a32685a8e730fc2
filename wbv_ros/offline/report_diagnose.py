# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The report of ``wbv-ros diagnose``, and the gravity evidence of its document.

One figure per body segment (measured H1, the re-fitted nominal and the augmented model,
mismatch bands shaded), the candidates' Delta BIC, ``report.md`` and ``index.html`` (template
``diagnose.html``) with the provenance.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wbv_ros.core.diagnose import Diagnosis

__all__ = ['gravity_evidence', 'write_report']


def gravity_evidence(sensors: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """
    Sensors whose gravity lies off +z after their mounting: independent evidence of a tilt.

    A tilted body sensor shows in the spectra as a coherent cross-axis response with a
    constant ratio (``sensor_offset``); its static gravity shows the same tilt without any
    model. Each entry: recording, sensor, tilt [deg], roll, pitch [deg], the warning.
    """
    out = []
    for path, locs in sensors.items():
        for loc, info in locs.items():
            g = info.get('gravity') or {}
            if not g.get('has_gravity') or not g.get('warnings'):
                continue
            tilt = g['residual_tilt_deg'] if g.get('residual_tilt_deg') is not None \
                else g['tilt_deg']
            out.append({'recording': path, 'sensor': loc, 'tilt_deg': tilt,
                        'roll_deg': g['roll_deg'], 'pitch_deg': g['pitch_deg'],
                        'warnings': g['warnings']})
    return out


def write_report(directory: Path, diag: Diagnosis, doc: dict[str, Any],
                 settings: dict[str, Any] | None = None) -> list[Path]:
    """
    Write the diagnosis report.

    PNG per body segment (transmissibility with mismatch bands shaded, re-fitted nominal and
    augmented model overlaid), the candidates' evidence, ``report.md`` and ``index.html``
    (template ``diagnose.html``) with the provenance (``settings``: name -> value shown).

    Returns
    -------
    list of Path
        Files written.
    """
    from wbv_ros.offline.progress import bar
    from wbv_ros.offline.report import atomic_write, provenance, pyplot, write_page
    plt = pyplot()
    files = []
    figures = []
    pairs = _channels(diag)
    named = doc['verdict']['effect'] not in ('none', 'unexplained')
    for seg in bar(list(dict.fromkeys(o.split('.')[0] for o, _ in pairs)),
                   'plotting segments'):
        path = _segment_figure(plt, directory, seg, diag, doc,
                               [(o, i) for o, i in pairs if o.split('.')[0] == seg], named)
        files.append(path)
        figures.append({'src': path.name, 'alt': f'{seg} diagnosis',
                        'caption': f'{seg}: measured H1 (dots), the re-fitted nominal model '
                                   '(dashed)' + (', the model with the named effect (solid)'
                                                 if named else '')
                                   + '; orange shading (the only shading): the bands where '
                                   'the nominal model fails.'})
    tried = [c for c in doc['candidates'] if c['evidence'].get('delta_bic') is not None]
    if tried:
        files.append(_candidates_figure(plt, directory, tried))
        figures.append({'src': files[-1].name, 'alt': 'candidate evidence',
                        'caption': 'ΔBIC of every candidate effect tried against the '
                                   're-fitted nominal model (below −50 drawn at −50).'})
    prov = provenance(doc['recordings'], {'model': doc['model'], **(settings or {}),
                                          'levels_mps2': doc.get('levels_mps2')})
    md = _markdown(diag, doc, files, prov)
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    files.append(write_page(directory / 'index.html', 'diagnose.html',
                            title=f"wbv_ros diagnosis: {doc['model']}", prov=prov, doc=doc,
                            figures=figures))
    return files


def _channels(diag: Diagnosis) -> list[tuple[str, str]]:
    """Channels of the recordings the re-fitted model has (output, input)."""
    assert diag.base_model is not None
    pairs = []
    for r in diag.records:
        for o in r.output_labels:
            for i in r.input_labels:
                if o in diag.base_model.output_labels and i in diag.base_model.input_labels \
                        and (o, i) not in pairs:
                    pairs.append((o, i))
    return pairs


def _segment_figure(plt: Any, directory: Path, seg: str, diag: Diagnosis, doc: dict[str, Any],
                    chans: Sequence[tuple[str, str]], named: bool) -> Path:
    """Magnitude and phase of one segment's channels with the mismatch bands; PNG written."""
    from matplotlib.patches import Patch

    from wbv_ros.offline.report import atomic_write, freq_axis
    fig, axes = plt.subplots(2, 1, figsize=(8.5, 7.0), sharex=True,
                             gridspec_kw={'height_ratios': [2.0, 1.2]})
    f_lo, f_hi = np.inf, 0.0
    for n, (out, inp) in enumerate(chans):
        lo, hi = _channel_lines(axes, diag, doc, out, inp, f'C{n}', named)
        f_lo, f_hi = min(f_lo, lo), max(f_hi, hi)
    shaded = [False, False]
    for m in doc['mismatches']:
        if m['output'].split('.')[0] != seg or m['aspect'] == 'level':
            continue
        k = 0 if m['aspect'] == 'magnitude' else 1
        axes[k].axvspan(m['band_hz'][0], m['band_hz'][1], color='orange', alpha=0.25, lw=0)
        shaded[k] = True
    axes[0].set_ylabel('|H| (body / platform)')
    axes[1].set_ylabel('phase [deg]')
    axes[1].set_ylim(-185, 185)
    axes[1].set_xlabel('frequency [Hz]')
    for k, ax in enumerate(axes):
        if f_hi > 0:
            freq_axis(ax, f_lo, f_hi)
        ax.grid(True, which='major', alpha=0.35)
        ax.grid(True, which='minor', alpha=0.12)
        handles, labels = ax.get_legend_handles_labels()
        if shaded[k]:
            handles.append(Patch(color='orange', alpha=0.25))
            labels.append(f"mismatch band ({'magnitude' if k == 0 else 'phase'})")
        ax.legend(handles, labels, fontsize=7 if k == 0 else 6,
                  loc='upper right' if k == 0 else 'lower left')
    fig.suptitle(f"{seg}: {doc['model']}, verdict {doc['verdict']['effect']}")
    fig.tight_layout()
    path = directory / f'diagnose_{seg}.png'

    def save(pth: Path) -> None:
        fig.savefig(pth, dpi=110, format='png')

    atomic_write(path, save)
    plt.close(fig)
    return path


def _channel_lines(axes: Any, diag: Diagnosis, doc: dict[str, Any], out: str, inp: str,
                   colour: str, named: bool) -> tuple[float, float]:
    """Measured, re-fitted and augmented responses of one channel; its frequency span."""
    f_lo, f_hi = np.inf, 0.0
    base = diag.base_model
    assert base is not None
    for k, rec in enumerate(diag.records):
        if out not in rec.output_labels or inp not in rec.input_labels:
            continue
        q, p = rec.output_labels.index(out), rec.input_labels.index(inp)
        sel = (rec.f > 0) & (rec.f <= 25.0)
        f = rec.f[sel]
        f_lo, f_hi = min(f_lo, float(f[0])), max(f_hi, float(f[-1]))
        level = None if diag.levels is None else diag.levels[k]
        lab: str | None = f'{out}/{inp} measured' + (f' ({level:.2g} m/s²)' if level else '')
        lab = lab if k == 0 or level else None
        axes[0].plot(f, np.abs(rec.h[sel, q, p]), '.', color=colour, ms=3.0, alpha=0.7,
                     label=lab)
        axes[1].plot(f, np.degrees(np.angle(rec.h[sel, q, p])), '.', color=colour, ms=3.0,
                     alpha=0.7, label=lab)
        hb = base.frequency_response(f)
        o_i, i_i = base.output_labels.index(out), base.input_labels.index(inp)
        lab = f'{out}/{inp} re-fitted nominal' if k == 0 else None
        axes[0].plot(f, np.abs(hb[o_i, i_i]), color=colour, lw=1.4, ls='--', label=lab)
        axes[1].plot(f, np.degrees(np.angle(hb[o_i, i_i])), color=colour, lw=1.4, ls='--',
                     label=lab)
        if named:
            fm = diag.final_models_by_level.get(level, diag.final_model)
            assert fm is not None
            ha = fm.frequency_response(f)
            o_a, i_a = fm.output_labels.index(out), fm.input_labels.index(inp)
            lab = f"{out}/{inp} + {doc['verdict']['effect']}" if k == 0 else None
            axes[0].plot(f, np.abs(ha[o_a, i_a]), color=colour, lw=1.8, label=lab)
            axes[1].plot(f, np.degrees(np.angle(ha[o_a, i_a])), color=colour, lw=1.8,
                         label=lab)
    return f_lo, f_hi


def _candidates_figure(plt: Any, directory: Path, tried: Sequence[dict[str, Any]]) -> Path:
    """Delta BIC of every candidate tried (accepted green); the PNG written."""
    from matplotlib.patches import Patch

    from wbv_ros.offline.report import atomic_write
    fig, ax = plt.subplots(figsize=(8.5, 0.45 * len(tried) + 1.5))
    labels = [c['evidence'].get('variant', c['effect']) for c in tried]
    vals = [max(c['evidence']['delta_bic'], -50.0) for c in tried]
    ax.barh(labels, vals, color=['C2' if c['accepted'] else '0.6' for c in tried])
    ax.axvline(6.0, color='k', lw=0.8, ls=':')
    ax.set_xscale('symlog', linthresh=10.0)
    ax.set_xlabel('ΔBIC against the re-fitted nominal (> 6 and Holm p < α: accepted)')
    ax.legend([Patch(color='C2'), Patch(color='0.6'),
               plt.Line2D([], [], color='k', lw=0.8, ls=':')],
              ['accepted', 'rejected', 'ΔBIC 6'], fontsize=7, loc='lower right')
    ax.invert_yaxis()
    fig.tight_layout()
    path = directory / 'diagnose_candidates.png'
    atomic_write(path, lambda pth: fig.savefig(pth, dpi=110, format='png'))
    plt.close(fig)
    return path


def _markdown(diag: Diagnosis, doc: dict[str, Any], figures: Sequence[Path],
              prov: dict[str, Any]) -> str:
    """``report.md``: verdict, fit, mismatch and candidate tables, figures, provenance."""
    from wbv_ros.offline.report import provenance_lines
    f = doc['fit']
    lines = [f"# wbv_ros diagnosis: {doc['model']}", '',
             f"**Verdict: {doc['verdict']['effect']}.** {doc['verdict']['summary']}", '',
             'Recordings: ' + ', '.join(f'`{r.source}`' for r in diag.records), '',
             f"Fit ({f['metric']}): re-fitted nominal {f['before']:.3g}, final "
             f"{f['after']:.3g}; held out "
             + ('–' if f['heldout_before'] is None else
                f"{f['heldout_before']:.3g} -> {f['heldout_after']:.3g}") + '.', '',
             '| mismatch | band [Hz] | aspect | score |', '|---|---|---|---|']
    for m in doc['mismatches']:
        score = '–' if m.get('score') is None else f"{m['score']:.1f}"
        lines.append(f"| {m['output']} / {m['input']} | {m['band_hz'][0]:.2f}-"
                     f"{m['band_hz'][1]:.2f} | {m['aspect']} | {score} |")
    lines += ['', '| candidate | accepted | Delta BIC | p (Holm) | parameters |',
              '|---|---|---|---|---|']
    for c in doc['candidates']:
        ev = c['evidence']
        par = '; '.join(f"{k} = {_pm(p['value'], p['se'])} {p['unit']}"
                        for k, p in c['params'].items())
        if 'delta_bic' not in ev:
            par = ev.get('reason', ev.get('error', ''))
        bic = '–' if ev.get('delta_bic') is None else f"{ev['delta_bic']:.1f}"
        ph = '–' if ev.get('p_holm') is None else f"{ev['p_holm']:.2g}"
        lines.append(f"| {ev.get('variant', c['effect'])} | {'yes' if c['accepted'] else 'no'}"
                     f" | {bic} | {ph} | {par} |")
    lines.append('')
    lines += [f'![{p.stem}]({p.name})' for p in figures]
    lines += ['', *provenance_lines(prov)]
    return '\n'.join(lines) + '\n'


def _pm(v: float | None, se: float | None) -> str:
    """``value ± se`` for the candidate table."""
    if v is None:
        return '–'
    if se is None:
        return f'{v:.4g}'
    return f'{v:.4g} ± {se:.2g}'
