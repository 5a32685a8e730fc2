# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model FRF evaluation of an identification: H(s) and dH/dphi, the residual, its Jacobian.

The residual is the complex log residual ``log(H_meas / H_model) / sigma`` (sigma^2 =
rel_var / 2, see :mod:`wbv_ros.core.fit.identify`) of each selected bin and channel, the model
smoothed by the Welch kernel; or the thesis' normalised magnitude and phase differences.
:func:`prediction_error` scores a fixed model the same way (the held-out check).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.errors import FitError, ModelError
from wbv_ros.core.fit.params import ParamMap, template_overrides
from wbv_ros.core.frf import FrfData, kernel_grid
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ['FitRecord', 'make_record', 'ModelEval', 'prediction_error', 'residuals',
           'select_channels', 'thesis_value']


class ModelEval:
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
        """Build the subject's model with the free parameters set to ``phi`` (SI units)."""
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


def _rmul(a: FloatArray, x: NDArray[np.complexfloating[Any, Any]]) -> ComplexArray:
    """Compute ``a @ x`` for real ``a`` and complex ``x`` by two real GEMMs (zgemm is slow)."""
    return (a @ np.ascontiguousarray(x.real)) + 1j * (a @ np.ascontiguousarray(x.imag))


@dataclass
class FitRecord:
    """One recording prepared for the fit: selected bins and channels, targets, weights."""

    data: FrfData
    ev: ModelEval
    f: FloatArray                      # selected bins [Hz]
    rows: NDArray[np.intp]             # selected bin indices into data.f
    pairs: list[tuple[int, int, int, int]]   # (data q, data p, model out, model in)
    mask: NDArray[np.bool_]            # (nf_sel, npairs) usable residuals
    hm: ComplexArray                   # (nf_sel, npairs) measured
    sigma: FloatArray                  # (nf_sel, npairs) std of log components
    norm_mag: FloatArray               # (npairs,) thesis normalisers
    norm_pha: FloatArray
    f_eval: FloatArray | None = None   # model grid (Welch-kernel neighbours included)
    smooth: FloatArray | None = None   # (nf_sel, n_eval): expected H1 = smooth @ H(f_eval)


def select_channels(model: BiodynamicModel, data: FrfData, band: tuple[float, float],
                    channels: Sequence[tuple[str, str]] | None
                    ) -> list[tuple[int, int, int, int]]:
    """
    Select the channels to fit: ``(data q, data p, model out, model in)`` index tuples.

    Either the named ``(output, input)`` ``channels``, or every channel the data and the model
    share that the model couples structurally within ``band`` [Hz] (not an exact zero).
    """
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


def make_record(rec: FrfData, ev: ModelEval, band: tuple[float, float],
                channels: Sequence[tuple[str, str]] | None, objective: str,
                min_coherence: float, min_averages: float, n_free: int,
                welch_kernel: bool = True) -> FitRecord:
    """
    Prepare one recording for the fit: bins in ``band`` [Hz], channels, mask and weights.

    Raises :class:`~wbv_ros.core.errors.FitError` when the recording cannot carry the fit: no
    channel in common with the model, too few Welch averages, too few bins or too low a
    coherence (below ``min_coherence`` in most bins).
    """
    name = rec.source or 'recording'
    pairs = select_channels(ev.m0, rec, band, channels)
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
        f_eval, smooth = kernel_grid(rec.f[rows], kern[0] * float(rec.f[1] - rec.f[0]),
                                     kern[1])
    return FitRecord(rec, ev, rec.f[rows], rows, pairs, mask, hm, sigma,
                     np.maximum(nmag, 1e-12), npha, f_eval, smooth)


def residuals(recs: Sequence[FitRecord], params: ParamMap, u: FloatArray, objective: str,
              jac: bool) -> tuple[FloatArray, FloatArray | None]:
    """
    Compute the stacked residual of all records at ``u`` and, with ``jac``, its Jacobian.

    ``objective`` 'log': real and imaginary parts of ``log(H_meas / H_model) / sigma``;
    otherwise the thesis' normalised magnitude and phase differences. Non-finite residuals are
    replaced by +-1e6 so that the solver steps back.
    """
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


def thesis_value(recs: Sequence[FitRecord], params: ParamMap, u: FloatArray) -> float:
    """Compute the thesis' objective at ``u``: the sum of squares over every finite bin."""
    tot = 0.0
    for rec in recs:
        thesis_rec = dataclasses.replace(rec, mask=np.isfinite(rec.hm) & (np.abs(rec.hm) > 0))
        r, _ = residuals([thesis_rec], params, u, 'thesis', jac=False)
        tot += float(r @ r)
    return tot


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
                                subj['posture'], template_overrides(base_model))
        pairs = select_channels(model, rec, band, channels)
        rows = np.flatnonzero((rec.f >= band[0]) & (rec.f <= band[1]) & (rec.f > 0))
        if not pairs or rows.size == 0:
            raise FitError(f'{rec.source or "recording"}: no channel or bin to compare with '
                           f'{model.name}')
        kern = rec.welch_kernel() if welch_kernel and rec.f.size > 1 else None
        if kern is not None:
            f_eval, smooth = kernel_grid(rec.f[rows], kern[0] * float(rec.f[1] - rec.f[0]),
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
