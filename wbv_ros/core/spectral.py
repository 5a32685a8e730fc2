# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Streaming Welch cross-spectral estimates and transmissibility.

Conventions follow ``scipy.signal.csd``: for input ``x`` (platform) and output ``y`` (body),
``gxy = conj(X) * Y`` (scaled), so ``H1 = gxy / gxx`` and
``coherence = |gxy|**2 / (gxx * gyy)``. Spectra are one-sided densities in (m/s²)²/Hz unless
``scaling='spectrum'``.

The accumulator keeps, for p inputs and q outputs, the input cross-spectral matrix
``gxx`` (p × p), the input/output matrix ``gxy`` (p × q) and the output auto-spectra ``gyy``
(q). Each segment is transformed once per channel and all products are formed from that one
FFT (one batched matrix product), which is what makes it faster than ``scipy.signal.csd``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
import enum
import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.fft
import scipy.signal
import scipy.stats

from wbv_ros.core.errors import ConfigError, DataError

__all__ = [
    'Averaging', 'band_mean', 'ComplexArray', 'CrossSpectra', 'CrossSpectralAccumulator',
    'DETRENDS', 'find_peaks', 'FloatArray', 'geometric_mean', 'parse_averaging', 'Peak',
    'Transmissibility', 'transmissibility', 'WelchConfig'
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


class Averaging(enum.Enum):
    """How segment periodograms are averaged."""

    CUMULATIVE = 'cumulative'
    """Plain mean of every segment since the last reset (equals ``scipy.signal.csd``)."""
    SLIDING = 'sliding'
    """Mean of the last ``n_sliding`` segments."""
    EXPONENTIAL = 'exponential'
    """Weighted mean, weight ``exp(-age / tau_segments)`` for a segment ``age`` segments old."""


DETRENDS = ('constant', 'linear', 'none')


@dataclass(frozen=True)
class WelchConfig:
    """
    Settings of a Welch estimate.

    Parameters
    ----------
    fs : float
        Sample rate of the (aligned) streams [Hz].
    nperseg : int
        Segment length [samples].
    noverlap : int
        Overlap between segments [samples], ``0 <= noverlap < nperseg``.
    window : str
        Any name ``scipy.signal.get_window`` accepts ('hann', 'hamming', 'blackman', ...);
        periodic (DFT-even), as in ``scipy.signal.csd``.
    detrend : {'constant', 'linear', 'none'}
        Per-segment detrend. 'constant' removes gravity and sensor bias.
    scaling : {'density', 'spectrum'}
        (m/s²)²/Hz or (m/s²)².
    averaging : Averaging
        Cumulative, sliding or exponential.
    n_sliding : int
        Segments kept by sliding averaging.
    tau_segments : float
        Time constant of exponential forgetting [segments].
    """

    fs: float
    nperseg: int = 1024
    noverlap: int = 512
    window: str = 'hann'
    detrend: str = 'constant'
    scaling: str = 'density'
    averaging: Averaging = Averaging.CUMULATIVE
    n_sliding: int = 32
    tau_segments: float = 16.0

    def __post_init__(self) -> None:
        """Check the settings (raises ConfigError naming the first bad one)."""
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise ConfigError(f'fs={self.fs!r} must be a positive finite rate in Hz')
        if int(self.nperseg) != self.nperseg or self.nperseg < 8:
            raise ConfigError(f'nperseg={self.nperseg!r} must be an integer >= 8')
        if int(self.noverlap) != self.noverlap or not 0 <= self.noverlap < self.nperseg:
            raise ConfigError(
                f'noverlap={self.noverlap!r} must be an integer with 0 <= noverlap < '
                f'nperseg={self.nperseg}')
        if self.detrend not in DETRENDS:
            raise ConfigError(f'detrend={self.detrend!r} must be one of {DETRENDS}')
        if self.scaling not in ('density', 'spectrum'):
            raise ConfigError(f"scaling={self.scaling!r} must be 'density' or 'spectrum'")
        if not isinstance(self.averaging, Averaging):
            object.__setattr__(self, 'averaging', parse_averaging(self.averaging))
        if int(self.n_sliding) != self.n_sliding or self.n_sliding < 1:
            raise ConfigError(f'n_sliding={self.n_sliding!r} must be an integer >= 1')
        if not (math.isfinite(self.tau_segments) and self.tau_segments > 0):
            raise ConfigError(f'tau_segments={self.tau_segments!r} must be > 0')
        try:
            scipy.signal.get_window(self.window, self.nperseg)
        except (ValueError, TypeError) as err:
            raise ConfigError(f'window={self.window!r} is not a scipy window: {err}') from err

    @property
    def step(self) -> int:
        """Hop between segment starts [samples]."""
        return self.nperseg - self.noverlap

    @property
    def frequencies(self) -> FloatArray:
        """One-sided frequency grid [Hz]."""
        return np.asarray(np.fft.rfftfreq(self.nperseg, d=1.0 / self.fs), dtype=np.float64)

    def scipy_kwargs(self) -> dict[str, Any]:
        """Every argument ``scipy.signal.csd`` needs to reproduce a cumulative estimate."""
        return dict(fs=self.fs, window=self.window, nperseg=self.nperseg,
                    noverlap=self.noverlap, nfft=self.nperseg,
                    detrend=False if self.detrend == 'none' else self.detrend,
                    return_onesided=True, scaling=self.scaling, average='mean')


def parse_averaging(value: object) -> Averaging:
    """Turn 'cumulative' / 'sliding' / 'exponential' (or an Averaging) into an Averaging."""
    if isinstance(value, Averaging):
        return value
    try:
        return Averaging(str(value))
    except ValueError:
        names = [a.value for a in Averaging]
        raise ConfigError(f'averaging={value!r} must be one of {names}') from None


@dataclass(frozen=True)
class CrossSpectra:
    """
    An averaged cross-spectral matrix.

    Attributes
    ----------
    f : ndarray, shape (nf,)
        Frequencies [Hz].
    gxx : ndarray, shape (nf, p, p)
        Input cross-spectral matrix, ``gxx[k, i, j] = E[conj(X_i) X_j]``.
    gxy : ndarray, shape (nf, p, q)
        Input/output cross-spectra, ``gxy[k, i, j] = E[conj(X_i) Y_j]``.
    gyy : ndarray, shape (nf, q)
        Output auto-spectra (real).
    n_averages : float
        Number of segments averaged (effective number for exponential averaging).
    n_segments : int
        Segments pushed since the last reset.
    """

    f: FloatArray
    gxx: ComplexArray
    gxy: ComplexArray
    gyy: FloatArray
    n_averages: float
    n_segments: int

    @property
    def p(self) -> int:
        """Number of inputs."""
        return int(self.gxx.shape[1])

    @property
    def q(self) -> int:
        """Number of outputs."""
        return int(self.gxy.shape[2])


class CrossSpectralAccumulator:
    """
    Streaming Welch estimate of the cross-spectral matrix of p inputs and q outputs.

    Feed blocks of any size with :meth:`push`; a segment is taken every ``step`` samples once
    ``nperseg`` samples are there, exactly as ``scipy.signal.csd`` cuts the concatenated
    record. With cumulative averaging :meth:`estimate` equals ``scipy.signal.csd`` on the
    concatenated record for any block split.

    Parameters
    ----------
    config : WelchConfig
        Welch settings.
    p, q : int
        Number of input and output channels.
    """

    def __init__(self, config: WelchConfig, p: int, q: int) -> None:
        if p < 1 or q < 0:
            raise ConfigError(f'need p >= 1 inputs and q >= 0 outputs, got {p=}, {q=}')
        self.config = config
        self.p = int(p)
        self.q = int(q)
        self._win = np.asarray(scipy.signal.get_window(config.window, config.nperseg),
                               dtype=np.float64)
        self._win_fft = scipy.fft.rfft(self._win)
        scale = 1.0 / (config.fs * np.sum(self._win ** 2)) if config.scaling == 'density' \
            else 1.0 / np.sum(self._win) ** 2
        nf = config.nperseg // 2 + 1
        # One-sided: double every bin except DC (and Nyquist for even nperseg), as scipy does.
        self._scale = np.full(nf, 2.0 * scale)
        self._scale[0] = scale
        if config.nperseg % 2 == 0:
            self._scale[-1] = scale
        self._f = config.frequencies
        self.reset()

    def reset(self) -> None:
        """Forget all averages and any partial segment."""
        nf = self._f.size
        p, m = self.p, self.p + self.q
        # Samples not yet in a segment: rows [0, _n) of a reused buffer (appending to it is
        # O(new samples), not O(nperseg) per push as a concatenation would be).
        self._buf = np.empty((self._buf_rows(), m))
        self._n = 0
        # Sums are kept (input, channel, frequency), frequency contiguous: each segment adds
        # one elementwise product with long inner loops; estimate() transposes once.
        self._sum_xz = np.zeros((p, m, nf), dtype=np.complex128)
        self._sum_yy = np.zeros((self.q, nf))
        self._weight = 0.0
        self._weight_sq = 0.0
        self._n_segments = 0
        self._history: deque[tuple[ComplexArray, FloatArray]] = deque()
        self._version = getattr(self, '_version', -1) + 1

    def discard_partial(self) -> int:
        """
        Drop the samples of a segment not yet complete (keep the averages).

        Used when the stream breaks (a long gap): the next segment starts after the break.

        Returns
        -------
        int
            Number of samples dropped.
        """
        n = self._n
        self._n = 0
        return n

    @property
    def n_segments(self) -> int:
        """Segments added since the last reset."""
        return self._n_segments

    @property
    def pending(self) -> int:
        """Samples waiting for the next segment."""
        return self._n

    @property
    def version(self) -> int:
        """
        Changes whenever :meth:`estimate` would (a segment averaged, a reset), never back.

        A caller can keep what it derived from an estimate until the version changes.
        """
        return self._version

    def push(self, x: ArrayLike, y: ArrayLike | None = None) -> int:
        """
        Add a block of samples.

        Parameters
        ----------
        x : array_like, shape (n, p)
            Input samples [m/s²].
        y : array_like, shape (n, q)
            Output samples [m/s²]; may be omitted when q == 0.

        Returns
        -------
        int
            Number of new segments averaged.
        """
        x = np.asarray(x, dtype=np.float64)
        if x.ndim == 1 and self.p == 1:
            x = x[:, None]
        if y is None:
            y = np.empty((x.shape[0], 0))
        y = np.asarray(y, dtype=np.float64)
        if y.ndim == 1 and self.q == 1:
            y = y[:, None]
        if x.ndim != 2 or x.shape[1] != self.p or y.ndim != 2 or y.shape[1] != self.q \
                or x.shape[0] != y.shape[0]:
            raise DataError(f'push expects x (n, {self.p}) and y (n, {self.q}); got '
                            f'{x.shape} and {y.shape}')
        n = x.shape[0]
        if n == 0:
            return 0
        end = self._n + n
        if end > self._buf.shape[0]:
            grown = np.empty((max(end, 2 * self._buf.shape[0]), self._buf.shape[1]))
            grown[:self._n] = self._buf[:self._n]
            self._buf = grown
        self._buf[self._n:end, :self.p] = x
        self._buf[self._n:end, self.p:] = y
        self._n = end
        cfg = self.config
        if end < cfg.nperseg:
            return 0
        nseg = (end - cfg.nperseg) // cfg.step + 1
        # Segments in chunks (bounded temporaries for big pushes), channel-major so that
        # detrend, window and FFT run along contiguous memory.
        for s0 in range(0, nseg, self._CHUNK):
            ns = min(self._CHUNK, nseg - s0)
            a = s0 * cfg.step
            span = np.ascontiguousarray(self._buf[a:a + (ns - 1) * cfg.step + cfg.nperseg].T)
            segs = np.lib.stride_tricks.sliding_window_view(span, cfg.nperseg, axis=1)
            self._add_segments(segs[:, ::cfg.step][:, :ns])  # (m, ns, nperseg)
        rest = end - nseg * cfg.step
        if self._buf.shape[0] > 4 * self._buf_rows():
            # A big push grew the buffer: do not keep the memory.
            keep = np.empty((max(self._buf_rows(), rest), self._buf.shape[1]))
            keep[:rest] = self._buf[nseg * cfg.step:end]
            self._buf = keep
        else:
            self._buf[:rest] = self._buf[nseg * cfg.step:end]
        self._n = rest
        return int(nseg)

    _CHUNK = 64
    """Segments transformed together."""

    def _buf_rows(self) -> int:
        return 2 * self.config.nperseg + 1024

    def _add_segments(self, segs: FloatArray) -> None:
        cfg = self.config
        if cfg.detrend == 'linear':
            segs = scipy.signal.detrend(segs, axis=-1, type='linear')
        # scipy.fft: the FFT scipy.signal.csd itself uses, and faster than numpy.fft here.
        z = scipy.fft.rfft(segs * self._win, n=cfg.nperseg, axis=-1)  # (m, nseg, nf)
        if cfg.detrend == 'constant':
            # FFT(w (x - mean)) = FFT(w x) - mean FFT(w): one pass over the data saved.
            z -= segs.mean(axis=-1, keepdims=True) * self._win_fft
        zx = z[:self.p]
        zy = z[self.p:]
        nseg = z.shape[1]
        if cfg.averaging is Averaging.CUMULATIVE:
            if nseg < 8:
                for k in range(nseg):
                    self._sum_xz += np.conj(zx[:, k, None, :]) * z[None, :, k, :]
            else:
                zt = z.transpose(2, 1, 0)  # (nf, nseg, m)
                self._sum_xz += (np.conj(zt[:, :, :self.p]).transpose(0, 2, 1) @ zt
                                 ).transpose(1, 2, 0)
            self._sum_yy += np.sum(zy.real ** 2 + zy.imag ** 2, axis=1)
            self._weight += nseg
            self._weight_sq += nseg
        else:
            for k in range(nseg):
                pxz = np.conj(zx[:, k, None, :]) * z[None, :, k, :]
                pyy = zy[:, k].real ** 2 + zy[:, k].imag ** 2
                self._add_one(pxz, pyy)
        self._n_segments += nseg
        self._version += 1

    def _add_one(self, pxz: ComplexArray, pyy: FloatArray) -> None:
        cfg = self.config
        if cfg.averaging is Averaging.SLIDING:
            self._history.append((pxz, pyy))
            self._sum_xz += pxz
            self._sum_yy += pyy
            self._weight += 1.0
            if len(self._history) > cfg.n_sliding:
                old_xz, old_yy = self._history.popleft()
                self._sum_xz -= old_xz
                self._sum_yy -= old_yy
                self._weight -= 1.0
            self._weight_sq = self._weight
            if self._n_segments % (16 * cfg.n_sliding) == 0:
                # Re-sum now and then so that the running subtraction never drifts.
                self._sum_xz = np.sum([h[0] for h in self._history], axis=0)
                self._sum_yy = np.sum([h[1] for h in self._history], axis=0)
        else:
            a = math.exp(-1.0 / cfg.tau_segments)
            self._sum_xz = a * self._sum_xz + pxz
            self._sum_yy = a * self._sum_yy + pyy
            self._weight = a * self._weight + 1.0
            self._weight_sq = a * a * self._weight_sq + 1.0

    @property
    def n_averages(self) -> float:
        """Averages in the estimate: segments, or (Σw)²/Σw² for exponential weights."""
        if self._weight_sq == 0.0:
            return 0.0
        return self._weight ** 2 / self._weight_sq

    def estimate(self) -> CrossSpectra:
        """
        Return the current averaged spectra.

        Raises
        ------
        DataError
            If no segment has been averaged yet.
        """
        if self._weight <= 0.0:
            raise DataError(f'no complete segment yet ({self.pending} of '
                            f'{self.config.nperseg} samples)')
        g = (self._sum_xz * (self._scale / self._weight)).transpose(2, 0, 1)
        gyy = np.ascontiguousarray((self._sum_yy * (self._scale / self._weight)).T)
        return CrossSpectra(f=self._f.copy(), gxx=np.ascontiguousarray(g[:, :, :self.p]),
                            gxy=np.ascontiguousarray(g[:, :, self.p:]), gyy=gyy,
                            n_averages=self.n_averages, n_segments=self._n_segments)


@dataclass(frozen=True)
class Transmissibility:
    """
    Transmissibility estimates from one :class:`CrossSpectra`.

    All arrays are indexed ``[k, output, input]`` (frequency first).

    Attributes
    ----------
    f : ndarray (nf,)
        Frequencies [Hz].
    h1 : ndarray (nf, q, p)
        ``H1 = Gxx⁻¹ Gxy`` (thesis Eq. 3.2), transposed to output × input. With one input
        this is ``gxy / gxx``.
    h2 : ndarray (nf, q, p)
        Per-pair ``H2 = gyy / gyx`` (single-input definition).
    coherence : ndarray (nf, q, p)
        Ordinary coherence ``|gxy|² / (gxx gyy)`` of each pair.
    multiple_coherence : ndarray (nf, q)
        Multiple coherence of each output with all inputs.
    n_averages : float
        Averages behind the estimate.
    """

    f: FloatArray
    h1: ComplexArray
    h2: ComplexArray
    coherence: FloatArray
    multiple_coherence: FloatArray
    n_averages: float
    input_labels: tuple[str, ...] = ()
    output_labels: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

    def channel_labels(self) -> list[tuple[str, str]]:
        """``(output, input)`` label of every channel, outputs outer, inputs inner."""
        return [(o, i) for o in self.output_labels for i in self.input_labels]

    def magnitude_band(self, confidence: float = 0.95) -> tuple[FloatArray, FloatArray]:
        """
        Confidence band on ``|h1|`` from the coherence and the number of averages.

        The normalized random error of ``|H1|`` (Bendat & Piersol 2010, Eqs. 9.73 and 7.x for
        p inputs) is ``ε = sqrt((1 − γ²) / (2 (n − p + 1) γ²))`` with ``γ²`` the multiple
        coherence of the output (the ordinary coherence for one input) and ``n`` the averages;
        the band is ``|H1| (1 ± z ε)`` with ``z`` the normal quantile of ``confidence``. It is
        a random-error band: bias from leakage at sharp peaks is not in it.

        Returns
        -------
        lo, hi : ndarray (nf, q, p)
            Lower and upper bound of ``|h1|`` (lower clipped at 0).
        """
        p = self.h1.shape[2]
        n = self.n_averages
        mag = np.abs(self.h1)
        if n - p + 1 <= 0:
            return np.zeros_like(mag), np.full_like(mag, np.inf)
        z = scipy.stats.norm.ppf(0.5 + 0.5 * confidence)
        g2 = self.multiple_coherence[:, :, None] if p > 1 else self.coherence
        g2 = np.clip(g2, 1e-12, 1.0)
        eps = np.sqrt((1.0 - g2) / (2.0 * (n - p + 1) * g2))
        return np.maximum(mag * (1 - z * eps), 0.0), mag * (1 + z * eps)


def transmissibility(cs: CrossSpectra, input_labels: Sequence[str] = (),
                     output_labels: Sequence[str] = ()) -> Transmissibility:
    """
    Compute H1, H2, ordinary and multiple coherence from cross-spectra.

    H1 uses all inputs at once (``solve(gxx, gxy)``, never an inverse); where ``gxx`` is
    singular (e.g. a bin with no excitation) the result is NaN.

    Parameters
    ----------
    cs : CrossSpectra
        Averaged spectra.
    input_labels, output_labels : sequence of str
        Channel names, e.g. ``('platform.x', ...)`` and ``('head.z', ...)``.
    """
    p = cs.p
    gxx, gxy, gyy = cs.gxx, cs.gxy, cs.gyy
    dxx = np.real(np.einsum('kii->ki', gxx))  # (nf, p)
    with np.errstate(divide='ignore', invalid='ignore'):
        if p == 1:
            h1t = gxy / gxx
        else:
            h1t = _solve_or_nan(gxx, gxy)
        h1 = h1t.transpose(0, 2, 1)
        coh = (np.abs(gxy) ** 2 / (dxx[:, :, None] * gyy[:, None, :])).transpose(0, 2, 1)
        # (complex already: the dtype only tells the type checker, no copy is made)
        h2 = np.asarray(gyy[:, None, :] / np.conj(gxy), dtype=np.complex128).transpose(0, 2, 1)
        # gamma²_y:x = gxy^H gxx^-1 gxy / gyy = Re(sum_i conj(gxy_i) h1t_i) / gyy
        mcoh = np.real(np.einsum('kiq,kiq->kq', np.conj(gxy), h1t)) / gyy
    return Transmissibility(f=cs.f, h1=h1, h2=h2, coherence=np.real(coh),
                            multiple_coherence=mcoh, n_averages=cs.n_averages,
                            input_labels=tuple(input_labels), output_labels=tuple(output_labels))


def _solve_or_nan(a: ComplexArray, b: ComplexArray) -> ComplexArray:
    """
    Solve ``a x = b`` for a stack of Hermitian PSD matrices; NaN where ``a`` is singular.

    Singularity is judged by the Hadamard ratio ``det(a) / Π diag(a)`` (1 for uncorrelated
    inputs, 0 for fully coherent ones) from a batched determinant: numpy's batched ``cond``
    (an SVD per bin) cost more than the whole Welch update.
    """
    out = np.full(b.shape, np.nan + 0j)
    finite = np.all(np.isfinite(a), axis=(1, 2))
    diag = np.real(np.einsum('kii->ki', a))
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.real(np.linalg.det(np.where(finite[:, None, None], a, 0.0))) \
            / np.prod(diag, axis=1)
    ok = finite & np.all(diag > 0, axis=1) & (ratio > 1e-12)
    if np.any(ok):
        out[ok] = np.linalg.solve(a[ok], b[ok])
    return out


def geometric_mean(h: ArrayLike, axis: int = 0) -> ComplexArray:
    """
    Geometric mean of transmissibilities across records (thesis Eq. 2.3).

    ``|T| = (Π |T_i|)^(1/n)`` and ``∠T = (1/n) Σ ∠T_i`` (phases unwrapped along
    frequency, the last axis, before averaging so that a wrap does not cancel).

    Parameters
    ----------
    h : array_like, complex, shape (n_records, ..., nf)
        Transmissibilities of each record, frequency last.
    axis : int
        Record axis.
    """
    h = np.asarray(h, dtype=np.complex128)
    if h.shape[axis] == 0:
        raise DataError('geometric_mean needs at least one record')
    mag = np.exp(np.mean(np.log(np.abs(h)), axis=axis))
    phase = np.mean(np.unwrap(np.angle(h), axis=-1), axis=axis)
    out: ComplexArray = mag * np.exp(1j * phase)
    return out


@dataclass(frozen=True)
class Peak:
    """A local maximum of |H|."""

    frequency_hz: float
    magnitude: float


def find_peaks(f: FloatArray, mag: FloatArray, band: tuple[float, float] = (0.5, 20.0),
               max_peaks: int = 5, min_prominence: float = 0.05) -> list[Peak]:
    """
    Find the local maxima of ``mag`` within ``band`` (inclusive), largest first.

    A peak's frequency and height are refined by the parabola in (f, |H|) through the bin and
    its one neighbour on either side (three-point interpolation); when the vertex falls more
    than a bin away, or the three points do not bend down, the bin itself is kept. Three points
    follow a resonance closer than a five-point least-squares fit does (test_find_peaks.py:
    a wider fit flattens the peak towards its skirts). Peaks less prominent than
    ``min_prominence`` × the largest value in band (noise ripples) are dropped.
    """
    f = np.asarray(f, dtype=np.float64)
    mag = np.asarray(mag, dtype=np.float64)
    sel = np.flatnonzero((f >= band[0]) & (f <= band[1]) & np.isfinite(mag))
    if sel.size < 3:
        return []
    m = mag[sel]
    idx, _ = scipy.signal.find_peaks(m, prominence=min_prominence * float(np.max(m)))
    peaks = []
    for i in idx:
        k = sel[i]
        half = 1
        ff = f[k - half:k + half + 1] - f[k]
        a, b, c = np.polyfit(ff, mag[k - half:k + half + 1], 2)
        if a < 0 and abs(-b / (2 * a)) <= (f[k + 1] - f[k]):
            x = -b / (2 * a)
            peaks.append(Peak(float(f[k] + x), float(c - b * b / (4 * a))))
        else:
            peaks.append(Peak(float(f[k]), float(mag[k])))
    peaks.sort(key=lambda pk: -pk.magnitude)
    return peaks[:max_peaks]


def band_mean(f: FloatArray, values: FloatArray, band: tuple[float, float]) -> float:
    """Mean of ``values`` over ``band`` [Hz] (NaN when the band holds no bin)."""
    sel = (f >= band[0]) & (f <= band[1])
    if not np.any(sel):
        return math.nan
    return float(np.nanmean(values[sel]))
