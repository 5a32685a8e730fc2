# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Frequency-domain identification of catalog-model parameters from measured transmissibility.

The fit minimises, over the free parameters of a catalog structure, the complex log residual

    r(f, channel) = log(H_meas / H_model) / sigma,   sigma^2 = rel_var / 2

split into its real part (log-magnitude ratio) and imaginary part (phase difference, wrapped).
``rel_var = E|dH/H|^2`` is the relative variance of the H1 estimate from the coherence and the
number of averages, ``(1 - g^2_mult) / (g^2 (n_eff - p))`` (Bendat & Piersol 2010, Sec. 9.3;
for one input ``(1 - g^2) / (g^2 (n - 1))``, i.e. ``var ~ (1 - g^2) / (2 n g^2)`` per real
component). With that noise model the cost at the truth is chi-square and the Jacobian gives
parameter standard errors directly; the bin-to-bin correlation of Welch estimates (Hann: 4/9
between neighbours) and the overlap of segments are accounted for by a covariance inflation
computed from the window.

The thesis objective (Wang 2012, Eqs. 2.38/3.19/4.25/5.26: magnitude and phase differences,
each normalised per channel) is available as ``objective='thesis'``. Its printed normaliser
``|| |H_th| - |H_g| ||`` makes every term sum to one (a constant objective); it is read as the
norm of the measured quantity, ``|| |H_g| ||`` and ``|| Pha(H_g) ||`` over the band.

Parameters are fitted in log space (positive by construction) within physiological bounds;
full symmetric joint matrices (the 3D head-neck K and C) are fitted through Cholesky factors, so
the damping stays PSD and the static stiffness PD; scalar joint springs that carry gravity get a
lower bound that keeps the posture statically stable. Every identified model must pass
``BiodynamicModel.stability_report()``.

Across recordings either every record enters the fit with its own noise model and subject
(``combine='joint'``, default) or the records are first combined by the geometric mean of the
thesis (Eq. 2.3, ``combine='geometric_mean'``).

The free parameters, their bounds and transforms are in :mod:`wbv_ros.core.fit.params`, the
model evaluation, residual and Jacobian in :mod:`wbv_ros.core.fit.evaluate`, the measured FRF
in :mod:`wbv_ros.core.frf`.

Public API::

    identify(model, data, IdentifyOptions(free=..., band_hz=(0.5, 20.0), ...))
        -> IdentificationResult
    prediction_error(model, data, band_hz=...) -> dict        (core.fit.evaluate)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
import time
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.optimize
import scipy.stats

from wbv_ros.core.errors import ConfigError, FitError, ModelError
from wbv_ros.core.files import json_safe as _f
from wbv_ros.core.fit import start as fit_start
from wbv_ros.core.fit.evaluate import FitRecord, make_record, ModelEval, residuals, thesis_value
from wbv_ros.core.fit.params import (
    default_free,
    derived_quantities,
    make_params,
    parameter_bounds,
    ParamMap,
    template_overrides,
)
from wbv_ros.core.frf import combine_geometric_mean, FrfData
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel, Parameter

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ['COMBINES', 'IdentificationResult', 'identify', 'IdentifyOptions', 'OBJECTIVES',
           'SCHEMA']

SCHEMA = 'wbv_ros.identification/1'
OBJECTIVES = ('log', 'thesis')
COMBINES = ('joint', 'geometric_mean')


# ---------------------------------------------------------------------------------- result
@dataclass
class IdentificationResult:
    """
    Outcome of :func:`identify`.

    Attributes
    ----------
    model : BiodynamicModel
        The identified model (fitted values, provenance with the fit; stable).
    family : str
        Catalog structure.
    free : tuple of str
        Fitted parameters.
    values, start : dict
        Fitted and starting values (units as ``model.params``).
    standard_errors : dict
        1-sigma standard errors in the parameter's unit (inf: not determined).
    relative_se : dict
        ``se / |value|`` (the log-space standard error for log parameters).
    correlation : numpy.ndarray
        Correlation matrix of the free parameters (order of ``free``).
    undetermined : tuple of str
        Parameters the data do not determine (relative SE above ``undetermined_rel_se``).
    at_bound : tuple of str
        Parameters that ended on a bound.
    derived : dict
        Derived quantities (litter mu), name -> (value, standard error).
    objective, combine : str
        Residual definition and how records were combined.
    cost : float
        Final least-squares cost ``0.5 sum r^2`` of ``objective``.
    chi2_per_residual : float
        ``sum r^2 / (n_residuals - n_free)`` (about 1 when model and noise model fit).
    thesis_objective : float
        The thesis' f_obj (Eq. 4.25 reading, see module doc) at the solution.
    n_residuals, n_bins : int
        Real residuals used; frequency bins used (summed over records).
    band_hz : tuple of float
        Fit band [Hz].
    channels : tuple of (output, input)
        Channels fitted.
    sources : tuple of str
        Recordings.
    n_starts, nfev : int
        Starts tried and function evaluations in total.
    converged : bool
        least_squares reported convergence.
    message : str
        least_squares message of the best start.
    elapsed_s : float
        Wall time [s].
    se_scale : float
        Factor applied to the Jacobian covariance (bin correlation x max(1, chi2)).
    notes : list of str
        Judgement calls (bounds raised for stability, Cholesky groups, ...).
    """

    model: BiodynamicModel
    family: str
    free: tuple[str, ...]
    values: dict[str, float]
    start: dict[str, float]
    standard_errors: dict[str, float]
    relative_se: dict[str, float]
    correlation: FloatArray
    undetermined: tuple[str, ...]
    at_bound: tuple[str, ...]
    derived: dict[str, tuple[float, float]]
    objective: str
    combine: str
    cost: float
    chi2_per_residual: float
    thesis_objective: float
    n_residuals: int
    n_bins: int
    band_hz: tuple[float, float]
    channels: tuple[tuple[str, str], ...]
    sources: tuple[str, ...]
    n_starts: int
    nfev: int
    converged: bool
    message: str
    elapsed_s: float
    se_scale: float
    notes: list[str]
    cov_u: FloatArray = field(repr=False, default_factory=lambda: np.zeros((0, 0)))
    _params: Any = field(repr=False, default=None)
    _u: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))
    _ev: Any = field(repr=False, default=None)

    def confidence_band(self, f_hz: ArrayLike, level: float = 0.95) -> dict[str, Any]:
        """
        Fitted transmissibility with a confidence band (linearised, from ``cov_u``).

        Parameters
        ----------
        f_hz : array_like
            Frequencies [Hz].
        level : float
            Two-sided confidence level.

        Returns
        -------
        dict
            ``h`` complex (nout, nin, nf); ``magnitude_lo``/``magnitude_hi`` (same shape);
            ``phase_se_rad``; ``log_magnitude_se``; ``output_labels``, ``input_labels``.
        """
        f = np.atleast_1d(np.asarray(f_hz, float))
        phi, dphi = self._params.to_phi(self._u)
        h, dh = self._ev.response(phi, f, jac=True)
        nf, nout, nin = h.shape
        dh = dh.reshape(dh.shape[0], nf, nout, nin)
        with np.errstate(divide='ignore', invalid='ignore'):
            g = np.einsum('ifpm,iu->ufpm', dh, dphi) / h[None]
        g = np.nan_to_num(g)
        cov = np.where(np.isfinite(self.cov_u), self.cov_u, 0.0)
        var_re = np.einsum('ufpm,uv,vfpm->fpm', g.real, cov, g.real)
        var_im = np.einsum('ufpm,uv,vfpm->fpm', g.imag, cov, g.imag)
        z = float(scipy.stats.norm.ppf(0.5 + level / 2.0))
        sd_re = np.sqrt(np.maximum(var_re, 0.0))
        mag = np.abs(h)
        return {'h': np.transpose(h, (1, 2, 0)),
                'magnitude_lo': np.transpose(mag * np.exp(-z * sd_re), (1, 2, 0)),
                'magnitude_hi': np.transpose(mag * np.exp(z * sd_re), (1, 2, 0)),
                'log_magnitude_se': np.transpose(sd_re, (1, 2, 0)),
                'phase_se_rad': np.transpose(np.sqrt(np.maximum(var_im, 0.0)), (1, 2, 0)),
                'output_labels': self.model.output_labels,
                'input_labels': self.model.input_labels}

    def bound_sides(self) -> dict[str, dict[str, Any]]:
        """
        Which bound each parameter in ``at_bound`` ended on.

        Returns
        -------
        dict
            name -> ``{'side': 'lower' | 'upper' | 'bound', 'bound': value or None}`` (the
            bound in the parameter's unit; ``'bound'`` / None for a Cholesky group, whose
            bound is on a factor, not on the parameter).
        """
        out: dict[str, dict[str, Any]] = {}
        if self._params is None or not self.at_bound:
            return {n: {'side': 'bound', 'bound': None} for n in self.at_bound}
        j = 0
        for b in self._params.blocks:
            n = 6 if b.kind == 'chol' else 1
            names = [x for x in b.names if x in self.at_bound]
            if names:
                if b.kind == 'chol':
                    for x in names:
                        out[x] = {'side': 'bound', 'bound': None}
                else:
                    u, lo, hi = float(self._u[j]), float(b.lo[0]), float(b.hi[0])
                    lower = u - lo <= hi - u
                    edge = lo if lower else hi
                    # exp(log(bound)) is the bound to rounding: 12 digits give it back.
                    val = float(f'{math.exp(edge):.12g}') if b.kind == 'log' else edge
                    out[names[0]] = {'side': 'lower' if lower else 'upper', 'bound': _f(val)}
            j += n
        for x in self.at_bound:
            out.setdefault(x, {'side': 'bound', 'bound': None})
        return out

    def fit_summary(self) -> dict[str, Any]:
        """Return the model-file ``fit`` block (plain YAML types)."""
        strong = []
        n = len(self.free)
        for i in range(n):
            for j in range(i + 1, n):
                rho = self.correlation[i, j]
                if np.isfinite(rho) and abs(rho) > 0.9:
                    strong.append([self.free[i], self.free[j], _f(rho)])
        return {
            'method': f'wbv_ros.core.fit.identify ({self.objective} objective, {self.combine}; '
                      'scipy least_squares TRF)',
            'band_hz': [float(b) for b in self.band_hz],
            'free': list(self.free),
            'cost': _f(self.cost),
            'chi2_per_residual': _f(self.chi2_per_residual),
            'thesis_objective': _f(self.thesis_objective),
            'n_residuals': int(self.n_residuals),
            'standard_errors': {k: _f(v) for k, v in self.standard_errors.items()},
            'relative_standard_errors': {k: _f(v) for k, v in self.relative_se.items()},
            'undetermined': list(self.undetermined),
            'at_bound': list(self.at_bound),
            'at_bound_sides': self.bound_sides(),
            'derived': {k: {'value': _f(v[0]), 'se': _f(v[1])} for k, v in self.derived.items()},
            'strong_correlations': strong,
            'se_scale': _f(self.se_scale),
        }

    def to_dict(self) -> dict[str, Any]:
        """Return the ``wbv_ros.identification/1`` document (JSON types; inf/NaN as None)."""
        sides = self.bound_sides()
        return {
            'schema': SCHEMA,
            'model': self.model.name,
            'family': self.family,
            'subject': dict(self.model.subject),
            'recordings': list(self.sources),
            'band_hz': [float(b) for b in self.band_hz],
            'channels': [{'output': o, 'input': i} for o, i in self.channels],
            'objective': self.objective,
            'combine': self.combine,
            'parameters': [{
                'name': k, 'value': _f(self.values[k]), 'unit': self.model.params[k].unit,
                'start': _f(self.start[k]), 'se': _f(self.standard_errors[k]),
                'relative_se': _f(self.relative_se[k]),
                'determined': k not in self.undetermined, 'at_bound': k in self.at_bound,
                'bound': sides[k]['side'] if k in sides else None,
                'bound_value': sides[k]['bound'] if k in sides else None}
                for k in self.free],
            'correlation': [[_f(x) for x in row] for row in self.correlation],
            'derived': {k: {'value': _f(v[0]), 'se': _f(v[1])} for k, v in self.derived.items()},
            'fit': {'cost': _f(self.cost), 'chi2_per_residual': _f(self.chi2_per_residual),
                    'thesis_objective': _f(self.thesis_objective),
                    'n_residuals': self.n_residuals, 'n_bins': self.n_bins,
                    'n_starts': self.n_starts, 'nfev': self.nfev, 'converged': self.converged,
                    'message': self.message, 'elapsed_s': self.elapsed_s,
                    'se_scale': _f(self.se_scale)},
            'stable': bool(self.model.stability_report()['stable']),
            'notes': list(self.notes),
        }


# ---------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class IdentifyOptions:
    """
    How :func:`identify` fits (every field has the default of a plain ``identify(model, data)``).

    Attributes
    ----------
    free : sequence of str, optional
        Parameters to fit (default :func:`~wbv_ros.core.fit.params.default_free`).
    band_hz : (lo, hi)
        Fit band [Hz].
    channels : sequence of (output, input), optional
        Channels to fit (default: every channel of the data the model couples
        structurally and whose coherence reaches ``min_coherence`` in a quarter of the band).
    combine : {'joint', 'geometric_mean'}
        Every record in the fit, or the thesis' geometric mean first (Eq. 2.3).
    objective : {'log', 'thesis'}
        Coherence-weighted complex log residual (default) or the thesis f_obj.
    min_coherence : float
        Bins below this coherence are left out (log objective).
    min_averages : float
        Fewer Welch averages than this: too short to identify.
    starts : int or 'auto'
        Number of starts (the first from the template, the others log-uniform jitter);
        'auto' adds 4 starts when the first leaves chi2/residual above 2.
    seed : int
        Seed of the multi-start jitter.
    start : mapping, optional
        Starting values overriding the template's.
    bounds : mapping, optional
        (lo, hi) per parameter overriding :func:`~wbv_ros.core.fit.params.parameter_bounds`.
    parametrization : {'log', 'linear'}
        'log' (default; Cholesky for full joint matrices) or 'linear' (the thesis' design
        variables, for reference runs).
    jac : {'analytic', '2-point'}
        Analytic (adjoint) Jacobian or least_squares' finite differences.
    undetermined_rel_se : float
        Relative standard error above which a parameter is flagged as not determined.
    max_nfev : int, optional
        Function evaluations per start (least_squares default when None).
    tol : float
        ftol = xtol of least_squares (gtol = tol / 100); the thesis used 1e-6.
    mass_kg, height_m : float, optional
        Subject body mass [kg] and stature [m] of a catalog model given by name.
    posture : str, optional
        Seated posture of a catalog model given by name.
    model_name : str, optional
        Name of the identified model (default the template's).
    require_stable : bool
        Raise FitError when the identified model is not stable.
    refit_undetermined : bool
        When some (not all) parameters are not determined, put them back to their start
        values, fix them and refit the others (the model file then carries the template's
        value, not an arbitrary point of a flat valley).
    welch_kernel : bool
        Compare the measurement with the model smoothed by the Welch window's spectral
        kernel (``FrfData.welch_kernel``; log objective), which removes the leakage bias of
        H1 near resonances.
    progress : callable, optional
        Called as ``progress(done, total)`` after each start of the multi-start fit (a
        progress bar; ``total`` may grow when ``starts='auto'`` adds starts).
    start_strategy : {'auto', 'staged', 'none'}
        Staged, screened start before the full fit (:mod:`wbv_ros.core.fit.start`);
        'auto' (default): for the 3-D models (three platform inputs) that split into planar
        sub-models (the supine 3-D ones).
    """

    free: Sequence[str] | None = None
    band_hz: Sequence[float] = (0.5, 20.0)
    channels: Sequence[tuple[str, str]] | None = None
    combine: str = 'joint'
    objective: str = 'log'
    min_coherence: float = 0.3
    min_averages: float = 8.0
    starts: int | str = 'auto'
    seed: int = 0
    start: Mapping[str, float] | None = None
    bounds: Mapping[str, tuple[float, float]] | None = None
    parametrization: str = 'log'
    jac: str = 'analytic'
    undetermined_rel_se: float = 0.5
    max_nfev: int | None = None
    tol: float = 1e-6
    mass_kg: float | None = None
    height_m: float | None = None
    posture: str | None = None
    model_name: str | None = None
    require_stable: bool = True
    refit_undetermined: bool = True
    welch_kernel: bool = True
    progress: Callable[[int, int], None] | None = field(default=None, compare=False)
    start_strategy: str = 'auto'

    def checked_band(self) -> tuple[float, float]:
        """
        Return the band [Hz] after checking every choice.

        Raises
        ------
        ConfigError
            Unknown objective, combine, parametrization, Jacobian or start strategy, or
            lo >= hi.
        """
        if self.objective not in OBJECTIVES:
            raise ConfigError(f'objective={self.objective!r} must be one of {OBJECTIVES}')
        if self.combine not in COMBINES:
            raise ConfigError(f'combine={self.combine!r} must be one of {COMBINES}')
        if self.parametrization not in ('log', 'linear'):
            raise ConfigError(f'parametrization={self.parametrization!r} must be '
                              "'log' or 'linear'")
        if self.jac not in ('analytic', '2-point'):
            raise ConfigError(f"jac={self.jac!r} must be 'analytic' or '2-point'")
        if self.start_strategy not in fit_start.STRATEGIES:
            raise ConfigError(f'start_strategy={self.start_strategy!r} must be one of '
                              f'{fit_start.STRATEGIES}')
        band = (float(self.band_hz[0]), float(self.band_hz[1]))
        if not 0.0 <= band[0] < band[1]:
            raise ConfigError(f'band_hz={list(band)} must be lo < hi')
        return band


@dataclass
class _Problem:
    """One identification set up: records, free parameters, transforms and the start."""

    template: BiodynamicModel
    opt: IdentifyOptions
    band: tuple[float, float]
    free: tuple[str, ...]
    base: dict[str, Any]
    phi_start: FloatArray
    recs: list[FitRecord]
    ev0: ModelEval
    params: ParamMap
    lo_u: FloatArray
    hi_u: FloatArray
    u0: FloatArray
    m_res: int
    notes: list[str]

    def fun(self, u: FloatArray) -> FloatArray:
        """Residual vector at optimizer point ``u``."""
        return residuals(self.recs, self.params, u, self.opt.objective, jac=False)[0]

    def jacobian(self, u: FloatArray) -> FloatArray:
        """Jacobian of :meth:`fun` at ``u``."""
        jmat = residuals(self.recs, self.params, u, self.opt.objective, jac=True)[1]
        assert jmat is not None
        return jmat


# ---------------------------------------------------------------------------------- identify
def identify(model: str | BiodynamicModel, data: FrfData | Sequence[FrfData],
             options: IdentifyOptions | None = None) -> IdentificationResult:
    """
    Fit the free parameters of a catalog structure to measured transmissibility.

    Parameters
    ----------
    model : str or BiodynamicModel
        Catalog name (built with the options' ``mass_kg``/``height_m``/``posture``) or a
        template model (e.g. from a model file): its non-free values are kept, free ones are
        the start.
    data : FrfData or sequence of FrfData
        One or several recordings (each may carry its own subject).
    options : IdentifyOptions, optional
        Free parameters, band, objective, starts, ... (default: ``IdentifyOptions()``).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    FitError
        The data cannot identify the parameters (no common channel, too short, band too
        narrow, coherence too low, nothing determined) or the fit is unstable; the message
        gives the reason and ``err.result`` any partial result.
    ConfigError
        Unknown free parameter, objective, combine or parametrization.
    """
    opt = IdentifyOptions() if options is None else options
    t0 = time.perf_counter()
    band = opt.checked_band()
    template = model if isinstance(model, BiodynamicModel) else build_model(
        model, opt.mass_kg, opt.height_m, opt.posture, model_name=opt.model_name)
    prob = _set_up(template, data, opt, band)
    sol, tried, nfev = _multistart(prob)
    result = _result(prob, sol, tried, nfev, data)
    result.elapsed_s = time.perf_counter() - t0
    result.model.provenance['fit']['elapsed_s'] = round(result.elapsed_s, 3)
    free_t, undetermined = prob.free, result.undetermined
    if opt.refit_undetermined and 0 < len(undetermined) < len(free_t):
        return _refit_determined(prob, result, data, t0)
    if len(undetermined) == len(free_t):
        # plain floats in the text (a numpy scalar's repr would read np.float64(...))
        rel = [float(result.relative_se[n]) for n in free_t]
        raise FitError(f'the data do not determine any of {list(free_t)} (relative standard '
                       f'errors {[round(x, 2) if math.isfinite(x) else None for x in rel]}); '
                       'widen the band or record longer', result)
    if opt.require_stable and not result.model.stability_report()['stable']:
        raise FitError(f'identified {template.family} is not stable', result)
    return _mark_bounds(result)


def _start_values(template: BiodynamicModel, free: Sequence[str], opt: IdentifyOptions,
                  start: Mapping[str, float] | None = None) -> FloatArray:
    """
    Return the start phi of the free parameters.

    ``start`` (default the options'), else the template's value.
    """
    start = opt.start if start is None else start
    return np.array([float(start[n]) if start and n in start
                     else template.params[n].value for n in free])


def _set_up(template: BiodynamicModel, data: FrfData | Sequence[FrfData],
            opt: IdentifyOptions, band: tuple[float, float]) -> _Problem:
    """Set up the problem: records, evaluators per subject, free parameters, transform, start."""
    records = [data] if isinstance(data, FrfData) else list(data)
    if not records:
        raise FitError('no recordings to identify from')
    if opt.combine == 'geometric_mean':
        records = [combine_geometric_mean(records)]
    free_t = tuple(default_free(template) if opt.free is None else opt.free)
    if not free_t:
        raise ConfigError(f'no free parameters for {template.family}')
    if len(set(free_t)) != len(free_t):
        raise ConfigError(f'free parameters repeat: {list(free_t)}')
    bnd: dict[str, tuple[float, float]] = {}
    for name in free_t:
        bnd[name] = cast(tuple[float, float], tuple(opt.bounds[name])) \
            if opt.bounds and name in opt.bounds else parameter_bounds(template, name)
    base = template_overrides(template)
    # staged start of the 3-D models (issue 14): the planar sub-models fitted alone first
    staged: Mapping[str, float] | None = None
    notes: list[str] = []
    if fit_start.applies(template, opt.start_strategy):
        staged, notes = fit_start.global_start(template, records, free_t, band, opt)
    phi_start = _start_values(template, free_t, opt, staged)
    # per-record evaluators and residual selections
    evals: dict[tuple[Any, ...], ModelEval] = {}
    recs: list[FitRecord] = []
    for rec in records:
        subj = dict(template.subject)
        if rec.subject:
            subj.update({k: rec.subject[k] for k in ('mass_kg', 'height_m', 'posture')
                         if rec.subject.get(k) is not None})
        key = (subj['mass_kg'], subj['height_m'], subj['posture'])
        if key not in evals:
            evals[key] = ModelEval(template.family, subj, base, free_t, phi_start,
                                   template.name if opt.model_name is None else opt.model_name)
        recs.append(make_record(rec, evals[key], band, opt.channels, opt.objective,
                                opt.min_coherence, opt.min_averages, len(free_t),
                                opt.welch_kernel))
    ev0 = evals[next(iter(evals))]
    params = make_params(ev0, free_t, bnd, phi_start, opt.parametrization, notes)
    lo_u, hi_u = params.bounds()
    u0 = np.clip(params.to_u(phi_start), lo_u + 1e-9 * (hi_u - lo_u),
                 hi_u - 1e-9 * (hi_u - lo_u))
    m_res = 2 * sum(int(r.mask.sum()) for r in recs)
    if m_res <= params.nu:
        raise FitError(f'{m_res} residuals for {params.nu} parameters: band too narrow or '
                       'coherence too low to identify the model')
    prob = _Problem(template, opt, band, free_t, base, phi_start, recs, ev0, params, lo_u,
                    hi_u, u0, m_res, notes)
    if opt.objective == 'log' and opt.parametrization == 'log':
        prob.u0 = _scale_start(prob.fun, params, u0, lo_u, hi_u, m_res, template, notes)
    return prob


def _multistart(prob: _Problem) -> tuple[scipy.optimize.OptimizeResult, int, int]:
    """
    Run least_squares from the start and from jittered starts.

    Returns the best solution, the number of starts that ran and of function evaluations.
    """
    opt, u0, lo_u, hi_u = prob.opt, prob.u0, prob.lo_u, prob.hi_u
    n_starts = 1 if opt.starts == 'auto' else int(opt.starts)
    if n_starts < 1:
        raise ConfigError(f'starts={opt.starts!r} must be >= 1 or auto')
    rng = np.random.default_rng(opt.seed)
    best = None
    nfev = 0
    tried = 0
    k = 0
    while k < n_starts:
        if k == 0:
            ustart = u0
        else:
            ustart = u0 + rng.normal(0.0, 1.0, u0.size) * np.where(
                np.isfinite(hi_u - lo_u), np.minimum(1.0, 0.25 * (hi_u - lo_u)), 1.0)
            ustart = np.clip(ustart, lo_u + 1e-6 * (hi_u - lo_u), hi_u - 1e-6 * (hi_u - lo_u))
        try:
            sol = scipy.optimize.least_squares(
                prob.fun, ustart, jac=prob.jacobian if opt.jac == 'analytic' else '2-point',
                bounds=(lo_u, hi_u), method='trf',
                x_scale=1.0 if opt.parametrization == 'log' else 'jac', ftol=opt.tol,
                xtol=opt.tol, gtol=1e-2 * opt.tol, max_nfev=opt.max_nfev)
        except (ModelError, np.linalg.LinAlgError, ValueError) as err:
            if k == 0 and n_starts == 1:
                raise FitError(f'fit failed from the start values: {err}') from err
            k += 1
            if opt.progress is not None:
                opt.progress(k, n_starts)
            continue
        tried += 1
        nfev += int(sol.nfev)
        if best is None or sol.cost < best.cost:
            best = sol
        if opt.starts == 'auto' and k == 0 and opt.objective == 'log':
            chi = 2 * sol.cost / max(prob.m_res - prob.params.nu, 1)
            if chi > 2.0:
                n_starts = 5
        k += 1
        if opt.progress is not None:
            opt.progress(k, n_starts)
    if best is None:
        raise FitError('every start failed')
    return best, tried, nfev


def _result(prob: _Problem, sol: scipy.optimize.OptimizeResult, tried: int, nfev: int,
            data: FrfData | Sequence[FrfData]) -> IdentificationResult:
    """Build the result at the solution: standard errors, correlations, the fitted model."""
    opt, params, recs, free_t = prob.opt, prob.params, prob.recs, prob.free
    phi, dphi = params.to_phi(sol.x)
    r, jmat = residuals(recs, params, sol.x, opt.objective, jac=True)
    assert jmat is not None
    chi2_red = float(r @ r) / max(prob.m_res - params.nu, 1)
    # covariance in u
    kappa = max(rec.data.bin_correlation_factor for rec in recs) \
        if opt.objective == 'log' else 1.0
    scale = kappa * (max(1.0, chi2_red) if opt.objective == 'log' else chi2_red)
    cov_u, null_u = _covariance(jmat, sol.x, prob.lo_u, prob.hi_u)
    cov_u = cov_u * scale
    cov_phi = dphi @ np.where(np.isfinite(cov_u), cov_u, 0.0) @ dphi.T
    se = np.sqrt(np.maximum(np.diag(cov_phi), 0.0))
    infinite = (np.abs(dphi) @ null_u.astype(float)) > 0
    se = np.where(infinite, np.inf, se)
    with np.errstate(divide='ignore', invalid='ignore'):
        rel = se / np.abs(phi)
        dd = np.sqrt(np.diag(cov_phi))
        corr = cov_phi / np.outer(dd, dd)
    corr[infinite, :] = np.nan
    corr[:, infinite] = np.nan
    values = {n: float(v) for n, v in zip(free_t, phi)}
    thesis = thesis_value(recs, params, sol.x) if opt.objective == 'log' else float(r @ r)
    sources = tuple(rec.data.source for rec in recs) if opt.combine == 'joint' else tuple(
        d.source for d in ([data] if isinstance(data, FrfData) else data))
    fitted = _finalise_model(prob.ev0, prob.template, values, free_t, prob.band, sources,
                             opt.objective, opt.combine)
    result = IdentificationResult(
        model=fitted, family=prob.template.family, free=free_t, values=values,
        start={n: float(v) for n, v in zip(free_t, prob.phi_start)},
        standard_errors={n: float(v) for n, v in zip(free_t, se)},
        relative_se={n: float(v) for n, v in zip(free_t, rel)}, correlation=corr,
        undetermined=tuple(n for n, rs in zip(free_t, rel) if not rs <= opt.undetermined_rel_se),
        at_bound=_at_bound(params, sol.x, prob.lo_u, prob.hi_u),
        derived=_derived(prob.template, params, sol.x, cov_u), objective=opt.objective,
        combine=opt.combine, cost=float(sol.cost), chi2_per_residual=chi2_red,
        thesis_objective=float(thesis), n_residuals=prob.m_res,
        n_bins=sum(int(rec.f.size) for rec in recs), band_hz=prob.band,
        channels=tuple(dict.fromkeys(
            (rec.data.output_labels[p[0]], rec.data.input_labels[p[1]])
            for rec in recs for p in rec.pairs)),
        sources=sources, n_starts=tried, nfev=nfev, converged=bool(sol.status > 0),
        message=str(sol.message), elapsed_s=0.0, se_scale=float(math.sqrt(scale)),
        notes=prob.notes, cov_u=cov_u, _params=params, _u=sol.x.copy(), _ev=prob.ev0)
    prov = dict(fitted.provenance)
    prov['fit'] = result.fit_summary()
    result.model = dataclasses.replace(fitted, provenance=prov)
    return result


def _refit_determined(prob: _Problem, result: IdentificationResult,
                      data: FrfData | Sequence[FrfData], t0: float) -> IdentificationResult:
    """Second pass: the undetermined parameters fixed at their start, the others refitted."""
    template, free_t, opt = prob.template, prob.free, prob.opt
    undetermined = result.undetermined
    kept = [n for n in free_t if n not in undetermined]
    fixed = {n: float(v) for n, v in zip(free_t, prob.phi_start) if n in undetermined}
    tmpl2 = build_model(template.family, template.subject['mass_kg'],
                        template.subject['height_m'], template.subject['posture'],
                        {**prob.base, **fixed}, model_name=template.name)
    tmpl2 = dataclasses.replace(tmpl2, params={
        k: (dataclasses.replace(p, source=template.params[k].source + (
            ' (not determined by the data: kept)' if k in fixed else ''))
            if k in template.params else p) for k, p in tmpl2.params.items()})
    opt2 = dataclasses.replace(
        opt, free=kept, band_hz=prob.band, starts=1,
        start={n: result.values[n] for n in kept}, mass_kg=None, height_m=None,
        posture=None, refit_undetermined=False, progress=None, start_strategy='none')
    res2 = identify(tmpl2, data, opt2)
    return _merge_refit(result, res2, fixed, time.perf_counter() - t0)


def _mark_bounds(result: IdentificationResult) -> IdentificationResult:
    """
    Mark at-bound parameters: the bound, not the data, set their value.

    Said in each such parameter's model-file ``source`` (the file must not pass a bound off as
    an identified value).
    """
    sides = result.bound_sides()
    if not sides:
        return result
    params = dict(result.model.params)
    for name, side in sides.items():
        p = params.get(name)
        if p is None or 'at bound' in p.source:
            continue
        where = side['side'] if side['side'] != 'bound' else 'a'
        val = '' if side['bound'] is None else f" {side['bound']:.6g} {p.unit}"
        params[name] = dataclasses.replace(
            p, source=f'{p.source} (at bound: {where} bound{val} - set by the bound, not '
            'determined by the data)')
    result.model = dataclasses.replace(result.model, params=params)
    return result


def _scale_start(fun: Any, params: ParamMap, u0: FloatArray, lo: FloatArray, hi: FloatArray,
                 m_res: int, template: BiodynamicModel, notes: list[str]) -> FloatArray:
    """
    Rescue a hopeless start (chi2/residual > 100): grid over common log-scale factors.

    Stiffness-like and damping-like parameters are shifted together (factors 10^-6..10^6
    in decades, each group), keeping their ratios; the best grid point starts the fit.
    """
    def chi(u: FloatArray) -> float:
        try:
            r = fun(u)
        except (ModelError, np.linalg.LinAlgError):
            return math.inf
        return float(r @ r) / max(m_res, 1)

    base = chi(u0)
    if base <= 100.0:
        return u0
    groups = {'k': np.zeros(u0.size, bool), 'c': np.zeros(u0.size, bool)}
    j = 0
    for b in params.blocks:
        if b.kind == 'log':
            unit = template.params[b.names[0]].unit
            if unit in ('N/m', 'N m/rad'):
                groups['k'][j] = True
            elif unit in ('N s/m', 'N m s/rad'):
                groups['c'][j] = True
        j += 6 if b.kind == 'chol' else 1
    best_u, best = u0, base
    shifts = np.log(10.0) * np.arange(-6, 7)
    for dk in shifts:
        for dc in shifts:
            u = u0 + dk * groups['k'] + dc * groups['c']
            u = np.clip(u, lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
            val = chi(u)
            if val < best:
                best_u, best = u, val
    if best < base:
        notes.append(f'start rescaled (common factors on stiffness / damping): chi2/residual '
                     f'{base:.3g} -> {best:.3g} before the fit')
    return best_u


def _merge_refit(first: IdentificationResult, second: IdentificationResult,
                 fixed: Mapping[str, float], elapsed: float) -> IdentificationResult:
    """Second pass (undetermined parameters fixed at their start) reported over all free."""
    free = first.free
    idx = [free.index(n) for n in second.free]
    corr = np.full((len(free), len(free)), np.nan)
    corr[np.ix_(idx, idx)] = second.correlation
    values = {n: (fixed[n] if n in fixed else second.values[n]) for n in free}
    # SE of a kept parameter (issue 14): the second pass is conditional on the fixed values
    # (too small); its error is the first pass' (marginal over the undetermined ones) plus
    # the shift that fixing them caused
    se = {n: (first.standard_errors[n] if n in fixed else math.hypot(
        max(first.standard_errors[n], second.standard_errors[n]),
        second.values[n] - first.values[n])) for n in free}
    rel = {n: (first.relative_se[n] if n in fixed else
               se[n] / abs(values[n]) if values[n] else math.inf) for n in free}
    und = tuple(n for n in free if n in fixed or n in second.undetermined)
    notes = list(first.notes) + [
        f'not determined by the data, kept at their start values: {sorted(fixed)} '
        '(second pass fits the others)'] + [n for n in second.notes if n not in first.notes]
    out = dataclasses.replace(
        second, free=free, values=values, start=first.start, standard_errors=se,
        relative_se=rel, correlation=corr, undetermined=und,
        at_bound=tuple(n for n in second.at_bound), notes=notes,
        n_starts=first.n_starts + second.n_starts, nfev=first.nfev + second.nfev,
        elapsed_s=elapsed)
    fit = out.fit_summary()
    fit['elapsed_s'] = round(elapsed, 3)
    prov = dict(out.model.provenance)
    prov['fit'] = fit
    prov['free'] = list(free)
    out.model = dataclasses.replace(out.model, provenance=prov)
    return out


def _covariance(jmat: FloatArray, u: FloatArray, lo: FloatArray, hi: FloatArray
                ) -> tuple[FloatArray, NDArray[np.bool_]]:
    """(J^T J)^-1 by SVD; directions with no information are infinite (null mask per u)."""
    _, sv, vt = np.linalg.svd(jmat, full_matrices=False)
    tol = sv.max() * max(jmat.shape) * np.finfo(float).eps * 1e3 if sv.size else 0.0
    keep = sv > tol
    v = vt.T
    cov = (v[:, keep] / sv[keep] ** 2) @ v[:, keep].T
    null = np.abs(v[:, ~keep]).max(axis=1) > 1e-6 if np.any(~keep) else np.zeros(u.size, bool)
    return cov, null


def _at_bound(params: ParamMap, u: FloatArray, lo: FloatArray, hi: FloatArray
              ) -> tuple[str, ...]:
    out: list[str] = []
    j = 0
    span = hi - lo
    for b in params.blocks:
        n = 6 if b.kind == 'chol' else 1
        sl = slice(j, j + n)
        if np.any((u[sl] - lo[sl] < 1e-6 * span[sl]) | (hi[sl] - u[sl] < 1e-6 * span[sl])):
            out.extend(b.names)
        j += n
    return tuple(out)


def _derived(template: BiodynamicModel, params: ParamMap, u: FloatArray, cov_u: FloatArray
             ) -> dict[str, tuple[float, float]]:
    phi, _ = params.to_phi(u)
    vals = derived_quantities(template, dict(zip(params.free, phi)))
    if not vals:
        return {}
    keys = list(vals)
    grad = np.zeros((len(keys), u.size))
    for j in range(u.size):
        h = 1e-6
        up = u.copy()
        up[j] += h
        phj, _ = params.to_phi(up)
        vj = derived_quantities(template, dict(zip(params.free, phj)))
        grad[:, j] = [(vj[k] - vals[k]) / h for k in keys]
    cov = np.where(np.isfinite(cov_u), cov_u, 0.0)
    var = np.einsum('ku,uv,kv->k', grad, cov, grad)
    inf = ~np.all(np.isfinite(cov_u), axis=1)
    out = {}
    for i, k in enumerate(keys):
        sd = math.inf if np.any(np.abs(grad[i, inf]) > 0) else math.sqrt(max(var[i], 0.0))
        out[k] = (float(vals[k]), float(sd))
    return out


def _finalise_model(ev: ModelEval, template: BiodynamicModel, values: Mapping[str, float],
                    free: Sequence[str], band: tuple[float, float], sources: Sequence[str],
                    objective: str, combine: str) -> BiodynamicModel:
    import numpy
    import scipy

    import wbv_ros
    subject = ev.subject
    m = build_model(ev.family, subject['mass_kg'], subject['height_m'], subject['posture'],
                    {**ev.base, **{k: float(v) for k, v in values.items()}},
                    model_name=ev.model_name)
    src = (f'identified: wbv-ros identify from {len(sources)} recording(s), '
           f'{band[0]:g}-{band[1]:g} Hz')
    new_params: dict[str, Parameter] = {}
    for k, p in m.params.items():
        if k in values:
            new_params[k] = dataclasses.replace(p, source=src)
        elif k in template.params and not p.derived:
            new_params[k] = dataclasses.replace(p, source=template.params[k].source)
        else:
            new_params[k] = p
    prov = {
        'source': f'wbv_ros {wbv_ros.__version__} identify (core.identify)',
        'recordings': [str(s) for s in sources],
        'band_hz': [float(band[0]), float(band[1])],
        'free': list(free),
        'objective': objective,
        'combine': combine,
        'software': {'wbv_ros': wbv_ros.__version__, 'numpy': numpy.__version__,
                     'scipy': scipy.__version__},
        'notes': list(m.notes),
    }
    return dataclasses.replace(m, params=new_params, provenance=prov)
