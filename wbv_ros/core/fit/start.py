# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Start strategy of the 3-D identification: a staged fit that finds the global basin.

From a poor start (the thesis' all-ones design variables) the full 3-D fit stalls in a local
minimum: one least-squares problem over 42 parameters and 9 channels, each of whose
parameters moves only a third of the residuals, whose start is rescaled by common factors
that suit no axis. Two steps get it to the reference parameters' objective:

1. **Decomposition.** Each free parameter's structural footprint, the channels
   (output, input) whose response changes when it is bumped, is computed at the template
   values; parameters that share a channel are joined (union-find). The supine 3-D models
   split exactly into the x, y and z planar sub-models (14 parameters and 3 channels each;
   the z sub-model is the thesis' planar model), the 3-D litter into three groups of 6.
   Each group is fitted alone on its own channels, which is the planar fit that converges
   from the all-ones start.
2. **Screening.** A group whose own fit does not reach the noise floor (chi2 per residual
   above ``chi2_ok``), and every group of a model that does not decompose (the seated 3-D
   head-neck with its full joint matrices), gets ``n_screen`` scrambled-Sobol starts
   (``scipy.stats.qmc``, seeded: deterministic) within ``decades`` of the start in log space;
   they are ranked by the model's chi2 on a coarse frequency grid (every ``coarse``-th bin)
   without a fit, and the ``n_keep`` best get a short fit (``screen_nfev`` evaluations).

The best values of every group make the start of the ordinary full fit (the caller's
:func:`~wbv_ros.core.fit.identify.identify`), which then only polishes the joint solution. The
staged start is used only when it is better than the caller's start (chi2 on the data), so
the strategy never makes a good start worse.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
import math
from typing import Any, TYPE_CHECKING

import numpy as np
import scipy.stats

from wbv_ros.core.errors import ConfigError, FitError, ModelError
from wbv_ros.core.fit.evaluate import prediction_error
from wbv_ros.core.fit.params import parameter_bounds
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel

if TYPE_CHECKING:       # core.fit.identify imports this module
    from wbv_ros.core.fit.identify import IdentifyOptions

__all__ = ['STRATEGIES', 'Group', 'applies', 'decompose', 'global_start']

STRATEGIES = ('auto', 'staged', 'none')


@dataclasses.dataclass(frozen=True)
class Group:
    """
    One independent sub-problem: parameters and the channels they alone move.

    Attributes
    ----------
    free : tuple of str
        Parameters of the group (order of the caller's ``free``).
    channels : tuple of (output, input)
        Channels whose response depends on them (and on no other group's parameter).
    """

    free: tuple[str, ...]
    channels: tuple[tuple[str, str], ...]


def applies(template: BiodynamicModel, strategy: str) -> bool:
    """
    Whether ``identify`` runs the staged start.

    'auto' (the default): for the 3-D models (three platform inputs) that decompose into
    sub-models (see :func:`global_start`); 'staged': always; 'none': never.
    """
    if strategy not in STRATEGIES:
        raise ConfigError(f'start_strategy={strategy!r} must be one of {STRATEGIES}')
    return strategy == 'staged' or (strategy == 'auto' and len(template.input_labels) >= 3)


def _overrides(model: BiodynamicModel, values: Mapping[str, float]) -> dict[str, Any]:
    out: dict[str, Any] = dict(model.options)
    out.update({k: p.value for k, p in model.params.items() if not p.derived})
    out.update({k: float(v) for k, v in values.items()})
    return out


def _with_values(template: BiodynamicModel, values: Mapping[str, float],
                 subject: Mapping[str, Any] | None = None) -> BiodynamicModel:
    subj = dict(template.subject if subject is None else subject)
    return build_model(template.family, subj['mass_kg'], subj['height_m'], subj['posture'],
                       _overrides(template, values), model_name=template.name)


def decompose(template: BiodynamicModel, free: Sequence[str],
              channels: Sequence[tuple[str, str]] | None = None,
              band_hz: Sequence[float] = (0.5, 20.0)) -> list[Group]:
    """
    Split the free parameters into groups that move disjoint sets of channels.

    Parameters
    ----------
    template : BiodynamicModel
        Structure and the values at which the footprints are taken.
    free : sequence of str
        Parameters to fit.
    channels : sequence of (output, input), optional
        Channels available (default every model channel).
    band_hz : (lo, hi)
        Band of the footprint grid [Hz].

    Returns
    -------
    list of Group
        One group per connected component (one group when the model does not decompose);
        parameters that move no available channel are left out.
    """
    grid = np.geomspace(max(float(band_hz[0]), 1e-2), float(band_hz[1]), 24)
    h0 = template.frequency_response(grid)                # (nout, nin, nf)
    pairs = [(o, i) for o in range(h0.shape[0]) for i in range(h0.shape[1])
             if channels is None or (template.output_labels[o], template.input_labels[i])
             in set(map(tuple, channels))]
    foot: dict[str, set[tuple[int, int]]] = {}
    for name in free:
        v = float(template.params[name].value)
        bumped = v * 1.5 if v > 0 else v + max(abs(v), 1e-2)
        try:
            h1 = _with_values(template, {name: bumped}).frequency_response(grid)
        except (ModelError, ValueError, np.linalg.LinAlgError):
            foot[name] = set(pairs)        # cannot tell: couple it to everything
            continue
        d = np.abs(h1 - h0).max(axis=-1)
        scale = max(float(d.max()), 1e-300)
        foot[name] = {p for p in pairs if d[p] > 1e-8 * scale}
    # union-find over parameters sharing a channel
    parent = {n: n for n in free}

    def root(n: str) -> str:
        while parent[n] != n:
            parent[n] = parent[parent[n]]
            n = parent[n]
        return n

    owner: dict[tuple[int, int], str] = {}
    for name in free:
        for p in foot[name]:
            if p in owner:
                parent[root(name)] = root(owner[p])
            else:
                owner[p] = name
    comps: dict[str, list[str]] = {}
    for name in free:
        if foot[name]:
            comps.setdefault(root(name), []).append(name)
    groups = []
    for names in comps.values():
        chans = sorted(set().union(*(foot[n] for n in names)))
        groups.append(Group(tuple(names), tuple((template.output_labels[o],
                                                 template.input_labels[i]) for o, i in chans)))
    return groups


def _coarse(rec: Any, stride: int) -> Any:
    """Every ``stride``-th bin of a record (the screening grid)."""
    if stride <= 1:
        return rec
    sl = slice(0, None, stride)
    return dataclasses.replace(
        rec, f=rec.f[sl], h=rec.h[sl], coherence=rec.coherence[sl],
        multiple_coherence=rec.multiple_coherence[sl],
        rel_var=None if rec.rel_var is None else rec.rel_var[sl])


def _chi2(template: BiodynamicModel, values: Mapping[str, float], records: Sequence[Any],
          band: Sequence[float], channels: Sequence[tuple[str, str]] | None,
          min_coherence: float) -> float:
    """chi2 per residual of the model with ``values`` on the records (inf if it fails)."""
    try:
        model = _with_values(template, values)
        pe = prediction_error(model, records, band, channels=channels,
                              min_coherence=min_coherence, welch_kernel=False)
    except (ModelError, FitError, ValueError, np.linalg.LinAlgError):
        return math.inf
    val = float(pe['chi2_per_residual'])
    return val if math.isfinite(val) else math.inf


def _subfit(template: BiodynamicModel, records: Sequence[Any], group: Group,
            start: Mapping[str, float], band: Sequence[float], options: IdentifyOptions,
            max_nfev: int | None) -> tuple[dict[str, float], float] | None:
    """Fit one group alone on its channels; (values, chi2 per residual) or None."""
    from wbv_ros.core.fit.identify import identify  # import cycle: identify calls us
    # the caller's options (objective, coherence, bounds, parametrization, ...) for one group;
    # the records are already combined and the template built
    sub = dataclasses.replace(
        options, free=group.free, band_hz=tuple(band), channels=group.channels,
        combine='joint', starts=1, start={n: start[n] for n in group.free},
        max_nfev=max_nfev, tol=1e-6, mass_kg=None, height_m=None, posture=None,
        require_stable=False, refit_undetermined=False, progress=None, start_strategy='none')
    res: Any
    try:
        res = identify(template, records, sub)
    except FitError as err:
        res = err.result
    except (ModelError, ValueError, np.linalg.LinAlgError):
        return None
    if res is None:
        return None
    return dict(res.values), float(res.chi2_per_residual)


def _sobol_starts(group: Group, start: Mapping[str, float], template: BiodynamicModel,
                  bounds: Mapping[str, tuple[float, float]], n: int, decades: float,
                  seed: int) -> list[dict[str, float]]:
    """Scrambled-Sobol points within ``decades`` of the start (log space, sign kept)."""
    dim = len(group.free)
    m = max(1, int(math.ceil(math.log2(max(n, 2)))))
    pts = scipy.stats.qmc.Sobol(dim, scramble=True, seed=seed).random_base2(m)[:n]
    out = []
    for row in pts:
        cand = {}
        for x, name in zip(row, group.free):
            v = float(start[name])
            lo, hi = bounds[name] if name in bounds else parameter_bounds(template, name)
            mag = max(abs(v), 1e-12) * 10.0 ** (decades * (2.0 * x - 1.0))
            val = math.copysign(mag, v) if v != 0 else mag
            cand[name] = float(np.clip(val, lo, hi)) if v > 0 else val
        out.append(cand)
    return out


def global_start(template: BiodynamicModel, records: Sequence[Any], free: Sequence[str],
                 band_hz: Sequence[float], options: IdentifyOptions | None = None, *,
                 n_screen: int = 16, n_keep: int = 2, decades: float = 2.0,
                 coarse: int = 2, chi2_ok: float = 2.0,
                 screen_nfev: int = 40) -> tuple[dict[str, float], list[str]]:
    """
    Compute a start for the full fit from the staged, screened sub-fits.

    Parameters
    ----------
    template : BiodynamicModel
        Structure, subject and the values of the non-free parameters.
    records : sequence of FrfData
        The recordings (already combined as the caller combines them).
    free : sequence of str
        Parameters to fit.
    band_hz : (lo, hi)
        Fit band [Hz].
    options : IdentifyOptions, optional
        The caller's options (default ``IdentifyOptions()``), of which the sub-fits inherit
        objective, coherence, bounds, parametrization, ...; and: ``start`` (the caller's
        start, default the template's values); ``start_strategy`` ('auto' stops when the
        model does not decompose, since the screened fit of a coupled 3-D model costs minutes
        and is not reliable yet; 'staged' screens it anyway); ``channels`` (channels to fit,
        default every channel the model couples); ``seed`` (of the Sobol scrambling: the
        strategy is deterministic for a seed).
    n_screen, n_keep : int
        Sobol starts screened per group, and how many of them get a short fit.
    decades : float
        Half-width of the screened box around the start [decades].
    coarse : int
        Bin stride of the screening grid.
    chi2_ok : float
        A group fit below this chi2 per residual is not screened further.
    screen_nfev : int
        Function evaluations of each short fit.

    Returns
    -------
    values : dict
        Start of every free parameter (the caller's start where the staged fit was worse).
    notes : list of str
        What the strategy did (for the result's notes).
    """
    if options is None:
        from wbv_ros.core.fit.identify import IdentifyOptions  # import cycle, as _subfit
        options = IdentifyOptions()
    start = options.start
    base = {n: float(start[n]) if start and n in start else float(template.params[n].value)
            for n in free}
    ref_tmpl = _with_values(template, base)
    groups = decompose(ref_tmpl, free, options.channels, band_hz)
    if not groups or (options.start_strategy == 'auto' and len(groups) == 1):
        return base, []
    screen = _Screen(n_screen, n_keep, decades, coarse, chi2_ok, screen_nfev)
    values, notes = _staged(ref_tmpl, template, records, groups, base, band_hz, options, screen)
    return _better_of(ref_tmpl, base, values, notes, records, band_hz, options)


@dataclasses.dataclass(frozen=True)
class _Screen:
    """Screening settings of :func:`global_start` (see there)."""

    n_screen: int
    n_keep: int
    decades: float
    coarse: int
    chi2_ok: float
    screen_nfev: int


def _staged(ref_tmpl: BiodynamicModel, template: BiodynamicModel, records: Sequence[Any],
            groups: Sequence[Group], base: Mapping[str, float], band_hz: Sequence[float],
            opts: IdentifyOptions, screen: _Screen) -> tuple[dict[str, float], list[str]]:
    """Fit or screen each group in turn; the staged values and what was done."""
    min_coh = float(opts.min_coherence)
    screen_recs = [_coarse(r, screen.coarse) for r in records]
    values = dict(base)
    notes = []
    for gi, grp in enumerate(groups):
        head = (f'staged start: group {gi + 1}/{len(groups)} ({len(grp.free)} parameters, '
                f'{len(grp.channels)} channels)')
        cands: list[dict[str, float]] = []
        if len(groups) > 1:
            # the planar sub-model alone on its own channels
            fit = _subfit(ref_tmpl, records, grp, base, band_hz, opts, None)
            if fit is not None:
                cands.append(fit[0])
                if fit[1] <= screen.chi2_ok:
                    values.update({n: fit[0][n] for n in grp.free})
                    notes.append(f'{head} fitted alone: chi2/residual {fit[1]:.3g}')
                    continue
        cands += _screened(ref_tmpl, template, screen_recs, grp, base, band_hz, opts, screen,
                           opts.seed + gi)
        if not cands:
            continue
        scored = [(_chi2(ref_tmpl, c, screen_recs, band_hz, grp.channels, min_coh), c)
                  for c in cands]
        best_chi, best_vals = min(scored, key=lambda t: t[0])
        values.update({n: best_vals[n] for n in grp.free})
        notes.append(f'{head} screened: {screen.n_screen} Sobol starts, '
                     f'{len(cands)} fitted, best chi2/residual {best_chi:.3g} (coarse grid)')
    return values, notes


def _screened(ref_tmpl: BiodynamicModel, template: BiodynamicModel,
              screen_recs: Sequence[Any], grp: Group, base: Mapping[str, float],
              band_hz: Sequence[float], opts: IdentifyOptions, screen: _Screen,
              seed: int) -> list[dict[str, float]]:
    """Short fits from the best of the start and Sobol points ranked on the coarse grid."""
    bounds = dict(opts.bounds or {})
    min_coh = float(opts.min_coherence)
    pts = [base] + _sobol_starts(grp, base, template, bounds, screen.n_screen,
                                 screen.decades, seed)
    ranked = sorted(((_chi2(ref_tmpl, p, screen_recs, band_hz, grp.channels, min_coh), k)
                     for k, p in enumerate(pts)), key=lambda t: t[0])
    out = []
    for chi, k in ranked[:screen.n_keep]:
        if not math.isfinite(chi):
            continue
        short = _subfit(ref_tmpl, screen_recs, grp, pts[k], band_hz,
                        dataclasses.replace(opts, welch_kernel=False), screen.screen_nfev)
        if short is not None:
            out.append(short[0])
    return out


def _better_of(ref_tmpl: BiodynamicModel, base: dict[str, float], values: dict[str, float],
               notes: list[str], records: Sequence[Any], band_hz: Sequence[float],
               opts: IdentifyOptions) -> tuple[dict[str, float], list[str]]:
    """Keep the caller's start when it is the better one (never worse than no strategy)."""
    min_coh = float(opts.min_coherence)
    c_base = _chi2(ref_tmpl, base, records, band_hz, opts.channels, min_coh)
    c_new = _chi2(ref_tmpl, values, records, band_hz, opts.channels, min_coh)
    if not c_new < c_base:
        return base, notes + [f'staged start not used (chi2/residual {c_new:.3g} >= start '
                              f'{c_base:.3g})']
    notes.append(f'staged start: chi2/residual {c_base:.3g} -> {c_new:.3g} before the full fit')
    return values, notes
