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

Public API::

    FrfData.from_transmissibility(tr, source=..., subject=..., welch=...)
    default_free(model) -> tuple[str, ...]
    parameter_bounds(model, name) -> (lo, hi)
    identify(model, data, free=None, band_hz=(0.5, 20.0), ...) -> IdentificationResult
    prediction_error(model, data, band_hz=...) -> dict
    combine_geometric_mean(records) -> FrfData
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.linalg
import scipy.optimize
import scipy.signal
import scipy.stats

from wbv_ros.core.errors import ConfigError, DataError, FitError, ModelError
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel, Parameter

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

SCHEMA = 'wbv_ros.identification/1'
OBJECTIVES = ('log', 'thesis')
COMBINES = ('joint', 'geometric_mean')

#: Physiological bounds by unit (lo, hi). They cover the thesis' optimisation bounds
#: (Eqs. 4.25 ff., 5.27/5.28: 1e-3..1e6) and every published value, and keep signs physical.
UNIT_BOUNDS: dict[str, tuple[float, float]] = {
    'N/m': (1.0, 1e7),
    'N s/m': (1e-3, 1e6),
    'N m/rad': (1e-3, 1e7),
    'N m s/rad': (1e-5, 1e6),
    '1': (1e-6, 1.0),
    's^2': (1e-6, 1.0),
}
_NOT_FREE_UNITS = ('m', 'deg', 'kg', 'kg m^2')
_CHOL_GROUPS = {
    'stiffness': ('k11', 'k12', 'k13', 'k22', 'k23', 'k33'),
    'damping': ('c11', 'c12', 'c13', 'c22', 'c23', 'c33'),
}
_TRI = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


# ---------------------------------------------------------------------------------- data
@dataclass(frozen=True)
class FrfData:
    """
    Measured transmissibility of one recording (or a combination of recordings).

    Attributes
    ----------
    f : numpy.ndarray (nf,)
        Frequencies [Hz].
    h : numpy.ndarray complex (nf, q, p)
        H1, output x input (absolute body / platform acceleration), dimensionless.
    coherence : numpy.ndarray (nf, q, p)
        Ordinary coherence of each pair.
    multiple_coherence : numpy.ndarray (nf, q)
        Multiple coherence of each output with all inputs (equals ``coherence`` for p = 1).
    n_averages : float
        Welch segments averaged.
    input_labels, output_labels : tuple of str
        'platform.z', ...; 'head.z', ...
    source : str
        Where the data came from (bag path, 'synthetic', ...).
    subject : dict or None
        ``{'mass_kg', 'height_m', 'posture'}`` of the recording's subject; None = the model's.
    window : str
        Welch window (for the bin-correlation correction).
    nperseg, noverlap : int or None
        Welch segment and overlap [samples]; None = 50 % overlap assumed.
    rel_var : numpy.ndarray (nf, q, p) or None
        Relative variance ``E|dH/H|^2``; None = from coherence and averages (see module doc).
    """

    f: FloatArray
    h: ComplexArray
    coherence: FloatArray
    multiple_coherence: FloatArray
    n_averages: float
    input_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    source: str = ''
    subject: dict[str, Any] | None = None
    window: str = 'hann'
    nperseg: int | None = None
    noverlap: int | None = None
    rel_var: FloatArray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        nf = np.shape(self.f)[0] if np.ndim(self.f) == 1 else -1
        q, p = len(self.output_labels), len(self.input_labels)
        if nf < 0 or np.shape(self.h) != (nf, q, p) or np.shape(self.coherence) != (nf, q, p):
            raise DataError(f'FrfData: h and coherence must be (nf, q, p) = ({nf}, {q}, {p}), '
                            f'got {np.shape(self.h)} and {np.shape(self.coherence)}')
        if np.shape(self.multiple_coherence) != (nf, q):
            raise DataError(f'FrfData: multiple_coherence must be ({nf}, {q})')
        if not self.n_averages > 0:
            raise DataError(f'FrfData: n_averages={self.n_averages} must be > 0')

    @classmethod
    def from_transmissibility(cls, tr: Any, source: str = '',
                              subject: Mapping[str, Any] | None = None,
                              welch: Any = None) -> 'FrfData':
        """
        Wrap a :class:`~wbv_ros.core.spectral.Transmissibility` (the streaming core's output).

        Parameters
        ----------
        tr : Transmissibility
            H1, coherence and averages of one recording.
        source : str
            Provenance (bag path).
        subject : mapping, optional
            Subject of the recording.
        welch : WelchConfig or PipelineConfig, optional
            Window, nperseg and noverlap (default: Hann, 50 % overlap).
        """
        kw: dict[str, Any] = {}
        if welch is not None:
            kw = {'window': str(welch.window), 'nperseg': int(welch.nperseg),
                  'noverlap': int(welch.noverlap)}
        return cls(np.asarray(tr.f, float), np.asarray(tr.h1, complex),
                   np.asarray(tr.coherence, float), np.asarray(tr.multiple_coherence, float),
                   float(tr.n_averages), tuple(tr.input_labels), tuple(tr.output_labels),
                   source, dict(subject) if subject is not None else None, **kw)

    @property
    def overlap_factor(self) -> float:
        """Variance increase of a Welch average from overlapping segments (>= 1)."""
        nper = self.nperseg or 512
        nover = nper // 2 if self.noverlap is None else self.noverlap
        w = np.asarray(scipy.signal.get_window(self.window, nper), float)
        step = max(1, nper - nover)
        tot = 0.0
        for j in range(1, nper // step + 1):
            lag = j * step
            if lag >= nper:
                break
            rho = float(np.dot(w[:nper - lag], w[lag:]) / np.dot(w, w))
            tot += rho * rho
        return 1.0 + 2.0 * tot

    @property
    def bin_correlation_factor(self) -> float:
        """
        Variance inflation of a smooth fit from the correlation of neighbouring bins.

        ``1 + 2 sum_l rho_l^2`` with ``rho_l = |DFT(w^2)[l]| / sum w^2`` (Hann: 1.94).
        """
        nper = self.nperseg or 512
        w2 = np.asarray(scipy.signal.get_window(self.window, nper), float) ** 2
        rho = np.abs(np.fft.rfft(w2)) / w2.sum()
        return float(1.0 + 2.0 * np.sum(rho[1:min(rho.size, 9)] ** 2))

    def welch_kernel(self) -> tuple[float, float] | None:
        """
        Three-point rule for the smoothing of H by the Welch window.

        ``E[H1](f) ~ (1 - 2 w1) H(f) + w1 (H(f - a df) + H(f + a df))`` matches the second and
        fourth moments of the window's power spectrum (flat input spectrum); Hann: a = 1 bin,
        w1 = 1/6. None for windows without finite moments (boxcar).

        Returns
        -------
        (a, w1) or None
            Offset [bins] and side weight.
        """
        nper = self.nperseg or 512
        w = np.asarray(scipy.signal.get_window(self.window, nper), float)
        d1 = np.diff(np.concatenate([w, w[:1]])) * nper
        d2 = np.diff(np.concatenate([w[-1:], w, w[:1]]), 2) * nper * nper
        m2 = float(np.sum(d1 ** 2) / np.sum(w ** 2)) / (2 * np.pi) ** 2
        m4 = float(np.sum(d2 ** 2) / np.sum(w ** 2)) / (2 * np.pi) ** 4
        if not (m2 > 0 and m4 > 0) or m4 / m2 > 16.0:
            return None
        a = math.sqrt(m4 / m2)
        return a, m2 / (2 * a * a)

    def relative_variance(self) -> FloatArray:
        """``E|dH/H|^2`` per bin and pair (inf where the estimate is unusable)."""
        if self.rel_var is not None:
            return np.asarray(self.rel_var, float)
        p = len(self.input_labels)
        n_eff = self.n_averages / self.overlap_factor
        g_ord = np.clip(np.nan_to_num(self.coherence, nan=0.0), 0.0, 1.0)
        g_mul = np.clip(np.nan_to_num(self.multiple_coherence, nan=0.0), 0.0, 1.0)
        g_mul = np.maximum(g_mul[:, :, None], g_ord) if p > 1 else g_ord
        dof = max(n_eff - p, 0.5)
        with np.errstate(divide='ignore', invalid='ignore'):
            out = (1.0 - np.minimum(g_mul, 1.0 - 1e-9)) / (g_ord * dof)
        return np.where(np.isfinite(out) & (g_ord > 0), out, np.inf)


def combine_geometric_mean(records: Sequence[FrfData]) -> FrfData:
    """
    One record from several: the geometric mean of the thesis (Eq. 2.3).

    ``|H| = (prod |H_i|)^(1/n)``, phase = mean of the unwrapped phases; the relative variance
    of the mean log is ``sum rel_var_i / n^2``; the coherence reported is the mean. The
    subject is kept only when every record has the same one (else the model's is used).

    Raises
    ------
    DataError
        No records, or different grids / channels.
    """
    if not records:
        raise DataError('combine_geometric_mean needs at least one record')
    if len(records) == 1:
        return records[0]
    r0 = records[0]
    for r in records[1:]:
        if r.f.shape != r0.f.shape or not np.allclose(r.f, r0.f) or \
                r.input_labels != r0.input_labels or r.output_labels != r0.output_labels:
            raise DataError(f'{r.source}: frequency grid or channels differ from '
                            f'{r0.source}; use one --fs/--nperseg for all recordings')
    from wbv_ros.core.spectral import geometric_mean
    stack = np.stack([r.h.transpose(1, 2, 0) for r in records])
    h = geometric_mean(stack).transpose(2, 0, 1)
    n = len(records)
    var = np.sum([r.relative_variance() for r in records], axis=0) / n ** 2
    return FrfData(r0.f, h, np.mean([r.coherence for r in records], axis=0),
                   np.mean([r.multiple_coherence for r in records], axis=0),
                   float(sum(r.n_averages for r in records)), r0.input_labels,
                   r0.output_labels, 'geometric_mean(' + ', '.join(r.source for r in records)
                   + ')', r0.subject if all(r.subject == r0.subject for r in records) else None,
                   r0.window, r0.nperseg, r0.noverlap, var)


# ---------------------------------------------------------------------------------- family
def default_free(model: BiodynamicModel) -> tuple[str, ...]:
    """
    The parameters a catalog structure identifies by default.

    Stiffness, damping and muscle parameters of the structure (not anthropometry, posture or
    sensor offsets). Litter structures follow the thesis' two-stage procedure (Sec. 4.3.2,
    5.5.2): the human parameters are those of the rigid-support fit and only the litter is
    free (``kb``/``cb`` of Table 14, or the ``mu`` ratios).
    """
    names = [k for k, p in model.params.items()
             if not p.derived and p.unit not in _NOT_FREE_UNITS]
    if model.family.endswith('_litter'):
        litter = [k for k in names if k.startswith(('kb', 'cb', 'mu_'))]
        return tuple(litter)
    return tuple(names)


def parameter_bounds(model: BiodynamicModel, name: str) -> tuple[float, float]:
    """
    Physiological bounds of one parameter (``UNIT_BOUNDS`` by unit).

    Raises
    ------
    ConfigError
        Unknown parameter, or one that cannot be fitted (length, angle, mass).
    """
    if name not in model.params:
        raise ConfigError(f'unknown parameter {name!r} of {model.family} '
                          f'(fittable: {list(default_free_all(model))})')
    par = model.params[name]
    if par.unit not in UNIT_BOUNDS:
        raise ConfigError(f'parameter {name!r} ({par.unit}) cannot be fitted: only stiffness, '
                          'damping, muscle and litter parameters are identified')
    return UNIT_BOUNDS[par.unit]


def default_free_all(model: BiodynamicModel) -> tuple[str, ...]:
    """Every parameter of the model that could be freed (by unit)."""
    return tuple(k for k, p in model.params.items() if p.unit in UNIT_BOUNDS)


def _template_overrides(model: BiodynamicModel) -> dict[str, Any]:
    out: dict[str, Any] = dict(model.options)
    out.update({k: p.value for k, p in model.params.items() if not p.derived})
    return out


def derived_quantities(model: BiodynamicModel, values: Mapping[str, float]
                       ) -> dict[str, float]:
    """
    Quantities derived from fitted parameters: the litter ratios of Table 14/15.

    ``mu_k_i = kb_i / (k_i + kb_i)``, ``mu_c_i = cb_i / (c_i + cb_i)`` for the planar litter
    with Table-14 springs.
    """
    vals = {k: p.value for k, p in model.params.items()}
    vals.update(values)
    out = {}
    for i in (1, 2, 3):
        if f'kb{i}' in vals and f'k{i}' in vals:
            out[f'mu_k{i}'] = vals[f'kb{i}'] / (vals[f'k{i}'] + vals[f'kb{i}'])
        if f'cb{i}' in vals and f'c{i}' in vals:
            out[f'mu_c{i}'] = vals[f'cb{i}'] / (vals[f'c{i}'] + vals[f'cb{i}'])
    return out


# ---------------------------------------------------------------------------------- model eval
class _ModelEval:
    """
    H(s) and dH/dphi of one structure for one subject, phi = the free physical parameters.

    Parameters whose effect on M, C, K is affine (every spring and damper) use precomputed
    matrix derivatives and an adjoint solve; others (litter series springs, muscle laws, sensor
    offsets) are rebuilt and differenced.
    """

    def __init__(self, family: str, subject: Mapping[str, Any], base: Mapping[str, Any],
                 free: Sequence[str], phi0: FloatArray, model_name: str) -> None:
        self.family = family
        self.subject = dict(subject)
        self.base = dict(base)
        self.free = tuple(free)
        self.model_name = model_name
        self.phi0 = np.asarray(phi0, float)
        m0 = self.build(self.phi0)
        self.m0 = m0
        n = len(self.free)
        self.affine = np.zeros(n, bool)
        nd = m0.ndof
        self.dm = np.zeros((n, nd, nd))
        self.dc = np.zeros((n, nd, nd))
        self.dk = np.zeros((n, nd, nd))
        for i in range(n):
            h = 0.5 * max(abs(self.phi0[i]), 1e-3)
            m1 = self.build(self._bump(self.phi0, i, h))
            m2 = self.build(self._bump(self.phi0, i, 2 * h))
            self.affine[i] = self._is_affine(m0, m1, m2)
            if self.affine[i]:
                self.dm[i] = (m1.mass - m0.mass) / h
                self.dc[i] = (m1.damping - m0.damping) / h
                self.dk[i] = (m1.stiffness - m0.stiffness) / h
        self.all_affine = bool(np.all(self.affine))
        # low-rank factors of every derivative matrix: dX_i = sum_r lam_r v_r v_r^T
        self.factors = {}
        for key, mats in (('m', self.dm), ('c', self.dc), ('k', self.dk)):
            vecs, lams, owner = [], [], []
            for i in range(n):
                mat = 0.5 * (mats[i] + mats[i].T)
                if not np.any(mat):
                    continue
                lam, vec = np.linalg.eigh(mat)
                keep = np.abs(lam) > 1e-12 * np.abs(lam).max()
                vecs.append(vec[:, keep].T)
                lams.append(lam[keep])
                owner.extend([i] * int(keep.sum()))
            if vecs:
                own = np.zeros((n, len(owner)))
                own[owner, np.arange(len(owner))] = 1.0
                self.factors[key] = (np.vstack(vecs), np.concatenate(lams), own)

    def build(self, phi: ArrayLike) -> BiodynamicModel:
        ov = dict(self.base)
        ov.update({k: float(v) for k, v in zip(self.free, np.asarray(phi, float))})
        return build_model(self.family, self.subject['mass_kg'], self.subject['height_m'],
                           self.subject['posture'], ov, model_name=self.model_name)

    @staticmethod
    def _bump(phi: FloatArray, i: int, h: float) -> FloatArray:
        out = phi.copy()
        out[i] += h
        return out

    @staticmethod
    def _is_affine(m0: BiodynamicModel, m1: BiodynamicModel, m2: BiodynamicModel) -> bool:
        for attr in ('b_input', 's_q', 's_u'):
            if not np.array_equal(getattr(m0, attr), getattr(m1, attr)):
                return False
        if len(m0.muscles) != len(m1.muscles) or m0.delay_s != m1.delay_s:
            return False
        for a, b in zip(m0.muscles, m1.muscles):
            if (a.k_a, a.c_m, a.p) != (b.k_a, b.c_m, b.p):
                return False
        for attr in ('mass', 'damping', 'stiffness'):
            x0, x1, x2 = getattr(m0, attr), getattr(m1, attr), getattr(m2, attr)
            scale = max(np.abs(x0).max(), np.abs(x1).max(), np.abs(x2).max(), 1e-300)
            if np.abs(x2 - 2 * x1 + x0).max() > 1e-9 * scale:
                return False
        return True

    def _matrices(self, phi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        dphi = phi - self.phi0
        m = self.m0.mass + np.tensordot(dphi, self.dm, 1)
        c = self.m0.damping + np.tensordot(dphi, self.dc, 1)
        k = self.m0.stiffness + np.tensordot(dphi, self.dk, 1)
        return m, c, k

    def response(self, phi: ArrayLike, f_hz: FloatArray, jac: bool = True,
                 pairs: Sequence[tuple[int, int]] | None = None
                 ) -> tuple[ComplexArray, ComplexArray | None]:
        """
        H (nf, nout, nin) and dH/dphi (n, nf, npairs) at ``f_hz``.

        Parameters
        ----------
        phi : array_like
            Free parameter values (order of ``free``).
        f_hz : numpy.ndarray
            Frequencies [Hz].
        jac : bool
            Also return the derivatives.
        pairs : sequence of (output, input) model indices, optional
            Channels of the derivatives (default all, outputs outer).

        Raises
        ------
        ModelError
            Singular dynamic stiffness (a parameter at a degenerate value).
        """
        phi = np.asarray(phi, float)
        s = 2j * np.pi * np.asarray(f_hz, float)
        if self.all_affine:
            model = self.m0
            m, c, k = self._matrices(phi)
            dyn = m[None] * (s * s)[:, None, None] + c[None] * s[:, None, None] + k[None]
            for mus in model.muscles:
                dyn = dyn + np.outer(mus.g, mus.g)[None] * mus.z(s)[:, None, None]
        else:
            model = self.build(phi)
            dyn = model.dynamic_stiffness(s)
        b = model.b_input.astype(complex)
        try:
            x = np.linalg.solve(dyn, np.broadcast_to(b, (s.size,) + b.shape))
        except np.linalg.LinAlgError as err:
            raise ModelError(f'{self.family}: singular dynamic stiffness ({err})') from err
        s2 = s * s
        delay = np.exp(-s * model.delay_s) if model.delay_s > 0 else np.ones_like(s)
        h_body = _rmul(model.s_q, x) * (s2 * delay)[:, None, None]
        h = h_body + model.s_u[None]
        if not jac:
            return h, None
        if pairs is None:
            pairs = [(o, i) for o in range(h.shape[1]) for i in range(h.shape[2])]
        oo = np.array([p[0] for p in pairs])
        ii = np.array([p[1] for p in pairs])
        n = len(self.free)
        if not self.all_affine:
            # rebuilt structure (litter series springs, muscle laws): forward differences
            dh = np.zeros((n, s.size, len(pairs)), complex)
            for i in range(n):
                step = 1e-6 * max(abs(phi[i]), 1e-8)
                m2 = self.build(self._bump(phi, i, step))
                h2 = np.transpose(m2.frequency_response(f_hz), (2, 0, 1))
                dh[i] = (h2[:, oo, ii] - h[:, oo, ii]) / step
            return h, dh
        # adjoint: dH_c = -s^2 y_c^T dD_i x_c, y_c = D^-T Sq[o_c], x_c = D^-1 B[:, i_c];
        # dD_i = s^2 dM_i + s dC_i + dK_i, each factored as sum_r lam_r v_r v_r^T
        y = np.linalg.solve(np.transpose(dyn, (0, 2, 1)),
                            np.broadcast_to(model.s_q[oo].T.astype(complex),
                                            (s.size, dyn.shape[1], len(pairs))))
        xs = x[:, :, ii]
        dh = np.zeros((n, s.size, len(pairs)), complex)
        for key, pw in (('m', s2), ('c', s), ('k', None)):
            if key not in self.factors:
                continue
            vecs, lams, own = self.factors[key]
            prod = _rmul(vecs, y) * _rmul(vecs, xs)                      # (f, r, c)
            prod *= lams[None, :, None]
            part = _rmul(own, prod)                                      # (f, n, c)
            part = np.transpose(part, (1, 0, 2))
            dh += part if pw is None else part * pw[None, :, None]
        dh *= -(s2 * delay)[None, :, None]
        return h, dh


def _rmul(a: FloatArray, x: ComplexArray) -> ComplexArray:
    """``a @ x`` for real ``a`` and complex ``x`` by two real GEMMs (zgemm is slow here)."""
    return (a @ np.ascontiguousarray(x.real)) + 1j * (a @ np.ascontiguousarray(x.imag))


# ---------------------------------------------------------------------------------- parameters
@dataclass
class _Block:
    kind: str                      # 'log' | 'linear' | 'chol'
    names: tuple[str, ...]
    lo: FloatArray
    hi: FloatArray
    offset: FloatArray | None = None   # chol: matrix added to L L^T


class _Params:
    """Optimizer vector u <-> free physical parameters phi (log / linear / Cholesky blocks)."""

    def __init__(self, free: Sequence[str], blocks: list[_Block]) -> None:
        self.free = tuple(free)
        self.blocks = blocks
        self.index = {n: i for i, n in enumerate(self.free)}
        self.nu = sum(self._size(b) for b in blocks)

    @staticmethod
    def _size(b: _Block) -> int:
        return 6 if b.kind == 'chol' else 1

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        lo = np.concatenate([b.lo for b in self.blocks])
        hi = np.concatenate([b.hi for b in self.blocks])
        return lo, hi

    def to_phi(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """phi (n,) and dphi/du (n, nu)."""
        phi = np.zeros(len(self.free))
        dphi = np.zeros((len(self.free), self.nu))
        j = 0
        for b in self.blocks:
            if b.kind == 'log':
                i = self.index[b.names[0]]
                phi[i] = math.exp(u[j])
                dphi[i, j] = phi[i]
                j += 1
            elif b.kind == 'linear':
                i = self.index[b.names[0]]
                phi[i] = u[j]
                dphi[i, j] = 1.0
                j += 1
            else:
                lmat, dl = _chol_from_u(u[j:j + 6])
                mat = lmat @ lmat.T + (b.offset if b.offset is not None else 0.0)
                for name, (r, c) in zip(b.names, _TRI):
                    i = self.index[name]
                    phi[i] = mat[r, c]
                    for v in range(6):
                        dm = dl[v] @ lmat.T + lmat @ dl[v].T
                        dphi[i, j + v] = dm[r, c]
                j += 6
        return phi, dphi

    def to_u(self, phi: FloatArray) -> FloatArray:
        u = []
        for b in self.blocks:
            if b.kind == 'log':
                u.append(math.log(phi[self.index[b.names[0]]]))
            elif b.kind == 'linear':
                u.append(phi[self.index[b.names[0]]])
            else:
                mat = np.zeros((3, 3))
                for name, (r, c) in zip(b.names, _TRI):
                    mat[r, c] = mat[c, r] = phi[self.index[name]]
                if b.offset is not None:
                    mat = mat - b.offset
                lam, vec = np.linalg.eigh(0.5 * (mat + mat.T))
                floor = 1e-3 * max(lam.max(), 1e-6)
                mat = (vec * np.maximum(lam, floor)) @ vec.T
                lmat = np.linalg.cholesky(mat)
                u.extend([math.log(lmat[0, 0]), lmat[1, 0], lmat[2, 0], math.log(lmat[1, 1]),
                          lmat[2, 1], math.log(lmat[2, 2])])
        return np.asarray(u, float)


def _chol_from_u(v: FloatArray) -> tuple[FloatArray, list[FloatArray]]:
    # v = [log l00, l10, l20, log l11, l21, log l22]
    lmat = np.zeros((3, 3))
    pos = ((0, 0, True), (1, 0, False), (2, 0, False), (1, 1, True), (2, 1, False),
           (2, 2, True))
    dl = []
    for val, (r, c, is_log) in zip(v, pos):
        lmat[r, c] = math.exp(val) if is_log else val
    for val, (r, c, is_log) in zip(v, pos):
        d = np.zeros((3, 3))
        d[r, c] = lmat[r, c] if is_log else 1.0
        dl.append(d)
    return lmat, dl


# ---------------------------------------------------------------------------------- records
@dataclass
class _Record:
    data: FrfData
    ev: _ModelEval
    f: FloatArray                      # selected bins [Hz]
    rows: FloatArray                   # selected bin indices into data.f
    pairs: list[tuple[int, int, int, int]]   # (data q, data p, model out, model in)
    mask: NDArray[np.bool_]            # (nf_sel, npairs) usable residuals
    hm: ComplexArray                   # (nf_sel, npairs) measured
    sigma: FloatArray                  # (nf_sel, npairs) std of log components
    norm_mag: FloatArray               # (npairs,) thesis normalisers
    norm_pha: FloatArray
    f_eval: FloatArray | None = None   # model grid (Welch-kernel neighbours included)
    smooth: FloatArray | None = None   # (nf_sel, n_eval): expected H1 = smooth @ H(f_eval)


def _select_channels(model: BiodynamicModel, data: FrfData, band: tuple[float, float],
                     channels: Sequence[tuple[str, str]] | None
                     ) -> list[tuple[int, int, int, int]]:
    pairs = []
    grid = np.geomspace(max(band[0], 1e-3), band[1], 60)
    hmod = np.abs(model.frequency_response(grid))
    for qi, out in enumerate(data.output_labels):
        if out not in model.output_labels:
            continue
        for pi, inp in enumerate(data.input_labels):
            if inp not in model.input_labels:
                continue
            oi, ii = model.output_labels.index(out), model.input_labels.index(inp)
            if channels is not None:
                if (out, inp) in channels:
                    pairs.append((qi, pi, oi, ii))
            elif np.max(hmod[oi, ii]) > 1e-8:   # structurally coupled (not an exact zero)
                pairs.append((qi, pi, oi, ii))
    return pairs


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
        """The model-file ``fit`` block (plain YAML types)."""
        strong = []
        n = len(self.free)
        for i in range(n):
            for j in range(i + 1, n):
                rho = self.correlation[i, j]
                if np.isfinite(rho) and abs(rho) > 0.9:
                    strong.append([self.free[i], self.free[j], _f(rho)])
        return {
            'method': f'wbv_ros.core.identify ({self.objective} objective, {self.combine}; '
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
        """The ``wbv_ros.identification/1`` document (JSON types; inf/NaN as None)."""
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


def _f(x: float) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


# ---------------------------------------------------------------------------------- identify
def identify(model: str | BiodynamicModel, data: FrfData | Sequence[FrfData],
             free: Sequence[str] | None = None, band_hz: Sequence[float] = (0.5, 20.0),
             *, channels: Sequence[tuple[str, str]] | None = None, combine: str = 'joint',
             objective: str = 'log', min_coherence: float = 0.3, min_averages: float = 8.0,
             starts: int | str = 'auto', seed: int = 0,
             start: Mapping[str, float] | None = None,
             bounds: Mapping[str, tuple[float, float]] | None = None,
             parametrization: str = 'log', jac: str = 'analytic',
             undetermined_rel_se: float = 0.5, max_nfev: int | None = None,
             tol: float = 1e-6, mass_kg: float | None = None, height_m: float | None = None,
             posture: str | None = None, model_name: str | None = None,
             require_stable: bool = True, refit_undetermined: bool = True,
             welch_kernel: bool = True,
             progress: Callable[[int, int], None] | None = None) -> IdentificationResult:
    """
    Fit the free parameters of a catalog structure to measured transmissibility.

    Parameters
    ----------
    model : str or BiodynamicModel
        Catalog name (built with ``mass_kg``/``height_m``/``posture``) or a template model
        (e.g. from a model file): its non-free values are kept, free ones are the start.
    data : FrfData or sequence of FrfData
        One or several recordings (each may carry its own subject).
    free : sequence of str, optional
        Parameters to fit (default :func:`default_free`).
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
        (lo, hi) per parameter overriding :func:`parameter_bounds`.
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
    require_stable : bool
        Raise FitError when the identified model is not stable.
    welch_kernel : bool
        Compare the measurement with the model smoothed by the Welch window's spectral
        kernel (``FrfData.welch_kernel``; log objective), which removes the leakage bias of
        H1 near resonances.
    refit_undetermined : bool
        When some (not all) parameters are not determined, put them back to their start
        values, fix them and refit the others (the model file then carries the template's
        value, not an arbitrary point of a flat valley).
    progress : callable, optional
        Called as ``progress(done, total)`` after each start of the multi-start fit (a
        progress bar; ``total`` may grow when ``starts='auto'`` adds starts).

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
    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        raise ConfigError(f'objective={objective!r} must be one of {OBJECTIVES}')
    if combine not in COMBINES:
        raise ConfigError(f'combine={combine!r} must be one of {COMBINES}')
    if parametrization not in ('log', 'linear'):
        raise ConfigError(f"parametrization={parametrization!r} must be 'log' or 'linear'")
    if jac not in ('analytic', '2-point'):
        raise ConfigError(f"jac={jac!r} must be 'analytic' or '2-point'")
    band = (float(band_hz[0]), float(band_hz[1]))
    if not 0.0 <= band[0] < band[1]:
        raise ConfigError(f'band_hz={list(band)} must be lo < hi')
    template = model if isinstance(model, BiodynamicModel) else build_model(
        model, mass_kg, height_m, posture, model_name=model_name)
    records = [data] if isinstance(data, FrfData) else list(data)
    if not records:
        raise FitError('no recordings to identify from')
    if combine == 'geometric_mean':
        records = [combine_geometric_mean(records)]
    free_t = tuple(default_free(template) if free is None else free)
    if not free_t:
        raise ConfigError(f'no free parameters for {template.family}')
    if len(set(free_t)) != len(free_t):
        raise ConfigError(f'free parameters repeat: {list(free_t)}')
    bnd = {}
    for name in free_t:
        bnd[name] = tuple(bounds[name]) if bounds and name in bounds else \
            parameter_bounds(template, name)
    base = _template_overrides(template)
    phi_start = np.array([float(start[n]) if start and n in start
                          else template.params[n].value for n in free_t])
    notes: list[str] = []

    # per-record evaluators and residual selections
    evals: dict[tuple[Any, ...], _ModelEval] = {}
    recs: list[_Record] = []
    for rec in records:
        subj = dict(template.subject)
        if rec.subject:
            subj.update({k: rec.subject[k] for k in ('mass_kg', 'height_m', 'posture')
                         if rec.subject.get(k) is not None})
        key = (subj['mass_kg'], subj['height_m'], subj['posture'])
        if key not in evals:
            evals[key] = _ModelEval(template.family, subj, base, free_t, phi_start,
                                    template.name if model_name is None else model_name)
        recs.append(_make_record(rec, evals[key], band, channels, objective, min_coherence,
                                 min_averages, len(free_t), welch_kernel))
    ev0 = evals[next(iter(evals))]
    params = _make_params(ev0, free_t, bnd, phi_start, parametrization, notes)
    lo_u, hi_u = params.bounds()
    u0 = np.clip(params.to_u(phi_start), lo_u + 1e-9 * (hi_u - lo_u),
                 hi_u - 1e-9 * (hi_u - lo_u))
    m_res = 2 * sum(int(r.mask.sum()) for r in recs)
    if m_res <= params.nu:
        raise FitError(f'{m_res} residuals for {params.nu} parameters: band too narrow or '
                       'coherence too low to identify the model')

    def fun(u: FloatArray) -> FloatArray:
        return _residuals(recs, params, u, objective, jac=False)[0]

    def jacobian(u: FloatArray) -> FloatArray:
        return _residuals(recs, params, u, objective, jac=True)[1]

    if objective == 'log' and parametrization == 'log':
        u0 = _scale_start(fun, params, u0, lo_u, hi_u, m_res, template, notes)
    n_starts = 1 if starts == 'auto' else int(starts)
    if n_starts < 1:
        raise ConfigError(f'starts={starts!r} must be >= 1 or auto')
    rng = np.random.default_rng(seed)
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
                fun, ustart, jac=jacobian if jac == 'analytic' else '2-point',
                bounds=(lo_u, hi_u), method='trf', x_scale=1.0 if parametrization == 'log'
                else 'jac', ftol=tol, xtol=tol, gtol=1e-2 * tol, max_nfev=max_nfev)
        except (ModelError, np.linalg.LinAlgError, ValueError) as err:
            if k == 0 and n_starts == 1:
                raise FitError(f'fit failed from the start values: {err}') from err
            k += 1
            if progress is not None:
                progress(k, n_starts)
            continue
        tried += 1
        nfev += int(sol.nfev)
        if best is None or sol.cost < best.cost:
            best = sol
        if starts == 'auto' and k == 0 and objective == 'log':
            chi = 2 * sol.cost / max(m_res - params.nu, 1)
            if chi > 2.0:
                n_starts = 5
        k += 1
        if progress is not None:
            progress(k, n_starts)
    if best is None:
        raise FitError('every start failed')
    sol = best
    phi, dphi = params.to_phi(sol.x)
    r, jmat = _residuals(recs, params, sol.x, objective, jac=True)
    chi2 = float(r @ r)
    dof = max(m_res - params.nu, 1)
    chi2_red = chi2 / dof
    # covariance in u
    kappa = max(rec.data.bin_correlation_factor for rec in recs) if objective == 'log' else 1.0
    scale = kappa * (max(1.0, chi2_red) if objective == 'log' else chi2_red)
    cov_u, null_u = _covariance(jmat, sol.x, lo_u, hi_u)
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
    undetermined = tuple(n for n, rs in zip(free_t, rel) if not rs <= undetermined_rel_se)
    at_bound = _at_bound(params, sol.x, lo_u, hi_u)
    values = {n: float(v) for n, v in zip(free_t, phi)}
    thesis = _thesis_value(recs, params, sol.x) if objective == 'log' else chi2
    sources = tuple(rec.data.source for rec in recs) if combine == 'joint' else tuple(
        r.source for r in ([data] if isinstance(data, FrfData) else data))
    derived = _derived(template, params, sol.x, cov_u)
    fitted = _finalise_model(ev0, template, values, free_t, band, sources, objective, combine)
    result = IdentificationResult(
        model=fitted, family=template.family, free=free_t, values=values,
        start={n: float(v) for n, v in zip(free_t, phi_start)},
        standard_errors={n: float(v) for n, v in zip(free_t, se)},
        relative_se={n: float(v) for n, v in zip(free_t, rel)}, correlation=corr,
        undetermined=undetermined, at_bound=at_bound, derived=derived, objective=objective,
        combine=combine, cost=float(sol.cost), chi2_per_residual=chi2_red,
        thesis_objective=float(thesis), n_residuals=m_res,
        n_bins=sum(int(r.f.size) for r in recs), band_hz=band,
        channels=tuple(dict.fromkeys(
            (rec.data.output_labels[p[0]], rec.data.input_labels[p[1]])
            for rec in recs for p in rec.pairs)),
        sources=sources, n_starts=tried, nfev=nfev, converged=bool(sol.status > 0),
        message=str(sol.message), elapsed_s=0.0, se_scale=float(math.sqrt(scale)), notes=notes,
        cov_u=cov_u, _params=params, _u=sol.x.copy(), _ev=ev0)
    prov = dict(fitted.provenance)
    prov['fit'] = result.fit_summary()
    result.model = dataclasses.replace(fitted, provenance=prov)
    result.elapsed_s = time.perf_counter() - t0
    result.model.provenance['fit']['elapsed_s'] = round(result.elapsed_s, 3)
    if refit_undetermined and 0 < len(undetermined) < len(free_t):
        kept = [n for n in free_t if n not in undetermined]
        fixed = {n: float(v) for n, v in zip(free_t, phi_start) if n in undetermined}
        tmpl2 = build_model(template.family, template.subject['mass_kg'],
                            template.subject['height_m'], template.subject['posture'],
                            {**base, **fixed}, model_name=template.name)
        tmpl2 = dataclasses.replace(tmpl2, params={
            k: (dataclasses.replace(p, source=template.params[k].source + (
                ' (not determined by the data: kept)' if k in fixed else ''))
                if k in template.params else p) for k, p in tmpl2.params.items()})
        res2 = identify(tmpl2, data, kept, band, channels=channels, combine=combine,
                        objective=objective, min_coherence=min_coherence,
                        min_averages=min_averages, starts=1, seed=seed,
                        start={n: values[n] for n in kept}, bounds=bounds,
                        parametrization=parametrization, jac=jac,
                        undetermined_rel_se=undetermined_rel_se, max_nfev=max_nfev, tol=tol,
                        model_name=model_name, require_stable=require_stable,
                        refit_undetermined=False, welch_kernel=welch_kernel)
        return _merge_refit(result, res2, fixed, time.perf_counter() - t0)
    if len(undetermined) == len(free_t):
        raise FitError(f'the data do not determine any of {list(free_t)} (relative standard '
                       f'errors {[round(x, 2) if math.isfinite(x) else None for x in rel]}); '
                       'widen the band or record longer', result)
    if require_stable and not result.model.stability_report()['stable']:
        raise FitError(f'identified {template.family} is not stable', result)
    return _mark_bounds(result)


def _mark_bounds(result: IdentificationResult) -> IdentificationResult:
    """Say in each at-bound parameter's model-file ``source`` that the bound, not the data,
    set its value (the file must not pass a bound off as an identified value)."""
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


def _scale_start(fun: Any, params: _Params, u0: FloatArray, lo: FloatArray, hi: FloatArray,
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
    se = {n: (first.standard_errors[n] if n in fixed else second.standard_errors[n])
          for n in free}
    rel = {n: (first.relative_se[n] if n in fixed else second.relative_se[n]) for n in free}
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


def _make_record(rec: FrfData, ev: _ModelEval, band: tuple[float, float],
                 channels: Sequence[tuple[str, str]] | None, objective: str,
                 min_coherence: float, min_averages: float, n_free: int,
                 welch_kernel: bool = True) -> _Record:
    name = rec.source or 'recording'
    pairs = _select_channels(ev.m0, rec, band, channels)
    if not pairs:
        raise FitError(f'{name}: no channel in common with {ev.family} (data '
                       f'{list(rec.output_labels)} / {list(rec.input_labels)}, model '
                       f'{list(ev.m0.output_labels)} / {list(ev.m0.input_labels)})')
    if rec.n_averages < min_averages:
        raise FitError(f'{name}: too short: {rec.n_averages:.0f} Welch averages (need >= '
                       f'{min_averages:g}); record longer or lower --nperseg')
    rows = np.flatnonzero((rec.f >= band[0]) & (rec.f <= band[1]) & (rec.f > 0))
    min_bins = max(8, n_free)
    if rows.size < min_bins:
        raise FitError(f'{name}: band too narrow: {rows.size} frequency bins in '
                       f'{band[0]:g}-{band[1]:g} Hz for {n_free} parameters (need >= '
                       f'{min_bins})')
    coh = np.stack([rec.coherence[rows, q, p] for q, p, _, _ in pairs], axis=1)
    good = np.nan_to_num(coh, nan=0.0) >= min_coherence
    frac_pair = good.mean(axis=0)
    if objective == 'log' and channels is None and np.any(frac_pair >= 0.25):
        # channels whose input was not excited carry no information: leave them out
        pairs = [p for p, fr in zip(pairs, frac_pair) if fr >= 0.25]
        coh = coh[:, frac_pair >= 0.25]
    hm = np.stack([rec.h[rows, q, p] for q, p, _, _ in pairs], axis=1)
    var = np.stack([rec.relative_variance()[rows, q, p] for q, p, _, _ in pairs], axis=1)
    finite = np.isfinite(hm) & (np.abs(hm) > 0)
    if objective == 'log':
        mask = finite & (np.nan_to_num(coh, nan=0.0) >= min_coherence) & np.isfinite(var)
    else:
        mask = finite
    frac = float(np.mean(np.nan_to_num(coh, nan=0.0) >= min_coherence))
    if frac < 0.25:
        raise FitError(f'{name}: coherence too low: {100 * frac:.0f} % of the bins in '
                       f'{band[0]:g}-{band[1]:g} Hz reach {min_coherence:g} (median '
                       f'{float(np.nanmedian(coh)):.2f}); excite harder or record longer')
    per_bin = mask.any(axis=1).sum()
    if per_bin < min_bins:
        raise FitError(f'{name}: band too narrow: only {per_bin} usable bins (coherence >= '
                       f'{min_coherence:g}) in {band[0]:g}-{band[1]:g} Hz')
    sigma = np.sqrt(np.where(mask, var, 1.0) / 2.0)
    mag = np.abs(hm)
    pha = np.unwrap(np.angle(np.where(finite, hm, 1.0)), axis=0)
    nmag = np.sqrt(np.sum(np.where(finite, mag, 0.0) ** 2, axis=0))
    npha = np.sqrt(np.sum(np.where(finite, pha, 0.0) ** 2, axis=0))
    npha = np.maximum(npha, 1e-3 * math.sqrt(rows.size))
    f_eval, smooth = (None, None)
    kern = rec.welch_kernel() if (objective == 'log' and welch_kernel) else None
    if kern is not None and rec.f.size > 1:
        f_eval, smooth = _kernel_grid(rec.f[rows], kern[0] * float(rec.f[1] - rec.f[0]),
                                      kern[1])
    return _Record(rec, ev, rec.f[rows], rows, pairs, mask, hm, sigma,
                   np.maximum(nmag, 1e-12), npha, f_eval, smooth)


def _kernel_grid(f: FloatArray, off: float, w1: float) -> tuple[FloatArray, FloatArray]:
    pts = np.concatenate([f - off, f, f + off])
    key = np.round(pts / max(off, 1e-12) * 1e6).astype(np.int64)
    uniq, inv = np.unique(key, return_inverse=True)
    f_eval = np.zeros(uniq.size)
    f_eval[inv] = pts
    smooth = np.zeros((f.size, uniq.size))
    n = f.size
    for k in range(n):
        if f[k] - off <= 0.0:
            smooth[k, inv[n + k]] = 1.0
            continue
        smooth[k, inv[k]] += w1
        smooth[k, inv[n + k]] += 1.0 - 2.0 * w1
        smooth[k, inv[2 * n + k]] += w1
    used = smooth.any(axis=0)
    return f_eval[used], smooth[:, used]


def _make_params(ev: _ModelEval, free: tuple[str, ...], bnd: Mapping[str, tuple[float, float]],
                 phi0: FloatArray, parametrization: str, notes: list[str]) -> _Params:
    blocks: list[_Block] = []
    used: set[str] = set()
    if parametrization == 'log':
        for kind, names in _CHOL_GROUPS.items():
            if not set(names) <= set(free):
                continue
            offset = None
            if kind == 'stiffness':
                kmat = np.zeros((3, 3))
                for n, (r, c) in zip(names, _TRI):
                    kmat[r, c] = kmat[c, r] = ev.m0.params[n].value
                k_rest = ev.m0.stiffness - kmat if ev.m0.ndof == 3 else np.zeros((3, 3))
                lam, vec = np.linalg.eigh(-0.5 * (k_rest + k_rest.T))
                offset = (vec * np.maximum(lam, 0.0)) @ vec.T
                notes.append('joint stiffness K = G + L L^T (G: gravity stiffness it must '
                             'carry, L Cholesky factor): posture statically stable')
            else:
                notes.append('joint damping C = L L^T (Cholesky factor): C stays PSD')
            lo = np.array([math.log(1e-4), -1e3, -1e3, math.log(1e-4), -1e3, math.log(1e-4)])
            hi = np.array([math.log(1e3), 1e3, 1e3, math.log(1e3), 1e3, math.log(1e3)])
            blocks.append(_Block('chol', names, lo, hi, offset))
            used.update(names)
    lo_stab = _stability_floor(ev, free, bnd)
    for i, name in enumerate(free):
        if name in used:
            continue
        lo, hi = bnd[name]
        if lo_stab.get(name, 0.0) > lo:
            notes.append(f'{name}: lower bound raised from {lo:g} to {lo_stab[name]:.4g} '
                         f'{ev.m0.params[name].unit} (static stability under gravity)')
            lo = lo_stab[name]
        if not lo < hi:
            raise ConfigError(f'bounds of {name}: lo={lo} must be < hi={hi}')
        if parametrization == 'log':
            if lo <= 0:
                raise ConfigError(f'bounds of {name}: lo={lo} must be > 0 for a log fit')
            blocks.append(_Block('log', (name,), np.array([math.log(lo)]),
                                 np.array([math.log(hi)])))
        else:
            blocks.append(_Block('linear', (name,), np.array([lo]), np.array([hi])))
        if not lo <= phi0[i] <= hi:
            notes.append(f'{name}: start {phi0[i]:g} outside [{lo:g}, {hi:g}], clipped')
    order = {n: i for i, n in enumerate(free)}
    blocks.sort(key=lambda b: order[b.names[0]])
    return _Params(free, blocks)


def _stability_floor(ev: _ModelEval, free: Sequence[str],
                     bnd: Mapping[str, tuple[float, float]]) -> dict[str, float]:
    """Uniform lower bound on PSD springs that keeps K PSD under gravity (0 = not needed)."""
    springs = [i for i, n in enumerate(free) if ev.affine[i] and np.any(ev.dk[i])
               and np.linalg.eigvalsh(ev.dk[i]).min() >= -1e-12 * np.abs(ev.dk[i]).max()
               and n not in _CHOL_GROUPS['stiffness']]
    if not springs:
        return {}
    k_rest = ev.m0.stiffness - np.tensordot(ev.phi0[springs], ev.dk[springs], 1)
    if np.linalg.eigvalsh(k_rest).min() >= -1e-9 * max(np.abs(ev.m0.stiffness).max(), 1.0):
        return {}
    total = ev.dk[springs].sum(axis=0)
    lo, hi = 0.0, 1.0
    while np.linalg.eigvalsh(k_rest + hi * total).min() < 0.0:
        hi *= 2.0
        if hi > 1e12:
            return {}
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.eigvalsh(k_rest + mid * total).min() < 0.0:
            lo = mid
        else:
            hi = mid
    return {free[i]: 1.05 * hi for i in springs}


def _residuals(recs: Sequence[_Record], params: _Params, u: FloatArray, objective: str,
               jac: bool) -> tuple[FloatArray, FloatArray | None]:
    phi, dphi = params.to_phi(u)
    rs, js = [], []
    for rec in recs:
        f_eval = rec.f if rec.f_eval is None else rec.f_eval
        mpairs = [(o, i) for _, _, o, i in rec.pairs]
        hmod, dh = rec.ev.response(phi, f_eval, jac=jac, pairs=mpairs)
        hsel = np.stack([hmod[:, o, i] for _, _, o, i in rec.pairs], axis=1)
        if rec.smooth is not None:
            hsel = rec.smooth @ hsel
        if objective == 'log':
            with np.errstate(divide='ignore', invalid='ignore'):
                lr = np.log(rec.hm / hsel)
            rr = np.concatenate([(lr.real / rec.sigma)[rec.mask], (lr.imag / rec.sigma)[rec.mask]])
        else:
            dmag = (np.abs(hsel) - np.abs(rec.hm)) / rec.norm_mag
            dpha = np.angle(hsel * np.conj(rec.hm)) / rec.norm_pha
            rr = np.concatenate([dmag[rec.mask], dpha[rec.mask]])
        rs.append(rr)
        if jac:
            assert dh is not None
            dsel = dh  # (n, f, c)
            if rec.smooth is not None:
                dsel = _rmul(rec.smooth, dsel)
            g = np.transpose(_rmul(dphi.T, np.transpose(dsel, (1, 0, 2))), (1, 0, 2)) \
                / hsel[None]
            if objective == 'log':
                jr = np.concatenate([(-g.real / rec.sigma[None])[:, rec.mask],
                                     (-g.imag / rec.sigma[None])[:, rec.mask]], axis=1)
            else:
                jm = (g.real * np.abs(hsel)[None]) / rec.norm_mag[None, None]
                jp = g.imag / rec.norm_pha[None, None]
                jr = np.concatenate([jm[:, rec.mask], jp[:, rec.mask]], axis=1)
            js.append(jr.T)
    r = np.concatenate(rs)
    if not np.all(np.isfinite(r)):
        r = np.nan_to_num(r, nan=1e6, posinf=1e6, neginf=-1e6)
    return r, (np.concatenate(js, axis=0) if jac else None)


def _thesis_value(recs: Sequence[_Record], params: _Params, u: FloatArray) -> float:
    tot = 0.0
    for rec in recs:
        thesis_rec = dataclasses.replace(rec, mask=np.isfinite(rec.hm) & (np.abs(rec.hm) > 0))
        r, _ = _residuals([thesis_rec], params, u, 'thesis', jac=False)
        tot += float(r @ r)
    return tot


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


def _at_bound(params: _Params, u: FloatArray, lo: FloatArray, hi: FloatArray
              ) -> tuple[str, ...]:
    out = []
    j = 0
    span = hi - lo
    for b in params.blocks:
        n = 6 if b.kind == 'chol' else 1
        sl = slice(j, j + n)
        if np.any((u[sl] - lo[sl] < 1e-6 * span[sl]) | (hi[sl] - u[sl] < 1e-6 * span[sl])):
            out.extend(b.names)
        j += n
    return tuple(out)


def _derived(template: BiodynamicModel, params: _Params, u: FloatArray, cov_u: FloatArray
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


def _finalise_model(ev: _ModelEval, template: BiodynamicModel, values: Mapping[str, float],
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


# ---------------------------------------------------------------------------------- prediction
def prediction_error(model: BiodynamicModel, data: FrfData | Sequence[FrfData],
                     band_hz: Sequence[float] = (0.5, 20.0), *,
                     channels: Sequence[tuple[str, str]] | None = None,
                     min_coherence: float = 0.3, welch_kernel: bool = True) -> dict[str, Any]:
    """
    How well a (fixed) model predicts recordings: the held-out check of an identification.

    The model is compared as :func:`identify` compares it: smoothed by the Welch kernel
    (``welch_kernel``), coherence-weighted, rebuilt for each record's subject when the
    record carries one.

    Returns
    -------
    dict
        ``chi2_per_residual`` (coherence-weighted log residual; about 1 when the model
        predicts within the measurement noise), ``rms_log_magnitude`` (natural log),
        ``rms_phase_rad``, ``thesis_objective``, ``n_residuals``, ``channels``.
    """
    records = [data] if isinstance(data, FrfData) else list(data)
    band = (float(band_hz[0]), float(band_hz[1]))
    tot = {'chi2': 0.0, 'n': 0, 'lm2': 0.0, 'ph2': 0.0, 'thesis': 0.0}
    chans: list[tuple[str, str]] = []
    base_model = model
    for rec in records:
        model = base_model
        if rec.subject and any(rec.subject.get(k) not in (None, base_model.subject[k])
                               for k in ('mass_kg', 'height_m', 'posture')):
            subj = {**base_model.subject, **{k: v for k, v in rec.subject.items()
                                             if v is not None}}
            model = build_model(base_model.family, subj['mass_kg'], subj['height_m'],
                                subj['posture'], _template_overrides(base_model))
        pairs = _select_channels(model, rec, band, channels)
        rows = np.flatnonzero((rec.f >= band[0]) & (rec.f <= band[1]) & (rec.f > 0))
        if not pairs or rows.size == 0:
            raise FitError(f'{rec.source or "recording"}: no channel or bin to compare with '
                           f'{model.name}')
        kern = rec.welch_kernel() if welch_kernel and rec.f.size > 1 else None
        if kern is not None:
            f_eval, smooth = _kernel_grid(rec.f[rows], kern[0] * float(rec.f[1] - rec.f[0]),
                                          kern[1])
            hmod = np.einsum('ge,pme->pmg', smooth, model.frequency_response(f_eval))
        else:
            hmod = model.frequency_response(rec.f[rows])
        var = rec.relative_variance()
        for q, p, o, i in pairs:
            hm = rec.h[rows, q, p]
            hs = hmod[o, i]
            ok = (np.isfinite(hm) & (np.abs(hm) > 0)
                  & (rec.coherence[rows, q, p] >= min_coherence)
                  & np.isfinite(var[rows, q, p]))
            lr = np.log(hm[ok] / hs[ok])
            sig2 = var[rows, q, p][ok] / 2.0
            tot['chi2'] += float(np.sum((lr.real ** 2 + lr.imag ** 2) / sig2))
            tot['n'] += 2 * int(ok.sum())
            tot['lm2'] += float(np.sum(lr.real ** 2))
            tot['ph2'] += float(np.sum(lr.imag ** 2))
            fin = np.isfinite(hm) & (np.abs(hm) > 0)
            nm = np.sqrt(np.sum(np.abs(hm[fin]) ** 2))
            npha = max(float(np.sqrt(np.sum(np.unwrap(np.angle(hm[fin])) ** 2))),
                       1e-3 * math.sqrt(fin.sum()))
            tot['thesis'] += float(np.sum(((np.abs(hs[fin]) - np.abs(hm[fin])) / nm) ** 2)
                                   + np.sum((np.angle(hs[fin] * np.conj(hm[fin])) / npha) ** 2))
            lab = (rec.output_labels[q], rec.input_labels[p])
            if lab not in chans:
                chans.append(lab)
    n = max(tot['n'], 1)
    return {'chi2_per_residual': tot['chi2'] / n,
            'rms_log_magnitude': math.sqrt(2 * tot['lm2'] / n),
            'rms_phase_rad': math.sqrt(2 * tot['ph2'] / n),
            'thesis_objective': tot['thesis'], 'n_residuals': tot['n'],
            'channels': [{'output': o, 'input': i} for o, i in chans]}
