# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros diagnose BAG… --model MODEL``: where a re-fitted model fails, and which physics is
missing (``wbv_ros.core.diagnose``).

Each bag is analysed whole and in two time halves (disjoint Welch segments: the held-out data
of the 2-fold check); its vibration magnitude is the vector-sum r.m.s. of the platform
acceleration (DC removed), so bags recorded at different magnitudes test level dependence.
Outputs (JSON, report) are written only after the diagnosis succeeded, each atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from wbv_ros.cli.options import _add_pipeline_options, _float


def recording_frf_halves(bag: str, overrides: Any, vals: dict[str, Any]
                         ) -> tuple[Any, Any, Any, float, dict[str, Any]]:
    """
    Whole-record and half-record H1 of one bag, and its vibration magnitude.

    Parameters
    ----------
    bag : str
        Bag or plain accelerometer file.
    overrides : RecordingSource or dict
        How to read it (topics, columns, mounting, namespace), or just role -> topic
        (``--topic``).
    vals : dict
        Transmissibility parameter values (``--fs``, ``--nperseg``, ...).

    Returns
    -------
    (full, first, second, level, sensors)
        FrfData of the whole record and of the halves (None when a half is too short for
        one Welch segment), the platform vector-sum r.m.s. [m/s^2] and each sensor's
        mounting and gravity estimate (``read_recording``).
    """
    import numpy as np

    from wbv_ros.core.errors import BagError
    from wbv_ros.core.frf import FrfData, midpoint_halves
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.bag import ImuSeries
    from wbv_ros.offline.recording import body_recording
    rec = body_recording(overrides, bag)
    segments, streams = rec.segments, rec.streams
    config = A.recording_config(vals, segments, streams)

    def frf(res: Any, source: str) -> Any:
        import dataclasses
        from wbv_ros.core.diagnose.cross import multi_input_rel_var
        d = FrfData.from_transmissibility(res.transmissibility, source=source, welch=config)
        cs = res.pipeline.cross_spectra()
        # the multi-input H1's own variance (right for cross channels and correlated inputs)
        rv = multi_input_rel_var(d.h, cs.gxx, cs.gyy, d.multiple_coherence, d.n_averages,
                                 d.overlap_factor)
        return dataclasses.replace(d, rel_var=rv)

    res = A.analyze_streams(str(bag), streams, config, comfort=False)
    full = frf(res, str(bag))
    plat = streams['platform'].acc
    level = float(np.sqrt(np.sum(np.var(plat, axis=0))))
    t0 = max(int(s.t_ns.min()) for s in streams.values())
    t1 = min(int(s.t_ns.max()) for s in streams.values())
    masks = dict(zip(streams, midpoint_halves([s.t_ns for s in streams.values()], (t0, t1))))
    halves = []
    for side in (0, 1):
        part = {}
        for name, s in streams.items():
            sel = masks[name][side]
            part[name] = ImuSeries(s.t_ns[sel], s.acc[sel], s.frame_id,
                                   None if s.record_ns is None else s.record_ns[sel])
        try:
            r = A.analyze_streams(str(bag), part, config, comfort=False)
        except BagError:
            return full, None, None, level, rec.sensors
        halves.append(frf(r, str(bag) + ('#a' if not halves else '#b')))
    return full, halves[0], halves[1], level, rec.sensors


def cmd_diagnose(args: argparse.Namespace) -> int:
    """Diagnose model mismatch in recordings (JSON and report)."""
    from wbv_ros.core.diagnose import diagnose, EFFECTS
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.cli.identify import fit_setup
    from wbv_ros.offline.progress import bar, print_written, Steps
    from wbv_ros.offline.report import write_json
    template, overrides, vals, band = fit_setup(args)
    # every measured channel is evidence: all platform and body axes (multi-input H1), also
    # those the model predicts as zero (wbv_ros.core.diagnose.cross)
    if not args.inputs:
        vals['input_axes'] = ['x', 'y', 'z']
    if not args.outputs:
        vals['output_axes'] = ['x', 'y', 'z']
    effects = None
    if args.effects:
        effects = [e.strip() for e in args.effects.split(',') if e.strip()]
        bad = [e for e in effects if e not in EFFECTS[2:]]
        if bad:
            raise ConfigError(f'--effects {bad[0]!r}: not an effect ({",".join(EFFECTS[2:])})')
    levels_arg = None
    if args.levels:
        levels_arg = [_float(x, '--levels') for x in args.levels.split(',')]
        if len(levels_arg) != len(args.bags) or any(not x > 0 for x in levels_arg):
            raise ConfigError(f'--levels needs one magnitude > 0 per bag ({len(args.bags)})')
    out = [recording_frf_halves(b, overrides, vals)
           for b in bar(args.bags, 'spectra', unit='rec')]
    records = [o[0] for o in out]
    halves = [(o[1], o[2]) for o in out]
    use_halves = None if any(h[0] is None for h in halves) else halves
    levels = levels_arg or [o[3] for o in out]
    with Steps('candidates', 'fit') as steps:
        diag = diagnose(template, records, halves=use_halves, levels=levels, band_hz=band,
                        effects=effects, min_coherence=args.min_coherence,
                        refit=not args.no_refit, seed=args.seed, resampled=True,
                        progress=steps.callback)
    doc = diag.to_dict()
    doc['recordings'] = [str(b) for b in args.bags]
    doc['levels_mps2'] = levels
    doc['sensors'] = {str(b): o[4] for b, o in zip(args.bags, out)}
    doc['gravity_evidence'] = gravity_evidence(doc['sensors'])
    if args.report:
        write_report(Path(args.report), diag, doc, {
            'band_hz': list(band), 'effects': effects or 'all', 'refit': not args.no_refit,
            'min_coherence': args.min_coherence, 'seed': args.seed,
            'welch': {'fs_hz': vals['fs_hz'], 'nperseg': vals['welch.nperseg'],
                      'overlap': vals['welch.overlap'], 'window': vals['welch.window']}})
    if args.json:
        write_json(Path(args.json), doc)
    if not args.quiet:
        _print(doc)
    print_written([args.json, args.report], args.quiet)
    return 0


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


def _print(doc: dict[str, Any]) -> None:
    v = doc['verdict']
    print(f"{doc['model']}: verdict {v['effect']}")
    print(v['summary'])
    for ev in doc.get('gravity_evidence', []):
        print(f"  gravity: {ev['sensor']} in {ev['recording']} lies {ev['tilt_deg']:.1f} deg "
              f"off z (roll {ev['roll_deg']:.1f}, pitch {ev['pitch_deg']:.1f} deg): evidence "
              'for sensor_offset (give --mounting or --level-from-rest to rotate it)')
    for m in doc['mismatches'][:6]:
        score = '–' if m.get('score') is None else f"{m['score']:.1f}"
        print(f"  mismatch {m['output']}/{m['input']} {m['band_hz'][0]:.2f}-"
              f"{m['band_hz'][1]:.2f} Hz {m['aspect']} (score {score})")
    for c in doc['candidates']:
        ev = c['evidence']
        if 'delta_bic' not in ev:
            continue
        print(f"  candidate {ev.get('variant', c['effect']):<28} "
              f"{'ACCEPTED' if c['accepted'] else 'rejected'}  Delta BIC "
              f"{ev['delta_bic'] if ev['delta_bic'] is not None else float('nan'):9.1f}  "
              f"p_holm {ev.get('p_holm') if ev.get('p_holm') is not None else 1.0:.2g}")
    f = doc['fit']
    ho = '' if f['heldout_before'] is None else (
        f", held out {f['heldout_before']:.3g} -> {f['heldout_after']:.3g}")
    print(f"  {f['metric']}: {f['before']:.3g} -> {f['after']:.3g}{ho}")


def write_report(directory: Path, diag: Any, doc: dict[str, Any],
                 settings: dict[str, Any] | None = None) -> list[Path]:
    """
    PNG per body segment (transmissibility with mismatch bands shaded, re-fitted nominal and
    augmented model overlaid), the candidates' evidence, ``report.md`` and ``index.html``
    (template ``diagnose.html``) with the provenance (``settings``: name -> value shown).

    Returns
    -------
    list of Path
        Files written.
    """
    import numpy as np
    from matplotlib.patches import Patch

    from wbv_ros.offline.progress import bar
    from wbv_ros.offline.report import (_figure, atomic_write, freq_axis, provenance,
                                        provenance_lines, write_page)
    plt = _figure()
    files = []
    figures = []
    recs = diag.records
    pairs = []
    for r in recs:
        for o in r.output_labels:
            for i in r.input_labels:
                if o in diag.base_model.output_labels and i in diag.base_model.input_labels \
                        and (o, i) not in pairs:
                    pairs.append((o, i))
    segments = list(dict.fromkeys(o.split('.')[0] for o, _ in pairs))
    named = doc['verdict']['effect'] not in ('none', 'unexplained')
    for seg in bar(segments, 'plotting segments'):
        chans = [(o, i) for o, i in pairs if o.split('.')[0] == seg]
        fig, axes = plt.subplots(2, 1, figsize=(8.5, 7.0), sharex=True,
                                 gridspec_kw={'height_ratios': [2.0, 1.2]})
        f_lo, f_hi = np.inf, 0.0
        for n, (out, inp) in enumerate(chans):
            colour = f'C{n}'
            for k, rec in enumerate(recs):
                if out not in rec.output_labels or inp not in rec.input_labels:
                    continue
                q, p = rec.output_labels.index(out), rec.input_labels.index(inp)
                sel = (rec.f > 0) & (rec.f <= 25.0)
                f = rec.f[sel]
                f_lo, f_hi = min(f_lo, float(f[0])), max(f_hi, float(f[-1]))
                level = None if diag.levels is None else diag.levels[k]
                lab = f'{out}/{inp} measured' + (f' ({level:.2g} m/s²)' if level else '')
                lab = lab if k == 0 or level else None
                axes[0].plot(f, np.abs(rec.h[sel, q, p]), '.', color=colour, ms=3.0,
                             alpha=0.7, label=lab)
                axes[1].plot(f, np.degrees(np.angle(rec.h[sel, q, p])), '.', color=colour,
                             ms=3.0, alpha=0.7, label=lab)
                hb = diag.base_model.frequency_response(f)
                o_i, i_i = diag.base_model.output_labels.index(out), \
                    diag.base_model.input_labels.index(inp)
                lab = f'{out}/{inp} re-fitted nominal' if k == 0 else None
                axes[0].plot(f, np.abs(hb[o_i, i_i]), color=colour, lw=1.4, ls='--', label=lab)
                axes[1].plot(f, np.degrees(np.angle(hb[o_i, i_i])), color=colour, lw=1.4,
                             ls='--', label=lab)
                if named:
                    fm = diag.final_models_by_level.get(level, diag.final_model)
                    ha = fm.frequency_response(f)
                    o_a, i_a = fm.output_labels.index(out), fm.input_labels.index(inp)
                    lab = f"{out}/{inp} + {doc['verdict']['effect']}" if k == 0 else None
                    axes[0].plot(f, np.abs(ha[o_a, i_a]), color=colour, lw=1.8, label=lab)
                    axes[1].plot(f, np.degrees(np.angle(ha[o_a, i_a])), color=colour, lw=1.8,
                                 label=lab)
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
        atomic_write(path, lambda pth, fig=fig: fig.savefig(pth, dpi=110, format='png'))
        plt.close(fig)
        files.append(path)
        figures.append({'src': path.name, 'alt': f'{seg} diagnosis',
                        'caption': f'{seg}: measured H1 (dots), the re-fitted nominal model '
                                   '(dashed)' + (', the model with the named effect (solid)'
                                                 if named else '')
                                   + '; orange shading (the only shading): the bands where '
                                   'the nominal model fails.'})
    # candidate evidence
    tried = [c for c in doc['candidates'] if c['evidence'].get('delta_bic') is not None]
    if tried:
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
        files.append(path)
        figures.append({'src': path.name, 'alt': 'candidate evidence',
                        'caption': 'ΔBIC of every candidate effect tried against the '
                                   're-fitted nominal model (below −50 drawn at −50).'})
    f = doc['fit']
    lines = [f"# wbv_ros diagnosis: {doc['model']}", '',
             f"**Verdict: {doc['verdict']['effect']}.** {doc['verdict']['summary']}", '',
             'Recordings: ' + ', '.join(f'`{r.source}`' for r in recs), '',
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
    lines += [f'![{p.stem}]({p.name})' for p in files]
    prov = provenance(doc['recordings'], {'model': doc['model'], **(settings or {}),
                                          'levels_mps2': doc.get('levels_mps2')})
    lines += ['', *provenance_lines(prov)]
    md = '\n'.join(lines) + '\n'
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    files.append(write_page(directory / 'index.html', 'diagnose.html',
                            title=f"wbv_ros diagnosis: {doc['model']}", prov=prov, doc=doc,
                            figures=figures))
    return files


def _pm(v: float | None, se: float | None) -> str:
    if v is None:
        return '–'
    if se is None:
        return f'{v:.4g}'
    return f'{v:.4g} ± {se:.2g}'


def register(sub: Any) -> None:
    """Add the ``diagnose`` subcommand."""
    p = sub.add_parser('diagnose', help='where a re-fitted model fails and which physics is '
                       'missing')
    from wbv_ros.offline.recording import add_columns_option
    p.add_argument('bags', nargs='+', metavar='BAG|FILE')
    p.add_argument('--model', required=True,
                   help='catalog name (wbv-ros model --help) or a model file (.yaml)')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='neutral|flexion|lateral_flexion|rotation (seated)')
    add_columns_option(p)
    p.add_argument('--levels', help='vibration magnitude per bag [m/s^2 rms], comma-separated '
                   '(default: vector-sum rms of the platform acceleration)')
    p.add_argument('--effects', help='candidate effects to try, comma-separated (default all)')
    p.add_argument('--no-refit', action='store_true',
                   help="diagnose the model as given (default: re-fit the structure's own "
                        'parameters first)')
    p.add_argument('--min-coherence', type=float, default=0.3,
                   help='leave out bins below this coherence (default 0.3)')
    p.add_argument('--seed', type=int, default=0, help='seed of the re-fit')
    p.add_argument('--json', type=Path, help='write wbv_ros.diagnosis/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_diagnose)
