# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model-mismatch diagnosis: locate where a re-fitted model fails, name the missing physics.

Pipeline (research/discrepancy.md section 3, reduced to what FRF data support):

1. **Re-fit** the nominal structure's own parameters (:func:`~wbv_ros.core.fit.identify`,
   then a polish on exactly the residual used below). Every later comparison is against this
   re-fitted model, never the nominal one, so wrong passive values alone are not "missing
   physics".
2. **Locate.** Residual ``r = ln(H_meas / H_model)`` (model smoothed by the Welch kernel), its
   real part (log magnitude) and imaginary part (phase) standardised by the noise of the H1
   estimate from coherence and averages (``FrfData.relative_variance``). Windowed sums of the
   standardised residual over 1...31 neighbouring bins, scaled by the exact variance of the
   sum under the Hann bin correlation (4/9 to the next bin, 1/36 to the one after), are tested
   against a Bonferroni threshold over every window, position, aspect, channel and record
   (alpha = 0.01): contiguous significant windows form a mismatch band. Across runs at
   different vibration magnitudes each run is re-fitted alone and the log of every parameter
   is regressed on the log magnitude ('level' aspect).
3. **Explain.** Each candidate effect is a physical element added to the structure (see
   :mod:`wbv_ros.core.diagnose.effects` and the options of the catalog) and fitted with the
   passive parameters free again. A candidate is accepted when all hold: the likelihood-ratio
   statistic ``(chi2_base - chi2_cand) / kappa`` (kappa: bin-correlation factor) gives a
   Holm-adjusted p < alpha over the candidates tried, ``Delta BIC >= 6``, and the held-out
   chi-square falls (2-fold: fit on one half of each recording's segments, score on the other,
   and back; or runs given as held out). The augmented model must then leave no significant
   band, otherwise the verdict is ``unexplained`` (partially explained). Candidates within
   ``Delta BIC < 2`` of the best are reported as not distinguishable, with the experiment that
   would separate them.

Public API::

    diagnose(model, records, *, halves=None, levels=None, band_hz=(0.5, 20), ...) -> Diagnosis
    Diagnosis.to_dict()          # the wbv_ros.diagnosis/1 document (DESIGN.md)
    LiveMonitor(model, band_hz, alpha, min_averages).update(frf) -> dict   # live node
    EFFECTS                      # effect ids

Sensor tilt, lever arm and cross-axis coupling are judged from the channels the model
predicts as zero (:mod:`wbv_ros.core.diagnose.cross`: a null test of the measured cross
spectrum, then the physics that explains it); the verdict names them when the coupled channels
are explained. Sensor latency (a whole IMU stream late) is the ``time_delay@sensor`` variant.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
import scipy.optimize
import scipy.stats

from wbv_ros.core.diagnose.cross import cross_evidence
from wbv_ros.core.diagnose.effects import add_hill_muscle, add_support_compliance, \
    add_wobbling_mass, body_mass_on_axis
from wbv_ros.core.errors import ConfigError, FitError, ModelError
from wbv_ros.core.fit.identify import identify, IdentifyOptions
from wbv_ros.core.fit.params import default_free, parameter_bounds, template_overrides
from wbv_ros.core.frf import bin_correlation, FrfData, kernel_grid
from wbv_ros.core.models import build_model, list_models
from wbv_ros.core.models.model import BiodynamicModel

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

SCHEMA = 'wbv_ros.diagnosis/1'
EFFECTS = ('none', 'unexplained', 'muscle', 'support_compliance', 'time_delay',
           'amplitude_softening', 'cross_axis_coupling', 'sensor_offset', 'wobbling_mass')
#: Family-wise error rate of the band scan and of the candidate tests.
ALPHA = 0.01
#: Minimum BIC gain of an accepted candidate, and the gap under which two are not told apart.
BIC_ACCEPT = 6.0
BIC_AMBIGUOUS = 2.0
_WINDOWS = (1, 3, 7, 15, 31)
#: Muscle inertia of the Hill candidate [kg m^2] (fixed: small against the head's, its
#: mode lies far above the band; the data do not determine it).
HILL_INERTIA = 1e-4
_STIFF_UNITS = ('N/m', 'N m/rad')
_DAMP_UNITS = ('N s/m', 'N m s/rad')
#: What separates two candidates that the data cannot tell apart.
_SEPARATE = {
    frozenset({'support_compliance', 'wobbling_mass'}):
        'an accelerometer on the support surface (board / cushion) under the body: a support '
        'compliance moves it, a wobbling mass does not',
    frozenset({'time_delay', 'muscle'}):
        'a relaxed / tensed muscle contrast (or EMG): a sensor delay does not change with '
        'muscle state',
    frozenset({'support_compliance', 'amplitude_softening'}):
        'runs at 3 or more vibration magnitudes with the same spectrum shape',
    frozenset({'wobbling_mass', 'amplitude_softening'}):
        'runs at 3 or more vibration magnitudes with the same spectrum shape',
    frozenset({'sensor_offset', 'wobbling_mass'}):
        'a second accelerometer on the same segment at a known distance',
    frozenset({'sensor_offset', 'support_compliance'}):
        'a second accelerometer on the same segment at a known distance',
    frozenset({'time_delay', 'sensor_offset'}):
        'a co-located reference accelerometer pair to measure channel skew',
    frozenset({'muscle', 'wobbling_mass'}):
        'a relaxed / tensed contrast with EMG at the same vibration: a muscle element '
        'changes with activation, a wobbling soft-tissue mass does not',
    frozenset({'muscle', 'support_compliance'}):
        'an accelerometer on the seat surface: a compliant support moves it, a muscle does '
        'not',
}
_DEFAULT_SEPARATE = 'a repeat with a second sensor on the affected segment'


# ---------------------------------------------------------------------------------- data


@dataclass
class _Rec:
    """One record prepared for the residual: selected bins, channels, noise."""

    data: FrfData
    level: float | None
    f: FloatArray                                  # selected bins [Hz]
    pairs: list[tuple[str, str]]                   # (output, input) labels
    hm: ComplexArray                               # (nf, npairs)
    sigma: FloatArray                              # (nf, npairs) std of log components
    mask: NDArray[np.bool_]                        # (nf, npairs)
    f_eval: FloatArray
    smooth: FloatArray                             # (nf, n_eval)
    kappa: float                                   # bin-correlation factor
    rho: tuple[float, ...]                         # bin correlation at lag 1, 2, ...
    nu: float = math.inf                           # dof of the noise estimate (t law)
    margin: FloatArray | None = None               # (nf, npairs, 2) bias bound (log units)

    @property
    def n(self) -> int:
        """Real residuals."""
        return 2 * int(self.mask.sum())


def _prepare(data: FrfData, level: float | None, pairs: Sequence[tuple[str, str]],
             band: tuple[float, float], min_coherence: float, resampled: bool = False
             ) -> _Rec:
    rows = np.flatnonzero((data.f >= band[0]) & (data.f <= band[1]) & (data.f > 0))
    if rows.size < 8:
        raise FitError(f'{data.source or "recording"}: only {rows.size} bins in '
                       f'{band[0]:g}-{band[1]:g} Hz')
    q_idx = [data.output_labels.index(o) for o, _ in pairs]
    p_idx = [data.input_labels.index(i) for _, i in pairs]
    hm = data.h[rows][:, q_idx, p_idx]
    coh = np.nan_to_num(data.coherence[rows][:, q_idx, p_idx], nan=0.0)
    var = data.relative_variance()[rows][:, q_idx, p_idx]
    mask = (np.isfinite(hm) & (np.abs(hm) > 0) & (coh >= min_coherence) & np.isfinite(var))
    f = data.f[rows]
    # The coherence formula's variance is itself estimated from few averages: the
    # standardised residual follows a t law with nu = 2 (n_eff - p) dof, variance
    # nu / (nu - 2) (inflated here; its tails enter the scan). The aligner's cubic
    # interpolation at the grid rate biases |H| and its phase by at most ``margin`` (an
    # equivalence margin of the scan, and uniform-bias variance margin^2 / 3 in the weights).
    nu = max(2.0 * (data.n_averages / data.overlap_factor - len(data.input_labels)), 4.5)
    margin = np.broadcast_to(interpolation_margin(f, _grid_rate(data))[:, None, :],
                             (f.size, len(pairs), 2)).copy() if resampled else \
        np.zeros((f.size, len(pairs), 2))
    sigma = np.sqrt(np.where(mask, var, 1.0) / 2.0 * nu / (nu - 2.0)
                    + (margin ** 2).max(axis=-1) / 3.0)
    kern = data.welch_kernel() if f.size > 1 else None
    if kern is not None:
        f_eval, smooth = kernel_grid(f, kern[0] * float(data.f[1] - data.f[0]), kern[1])
    else:
        f_eval, smooth = f.copy(), np.eye(f.size)
    rho = bin_correlation(data)
    return _Rec(data, level, f, list(pairs), np.where(mask, hm, 1.0), sigma, mask, f_eval,
                smooth, 1.0 + 2.0 * sum(r * r for r in rho), rho, nu, margin)


def _grid_rate(data: FrfData) -> float:
    """Sample rate of the common grid the spectra were computed on [Hz]."""
    if data.nperseg and data.f.size > 1:
        return float(data.f[1] - data.f[0]) * data.nperseg
    return 2.0 * float(data.f[-1])


def interpolation_margin(f_hz: FloatArray, fs: float, sync_s: float = 1e-4) -> FloatArray:
    """
    Bound of the bias of ln H from resampling each stream on the grid (cubic Lagrange on
    four samples at an unknown fractional offset; magnitude: one stream's worst attenuation,
    phase: twice the worst phase error) plus a residual clock-sync error ``sync_s`` [s]
    (phase). Returns (nf, 2): magnitude and phase margins (log units / rad).
    """
    mu = np.linspace(0.0, 1.0, 41)[:, None]
    w = 2.0 * np.pi * np.asarray(f_hz, float)[None, :] / fs
    wts = (-mu * (mu - 1) * (mu - 2) / 6, (mu + 1) * (mu - 1) * (mu - 2) / 2,
           -(mu + 1) * mu * (mu - 2) / 2, (mu + 1) * mu * (mu - 1) / 6)
    h = sum(wk * np.exp(1j * w * (k - mu)) for wk, k in zip(wts, (-1, 0, 1, 2)))
    lh = np.log(h)
    mag = np.abs(lh.real).max(axis=0)
    ph = 2.0 * np.abs(lh.imag).max(axis=0) + 2.0 * np.pi * np.asarray(f_hz, float) * sync_s
    return np.column_stack([mag, ph])


def _coupled_pairs(model: BiodynamicModel, data: FrfData, band: tuple[float, float],
                   min_coherence: float) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """(channels the model couples, coherent channels it does not)."""
    grid = np.geomspace(max(band[0], 1e-3), band[1], 60)
    hmod = np.abs(model.frequency_response(grid))
    rows = (data.f >= band[0]) & (data.f <= band[1]) & (data.f > 0)
    n_eff = max(data.n_averages / data.overlap_factor, 2.0)
    c_null = 1.0 - ALPHA ** (1.0 / max(n_eff - 1.0, 1.0))
    inside, outside = [], []
    for qi, out in enumerate(data.output_labels):
        for pi, inp in enumerate(data.input_labels):
            coh = np.nan_to_num(data.coherence[rows, qi, pi], nan=0.0)
            coupled = (out in model.output_labels and inp in model.input_labels
                       and np.max(hmod[model.output_labels.index(out),
                                       model.input_labels.index(inp)]) > 1e-8)
            if coupled:
                if np.mean(coh >= min_coherence) >= 0.25:
                    inside.append((out, inp))
            elif np.mean(coh >= max(c_null, min_coherence)) >= 0.25:
                outside.append((out, inp))
    return inside, outside


# ---------------------------------------------------------------------------------- structures
@dataclass(frozen=True)
class _Extra:
    """One parameter a candidate adds."""

    name: str
    unit: str
    lo: float
    hi: float
    log: bool
    description: str
    #: smallest |value| that counts as the effect (below: within the set-up's tolerance)
    floor: float = 0.0


#: Residual clock offset between IMU streams that a synchronised ROS set-up leaves [s]; a
#: stream latency below it is not named.
SYNC_TOLERANCE_S = 5e-4


@dataclass
class _Structure:
    """A model structure: nominal, or nominal + one candidate element."""

    effect: str
    label: str
    extras: tuple[_Extra, ...]
    build: Callable[[Mapping[str, float], float | None], BiodynamicModel]
    starts: list[dict[str, float]] = field(default_factory=lambda: [{}])
    what: str = ''
    cache_derivs: bool = True
    #: stream latencies: extra parameter -> body segment whose IMU stream it delays
    #: (everything that sensor measures, the rigid-body part included: H e^(-s T))
    latency: dict[str, str] = field(default_factory=dict)
    #: resampling nuisance: extra parameter -> body segment whose |H| it scales by
    #: ``exp(beta m(f))`` (m: the interpolation margin, |beta| <= 1)
    shape: dict[str, str] = field(default_factory=dict)

    def factor(self, vals: Mapping[str, float], rec: '_Rec') -> ComplexArray | None:
        """Per-bin, per-pair factor of the stream latencies and the resampling nuisance."""
        if not self.latency and not self.shape:
            return None
        s = 2j * np.pi * rec.f
        out = np.ones((rec.f.size, len(rec.pairs)), complex)
        for name, seg in self.latency.items():
            for ci, (o, _) in enumerate(rec.pairs):
                if o.split('.')[0] == seg:
                    out[:, ci] *= np.exp(-s * vals[name])
        if rec.margin is not None:
            for name, seg in self.shape.items():
                for ci, (o, _) in enumerate(rec.pairs):
                    if o.split('.')[0] == seg:
                        out[:, ci] *= np.exp(vals[name] * rec.margin[:, ci, 0])
        return out


class _Family:
    """Builds the nominal structure for given passive values (subject and options fixed)."""

    def __init__(self, template: BiodynamicModel) -> None:
        self.template = template
        self.family = template.family
        self.subject = dict(template.subject)
        self.base = template_overrides(template)
        self.name = template.name

    def build(self, values: Mapping[str, float], family: str | None = None,
              extra_overrides: Mapping[str, Any] | None = None) -> BiodynamicModel:
        ov = dict(self.base)
        ov.update({k: float(v) for k, v in values.items()})
        if extra_overrides:
            ov.update(extra_overrides)
        fam = family or self.family
        if fam != self.family:
            ov = {k: v for k, v in ov.items()
                  if k in build_model(fam, self.subject['mass_kg'], self.subject['height_m'],
                                      self.subject['posture']).params
                  or k in values or (extra_overrides and k in extra_overrides)}
        return build_model(fam, self.subject['mass_kg'], self.subject['height_m'],
                           self.subject['posture'], ov, model_name=self.name)


# ---------------------------------------------------------------------------------- fitting
@dataclass
class _Fit:
    structure: _Structure
    names: tuple[str, ...]
    log: NDArray[np.bool_]
    u: FloatArray
    values: dict[str, float]
    chi2: float
    n: int
    se: dict[str, float]
    residuals: list[FloatArray]          # per record (nf, npairs, 2) standardised, nan = unused
    ok: bool = True

    @property
    def n_params(self) -> int:
        return len(self.names)

    @property
    def chi2_red(self) -> float:
        return self.chi2 / max(self.n - self.n_params, 1)


def _smooth(rec: _Rec, h_eval: ComplexArray) -> ComplexArray:
    """Welch-kernel smoothing ``smooth @ h_eval`` along the first axis (sparse form)."""
    idx, wts = rec.__dict__.get('_sparse', (None, None))
    if idx is None:
        nnz = max(int((rec.smooth != 0).sum(axis=1).max()), 1)
        idx = np.zeros((rec.f.size, nnz), int)
        wts = np.zeros((rec.f.size, nnz))
        for k in range(rec.f.size):
            cols = np.flatnonzero(rec.smooth[k])
            idx[k, :cols.size] = cols
            wts[k, :cols.size] = rec.smooth[k, cols]
        rec.__dict__['_sparse'] = (idx, wts)
    w = wts.reshape(wts.shape + (1,) * (h_eval.ndim - 1))
    return np.sum(h_eval[idx] * w, axis=1)


def _same_maps(m0: BiodynamicModel, m1: BiodynamicModel) -> bool:
    """Same input / sensor maps, delay and muscle laws (only M, C, K may differ)."""
    return (m1.ndof == m0.ndof and np.array_equal(m1.b_input, m0.b_input)
            and np.array_equal(m1.s_q, m0.s_q) and np.array_equal(m1.s_u, m0.s_u)
            and m1.delay_s == m0.delay_s and len(m1.muscles) == len(m0.muscles)
            and all((a.k_a, a.c_m, a.p) == (b.k_a, b.c_m, b.p)
                    for a, b in zip(m1.muscles, m0.muscles)))


def _allpass(model: BiodynamicModel, s: ComplexArray) -> ComplexArray | None:
    """
    Phase factor of the stable realization of a muscle model (None for passive models).

    The thesis muscle law has right-half-plane poles; a real subject is a causal stable
    system, which is what the catalog realizes (``realization.allpass_realization``: same
    |H(jw)|, each RHP pole mirrored, +1 at 0 Hz). Measured data are compared with that.
    """
    if not model.muscles:
        return None
    poles = model._thesis_poles()
    out = np.ones_like(s)
    for a in poles:
        if a.real <= 0:
            continue
        if abs(a.imag) <= 1e-12 * max(1.0, abs(a)):
            out = out * (a.real - s) / (s + a.real)
        elif a.imag > 0:
            out = out * (s - a) / (s + np.conj(a)) * (s - np.conj(a)) / (s + a)
    return out


def _frequency_response(model: BiodynamicModel, f_hz: FloatArray) -> ComplexArray:
    """Exact response of the (realized) system: thesis form, muscle poles mirrored."""
    h = model.frequency_response(f_hz)
    ap = _allpass(model, 2j * np.pi * np.asarray(f_hz, float))
    if ap is not None:
        h = h * ap[None, None, :]     # the catalog realizes H ap (feed-through included)
    return h


def _model_response(model: BiodynamicModel, rec: _Rec) -> ComplexArray:
    h = _frequency_response(model, rec.f_eval)
    o_idx = [model.output_labels.index(o) for o, _ in rec.pairs]
    i_idx = [model.input_labels.index(i) for _, i in rec.pairs]
    return _smooth(rec, h[o_idx, i_idx, :].T)


def _record_residual(model: BiodynamicModel, rec: _Rec,
                     factor: ComplexArray | None = None) -> FloatArray:
    """Standardised (nf, npairs, 2) log residual, NaN where unused."""
    hs = _model_response(model, rec)
    if factor is not None:
        hs = hs * factor
    with np.errstate(divide='ignore', invalid='ignore'):
        lr = np.log(rec.hm / hs)
    z = np.stack([lr.real / rec.sigma, lr.imag / rec.sigma], axis=-1)
    z[~rec.mask] = np.nan
    return z


class _Objective:
    def __init__(self, structure: _Structure, recs: Sequence[_Rec], passive: Sequence[str],
                 template: BiodynamicModel) -> None:
        self.structure = structure
        self.recs = list(recs)
        self.names = tuple(passive) + tuple(e.name for e in structure.extras)
        lo, hi, log = [], [], []
        for n in passive:
            a, b = parameter_bounds(template, n)
            lo.append(math.log(a))
            hi.append(math.log(b))
            log.append(True)
        for e in structure.extras:
            lo.append(math.log(e.lo) if e.log else e.lo)
            hi.append(math.log(e.hi) if e.log else e.hi)
            log.append(e.log)
        self.lo = np.array(lo)
        self.hi = np.array(hi)
        self.log = np.array(log, bool)
        self.n = sum(r.n for r in self.recs)
        self._dcache: dict[tuple[Any, int], tuple[FloatArray, ...]] = {}

    def to_u(self, values: Mapping[str, float]) -> FloatArray:
        u = np.array([math.log(max(values[n], 1e-300)) if lg else float(values[n])
                      for n, lg in zip(self.names, self.log)])
        span = self.hi - self.lo
        return np.clip(u, self.lo + 1e-6 * span, self.hi - 1e-6 * span)

    def values(self, u: FloatArray) -> dict[str, float]:
        return {n: float(math.exp(x) if lg else x) for n, x, lg in zip(self.names, u, self.log)}

    def residual_list(self, u: FloatArray) -> list[FloatArray] | None:
        vals = self.values(u)
        out = []
        cache: dict[Any, BiodynamicModel] = {}
        try:
            for rec in self.recs:
                key = rec.level
                if key not in cache:
                    cache[key] = self.structure.build(vals, rec.level)
                out.append(_record_residual(cache[key], rec, self.structure.factor(vals, rec)))
        except (ModelError, np.linalg.LinAlgError, ValueError, ZeroDivisionError):
            return None
        return out

    def jac(self, u: FloatArray) -> FloatArray:  # noqa: C901
        """
        d residual / du: adjoint for parameters that act on M, C, K only, else differences.

        Around the current point each parameter is bumped once; when the bump leaves the
        input and sensor maps, the delay and the muscle laws unchanged, its M, C, K
        differences enter ``dH = -s^2 e^(-sT) Sq D^-1 dD D^-1 B`` (exact derivative of the
        linearised matrices), otherwise the record's response is recomputed.
        """
        vals = self.values(u)
        h_steps = np.where(self.log, 1e-6, 1e-6 * np.maximum(np.abs(u), 1e-2))
        blocks = []
        for rec in self.recs:
            try:
                m0 = self.structure.build(vals, rec.level)
            except (ModelError, np.linalg.LinAlgError, ValueError):
                return np.zeros((self.n, u.size))
            s = 2j * np.pi * rec.f_eval
            o_idx = [m0.output_labels.index(o) for o, _ in rec.pairs]
            i_idx = [m0.input_labels.index(i) for _, i in rec.pairs]
            dyn = m0.dynamic_stiffness(s)
            x = np.linalg.solve(dyn, np.broadcast_to(m0.b_input.astype(complex),
                                                     (s.size,) + m0.b_input.shape))
            yv = np.linalg.solve(np.transpose(dyn, (0, 2, 1)),
                                 np.broadcast_to(m0.s_q[o_idx].T.astype(complex),
                                                 (s.size, m0.ndof, len(o_idx))))
            xs = x[:, :, i_idx]                                  # (f, n, c)
            delay = np.exp(-s * m0.delay_s) if m0.delay_s > 0 else np.ones_like(s)
            ap = _allpass(m0, s)
            h_body = np.einsum('cn,fnc->fc', m0.s_q[o_idx], xs)
            h0 = h_body * (s * s * delay)[:, None] + m0.s_u[o_idx, i_idx][None, :]
            if ap is not None:
                h0 = h0 * ap[:, None]
            hs0 = _smooth(rec, h0)
            fac = self.structure.factor(vals, rec)
            if fac is not None:
                hs0 = hs0 * fac
            dz = np.zeros((rec.f.size, len(rec.pairs), u.size), complex)
            for j in range(u.size):
                seg = self.structure.latency.get(self.names[j])
                if seg is not None:
                    # r = ln H_meas - ln(H e^(-s T)): dr/dT = s on the sensor's channels
                    for ci, (o, _) in enumerate(rec.pairs):
                        if o.split('.')[0] == seg:
                            dz[:, ci, j] = 2j * np.pi * rec.f
                    continue
                seg = self.structure.shape.get(self.names[j])
                if seg is not None:
                    for ci, (o, _) in enumerate(rec.pairs):
                        if o.split('.')[0] == seg and rec.margin is not None:
                            dz[:, ci, j] = -rec.margin[:, ci, 0]
                    continue
                mats = self._dcache.get((rec.level, j)) if self.structure.cache_derivs \
                    else None
                m1 = None
                if m0.muscles:
                    mats = None
                if mats is None:
                    up = u.copy()
                    up[j] += h_steps[j]
                    try:
                        m1 = self.structure.build(self.values(up), rec.level)
                    except (ModelError, np.linalg.LinAlgError, ValueError):
                        continue
                    if _same_maps(m0, m1) and not m0.muscles:
                        mats = ((m1.mass - m0.mass) / h_steps[j],
                                (m1.damping - m0.damping) / h_steps[j],
                                (m1.stiffness - m0.stiffness) / h_steps[j])
                        if self.structure.cache_derivs and self.log[j]:
                            up[j] += h_steps[j]
                            m2 = self.structure.build(self.values(up), rec.level)
                            # affine in phi = exp(u): constant d/dphi, scaled by phi here
                            ph0 = math.exp(u[j])
                            ph1 = math.exp(u[j] + h_steps[j])
                            ph2 = math.exp(u[j] + 2 * h_steps[j])
                            ok = _same_maps(m0, m2)
                            for a0, a1, a2 in ((m0.mass, m1.mass, m2.mass),
                                               (m0.damping, m1.damping, m2.damping),
                                               (m0.stiffness, m1.stiffness, m2.stiffness)):
                                d1 = (a1 - a0) / (ph1 - ph0)
                                d2 = (a2 - a1) / (ph2 - ph1)
                                sc = max(np.abs(d1).max(), 1e-300)
                                ok = ok and np.abs(d1 - d2).max() <= 1e-5 * sc
                            if ok:
                                self._dcache[(rec.level, j)] = tuple(
                                    (a1 - a0) / (ph1 - ph0) for a0, a1 in (
                                        (m0.mass, m1.mass), (m0.damping, m1.damping),
                                        (m0.stiffness, m1.stiffness)))
                else:
                    ph = math.exp(u[j])
                    mats = tuple(a * ph for a in mats)
                if mats is not None:
                    dm, dc, dk = mats
                    tot = np.zeros((s.size, len(o_idx)), complex)
                    for mat, pw in ((dm, s * s), (dc, s), (dk, None)):
                        if not np.any(mat):
                            continue
                        t = np.sum(yv * (mat @ xs), axis=1)
                        tot += t if pw is None else t * pw[:, None]
                    dhs = _smooth(rec, -tot * (s * s * delay)[:, None])
                    if fac is not None:
                        dhs = dhs * fac
                else:
                    assert m1 is not None
                    h1 = _smooth(rec, _frequency_response(m1, rec.f_eval)[o_idx, i_idx, :].T)
                    if fac is not None:
                        h1 = h1 * self.structure.factor(self.values(up), rec)
                    dhs = (h1 - hs0) / h_steps[j]
                dz[:, :, j] = -dhs / hs0
            jr = np.concatenate([(dz.real / rec.sigma[:, :, None])[rec.mask],
                                 (dz.imag / rec.sigma[:, :, None])[rec.mask]], axis=0)
            blocks.append(jr)
        return np.concatenate(blocks, axis=0)

    def __call__(self, u: FloatArray) -> FloatArray:
        res = self.residual_list(u)
        if res is None:
            return np.full(self.n, 1e3)
        r = np.concatenate([np.concatenate([z[..., 0][rec.mask], z[..., 1][rec.mask]])
                            for z, rec in zip(res, self.recs)])
        return np.nan_to_num(r, nan=1e3, posinf=1e3, neginf=-1e3)


def _fit(structure: _Structure, recs: Sequence[_Rec], passive: Sequence[str],
         start: Mapping[str, float], template: BiodynamicModel,
         max_nfev: int = 200) -> _Fit:
    obj = _Objective(structure, recs, passive, template)
    # scipy's lsmr trust-region step needs a 2-D subspace: one parameter takes the exact one
    tr_solver = 'lsmr' if len(obj.names) > 1 else 'exact'
    best = None
    starts = structure.starts or [{}]
    for extra_start in starts:
        vals = {**start, **extra_start}
        for e in structure.extras:
            vals.setdefault(e.name, math.sqrt(e.lo * e.hi) if e.log else 0.5 * (e.lo + e.hi))
        u0 = obj.to_u(vals)
        try:
            sol = scipy.optimize.least_squares(
                obj, u0, jac=obj.jac, bounds=(obj.lo, obj.hi), method='trf', tr_solver=tr_solver,
                x_scale=1.0, ftol=1e-5, xtol=1e-6,
                max_nfev=max_nfev if len(starts) == 1 else max(20, max_nfev // 4))
        except (ValueError, np.linalg.LinAlgError):
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise FitError(f'{structure.label}: every start failed')
    sol = best
    if len(starts) > 1:
        sol = scipy.optimize.least_squares(
            obj, sol.x, jac=obj.jac, bounds=(obj.lo, obj.hi), method='trf', x_scale=1.0,
            tr_solver=tr_solver, ftol=1e-5, xtol=1e-6, max_nfev=max_nfev)
    r = sol.fun
    chi2 = float(r @ r)
    jm = np.asarray(sol.jac, float)
    kappa = max(rec.kappa for rec in recs)
    dof = max(obj.n - len(obj.names), 1)
    scale = kappa * max(1.0, chi2 / dof)
    try:
        _, sv, vt = np.linalg.svd(jm, full_matrices=False)
        keep = sv > sv.max() * 1e-10
        cov = (vt.T[:, keep] / sv[keep] ** 2) @ vt.T[:, keep].T * scale
        null = ~keep
        weak = (np.abs(vt[null]).max(axis=0) > 1e-3) if np.any(null) else np.zeros(
            len(obj.names), bool)
    except np.linalg.LinAlgError:
        cov = np.full((len(obj.names),) * 2, np.inf)
        weak = np.ones(len(obj.names), bool)
    vals = obj.values(sol.x)
    se = {}
    for i, (n, lg) in enumerate(zip(obj.names, obj.log)):
        sd = math.sqrt(max(cov[i, i], 0.0)) if math.isfinite(cov[i, i]) else math.inf
        if weak[i]:
            sd = math.inf
        se[n] = vals[n] * sd if lg else sd
    res = obj.residual_list(sol.x) or [np.full(rec.hm.shape + (2,), np.nan) for rec in recs]
    return _Fit(structure, obj.names, obj.log, sol.x, vals, chi2, obj.n, se, res)


def _score(structure: _Structure, recs: Sequence[_Rec], values: Mapping[str, float]) -> float:
    """chi-square of fixed parameter values on other records."""
    chi2 = 0.0
    cache: dict[Any, BiodynamicModel] = {}
    for rec in recs:
        if rec.level not in cache:
            cache[rec.level] = structure.build(values, rec.level)
        z = _record_residual(cache[rec.level], rec, structure.factor(values, rec))
        chi2 += float(np.nansum(z ** 2))
    return chi2


# ---------------------------------------------------------------------------------- locate
def _window_var(w: int, rho: Sequence[float]) -> float:
    tot = float(w)
    for lag, r in enumerate(rho, start=1):
        if lag >= w:
            break
        tot += 2.0 * (w - lag) * r
    return tot


def _scan(fit: _Fit, recs: Sequence[_Rec], alpha: float = ALPHA) -> list[dict[str, Any]]:
    """Significant contiguous bands of the standardised residual of a fit."""
    tests = []
    n_tests = 0
    for ri, (rec, z) in enumerate(zip(recs, fit.residuals)):
        for ci, (out, inp) in enumerate(rec.pairs):
            for ai, aspect in enumerate(('magnitude', 'phase')):
                zz = z[:, ci, ai]
                ok = np.isfinite(zz)
                idx = np.flatnonzero(ok)
                if idx.size < 3:
                    continue
                for w in _WINDOWS:
                    if w > idx.size:
                        break
                    n_tests += max(1, idx.size // w) if w > 1 else idx.size
                tests.append((ri, ci, out, inp, aspect, idx, zz[idx]))
    if not tests:
        return []
    zcrit = float(scipy.stats.norm.isf(alpha / (2.0 * max(n_tests, 1))))
    found = []
    for ri, ci, out, inp, aspect, idx, zz in tests:
        rec = recs[ri]
        sig = np.zeros(zz.size, bool)
        score = np.zeros(zz.size)
        ai = 0 if aspect == 'magnitude' else 1
        mz = (rec.margin[idx, ci, ai] / rec.sigma[idx, ci]) if rec.margin is not None \
            else np.zeros(zz.size)
        for w in _WINDOWS:
            if w > zz.size:
                break
            vw = math.sqrt(_window_var(w, rec.rho))
            c = np.convolve(zz, np.ones(w), mode='valid') / vw
            # a bias up to the margin is not a mismatch (equivalence margin)
            cm = np.convolve(mz, np.ones(w), mode='valid') / vw
            c = np.sign(c) * np.maximum(np.abs(c) - cm, 0.0)
            c = _t_to_normal(c, rec.nu, w * w / _window_var(w, rec.rho))
            hit = np.flatnonzero(np.abs(c) > zcrit)
            for h in hit:
                sig[h:h + w] = True
                score[h:h + w] = np.maximum(score[h:h + w], np.abs(c[h]))
        if not np.any(sig):
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], sig.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            sel = idx[a:b]
            lr = np.log(rec.hm[sel, ci] / _model_response_cached(fit, rec, ri)[sel, ci])
            part = lr.real if aspect == 'magnitude' else lr.imag
            # core of the band: around the largest smoothed deviation (in noise units)
            zs = np.convolve(zz[a:b], np.ones(3) / 3.0, mode='same') if b - a >= 3 \
                else zz[a:b]
            k = int(np.argmax(np.abs(zs)))
            lo_k = k
            while lo_k > 0 and abs(zs[lo_k - 1]) >= 0.5 * abs(zs[k]):
                lo_k -= 1
            hi_k = k
            while hi_k < zs.size - 1 and abs(zs[hi_k + 1]) >= 0.5 * abs(zs[k]):
                hi_k += 1
            core = part[lo_k:hi_k + 1]
            found.append({'output': out, 'input': inp,
                          'band_hz': [float(rec.f[sel[lo_k]]), float(rec.f[sel[hi_k]])],
                          'aspect': aspect, 'score': float(score[a:b].max()),
                          'recording': rec.data.source,
                          'extent_hz': [float(rec.f[sel[0]]), float(rec.f[sel[-1]])],
                          'mean_log_ratio' if aspect == 'magnitude' else 'mean_phase_rad':
                          float(np.mean(core)), 'threshold': zcrit})
    return found


def _t_to_normal(c: FloatArray, nu: float, w_eff: float) -> FloatArray:
    """
    Normal score of a (window sum of) unit-variance t residual(s): a sum of ``w_eff``
    independent t_nu terms is close to a t law with ``4 + (nu - 4) w_eff`` dof (same excess
    kurtosis); its tail probability mapped to the normal.
    """
    if not math.isfinite(nu):
        return c
    nu_w = 4.0 + (nu - 4.0) * max(w_eff, 1.0)
    t = c * math.sqrt(nu_w / (nu_w - 2.0))
    p = scipy.stats.t.sf(np.abs(t), nu_w)
    return np.sign(c) * scipy.stats.norm.isf(np.maximum(p, 1e-300))


def _model_response_cached(fit: _Fit, rec: _Rec, ri: int) -> ComplexArray:
    key = ('_h', ri)
    cache = fit.__dict__.setdefault('_hcache', {})
    if key not in cache:
        h = _model_response(fit.structure.build(fit.values, rec.level), rec)
        fac = fit.structure.factor(fit.values, rec)
        cache[key] = h if fac is None else h * fac
    return cache[key]


def _signature_bands(base: _Fit, cand: _Fit, recs: Sequence[_Rec]) -> list[dict[str, Any]]:
    """Where a candidate changes the model most, in noise units (its located signature)."""
    out = []
    for ri, rec in enumerate(recs):
        hb = _model_response_cached(base, rec, ri)
        hc = _model_response_cached(cand, rec, ri)
        d = np.log(hc / hb)
        for ci, (o, i) in enumerate(rec.pairs):
            for aspect, part in (('magnitude', d[:, ci].real), ('phase', d[:, ci].imag)):
                zz = np.where(rec.mask[:, ci], part / rec.sigma[:, ci], 0.0)
                lam = float(np.sum(zz ** 2) / rec.kappa)
                if lam < 4.0:
                    continue
                k = int(np.argmax(np.abs(zz)))
                thr = 0.5 * abs(zz[k])
                a = k
                while a > 0 and abs(zz[a - 1]) >= thr:
                    a -= 1
                b = k
                while b < zz.size - 1 and abs(zz[b + 1]) >= thr:
                    b += 1
                entry = {'output': o, 'input': i, 'band_hz': [float(rec.f[a]), float(rec.f[b])],
                         'aspect': aspect, 'score': math.sqrt(lam),
                         'recording': rec.data.source, 'located_by': 'candidate signature'}
                if aspect == 'magnitude':
                    entry['mean_log_ratio'] = float(-np.mean(part[a:b + 1]))
                else:
                    entry['mean_phase_rad'] = float(-np.mean(part[a:b + 1]))
                out.append(entry)
    out.sort(key=lambda m: -m['score'])
    return out[:4]


# ---------------------------------------------------------------------------------- result
@dataclass
class Diagnosis:
    """
    Outcome of :func:`diagnose`.

    Attributes
    ----------
    model : str
        Model name.
    effect : str
        Verdict effect id (``EFFECTS``).
    summary : str
        Plain words for an engineer.
    mismatches : list of dict
        Located mismatches (``output``, ``input``, ``band_hz`` [Hz], ``aspect``, ``score``
        in standard deviations; plus ``recording`` and the mean log ratio / phase).
    candidates : list of dict
        ``effect``, ``accepted``, ``params`` (value, se, unit), ``evidence``.
    fit : dict
        ``metric`` ('chi2_per_residual'), ``before`` (re-fitted nominal), ``after``
        (augmented), ``heldout_before``, ``heldout_after`` (None without held-out data),
        ``nominal`` (catalog values, before the re-fit).
    base_model, final_model : BiodynamicModel
        Re-fitted nominal structure and the accepted augmented model (the base when none).
    records : list of FrfData
        Recordings diagnosed.
    levels : list of float or None
        Vibration magnitudes of the records [m/s^2 rms].
    """

    model: str
    effect: str
    summary: str
    mismatches: list[dict[str, Any]]
    candidates: list[dict[str, Any]]
    fit: dict[str, Any]
    base_model: BiodynamicModel | None = None
    final_model: BiodynamicModel | None = None
    records: list[FrfData] = field(default_factory=list)
    levels: list[float] | None = None
    final_models_by_level: dict[Any, BiodynamicModel] = field(
        default_factory=dict, repr=False)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """The ``wbv_ros.diagnosis/1`` document (JSON types; inf/NaN as None)."""
        return _json({
            'schema': SCHEMA, 'model': self.model,
            'verdict': {'effect': self.effect, 'summary': self.summary},
            'mismatches': self.mismatches, 'candidates': self.candidates, 'fit': self.fit,
            'notes': self.notes,
        })


def _json(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    return obj


# ---------------------------------------------------------------------------------- candidates
def _candidates(fam: _Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]],
                levels: Sequence[float | None], streams: bool = True
                ) -> tuple[list[_Structure], list[dict]]:
    tmpl = fam.template
    out: list[_Structure] = []
    skipped: list[dict[str, Any]] = []

    def base_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({k: vals[k] for k in passive})

    # time delay
    d0 = float(tmpl.delay_s)

    def delay_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({k: vals[k] for k in passive},
                         extra_overrides={'delay_s': d0 + vals['delay_s']})

    out.append(_Structure(
        'time_delay', 'time_delay',
        (_Extra('delay_s', 's', 0.0, 0.2, False, 'time delay on the body response',
                SYNC_TOLERANCE_S),),
        delay_build, [{'delay_s': 0.005}, {'delay_s': 0.03}],
        'a time delay e^(-s Td) on the body response (neuromuscular or sensor)'))
    # stream latency of the body IMUs: everything a sensor measures is late
    segs = sorted({o.split('.')[0] for o, _ in pairs}) if streams else []
    if segs:
        lat = {f'latency_{g}_s': g for g in segs}
        out.append(_Structure(
            'time_delay', 'time_delay@sensor',
            tuple(_Extra(k, 's', -0.05, 0.1, False,
                         f'latency of the {g} IMU stream against the platform IMU',
                         SYNC_TOLERANCE_S) for k, g in lat.items()),
            base_build, [{k: 0.0 for k in lat}],
            'a latency of the body IMU stream(s): the whole measured response, rigid-body '
            'part included, arrives late (sensor or transport delay, not physiology)',
            latency=lat))

    # support compliance
    z_in = next((i for i in tmpl.input_labels if i.endswith('.z')), tmpl.input_labels[0])
    if not tmpl.muscles:
        m_body = body_mass_on_axis(tmpl, z_in)

        def support_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
            return add_support_compliance(base_build(vals, level), vals['support_m_kg'],
                                          vals['support_k'], vals['support_c'], z_in)

        starts = []
        for f_s in (6.0, 12.0):
            m_b = max(0.1 * m_body, 1.0)
            k = (m_b + m_body) * (2 * math.pi * f_s) ** 2
            starts.append({'support_m_kg': m_b, 'support_k': k,
                           'support_c': 2 * 0.3 * math.sqrt(k * (m_b + m_body))})
        out.append(_Structure(
            'support_compliance', 'support_compliance',
            (_Extra('support_m_kg', 'kg', max(0.02 * m_body, 0.2), max(m_body, 2.0), True,
                    'support mass (board + body mass not in the model)'),
             _Extra('support_k', 'N/m', 1e2, 1e8, True, 'support stiffness'),
             _Extra('support_c', 'N s/m', 1.0, 1e6, True, 'support damping')),
            support_build, starts,
            f'a compliant support (mass on a spring-damper) under the body along {z_in}'))
    else:
        skipped.append({'effect': 'support_compliance', 'reason': 'model has muscle elements'})

    # wobbling mass on each fitted output along an excited axis
    m_tot = body_mass_on_axis(tmpl, z_in) if z_in in tmpl.input_labels else 10.0
    seen = set()
    for out_lab, inp in pairs:
        if out_lab in seen or out_lab not in tmpl.output_labels:
            continue
        o = tmpl.output_labels.index(out_lab)
        if np.max(np.abs(tmpl.s_u[o])) < 0.5:
            continue
        seen.add(out_lab)

        def wob_build(vals: Mapping[str, float], level: float | None,
                      lab: str = out_lab) -> BiodynamicModel:
            return add_wobbling_mass(base_build(vals, level), lab, vals['wobble_m_kg'],
                                     vals['wobble_k'], vals['wobble_c'])

        mw = max(0.03 * m_tot, 0.1)
        starts = [{'wobble_m_kg': mw, 'wobble_k': mw * (2 * math.pi * fw) ** 2,
                   'wobble_c': 2 * 0.3 * mw * 2 * math.pi * fw} for fw in (4.0, 9.0)]
        out.append(_Structure(
            'wobbling_mass', f'wobbling_mass@{out_lab}',
            (_Extra('wobble_m_kg', 'kg', max(0.002 * m_tot, 0.01), max(0.3 * m_tot, 0.5),
                    True, f'wobbling mass at {out_lab}'),
             _Extra('wobble_k', 'N/m', 1.0, 1e7, True, 'wobbling-mass stiffness'),
             _Extra('wobble_c', 'N s/m', 0.01, 1e5, True, 'wobbling-mass damping')),
            wob_build, starts, f'a wobbling soft-tissue mass on the {out_lab} segment'))

    # sensor offset (lever arm) parameters of the catalog
    offs = [k for k, p in tmpl.params.items() if p.unit == 'm'
            and 'sensor offset' in p.description]
    offs = [k for k in offs if any(
        tmpl.params[k].description.startswith(o.split('.')[0]) for o, _ in pairs)] or offs
    if offs:
        def off_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
            return fam.build({**{k: vals[k] for k in passive},
                              **{k: tmpl.params[k].value + vals[k] for k in offs}})

        out.append(_Structure(
            'sensor_offset', 'sensor_offset',
            tuple(_Extra(k, 'm', -0.15, 0.15, False, tmpl.params[k].description)
                  for k in offs),
            off_build, [{k: 0.0 for k in offs}],
            'sensors away from the segment points the model reads (lever arm)'))
    else:
        skipped.append({'effect': 'sensor_offset',
                        'reason': f'{tmpl.family} has no sensor-offset parameter'})

    # amplitude softening across runs
    lv = [x for x in levels if x is not None and x > 0]
    if len(lv) >= 3 and len(set(np.round(lv, 6))) >= 2 and max(lv) / min(lv) >= 1.3 \
            and len(lv) == len(levels):
        a_ref = float(np.exp(np.mean(np.log(lv))))
        stiff = [k for k, p in tmpl.params.items() if not p.derived and p.unit in _STIFF_UNITS]
        damp = [k for k, p in tmpl.params.items() if not p.derived and p.unit in _DAMP_UNITS]

        def soft_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
            ratio = (level or a_ref) / a_ref
            cur = {k: tmpl.params[k].value for k in stiff + damp}
            cur.update({k: vals[k] for k in passive})
            fk = ratio ** (-vals['beta_k'])
            fc = ratio ** (-vals['beta_c'])
            return fam.build({k: v * (fk if k in stiff else fc) for k, v in cur.items()})

        out.append(_Structure(
            'amplitude_softening', 'amplitude_softening',
            (_Extra('beta_k', '1', -1.5, 1.5, False,
                    f'stiffness exponent: k = k0 (a / {a_ref:.3g} m/s^2)^-beta_k'),
             _Extra('beta_c', '1', -1.5, 1.5, False,
                    f'damping exponent: c = c0 (a / {a_ref:.3g} m/s^2)^-beta_c')),
            soft_build, [{'beta_k': 0.0, 'beta_c': 0.0}],
            'stiffness and damping that change with vibration magnitude',
            cache_derivs=False))
    else:
        skipped.append({'effect': 'amplitude_softening',
                        'reason': 'needs 3 or more runs at different vibration magnitudes '
                                  '(levels)'})

    # active muscle as a causal Hill-type network on the first joint (seated passive)
    if tmpl.family.endswith('_passive') and not tmpl.muscles:
        k0 = max((p.value for k, p in tmpl.params.items() if p.unit == 'N m/rad'
                  and not p.derived), default=10.0)
        c0 = max((p.value for k, p in tmpl.params.items() if p.unit == 'N m s/rad'
                  and not p.derived), default=0.5)

        def hill_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
            return add_hill_muscle(base_build(vals, level), 0, vals['hill_k_se'],
                                   vals['hill_c_ce'], vals['hill_k_pe'], HILL_INERTIA)

        out.append(_Structure(
            'muscle', 'muscle@hill',
            (_Extra('hill_k_se', 'N m/rad', 1e-2, 1e4, True, 'series elastic element'),
             _Extra('hill_c_ce', 'N m s/rad', 1e-3, 1e3, True, 'contractile damper'),
             _Extra('hill_k_pe', 'N m/rad', 1e-3, 1e4, True, 'parallel elastic element')),
            hill_build, [{'hill_k_se': 3 * k0, 'hill_c_ce': c0, 'hill_k_pe': 0.3 * k0},
                         {'hill_k_se': 10 * k0, 'hill_c_ce': 3 * c0, 'hill_k_pe': k0}],
            f'a Hill-type muscle on {tmpl.dof_labels[0]} (series elastic spring to a '
            'contractile damper parallel to a parallel elastic spring)'))
    # active muscle (seated passive structures), thesis form
    if tmpl.family.endswith('_passive') and tmpl.family.replace('_passive', '_muscle') \
            in list_models():
        mfam = tmpl.family.replace('_passive', '_muscle')
        mm = build_model(mfam, tmpl.subject['mass_kg'], tmpl.subject['height_m'],
                         tmpl.subject['posture'])
        mus = [k for k, p in mm.params.items() if k not in tmpl.params
               and p.unit in ('N m/rad', 'N m s/rad', 's^2')]
        if mus:
            def mus_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
                return fam.build({**{k: vals[k] for k in passive},
                                  **{k: vals[k] for k in mus}}, family=mfam)

            ext = []
            for k in mus:
                lo, hi = {'N m/rad': (1e-3, 1e5), 'N m s/rad': (1e-4, 1e4),
                          's^2': (1e-7, 1e-1)}[mm.params[k].unit]
                ext.append(_Extra(k, mm.params[k].unit, lo, hi, True,
                                  mm.params[k].description))
            out.append(_Structure(
                'muscle', 'muscle', tuple(ext), mus_build,
                [{k: min(max(mm.params[k].value, e.lo * 1.01), e.hi / 1.01)
                  for k, e in zip(mus, ext)}],
                'an active muscle element (thesis muscle law) on the joint'))
    else:
        skipped.append({'effect': 'muscle',
                        'reason': f'no muscle realization of {tmpl.family} in the catalog'})
    return out, skipped


# ---------------------------------------------------------------------------------- diagnose
def diagnose(model: str | BiodynamicModel, records: FrfData | Sequence[FrfData], *,
             halves: Sequence[tuple[FrfData, FrfData]] | None = None,
             heldout: Sequence[FrfData] | None = None,
             levels: Sequence[float] | None = None, band_hz: Sequence[float] = (0.5, 20.0),
             effects: Sequence[str] | None = None, refit: bool = True,
             min_coherence: float = 0.3, alpha: float = ALPHA,
             mass_kg: float | None = None, height_m: float | None = None,
             posture: str | None = None, seed: int = 0, resampled: bool = False,
             progress: Callable[[int, int], None] | None = None) -> Diagnosis:
    """
    Diagnose what a (re-fitted) model structure misses in recordings.

    Parameters
    ----------
    model : str or BiodynamicModel
        Catalog name (built for ``mass_kg``/``height_m``/``posture``) or a model (file).
    records : FrfData or sequence of FrfData
        Recordings (e.g. runs at different vibration magnitudes); fitted jointly.
    halves : sequence of (FrfData, FrfData), optional
        Two disjoint halves of each record (same order): the 2-fold held-out check
        (:func:`~wbv_ros.core.frf.frf_with_halves`).
    heldout : sequence of FrfData, optional
        Recordings not used in the fit (their ``levels`` are then not known: only for
        level-independent structures). Used when ``halves`` is None.
    levels : sequence of float, optional
        Vibration magnitude of each record [m/s^2 rms], for the level aspect and
        ``amplitude_softening``.
    band_hz : (lo, hi)
        Band [Hz].
    effects : sequence of str, optional
        Candidate effects to try (default all that apply).
    refit : bool
        Re-fit the structure's own parameters first (default; False diagnoses the model as
        given).
    min_coherence : float
        Bins below this coherence are not used.
    alpha : float
        Family-wise error rate of the band scan and of the candidate tests.
    seed : int
        Seed of the identification's multi-start.
    progress : callable, optional
        Called as ``progress(done, total)`` around each candidate fit (a progress bar).
    resampled : bool
        The spectra come from streams resampled onto a common grid (bags: the aligner's
        cubic interpolation at each stream's own clock): its bias bound is an equivalence
        margin of the mismatch scan (:func:`interpolation_margin`).

    Returns
    -------
    Diagnosis

    Raises
    ------
    FitError
        The recordings cannot support a diagnosis (no common channel, too short).
    ConfigError
        Bad arguments (lengths of ``levels`` / ``halves``, unknown effect).
    """
    band = (float(band_hz[0]), float(band_hz[1]))
    if not 0.0 <= band[0] < band[1]:
        raise ConfigError(f'band_hz={list(band)} must be lo < hi')
    recs_in = [records] if isinstance(records, FrfData) else list(records)
    if not recs_in:
        raise FitError('no recordings to diagnose')
    if levels is not None and len(levels) != len(recs_in):
        raise ConfigError(f'{len(levels)} levels for {len(recs_in)} recordings')
    if halves is not None and len(halves) != len(recs_in):
        raise ConfigError(f'{len(halves)} halves for {len(recs_in)} recordings')
    if effects is not None:
        bad = [e for e in effects if e not in EFFECTS]
        if bad:
            raise ConfigError(f'unknown effect {bad[0]!r}; effects: {list(EFFECTS[2:])}')
    template = model if isinstance(model, BiodynamicModel) else build_model(
        model, mass_kg, height_m, posture)
    lv: list[float | None] = list(levels) if levels is not None else [None] * len(recs_in)
    notes: list[str] = []

    # channels
    pairs: list[tuple[str, str]] = []
    for rec in recs_in:
        inside, outside = _coupled_pairs(template, rec, band, min_coherence)
        pairs += [p for p in inside if p not in pairs]
    if not pairs:
        raise FitError(f'no channel of the recordings is coupled in {template.family} with '
                       f'coherence >= {min_coherence:g}')
    for rec in recs_in:
        pairs = [p for p in pairs if p[0] in rec.output_labels and p[1] in rec.input_labels]

    def prep(data: Sequence[FrfData], lvls: Sequence[float | None]) -> list[_Rec]:
        return [_prepare(d, lev, pairs, band, min_coherence, resampled)
                for d, lev in zip(data, lvls)]

    recs = prep(recs_in, lv)

    # 1. re-fit the nominal structure
    nominal = _Structure('none', 'nominal', (), lambda v, lev: template)
    nominal_chi2 = _score(nominal, recs, {}) / max(sum(r.n for r in recs), 1)
    nominal_template = template
    if refit:
        template, passive = _refit_nominal(template, recs_in, recs, band, pairs,
                                           min_coherence, seed, notes)
        # log-parametrised re-fits: signed entries (off-diagonal joint matrices) stay fixed
        passive = [n for n in passive if template.params[n].value > 0]
    else:
        passive = []
    fam = _Family(template)
    start = {k: template.params[k].value for k in passive}
    base_struct = _Structure('none', 'nominal (re-fitted)', (),
                             lambda v, lev: fam.build({k: v[k] for k in passive}))
    if resampled:
        # separate sensor clocks: the base may shift each body stream within the clock-sync
        # tolerance (a nuisance), so that a within-tolerance offset is never 'physics'
        # and scale |H| within the aligner's interpolation margin (the grid resampling of
        # each stream at its own clock phase)
        segs = sorted({o.split('.')[0] for o, _ in pairs})
        lat = {f'sync_{g}_s': g for g in segs}
        shp = {f'resample_{g}': g for g in segs}
        base_struct = _Structure(
            'none', 'nominal (re-fitted, clock-sync and resampling tolerance)',
            tuple(_Extra(k, 's', -SYNC_TOLERANCE_S, SYNC_TOLERANCE_S, False,
                         f'{g} stream offset within the clock-sync tolerance')
                  for k, g in lat.items())
            + tuple(_Extra(k, '1', -1.0, 1.0, False,
                           f'{g} |H| within the resampling margin') for k, g in shp.items()),
            base_struct.build, [{**{k: 0.0 for k in lat}, **{k: 0.0 for k in shp}}],
            latency=lat, shape=shp)
    base = _fit(base_struct, recs, passive, start, template) if passive else _Fit(
        base_struct, (), np.zeros(0, bool), np.zeros(0), {}, _score(base_struct, recs, {}),
        sum(r.n for r in recs), {}, [_record_residual(template, r) for r in recs])
    start = {k: base.values[k] for k in passive}
    nominal_start = {k: nominal_template.params[k].value for k in passive
                     if k in nominal_template.params}
    if len(nominal_start) != len(passive):
        nominal_start = {}

    # 2. locate
    mismatches = _scan(base, recs, alpha)
    kappa = max(r.kappa for r in recs)
    nu = min(r.nu for r in recs)
    var_z2 = 2.0 if not math.isfinite(nu) else (2.0 * nu - 2.0) / (nu - 4.0)   # t law
    glob_z = (base.chi2 - (base.n - base.n_params)) / math.sqrt(var_z2 * base.n * kappa)
    level_mm, level_info = _level_trend(base_struct, recs, passive, start, template, alpha) \
        if sum(x is not None for x in lv) >= 3 and len(recs) >= 3 else ([], None)
    mismatches += level_mm
    cross_mm, cross_cands, cross_notes = cross_evidence(
        nominal_template, recs_in, band, alpha, kappa,
        fam.build({k: base.values[k] for k in passive}), min_coherence, halves)
    notes += cross_notes

    # 3. explain
    # a stream latency needs separately clocked streams (resampled bags)
    structs, skipped = _candidates(fam, passive, pairs, lv, resampled)
    if effects is not None:
        structs = [s for s in structs if s.effect in effects]
    # the same candidates on the nominal values of the parameters the re-fit does not free:
    # a poor base fit has pushed them to absorb part of the effect
    nominal_structs: dict[str, _Structure] = {}
    if refit and base.chi2_red > 2.0 and nominal_start:
        nominal_structs = {s.label: s for s in _candidates(
            _Family(nominal_template), passive, pairs, lv, resampled)[0]}
    n_eff = base.n / kappa
    cands: list[dict[str, Any]] = []
    fits: dict[str, _Fit] = {}
    for n_done, st in enumerate(structs):
        if progress is not None:
            progress(n_done, len(structs))
        try:
            fc = _fit(st, recs, passive, start, template)
            if base.chi2_red > 2.0 and nominal_start:
                # a poor base fit distorts the passive values: also start from the nominal
                alt = _fit(st, recs, passive, nominal_start, template)
                if alt.chi2 < fc.chi2:
                    fc = alt
                if st.label in nominal_structs:
                    alt = _fit(nominal_structs[st.label], recs, passive, nominal_start,
                               nominal_template)
                    if alt.chi2 < fc.chi2:
                        fc = alt
        except FitError as err:
            cands.append({'effect': st.effect, 'accepted': False, 'params': {},
                          'evidence': {'variant': st.label, 'error': str(err)}})
            continue
        fits[st.label] = fc
        q = len(st.extras)
        scale = max(1.0, fc.chi2_red)
        lr = max(base.chi2 - fc.chi2, 0.0) / (kappa * scale)
        p = float(scipy.stats.chi2.sf(lr, q))
        d_bic = lr - q * math.log(max(n_eff, 2.0))
        d_aic = lr - 2.0 * q
        cands.append({
            'effect': st.effect, 'accepted': False,
            'params': {e.name: {'value': fc.values[e.name], 'se': fc.se[e.name],
                                'unit': e.unit, 'description': e.description}
                       for e in st.extras},
            'evidence': {'variant': st.label, 'what': st.what, 'n_params': q,
                         'lrt_statistic': lr, 'p_value': p, 'delta_aic': d_aic,
                         'delta_bic': d_bic, 'chi2_per_residual': fc.chi2_red}})
    if progress is not None:
        progress(len(structs), len(structs))
    # Holm over the candidates tried
    order = sorted(range(len(cands)), key=lambda k: cands[k]['evidence'].get('p_value', 1.0))
    m = len(order)
    running = 0.0
    for rank, k in enumerate(order):
        p = cands[k]['evidence'].get('p_value', 1.0)
        running = max(running, min(1.0, (m - rank) * p))
        cands[k]['evidence']['p_holm'] = running
    floors = {st.label: {e.name: e.floor for e in st.extras if e.floor > 0} for st in structs}
    for c in cands:
        fl = floors.get(c['evidence'].get('variant'), {})
        if fl and c['evidence'].get('p_holm', 1.0) < alpha and all(
                abs(c['params'][k]['value']) < v for k, v in fl.items()):
            c['evidence']['p_holm_before_floor'] = c['evidence']['p_holm']
            c['evidence']['p_holm'] = 1.0
            c['evidence']['below_floor'] = fl
    prelim = [c for c in cands if c['evidence'].get('p_holm', 1.0) < alpha
              and c['evidence'].get('delta_bic', -1.0) >= BIC_ACCEPT]
    prelim.sort(key=lambda c: -c['evidence']['delta_bic'])
    for c in cands:
        if c not in prelim and 'p_holm' in c['evidence']:
            c['evidence']['rejected_because'] = (
                'every parameter within the set-up tolerance '
                f"{c['evidence']['below_floor']}" if 'below_floor' in c['evidence'] else
                'not significant after Holm correction' if c['evidence']['p_holm'] >= alpha
                else f'Delta BIC below {BIC_ACCEPT:g}')
    ho_base = None
    if prelim and (halves is not None or heldout):
        ho_base = _heldout(base_struct, passive, start, template, recs, halves, heldout,
                           pairs, band, min_coherence, lv)
    accepted: list[dict[str, Any]] = []
    n_checked = 0
    for c in prelim:
        if accepted and c['evidence']['delta_bic'] < accepted[0]['evidence']['delta_bic'] \
                - BIC_AMBIGUOUS:
            c['evidence']['rejected_because'] = (
                f"explains less than {accepted[0]['effect']} (Delta BIC "
                f"{c['evidence']['delta_bic']:.1f} vs {accepted[0]['evidence']['delta_bic']:.1f})")
            continue
        if n_checked >= 3:
            c['evidence']['rejected_because'] = 'not checked on held-out data (3 already)'
            continue
        st = fits[c['evidence']['variant']].structure
        c['evidence']['heldout'] = None
        if ho_base is not None:
            n_checked += 1
            ho = _heldout(st, passive, {**start, **fits[st.label].values}, template, recs,
                          halves, heldout, pairs, band, min_coherence, lv)
            c['evidence']['heldout'] = {'chi2_per_residual_before': ho_base[0] / ho_base[1],
                                        'chi2_per_residual_after': ho[0] / ho[1],
                                        'n_residuals': ho[1]}
            if not ho[0] < ho_base[0]:
                c['evidence']['rejected_because'] = 'no improvement on held-out data'
                continue
        accepted.append(c)
    for c in accepted:
        c['accepted'] = True
    cands += cross_cands
    for s in skipped:
        cands.append({'effect': s['effect'], 'accepted': False, 'params': {},
                      'evidence': {'applicable': False, 'reason': s['reason']}})

    # 4. decide
    best = accepted[0] if accepted else None
    best_fit = fits[best['evidence']['variant']] if best else base
    post_mm: list[dict[str, Any]] = []
    if best is not None:
        post_mm = _scan(best_fit, recs, alpha)
        if post_mm and refit:
            # the base re-fit was distorted by the effect itself (few parameters came out
            # determined): the named element with every passive parameter free again
            wide = _wide_refit(best_fit.structure.label, nominal_template, pairs, lv, recs,
                               {**best_fit.values}, passive)
            if wide is not None and wide.chi2 < best_fit.chi2:
                post_wide = _scan(wide, recs, alpha)
                if len(post_wide) < len(post_mm):
                    best_fit, post_mm = wide, post_wide
                    fits[best['evidence']['variant']] = wide
                    best['params'] = {e.name: {'value': wide.values[e.name],
                                               'se': wide.se[e.name], 'unit': e.unit,
                                               'description': e.description}
                                      for e in wide.structure.extras}
                    best['evidence']['passive_refit'] = 'all default free parameters'
        best['evidence']['remaining_mismatches'] = len(post_mm)
    ambiguous = [c for c in accepted[1:] if c['effect'] != best['effect']
                 and best['evidence']['delta_bic'] - c['evidence']['delta_bic']
                 < BIC_AMBIGUOUS] if best else []
    glob_bad = glob_z > 4.0
    if best is not None and not post_mm:
        effect = best['effect']
        if not mismatches:
            mismatches = _signature_bands(base, best_fit, recs)
    elif best is not None:
        effect = 'unexplained'
        best['accepted'] = False
        best['evidence']['rejected_because'] = 'leaves significant mismatch bands'
        for c in accepted:
            c['accepted'] = False
        ambiguous = []
    elif mismatches or glob_bad:
        effect = 'unexplained'
    else:
        effect = 'none'
    cross_best = next((c for c in cross_cands if c['accepted']), None)
    coupled_too = False
    if effect == 'none' and cross_best is not None:
        effect = cross_best['effect']
    elif effect == 'unexplained' and cross_best is not None and \
            cross_best['evidence'].get('explained_by') == 'own dynamics':
        # a coupling with its own dynamics (asymmetric contact) also changes the direct
        # channels: the cross channel names it, the coupled channels cannot be re-fitted
        effect = 'cross_axis_coupling'
        coupled_too = True
        best = None
        best_fit = base
        ambiguous = []
    mismatches = mismatches + cross_mm
    final_fit = best_fit if effect not in ('none', 'unexplained') else base
    ho_after = None
    ho_before = None if ho_base is None else ho_base[0] / ho_base[1]
    if best is not None and best['evidence'].get('heldout'):
        ho_after = best['evidence']['heldout']['chi2_per_residual_after'] if \
            effect == best['effect'] else ho_before
    fit = {'metric': 'chi2_per_residual', 'before': base.chi2_red, 'after': final_fit.chi2_red,
           'heldout_before': ho_before, 'heldout_after': ho_after if ho_before is not None
           else None, 'nominal': nominal_chi2, 'global_adequacy_z': glob_z,
           'n_residuals': base.n}
    if ho_before is not None and ho_after is None:
        fit['heldout_after'] = ho_before
    summary = _summary(template, effect, best, ambiguous, mismatches, fit, level_info,
                       base, final_fit, post_mm, cross_best)
    if coupled_too:
        summary = (f'The channels {template.family} couples deviate beyond what a re-fit or a '
                   'library element explains, and a channel it predicts as zero responds: '
                   + _lower_first(summary.split('. ', 1)[-1].lstrip())
                   + ' The same coupling changes the direct channels (the model structure '
                   'lacks the coupled fore-aft and vertical motion).')
    final_models = {}
    for rec in recs:
        if rec.level not in final_models:
            final_models[rec.level] = final_fit.structure.build(final_fit.values, rec.level)
    base_model = fam.build({k: base.values[k] for k in passive})
    cands.sort(key=lambda c: (not c['accepted'], -(c['evidence'].get('delta_bic') or -1e9)))
    if ambiguous:
        notes.append('not distinguishable with these data: ' + ', '.join(
            c['effect'] for c in [best] + ambiguous))
    return Diagnosis(template.name, effect, summary, mismatches, cands, fit, base_model,
                     final_models[recs[0].level], list(recs_in), None if levels is None
                     else [float(x) for x in levels], final_models, notes)


def _wide_refit(label: str, nominal: BiodynamicModel, pairs: Sequence[tuple[str, str]],
                lv: Sequence[float | None], recs: Sequence[_Rec], start: Mapping[str, float],
                passive: Sequence[str]) -> _Fit | None:
    """A candidate (by label) on the nominal structure with every default free passive
    parameter re-fitted (None when that adds nothing or fails)."""
    wide = [n for n in default_free(nominal) if nominal.params[n].value > 0]
    if not set(wide) - set(passive):
        return None
    structs = {st.label: st for st in _candidates(_Family(nominal), wide, pairs, lv)[0]}
    st = structs.get(label)
    if st is None:
        return None
    vals = {k: nominal.params[k].value for k in wide}
    vals.update({e.name: start[e.name] for e in st.extras if e.name in start})
    try:
        return _fit(dataclasses.replace(st, starts=[{}]), recs, wide, vals, nominal,
                    max_nfev=100)
    except FitError:
        return None


def _refit_nominal(template: BiodynamicModel, data: Sequence[FrfData], recs: Sequence[_Rec],
                   band: tuple[float, float], pairs: Sequence[tuple[str, str]],
                   min_coherence: float, seed: int, notes: list[str]
                   ) -> tuple[BiodynamicModel, list[str]]:
    """
    Re-fit the structure's own parameters; return the re-fitted template and the
    parameters the data determine (the passive set every candidate re-fits).

    :func:`identify` first; when it gives up (e.g. a delay the structure cannot follow makes
    every standard error huge), a plain fit of the default free parameters on the diagnosis
    residual, keeping those with a relative standard error below 0.5.
    """
    try:
        idr = identify(template, list(data), IdentifyOptions(
            band_hz=band, channels=list(pairs), min_coherence=min_coherence, seed=seed,
            starts=1))
        passive = [n for n in idr.free if n not in idr.undetermined]
        out = dataclasses.replace(idr.model, name=template.name)
        notes.append(f'nominal structure re-fitted by identify: {len(passive)} of '
                     f'{len(idr.free)} parameters determined ({", ".join(passive)})')
        return out, passive
    except FitError as err:
        notes.append(f'identify gave up ({err}); re-fitted on the diagnosis residual')
    fam = _Family(template)
    free = [n for n in default_free(template) if template.params[n].value > 0]
    for _ in range(2):
        st = _Structure('none', 'nominal', (),
                        lambda v, lev, fr=tuple(free): fam.build({k: v[k] for k in fr}))
        f = _fit(st, recs, free, {k: template.params[k].value for k in free}, template)
        kappa = max(r.kappa for r in recs)
        scale = math.sqrt(kappa * max(1.0, f.chi2_red))
        keep = [n for n in free if f.se[n] / scale * math.sqrt(kappa) / f.values[n] < 0.5]
        if len(keep) == len(free) or not keep:
            break
        free = keep
    out = fam.build({k: f.values[k] for k in free})
    notes.append(f'{len(free)} parameters re-fitted ({", ".join(free)})')
    return out, free


def _heldout(st: _Structure, passive: Sequence[str], start: Mapping[str, float],
             template: BiodynamicModel, recs: Sequence[_Rec],
             halves: Sequence[tuple[FrfData, FrfData]] | None,
             heldout: Sequence[FrfData] | None, pairs: Sequence[tuple[str, str]],
             band: tuple[float, float], min_coherence: float,
             lv: Sequence[float | None]) -> tuple[float, int]:
    """Held-out chi-square and residual count (2-fold over halves, or on held-out runs)."""
    if halves is not None:
        rs = bool(recs and recs[0].margin is not None and np.any(recs[0].margin))
        a = [_prepare(h[0], lev, pairs, band, min_coherence, rs) for h, lev in zip(halves, lv)]
        b = [_prepare(h[1], lev, pairs, band, min_coherence, rs) for h, lev in zip(halves, lv)]
        chi2, n = 0.0, 0
        for train, test in ((a, b), (b, a)):
            names = list(passive) + [e.name for e in st.extras]
            f = _fit(dataclasses.replace(st, starts=[{}]), train, passive,
                     {k: start[k] for k in names if k in start}, template, max_nfev=60)
            chi2 += _score(st, test, f.values)
            n += sum(r.n for r in test)
        return chi2, n
    assert heldout is not None
    rs = bool(recs and recs[0].margin is not None and np.any(recs[0].margin))
    test = [_prepare(h, None, pairs, band, min_coherence, rs) for h in heldout]
    return _score(st, test, dict(start)), sum(r.n for r in test)


def _level_trend(st: _Structure, recs: Sequence[_Rec], passive: Sequence[str],
                 start: Mapping[str, float], template: BiodynamicModel, alpha: float
                 ) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """Per-run re-fits: does a parameter trend with vibration magnitude?"""
    runs = [r for r in recs if r.level is not None]
    lev = np.log([r.level for r in runs])
    if np.ptp(lev) < math.log(1.3) or not passive:
        return [], None
    per = []
    for r in runs:
        f = _fit(dataclasses.replace(st, starts=[{}]), [r], passive, start, template,
                 max_nfev=60)
        per.append(f)
    out = []
    info: dict[str, Any] = {'levels': [r.level for r in runs], 'parameters': {}}
    zcrit = float(scipy.stats.norm.isf(alpha / (2.0 * len(passive))))
    best = None
    for n in passive:
        y = np.log([f.values[n] for f in per])
        se = np.array([f.se[n] / f.values[n] for f in per])
        if not np.all(np.isfinite(se)) or np.any(se <= 0):
            continue
        w = 1.0 / se ** 2
        xm = np.sum(w * lev) / w.sum()
        sxx = np.sum(w * (lev - xm) ** 2)
        if sxx <= 0:
            continue
        slope = float(np.sum(w * (lev - xm) * (y - np.sum(w * y) / w.sum())) / sxx)
        z = slope / math.sqrt(1.0 / sxx)
        info['parameters'][n] = {'values': [f.values[n] for f in per], 'slope': slope,
                                 'z': z}
        if abs(z) > zcrit and (best is None or abs(z) > abs(best[1])):
            best = (n, z, slope)
    if best is not None:
        # the channel whose per-run fits move most against the pooled fit
        ci = int(np.argmax([sum(float(np.nansum(f.residuals[0][:, c] ** 2)) for f in per)
                            for c in range(len(runs[0].pairs))])) if per else 0
        o, i = runs[0].pairs[ci]
        out.append({'output': o, 'input': i,
                    'band_hz': [float(runs[0].f[0]), float(runs[0].f[-1])], 'aspect': 'level',
                    'score': abs(best[1]), 'parameter': best[0],
                    'exponent': best[2], 'threshold': zcrit})
        info['trend'] = {'parameter': best[0], 'z': best[1], 'exponent': best[2]}
    return out, info


# ---------------------------------------------------------------------------------- words
def _lower_first(text: str) -> str:
    return text[:1].lower() + text[1:]


def _fmt(v: float, se: float | None, unit: str) -> str:
    unit = '' if unit == '1' else ' ' + unit
    if se is None or not math.isfinite(se):
        return f'{v:.3g}{unit}'
    return f'{v:.3g} ± {se:.2g}{unit}'


def _summary(template: BiodynamicModel, effect: str, best: dict[str, Any] | None,
             ambiguous: Sequence[dict[str, Any]], mismatches: Sequence[dict[str, Any]],
             fit: Mapping[str, Any], level_info: Mapping[str, Any] | None, base: _Fit,
             final: _Fit, post_mm: Sequence[dict[str, Any]],
             cross: dict[str, Any] | None = None) -> str:
    text = _summary_main(template, effect, best, ambiguous, mismatches, fit, post_mm)
    if cross is not None:
        ev = cross['evidence']
        kind = ev.get('explained_by')
        lead = (f" The {ev['output']} channel responds to {ev['input']} although "
                f'{template.family} predicts it as zero (null test z = {ev["null_z"]:.1f})')
        if kind == 'tilt':
            p = cross['params']['tilt_deg']
            text += (f'{lead}: its ratio to {ev["fits"][0]["reference"]} is a real constant, '
                     f"i.e. the sensor is tilted by {_fmt(p['value'], p['se'], 'deg')} "
                     '(re-mount it or rotate the data).')
        elif kind == 'lever_arm':
            p = cross['params']['lever_arm_m']
            text += (f"{lead}: it follows the model's pitch acceleration of the segment, i.e. "
                     f"the sensor sits {_fmt(100 * p['value'], 100 * (p['se'] or 0), 'cm')} "
                     'above the segment point and the rotation leaks into the fore-aft axis.')
        elif kind == 'incline':
            p = cross['params']['incline_deg']
            ref = next(x['reference'] for x in ev['fits'] if x['kind'] == 'incline')
            text += (f'{lead}: it is a real constant times {ref}, i.e. the support (and the '
                     f"body on it) is inclined by {_fmt(p['value'], p['se'], 'deg')}: the "
                     'platform motion couples into the body axis the model leaves out.')
        else:
            p = cross['params']
            text += (f" The {ev['output']} channel responds to {ev['input']} although "
                     f'{template.family} predicts it as zero (transmissibility up to '
                     f"{p['peak_magnitude']['value']:.2g} at {p['peak_hz']['value']:.1f} Hz, "
                     'frequency-dependent, so not a sensor tilt): cross-axis coupling '
                     'the model structure lacks.')
    return text


def _summary_main(template: BiodynamicModel, effect: str, best: dict[str, Any] | None,
                  ambiguous: Sequence[dict[str, Any]], mismatches: Sequence[dict[str, Any]],
                  fit: Mapping[str, Any], post_mm: Sequence[dict[str, Any]]) -> str:
    name = template.family
    parts = []
    located = [m for m in mismatches if m.get('score') is not None]
    located.sort(key=lambda m: (not (effect == 'amplitude_softening'
                                     and m['aspect'] == 'level'), -(m['score'] or 0)))
    if located:
        m = located[0]
        if m['aspect'] == 'level':
            parts.append(f"the fitted {m['parameter']} changes with vibration magnitude "
                         f"(exponent {m['exponent']:+.2f} per log unit, z = {m['score']:.1f})")
        elif m['aspect'] == 'magnitude':
            pct = 100.0 * (math.exp(m.get('mean_log_ratio', 0.0)) - 1.0)
            parts.append(f"the {m['output']} response to {m['input']} at "
                         f"{m['band_hz'][0]:.1f}-{m['band_hz'][1]:.1f} Hz is "
                         f"{abs(pct):.0f} % {'above' if pct > 0 else 'below'} the re-fitted "
                         f"{name} model (z = {m['score']:.1f})")
        else:
            deg = math.degrees(m.get('mean_phase_rad', 0.0))
            parts.append(f"the {m['output']} response to {m['input']} at "
                         f"{m['band_hz'][0]:.1f}-{m['band_hz'][1]:.1f} Hz "
                         f"{'leads' if deg > 0 else 'lags'} the re-fitted {name} model by "
                         f"{abs(deg):.0f} deg (z = {m['score']:.1f})")
    ho = ''
    if fit.get('heldout_before') is not None:
        ho = (f"; on held-out data chi2/residual falls from {fit['heldout_before']:.3g} to "
              f"{fit['heldout_after']:.3g}")
    if effect in ('sensor_offset', 'cross_axis_coupling') and best is None:
        return (f'The re-fitted {name} model explains the channels it couples '
                f"(chi2/residual {fit['before']:.3g}).")
    if effect == 'none':
        return (f'No mismatch beyond the measurement noise: the re-fitted {name} model '
                f"explains the recordings (chi2/residual {fit['before']:.3g}; nominal "
                f"parameters gave {fit['nominal']:.3g}). No element needs to be added.")
    if effect == 'unexplained':
        text = (f"Something is missing from {name}: " + (parts[0] if parts else
                f"chi2/residual {fit['before']:.3g} is above the noise") + '. ')
        if best is not None:
            text += (f"The best candidate ({best['effect']}) improves the fit but leaves "
                     f'{len(post_mm)} significant band(s): no candidate in the library '
                     'explains it. ')
        else:
            text += 'No candidate element in the library explains it. '
        return text + ('Check the sensors and the set-up, or extend the model structure '
                       'in the flagged band.')
    assert best is not None
    params = '; '.join(f"{p['description']} {_fmt(p['value'], p['se'], p['unit'])}"
                       for p in best['params'].values())
    ev = best['evidence']
    text = ((parts[0][0].upper() + parts[0][1:] + '. ') if parts else '')
    text += (f"{ev['what'][0].upper() + ev['what'][1:]} explains it ({params}): "
             f"chi2/residual {fit['before']:.3g} -> {fit['after']:.3g} (Delta BIC "
             f"{ev['delta_bic']:.0f}, LRT p = {ev['p_holm']:.1g}){ho}.")
    if ambiguous:
        others = ', '.join(c['effect'] for c in ambiguous)
        sep = _SEPARATE.get(frozenset({best['effect'], ambiguous[0]['effect']}),
                            _DEFAULT_SEPARATE)
        text += (f' These data cannot tell it from {others} (Delta BIC within '
                 f'{BIC_AMBIGUOUS:g}); {sep} would separate them.')
    return text


# ---------------------------------------------------------------------------------- live
class LiveMonitor:
    """
    Compare a live transmissibility estimate with a fixed (running) model.

    The live check of the prediction node's model: no re-fit and no candidates (those need
    the offline diagnosis), only the located mismatches of :func:`diagnose` step 2 against
    the model as it runs, once the Welch estimate has ``min_averages`` averages.

    Parameters
    ----------
    model : BiodynamicModel
        The running model.
    band_hz : (lo, hi)
        Band [Hz].
    alpha : float
        Family-wise error rate of the band scan.
    min_averages : float
        Averages needed before deciding.
    min_coherence : float
        Bins below this coherence are not used.
    """

    def __init__(self, model: BiodynamicModel, band_hz: Sequence[float] = (0.5, 20.0),
                 alpha: float = ALPHA, min_averages: float = 20.0,
                 min_coherence: float = 0.3) -> None:
        if not 0.0 < alpha < 1.0:
            raise ConfigError(f'alpha={alpha} must be in (0, 1)')
        if not min_averages >= 2:
            raise ConfigError(f'min_averages={min_averages} must be >= 2')
        self.model = model
        self.band = (float(band_hz[0]), float(band_hz[1]))
        self.alpha = float(alpha)
        self.min_averages = float(min_averages)
        self.min_coherence = float(min_coherence)
        self._struct = _Structure('none', 'running model', (), lambda v, lev: model)

    def update(self, data: FrfData) -> dict[str, Any]:
        """
        Check one estimate.

        Returns
        -------
        dict
            ``ready`` (enough averages and a coupled channel), ``n_averages``,
            ``mismatches`` (as in :class:`Diagnosis`), ``chi2_per_residual`` (None when not
            ready), ``channels``.
        """
        out: dict[str, Any] = {'ready': False, 'n_averages': float(data.n_averages),
                               'mismatches': [], 'chi2_per_residual': None, 'channels': []}
        if data.n_averages < self.min_averages:
            return out
        pairs, _ = _coupled_pairs(self.model, data, self.band, self.min_coherence)
        if not pairs:
            return out
        try:
            rec = _prepare(data, None, pairs, self.band, self.min_coherence)
        except FitError:
            return out
        z = _record_residual(self.model, rec)
        chi2 = float(np.nansum(z ** 2))
        fit = _Fit(self._struct, (), np.zeros(0, bool), np.zeros(0), {}, chi2, rec.n, {}, [z])
        out.update({'ready': True, 'mismatches': _json(_scan(fit, [rec], self.alpha)),
                    'chi2_per_residual': chi2 / max(rec.n, 1),
                    'channels': [f'{o}/{i}' for o, i in pairs]})
        return out
