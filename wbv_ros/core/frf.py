# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The measured frequency response (FRF) of a recording, as the fit and the diagnosis read it.

:class:`FrfData` holds H1, coherence and the Welch set-up of one recording (or of several
combined by :func:`combine_geometric_mean`, the thesis' Eq. 2.3). The Welch kernel
(:meth:`FrfData.welch_kernel`, :func:`kernel_grid`) is the smoothing of H by the window's
spectral leakage, which both compare the model through. :func:`midpoint_halves` is the one
rule that cuts a recording into the two disjoint halves of the held-out check, and
:func:`frf_with_halves` applies it to sampled arrays.

Public API::

    FrfData.from_transmissibility(tr, source=..., subject=..., welch=...)
    combine_geometric_mean(records) -> FrfData
    kernel_grid(f, offset_hz, w1) -> (f_eval, smooth)
    bin_correlation(window, nperseg) -> squared bin correlations at lag 1, 2, ...
    midpoint_halves(stamps, span) -> [(first_mask, second_mask), ...]
    frf_with_halves(u, y, fs, nperseg, input_labels, output_labels) -> (full, a, b)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
import scipy.signal

from wbv_ros.core.errors import DataError

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
BoolArray = NDArray[np.bool_]

__all__ = ['bin_correlation', 'combine_geometric_mean', 'FrfData', 'frf_with_halves',
           'kernel_grid', 'midpoint_halves']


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
        """Check the shapes: h and coherence (nf, q, p), multiple coherence (nf, q)."""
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


def kernel_grid(f: FloatArray, off: float, w1: float) -> tuple[FloatArray, FloatArray]:
    """
    Model grid and weights of the three-point Welch kernel (:meth:`FrfData.welch_kernel`).

    Parameters
    ----------
    f : numpy.ndarray (nf,)
        Bins the measurement is compared at [Hz].
    off : float
        Kernel offset [Hz] (``a * df``).
    w1 : float
        Side weight of the kernel.

    Returns
    -------
    f_eval : numpy.ndarray (n_eval,)
        Frequencies the model is evaluated at [Hz] (the bins and their neighbours).
    smooth : numpy.ndarray (nf, n_eval)
        Expected H1 at ``f`` = ``smooth @ H(f_eval)``; bins whose lower neighbour would be
        at or below 0 Hz take the model unsmoothed.
    """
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


def bin_correlation(data: FrfData) -> tuple[float, ...]:
    """
    Squared correlation of Welch bins at lag 1, 2, ... 8 of the record's window.

    ``rho_l^2`` with ``rho_l = |DFT(w^2)[l]| / sum w^2`` (Hann: 4/9, 1/36, 0, ...); the
    variance of a sum of neighbouring standardised residuals follows from it.
    """
    nper = data.nperseg or 512
    w2 = np.asarray(scipy.signal.get_window(data.window, nper), float) ** 2
    rho = np.abs(np.fft.rfft(w2)) / w2.sum()
    return tuple(float(r * r) for r in rho[1:min(rho.size, 9)])


def frf_with_halves(u: FloatArray, y: FloatArray, fs: float, nperseg: int,
                    input_labels: Sequence[str], output_labels: Sequence[str], *,
                    source: str = '', subject: Mapping[str, Any] | None = None
                    ) -> tuple[FrfData, FrfData, FrfData]:
    """
    H1 of a whole recording and of its two time halves (Hann, 50 % overlap).

    Parameters
    ----------
    u : numpy.ndarray (n, p)
        Platform accelerations [m/s^2].
    y : numpy.ndarray (n, q)
        Body accelerations [m/s^2].
    fs : float
        Sample rate [Hz].
    nperseg : int
        Welch segment [samples].
    input_labels, output_labels : sequence of str
        Channel names.
    source : str
        Provenance.
    subject : mapping, optional
        Subject of the recording.

    Returns
    -------
    (full, first_half, second_half) : FrfData
        The halves hold disjoint segments (independent noise): the held-out data of the
        2-fold check.
    """
    from wbv_ros.core.spectral import CrossSpectralAccumulator, transmissibility, WelchConfig
    u = np.atleast_2d(np.asarray(u, float))
    y = np.atleast_2d(np.asarray(y, float))
    if u.shape[0] != y.shape[0] or u.shape[0] < 4 * nperseg:
        raise DataError(f'need equal-length u, y of at least {4 * nperseg} samples')
    cfg = WelchConfig(fs=fs, nperseg=nperseg, noverlap=nperseg // 2)
    out = []
    first, second = midpoint_halves([np.arange(u.shape[0])], (0, u.shape[0]))[0]
    whole = np.ones(u.shape[0], bool)
    for sel, tag in ((whole, ''), (first, '#a'), (second, '#b')):
        acc = CrossSpectralAccumulator(cfg, u.shape[1], y.shape[1])
        acc.push(u[sel], y[sel])
        tr = transmissibility(acc.estimate(), tuple(input_labels), tuple(output_labels))
        out.append(FrfData.from_transmissibility(tr, source=source + tag, subject=subject,
                                                 welch=cfg))
    return out[0], out[1], out[2]


def midpoint_halves(stamps: Sequence[NDArray[np.int64]], span: tuple[int, int]
                    ) -> list[tuple[BoolArray, BoolArray]]:
    """
    Return the held-out split: every stream cut at the middle of the common time span.

    Parameters
    ----------
    stamps : sequence of numpy.ndarray of int
        Sample times of each stream (any integer unit: ns for bags, sample index for arrays).
    span : (start, end)
        Common span of the streams in the same unit; the cut is at ``(start + end) // 2``.

    Returns
    -------
    list of (first, second)
        Per stream, the masks of the samples before the cut and at or after it: disjoint
        halves with independent noise (the 2-fold check of the diagnosis).
    """
    mid = (int(span[0]) + int(span[1])) // 2
    return [(np.asarray(t) < mid, np.asarray(t) >= mid) for t in stamps]
