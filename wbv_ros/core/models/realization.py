# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Stable realizations of frequency-domain-only thesis forms.

Two of the thesis' structures are not stable time-domain systems (research/thesis_check.md
sections 2 and 5): the muscle law ``Z(jw) = (k_a + j w c_m)(1 + P w^2)`` (its jerk term puts a
root in the right half-plane for every positive parameter set) and Table 9's indefinite
damping matrix. This module provides

- ``nearest_psd``: the nearest symmetric positive semidefinite matrix (Frobenius norm,
  eigenvalue clipping, Higham 1988);
- ``allpass_realization``: a causal stable system with exactly the same |H(jw)| as a rational
  form with right-half-plane poles (each RHP pole is mirrored by an all-pass factor; only the
  phase changes, identically for every channel). The residues are found with the poles fixed
  (the final step of Gustavsen and Semlyen's vector fitting), which is exact for a rational H.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.models.statespace import StateSpace

__all__ = [
    'allpass_realization', 'AllpassReport', 'ComplexArray', 'fit_residues', 'FloatArray',
    'nearest_psd', 'polynomial_poles', 'realize_fit'
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def nearest_psd(mat: FloatArray) -> FloatArray:
    """
    Nearest symmetric positive semidefinite matrix in the Frobenius norm.

    Parameters
    ----------
    mat : numpy.ndarray
        Square matrix (it is symmetrised first).

    Returns
    -------
    numpy.ndarray
        ``V max(L, 0) V^T`` from the eigen-decomposition of ``(mat + mat^T)/2``.
    """
    sym = 0.5 * (np.asarray(mat, dtype=np.float64) + np.asarray(mat, dtype=np.float64).T)
    lam, vec = np.linalg.eigh(sym)
    out = (vec * np.clip(lam, 0.0, None)) @ vec.T
    psd: FloatArray = 0.5 * (out + out.T)
    return psd


def _is_real(a: complex) -> bool:
    return abs(a.imag) <= 1e-12 * max(1.0, abs(a))


def _basis(s: ComplexArray, poles: ComplexArray) -> ComplexArray:
    """Real-coefficient basis: one column per real pole, two per complex pair (nf, npar)."""
    cols = []
    for a in poles:
        p = 1.0 / (s - a)
        if _is_real(a):
            cols.append(p)
        else:
            q = 1.0 / (s - np.conj(a))
            cols.append(p + q)
            cols.append(1j * p - 1j * q)
    return np.array(cols).T


def _blocks(poles: ComplexArray) -> tuple[FloatArray, FloatArray]:
    """Real block-diagonal A and input vector b of a pole set (Gustavsen's real form)."""
    npar = sum(1 if _is_real(a) else 2 for a in poles)
    amat = np.zeros((npar, npar))
    bvec = np.zeros(npar)
    i = 0
    for a in poles:
        if _is_real(a):
            amat[i, i] = a.real
            bvec[i] = 1.0
            i += 1
        else:
            amat[i:i + 2, i:i + 2] = [[a.real, a.imag], [-a.imag, a.real]]
            bvec[i] = 2.0
            i += 2
    return amat, bvec


def realize_fit(poles: ComplexArray, resid: FloatArray, direct: FloatArray, noutputs: int,
                ninputs: int) -> StateSpace:
    """
    State-space realization of a ``vector_fit`` result.

    Columns of ``resid``/``direct`` are ordered output-major (column = out * ninputs + in).
    Each input gets its own copy of the pole set (``npar * ninputs`` states).
    """
    blk, bcol = _blocks(poles)
    npar = blk.shape[0]
    n = npar * ninputs
    a_m = np.zeros((n, n))
    b_m = np.zeros((n, ninputs))
    c_m = np.zeros((noutputs, n))
    d_m = np.zeros((noutputs, ninputs))
    for j in range(ninputs):
        sl = slice(j * npar, (j + 1) * npar)
        a_m[sl, sl] = blk
        b_m[sl, j] = bcol
        for o in range(noutputs):
            col = o * ninputs + j
            c_m[o, sl] = resid[col]
            d_m[o, j] = direct[col]
    return StateSpace(a_m, b_m, c_m, d_m)


def _split_poles(poles: ComplexArray) -> ComplexArray:
    """Real poles and upper-half-plane pair members, real first (basis order)."""
    real = sorted((complex(a.real, 0.0) for a in poles if _is_real(a)), key=lambda z: z.real)
    cplx = sorted((a for a in poles if not _is_real(a) and a.imag > 0), key=abs)
    return np.array(real + cplx, dtype=np.complex128)


def fit_residues(f_hz: FloatArray, h: ComplexArray, poles: ComplexArray) -> StateSpace:
    """
    Realize ``h`` (noutputs, ninputs, nf) as a proper rational matrix with the given poles.

    The residues and direct terms are the real least-squares solution on the samples
    (relative weighting per channel). When ``h`` really is rational with exactly these poles
    the realization is exact to rounding.
    """
    s = np.asarray(2j * np.pi * np.asarray(f_hz, dtype=np.float64), dtype=np.complex128)
    up = _split_poles(np.asarray(poles, dtype=np.complex128))
    phi = _basis(s, up)
    nf = s.size
    p, m, _ = h.shape
    npar = phi.shape[1]
    resid = np.zeros((p * m, npar))
    direct = np.zeros(p * m)
    base = np.hstack([phi, np.ones((nf, 1))])
    for o in range(p):
        for j in range(m):
            target = h[o, j]
            wt = 1.0 / np.maximum(np.abs(target), 1e-12 * max(np.abs(target).max(), 1e-300))
            a_w = base * wt[:, None]
            a_r = np.vstack([a_w.real, a_w.imag])
            b_r = np.concatenate([(target * wt).real, (target * wt).imag])
            colscale = np.maximum(np.linalg.norm(a_r, axis=0), 1e-300)
            sol = np.linalg.lstsq(a_r / colscale, b_r, rcond=None)[0] / colscale
            resid[o * m + j] = sol[:npar]
            direct[o * m + j] = sol[npar]
    return realize_fit(up, resid, direct, p, m)


def polynomial_poles(coeffs: list[FloatArray]) -> ComplexArray:
    """
    Finite roots of det(sum_k A_k s^k) = 0 for square matrices A_0..A_r (companion pencil).

    Infinite eigenvalues (singular leading coefficient) are dropped.
    """
    import scipy.linalg

    order = len(coeffs) - 1
    n = coeffs[0].shape[0]
    big = n * order
    amat = np.zeros((big, big))
    emat = np.eye(big)
    for k in range(order - 1):
        amat[k * n:(k + 1) * n, (k + 1) * n:(k + 2) * n] = np.eye(n)
    for k in range(order):
        amat[(order - 1) * n:, k * n:(k + 1) * n] = -coeffs[k]
    emat[(order - 1) * n:, (order - 1) * n:] = coeffs[order]
    lam = scipy.linalg.eigvals(amat, emat)
    finite = np.isfinite(lam) & (np.abs(lam) < 1e12)
    poles: ComplexArray = lam[finite].astype(np.complex128)
    return poles


@dataclass(frozen=True)
class AllpassReport:
    """
    How a reflected (all-pass) realization differs from the frequency-domain form.

    Attributes
    ----------
    reflected_poles : tuple of complex
        Right-half-plane poles of the thesis form that were mirrored to -conj(p) [1/s].
    band_hz : tuple of float
        Band of the comparison [Hz].
    max_magnitude_error : float
        max | |H_real| - |H_thesis| | / max |H_thesis| over the band and channels (only fit
        rounding: the all-pass factor has unit magnitude).
    max_phase_deviation_rad : float
        max |arg(H_real / H_thesis)| over the band (the all-pass phase, common to all channels).
    max_complex_rel_error : float
        max |H_real - H_thesis| / max |H_thesis| over the band (worst channel).
    """

    reflected_poles: tuple[complex, ...]
    band_hz: tuple[float, float]
    max_magnitude_error: float
    max_phase_deviation_rad: float
    max_complex_rel_error: float


def allpass_realization(h_func: Callable[[ComplexArray], ComplexArray], poles: ComplexArray,
                        band_hz: tuple[float, float] = (0.5, 20.0), reflect: bool = True
                        ) -> tuple[StateSpace, AllpassReport]:
    """
    Stable realization with the same |H(jw)| as a rational form that has RHP poles.

    ``H_real(s) = H(s) prod_i (s - p_i)/(s + conj(p_i))`` over the right-half-plane poles p_i
    (for a real pole with the sign ``(p_i - s)/(s + p_i)``, so every factor is +1 at s = 0 and
    the static gain H(0) is kept): the all-pass factor cancels them and puts their mirror
    images in the left half-plane, so the magnitude on the imaginary axis is unchanged for
    every channel and only the phase moves.

    Parameters
    ----------
    h_func : callable
        ``h_func(s)`` for complex ``s`` (nf,) returns (noutputs, ninputs, nf).
    poles : numpy.ndarray
        All finite poles of H (both members of conjugate pairs).
    band_hz : tuple of float
        Band for the report [Hz].
    reflect : bool
        False realizes H as it is (keeping unstable poles), e.g. for a statically unstable
        model whose divergence is physical.
    """
    poles = np.asarray(poles, dtype=np.complex128)
    rhp = [a for a in poles if a.real > 0 and (_is_real(a) or a.imag > 0)] if reflect else []
    new = np.array([a if a.real <= 0 or not reflect else -np.conj(a) for a in poles],
                   dtype=np.complex128)
    mags = np.abs(new[np.abs(new) > 0])
    lo = max(1e-3, float(mags.min()) / (2 * np.pi) / 30.0) if mags.size else 1e-2
    hi = float(mags.max()) / (2 * np.pi) * 30.0 if mags.size else 1e3
    f_fit = np.geomspace(min(lo, band_hz[0] / 2), max(hi, 2 * band_hz[1]), 600)

    def allpass(s: ComplexArray) -> ComplexArray:
        # a real pole uses (a - s)/(s + a): +1 at s = 0, so the realization keeps the static
        # gain H(0) (the body follows the platform at 0 Hz); a conjugate pair's factor is +1
        # at s = 0 already. |factor(jw)| = 1 either way.
        out = np.ones_like(s)
        for a in rhp:
            if _is_real(a):
                out = out * (a.real - s) / (s + a.real)
            else:
                out = out * (s - a) / (s + np.conj(a)) * (s - np.conj(a)) / (s + a)
        return out

    s_fit = np.asarray(2j * np.pi * f_fit, dtype=np.complex128)
    target = h_func(s_fit) * allpass(s_fit)[None, None, :]
    sys = fit_residues(f_fit, target, new)
    f_band = np.geomspace(band_hz[0], band_hz[1], 400)
    h_th = h_func(np.asarray(2j * np.pi * f_band, dtype=np.complex128))
    h_re = sys.frequency_response(f_band)
    scale = np.maximum(np.abs(h_th).max(axis=2, keepdims=True), 1e-300)
    mag_err = float(np.max(np.abs(np.abs(h_re) - np.abs(h_th)) / scale))
    cplx_err = float(np.max(np.abs(h_re - h_th) / scale))
    ok = np.abs(h_th) > 1e-9 * scale
    phase = float(np.max(np.abs(np.angle(h_re[ok] / h_th[ok])))) if np.any(ok) else 0.0
    rep = AllpassReport(tuple(complex(a) for a in rhp), (float(band_hz[0]), float(band_hz[1])),
                        mag_err, phase, cplx_err)
    return sys, rep
