# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros identify``: fit a catalog model's parameters to recordings.

The spectral work of each recording (read, align, streaming Welch H1) runs in its own process
(``concurrent.futures.ProcessPoolExecutor``) or, with ``--scheduler ADDRESS``, on a
dask.distributed cluster (optional extra ``wbv_ros[dask]``); the fit itself
(``wbv_ros.core.fit``) runs here. Outputs (model file, JSON, report) are written only
after the fit succeeded, each atomically.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import sys
from typing import Any, Sequence

from wbv_ros.cli.options import _add_pipeline_options, _float, _pipeline_values

SCHEMA = 'wbv_ros.identification/1'


def recording_frf(bag: str, overrides: Any, vals: dict[str, Any]) -> Any:
    """
    H1 of one recording through the analysis pipeline (runs in a worker process).

    Parameters
    ----------
    bag : str
        Bag or plain accelerometer file.
    overrides : RecordingSource or dict
        How to read it (:class:`~wbv_ros.offline.recording.RecordingSource`: topics, columns,
        mounting, namespace), or just role -> topic (``--topic``).
    vals : dict
        Transmissibility parameter values (``--fs``, ``--nperseg``, ...).

    Returns
    -------
    FrfData
    """
    from wbv_ros.core.frf import FrfData
    from wbv_ros.offline import analyze as A
    from wbv_ros.offline.recording import body_recording
    rec = body_recording(overrides, bag)  # one open, one read, in ISO axes
    config = A.recording_config(vals, rec.segments, rec.streams)
    res = A.analyze_streams(str(bag), rec.streams, config, comfort=False)
    return FrfData.from_transmissibility(res.transmissibility, source=str(bag), welch=config)


def _spectra(bags: Sequence[str], overrides: Any, vals: dict[str, Any],
             scheduler: str | None, workers: int | None) -> list[Any]:
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.offline.progress import bar
    if not bags:
        return []
    if scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise ConfigError("--scheduler needs dask.distributed: pip install "
                              "'wbv_ros[dask]'") from None
        try:
            client = Client(scheduler, timeout=20)
        except (OSError, TimeoutError) as err:
            raise ConfigError(f'--scheduler {scheduler}: cannot connect ({err})') from None
        try:
            futures = client.map(recording_frf, list(bags), [overrides] * len(bags),
                                 [vals] * len(bags), pure=False)
            return [fut.result() for fut in bar(futures, 'spectra', unit='rec')]
        finally:
            client.close()
    n = min(len(bags), workers or os.cpu_count() or 1)
    if n <= 1 or len(bags) == 1:
        return [recording_frf(b, overrides, vals) for b in bar(bags, 'spectra', unit='rec')]
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=n) as pool:
        return list(bar(pool.map(recording_frf, bags, [overrides] * len(bags),
                                 [vals] * len(bags)), 'spectra', len(bags), 'rec'))


def fit_setup(args: argparse.Namespace) -> tuple[Any, Any, dict[str, Any],
                                                 tuple[float, float]]:
    """
    Model template, recording source, pipeline values and band of ``identify`` and ``diagnose``.

    The source (:class:`~wbv_ros.offline.recording.RecordingSource`) reads bags and plain
    files (``--topic``, ``--columns``, ``--fs``) and applies the mountings as ``analyze`` does.
    The Welch axes default to the model's input and output axes; ``--band`` is lo,hi [Hz].
    """
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.fit import resolve_model
    from wbv_ros.offline.recording import recording_source
    template = resolve_model(args.model, args.mass, args.height, args.posture)
    vals = _pipeline_values(args)
    overrides = recording_source(args, vals)
    if not args.inputs:
        vals['input_axes'] = sorted({lab.split('.')[1] for lab in template.input_labels})
    if not args.outputs:
        vals['output_axes'] = sorted({lab.split('.')[1] for lab in template.output_labels})
    band = (0.5, 20.0)
    if args.band:
        parts = [_float(b, '--band') for b in args.band.split(',')]
        if len(parts) != 2:
            raise ConfigError(f'--band {args.band!r} must be lo,hi')
        band = (parts[0], parts[1])
    return template, overrides, vals, band


def cmd_identify(args: argparse.Namespace) -> int:
    """Identify model parameters from recordings (model file, JSON, report)."""
    from wbv_ros.core.errors import ConfigError
    from wbv_ros.core.fit import identify, IdentifyOptions, prediction_error
    from wbv_ros.core.models import save_model_file
    from wbv_ros.offline.progress import print_written, Steps
    from wbv_ros.offline.report import atomic_write, write_json
    template, overrides, vals, band = fit_setup(args)
    free = [p.strip() for p in args.free.split(',') if p.strip()] if args.free else None
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f'--workers {args.workers} must be >= 1')
    starts: int | str = 'auto' if args.starts == 'auto' else _int(args.starts, '--starts')
    records = _spectra(args.bags, overrides, vals, args.scheduler, args.workers)
    holdout = _spectra(args.holdout, overrides, vals, args.scheduler, args.workers)
    with Steps('fit (starts)', 'start') as steps:
        result = identify(template, records, IdentifyOptions(
            free=free, band_hz=band, combine=args.combine, objective=args.objective,
            min_coherence=args.min_coherence, starts=starts, seed=args.seed,
            bounds=_bounds(args.bound) or None, progress=steps.callback))
    doc = result.to_dict()
    doc['warnings'] = fit_warnings(result, args)
    doc['welch'] = {'fs_hz': vals['fs_hz'], 'nperseg': vals['welch.nperseg'],
                    'overlap': vals['welch.overlap'], 'window': vals['welch.window'],
                    'n_averages': [r.n_averages for r in records]}
    if holdout:
        before = prediction_error(template, holdout, band, channels=list(result.channels),
                                  min_coherence=args.min_coherence)
        after = prediction_error(result.model, holdout, band, channels=list(result.channels),
                                 min_coherence=args.min_coherence)
        doc['holdout'] = {'recordings': [h.source for h in holdout], 'before': before,
                          'after': after}
    text_model = None
    if args.out:
        import tempfile
        # render first (into a scratch file) so a failure leaves nothing behind
        with tempfile.TemporaryDirectory() as tmp:
            scratch = Path(tmp) / 'model.yaml'
            save_model_file(result.model, scratch)
            text_model = scratch.read_text(encoding='utf-8')
    if args.report:
        _write_report(Path(args.report), result, records, holdout, doc)
    if args.json:
        write_json(Path(args.json), _json_safe(doc))
    if text_model is not None:
        atomic_write(Path(args.out), lambda p: p.write_text(text_model, encoding='utf-8'))
    if not args.quiet:
        _print(result, doc)
    else:
        for line in doc['warnings']:
            print(f'warning: {line}', file=sys.stderr)
    print_written([args.out, args.json, args.report], args.quiet)
    return 0


def _bounds(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``--bound NAME=LO,HI`` items (in the parameter's unit)."""
    from wbv_ros.core.errors import ConfigError
    out = {}
    for item in items:
        name, sep, rest = item.partition('=')
        parts = rest.split(',')
        if not sep or not name or len(parts) != 2:
            raise ConfigError(f'--bound {item!r} must be NAME=LO,HI')
        lo, hi = (_float(x, '--bound') for x in parts)
        if not lo < hi:
            raise ConfigError(f'--bound {item!r}: LO must be below HI')
        out[name.strip()] = (lo, hi)
    return out


def _int(text: str, name: str) -> int:
    from wbv_ros.core.errors import ConfigError
    try:
        return int(text)
    except ValueError:
        raise ConfigError(f"{name} {text!r} must be an integer or 'auto'") from None


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, 'item') and not isinstance(obj, (str, bytes)):
        return _json_safe(obj.item())
    return obj


def _print(result: Any, doc: dict[str, Any]) -> None:
    print(f'{result.family}: {len(result.sources)} recording(s), band '
          f'{result.band_hz[0]:g}-{result.band_hz[1]:g} Hz, {len(result.channels)} channel(s), '
          f'chi2/residual {result.chi2_per_residual:.3g}, {result.elapsed_s:.2f} s')
    print(f"{'parameter':<10}{'value':>14}{'se':>12}{'rel se':>9}  unit")
    for p in doc['parameters']:
        se = '–' if p['se'] is None else f"{p['se']:.4g}"
        rel = '–' if p['relative_se'] is None else (
            '>999%' if p['relative_se'] > 9.99 else f"{100 * p['relative_se']:.1f}%")
        flag = '' if p['determined'] else '  (not determined: start kept)'
        if p.get('at_bound'):
            flag += '  (at bound' + (f": {p['bound']} {p['bound_value']:.4g} {p['unit']}"
                                     if p.get('bound_value') is not None else '') + ')'
        print(f"{p['name']:<10}{p['value']:>14.6g}{se:>12}{rel:>9}  {p['unit']}{flag}")
    for k, v in doc['derived'].items():
        se = '–' if v['se'] is None else f"{v['se']:.3g}"
        print(f"{k:<10}{v['value']:>14.6g}{se:>12}           (derived)")
    if 'holdout' in doc:
        b, a = doc['holdout']['before'], doc['holdout']['after']
        print(f"held out: chi2/residual {b['chi2_per_residual']:.3g} (start) -> "
              f"{a['chi2_per_residual']:.3g} (identified)")
    for line in doc.get('warnings', []):
        print(f'warning: {line}', file=sys.stderr)


CHI2_WARN = 3.0
"""chi2/residual above which a fit does not explain the data within the noise."""


def fit_warnings(result: Any, args: argparse.Namespace) -> list[str]:
    """One line per thing a user must know about the fit: bounds hit, a poor fit."""
    out = []
    for name, side in result.bound_sides().items():
        unit = result.model.params[name].unit if name in result.model.params else ''
        where = '' if side['bound'] is None else f" ({side['side']} bound {side['bound']:.4g} " \
            f'{unit})'
        out.append(f'{name} ended at its bound{where}: the bound, not the data, sets it '
                   '(widen the band, free fewer parameters or check the model)')
    chi2 = result.chi2_per_residual
    if math.isfinite(chi2) and chi2 > CHI2_WARN:
        out.append(f'chi2/residual {chi2:.3g} > {CHI2_WARN:g}: {result.family} does not explain '
                   'the data within the noise; find which physics is missing with wbv-ros '
                   f"diagnose {' '.join(args.bags)} --model {args.model}")
    return out


def _write_report(directory: Path, result: Any, records: Sequence[Any],
                  holdout: Sequence[Any], doc: dict[str, Any]) -> list[Path]:
    """
    PNG per body segment (measured, identified with its 95 % band, held out), ``report.md``
    and ``index.html`` (template ``identify.html``) with the provenance.
    """
    import numpy as np

    from wbv_ros.offline.progress import bar
    from wbv_ros.offline.report import (_figure, _num, atomic_write, band_edges, freq_axis,
                                        provenance, provenance_lines, write_page)
    plt = _figure()
    files = []
    lo, hi = result.band_hz
    f = np.geomspace(max(lo * 0.8, 0.05), hi * 1.25, 400)
    band = result.confidence_band(f)
    segments = list(dict.fromkeys(o.split('.')[0] for o, _ in result.channels))
    figures = []
    for seg in bar(segments, 'plotting segments'):
        chans = [(o, i) for o, i in result.channels if o.split('.')[0] == seg]
        fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.5), sharex=True,
                                 gridspec_kw={'height_ratios': [2.2, 1.3, 1.0]})
        for n, (out, inp) in enumerate(chans):
            colour = f'C{n}'
            o = result.model.output_labels.index(out)
            i = result.model.input_labels.index(inp)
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
                axes[1].plot(rec.f[sel], np.degrees(np.angle(rec.h[sel, q, p])), label=lab,
                             **kw)
                axes[2].plot(rec.f[sel], rec.coherence[sel, q, p], label=lab, **kw)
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
        files.append(path)
        figures.append({'src': path.name, 'alt': f'{seg} identified',
                        'caption': f'{seg}: measured H1 (thin; dotted: held out), the '
                                   'identified model (bold) with its 95 % band (the only '
                                   'shading), and the measured coherence; dotted verticals: '
                                   'fit band edges.'})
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
        lines.append(f"| {p['name']} | {p['value']:.6g} | {_num(p['se'], '.4g')} | {rel} | "
                     f"{p['unit']} | {det} |")
    if 'holdout' in doc:
        b, a = doc['holdout']['before'], doc['holdout']['after']
        lines += ['', f"Held out ({', '.join(doc['holdout']['recordings'])}): chi2/residual "
                  f"{b['chi2_per_residual']:.3g} with the start model, "
                  f"{a['chi2_per_residual']:.3g} identified."]
    lines += [''] + [f'Warning: {w}' for w in doc.get('warnings', [])]
    lines.append('')
    lines += [f'![{seg}](identify_{seg}.png)' for seg in segments]
    settings = {'model': doc['model'], 'free': [p['name'] for p in doc['parameters']],
                'band_hz': doc['band_hz'], 'objective': doc['objective'],
                'combine': doc['combine'], 'welch': {k: v for k, v in doc['welch'].items()
                                                     if k != 'n_averages'}}
    prov = provenance(list(result.sources) + [h.source for h in holdout], settings)
    lines += ['', *provenance_lines(prov)]
    md = '\n'.join(lines) + '\n'
    files.append(atomic_write(directory / 'report.md', lambda p: p.write_text(md)))
    files.append(write_page(directory / 'index.html', 'identify.html',
                            title=f'wbv_ros identification: {result.family}', prov=prov,
                            doc=doc, figures=figures))
    return files


def register(sub: Any) -> None:
    """Add the ``identify`` subcommand."""
    from wbv_ros.offline.recording import add_columns_option
    p = sub.add_parser('identify', help='fit model parameters to recordings (model file out)')
    p.add_argument('bags', nargs='+', metavar='BAG|FILE')
    p.add_argument('--model', required=True,
                   help='catalog name (wbv-ros model --help) or a model file (.yaml)')
    p.add_argument('--mass', type=float, help='subject body mass [kg]')
    p.add_argument('--height', type=float, help='subject stature [m]')
    p.add_argument('--posture', help='neutral|flexion|lateral_flexion|rotation (seated)')
    add_columns_option(p)
    p.add_argument('--free', help='parameters to fit, comma-separated (default: the '
                   "structure's stiffness/damping; litter models: the litter only)")
    p.add_argument('--bound', action='append', default=[], metavar='NAME=LO,HI',
                   help="search range of a free parameter in its unit (default: the "
                        'physiological range of its unit); repeatable')
    p.add_argument('--objective', choices=('log', 'thesis'), default='log',
                   help='coherence-weighted complex log residual (default) or the thesis '
                        'f_obj (Eq. 4.25)')
    p.add_argument('--combine', choices=('joint', 'geometric_mean'), default='joint',
                   help='fit all recordings jointly (default) or their geometric mean '
                        '(thesis Eq. 2.3)')
    p.add_argument('--min-coherence', type=float, default=0.3,
                   help='leave out bins below this coherence (default 0.3)')
    p.add_argument('--starts', default='auto', help="multi-start count (default 'auto')")
    p.add_argument('--seed', type=int, default=0, help='seed of the multi-start jitter')
    p.add_argument('--out', type=Path, help='write the identified model file here')
    p.add_argument('--json', type=Path, help='write wbv_ros.identification/1 JSON here')
    p.add_argument('--report', type=Path, help='write PNG plots and index.html here')
    p.add_argument('--holdout', action='append', default=[], metavar='BAG',
                   help='recording not used in the fit, to check the prediction; repeatable')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='run the per-recording spectra on a dask.distributed scheduler '
                        "(needs the extra wbv_ros[dask])")
    p.add_argument('--workers', type=int, help='local worker processes (default: CPUs)')
    p.add_argument('--quiet', action='store_true', help='print nothing on success')
    _add_pipeline_options(p)
    p.set_defaults(func=cmd_identify)
