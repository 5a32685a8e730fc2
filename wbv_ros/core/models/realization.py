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
- ``vector_fit``: a rational approximation with stable poles of sampled frequency responses
  (Gustavsen and Semlyen 1999, real-pole-pair formulation, unstable poles flipped), realized as
  a ``StateSpace``. It is used to turn the non-causal muscle form into a causal stable system
  that matches it inside a stated band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models.statespace import StateSpace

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
    return 0.5 * (out + out.T)


@dataclass(frozen=True)
class FitReport:
    """
    Quality of a rational fit over its band.

    Attributes
    ----------
    npoles : int
        Number of poles per input (complex pairs counted twice).
    band_hz : tuple of float
        Fitting band [Hz].
    max_abs_error : float
        max |H_fit - H_target| over the band and all channels.
    max_rel_error : float
        ``max_abs_error`` divided by max |H_target| of the same channel (worst channel).
    """

    npoles: int
    band_hz: tuple[float, float]
    max_abs_error: float
    max_rel_error: float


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


def vector_fit(f_hz: FloatArray, h: ComplexArray, npairs: int, n_iter: int = 15,
               weight: FloatArray | None = None) -> tuple[ComplexArray, FloatArray, FloatArray]:
    """
    Fit ``h(s) ~ sum_n c_n/(s - a_n) (+ conjugates) + d`` with common stable poles.

    Parameters
    ----------
    f_hz : numpy.ndarray
        Sample frequencies [Hz], shape (nf,), ascending.
    h : numpy.ndarray
        Samples, shape (nf, ncol) (each column one scalar response).
    npairs : int
        Order / 2: the fit starts from ``npairs`` complex pairs; relocation may turn a pair into
        two real poles (order is kept).
    n_iter : int
        Pole-relocation iterations.
    weight : numpy.ndarray, optional
        Per-sample, per-column weights, shape (nf, ncol).

    Returns
    -------
    poles : numpy.ndarray
        Real poles and upper-half-plane members of complex pairs, all with Re < 0.
    resid : numpy.ndarray
        Real coefficients (ncol, npar) in the order of ``_basis``.
    direct : numpy.ndarray
        Direct terms, shape (ncol,).
    """
    s = 2j * np.pi * np.asarray(f_hz, dtype=np.float64)
    hh = np.asarray(h, dtype=np.complex128)
    nf, ncol = hh.shape
    wt = np.ones((nf, ncol)) if weight is None else np.asarray(weight, dtype=np.float64)
    beta = 2 * np.pi * np.geomspace(f_hz[0], f_hz[-1], npairs)
    poles = (-beta / 100.0 + 1j * beta).astype(np.complex128)
    for _ in range(n_iter):
        phi = _basis(s, poles)
        npar = phi.shape[1]
        rows = []
        rhs = []
        for col in range(ncol):
            w = wt[:, col][:, None]
            a_own = np.hstack([phi, np.ones((nf, 1))]) * w
            a_sig = -(hh[:, col][:, None] * phi) * w
            full = np.hstack([a_own, a_sig])
            full_r = np.vstack([full.real, full.imag])
            b_r = np.concatenate([(hh[:, col] * wt[:, col]).real,
                                  (hh[:, col] * wt[:, col]).imag])
            q, r = np.linalg.qr(full_r)
            nown = npar + 1
            rows.append(r[nown:, nown:])
            rhs.append((q.T @ b_r)[nown:])
        sig = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)[0]
        amat, bvec = _blocks(poles)
        new = np.linalg.eigvals(amat - np.outer(bvec, sig))
        new = np.where(new.real > 0, -new.real + 1j * new.imag, new)
        real = [complex(a.real, 0.0) for a in new if _is_real(a)]
        cplx = [a for a in new if not _is_real(a) and a.imag > 0]
        poles = np.array(sorted(real, key=lambda z: z.real) + sorted(cplx, key=abs),
                         dtype=np.complex128)
    phi = _basis(s, poles)
    npar = phi.shape[1]
    resid = np.zeros((ncol, npar))
    direct = np.zeros(ncol)
    for col in range(ncol):
        w = wt[:, col][:, None]
        a_own = np.hstack([phi, np.ones((nf, 1))]) * w
        a_r = np.vstack([a_own.real, a_own.imag])
        b_r = np.concatenate([(hh[:, col] * wt[:, col]).real, (hh[:, col] * wt[:, col]).imag])
        sol = np.linalg.lstsq(a_r, b_r, rcond=None)[0]
        resid[col] = sol[:npar]
        direct[col] = sol[npar]
    return poles, resid, direct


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


def fit_stable(f_hz: FloatArray, h: ComplexArray, band_hz: tuple[float, float],
               max_pairs: int = 10, rel_tol: float = 2e-3) -> tuple[StateSpace, FitReport]:
    """
    Smallest stable rational realization of ``h`` meeting ``rel_tol`` in the band.

    Parameters
    ----------
    f_hz : numpy.ndarray
        Frequencies [Hz] spanning ``band_hz``.
    h : numpy.ndarray
        Target response, shape (noutputs, ninputs, nf).
    band_hz : tuple of float
        Band in which the error is measured [Hz].
    max_pairs : int
        Largest number of pole pairs tried.
    rel_tol : float
        Target for the worst channel's max |error| / max |target|.

    Returns
    -------
    (StateSpace, FitReport)
        Continuous stable system and its fit quality (the best one tried if none meets the
        tolerance).
    """
    p, m, nf = h.shape
    cols = h.reshape(p * m, nf).T
    scale = np.maximum(np.max(np.abs(cols), axis=0), 1e-300)
    inband = (f_hz >= band_hz[0]) & (f_hz <= band_hz[1])
    weight = np.ones_like(cols.real) / scale[None, :]
    best: tuple[StateSpace, FitReport] | None = None
    for npairs in range(1, max_pairs + 1):
        poles, resid, direct = vector_fit(f_hz, cols, npairs, weight=weight)
        if np.any(poles.real >= 0):
            continue
        sys = realize_fit(poles, resid, direct, p, m)
        err = np.abs(sys.frequency_response(f_hz[inband]) - h[:, :, inband])
        abs_err = float(err.max())
        rel_err = float(np.max(err.reshape(p * m, -1).max(axis=1) / scale))
        rep = FitReport(sys.nstates // m, (float(band_hz[0]), float(band_hz[1])), abs_err, rel_err)
        if best is None or rel_err < best[1].max_rel_error:
            best = (sys, rep)
        if rel_err <= rel_tol:
            break
    if best is None:
        raise ModelError('no stable rational fit found')
    return best
