# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Running r.m.s. of weighted signals, ISO 2631-1 Eqs. (2) and (3).

Linear (Eq. 2): ``sqrt(sum of a**2 over the last tau / (tau fs))``, a window of
``round(tau * fs)`` samples (samples before the start count as zero); exponential (Eq. 3):
``I[n] = (1 - alpha) I[n-1] + alpha a[n]**2``, ``alpha = 1 - exp(-1 / (tau fs))`` (unit DC
gain). ``tau`` = 1 s (default), 0.125 s or 8 s (ISO 8041-1). MTVV is the maximum of the
running r.m.s. over the record (Eq. 4).

:class:`RunningRms` returns the value at every sample (one-shot functions, plots);
:class:`RunningExtremes` keeps only what a meter needs - the largest and the last mean square
of each block - for many channels at O(1) per sample.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
import scipy.signal

from wbv_ros.core.errors import ConfigError

__all__ = ['FloatArray', 'RunningExtremes', 'RunningMethod', 'RunningRms']

FloatArray = NDArray[np.float64]
RunningMethod = Literal['linear', 'exponential']

_MAX = np.maximum.reduce


class RunningRms:
    """
    Streaming running r.m.s. of weighted signals (ISO 2631-1 Eqs. 2 and 3).

    Parameters
    ----------
    fs : float
        Sample rate [Hz].
    tau : float
        Integration time (linear) or time constant (exponential) [s].
    method : {'linear', 'exponential'}
        Moving window of ``round(tau fs)`` samples, or first-order exponential averaging.
    n_channels : int
        Number of columns.
    """

    def __init__(self, fs: float, tau: float = 1.0, method: RunningMethod = 'linear',
                 n_channels: int = 1) -> None:
        if not (math.isfinite(tau) and tau > 0.0 and math.isfinite(fs) and fs > 0.0):
            raise ConfigError(f'tau and fs must be positive, got {tau=} {fs=}')
        if method not in ('linear', 'exponential'):
            raise ConfigError(f"method must be 'linear' or 'exponential', got {method!r}")
        self.fs, self.tau, self.method, self.n_channels = float(fs), float(tau), method, n_channels
        self.window = max(1, int(round(tau * fs)))
        self.alpha = -math.expm1(-1.0 / (tau * fs))
        self.reset()

    def reset(self) -> None:
        """Forget the history (as if preceded by silence)."""
        self._tail = np.zeros((self.window, self.n_channels))
        self._state = np.zeros((1, self.n_channels))

    def process(self, y: FloatArray) -> FloatArray:
        """
        Return the running r.m.s. at every sample of the next block.

        Parameters
        ----------
        y : ndarray, shape (n, n_channels)
            Weighted acceleration [m/s²].

        Returns
        -------
        ndarray, shape (n, n_channels)
            Running r.m.s. [m/s²].
        """
        q = y * y
        if q.shape[0] == 0:
            return np.zeros_like(q)
        if self.method == 'exponential':
            mean_sq, self._state = scipy.signal.lfilter([self.alpha], [1.0, self.alpha - 1.0],
                                                        q, axis=0, zi=self._state)
        else:
            ext = np.concatenate([self._tail, q], axis=0)
            csum = np.cumsum(ext, axis=0)
            mean_sq = (csum[self.window:] - csum[:-self.window]) / self.window
            self._tail = ext[-self.window:]
        return np.sqrt(np.maximum(np.asarray(mean_sq, dtype=np.float64), 0.0))


class RunningExtremes:
    """
    Largest and last running mean square of channel-major squared signals, block by block.

    Linear: the sums over the last ``window`` samples are differences of cumulative sums kept
    in a buffer of ``window + capacity`` columns; when it is full, the last ``window``
    cumulative values are moved to the front, re-anchored at zero, so the sums never run over
    more than ``window + capacity`` samples (bounded rounding) and each sample costs O(1)
    whatever the block size. Exponential: the first-order section
    ``alpha / (1 - (1 - alpha) z^-1)`` (ISO 2631-1 Eq. 3).

    Parameters
    ----------
    window : int
        Linear window [samples].
    alpha : float
        Exponential smoothing factor [-].
    method : {'linear', 'exponential'}
        Averaging.
    n_channels : int
        Rows of the input.
    capacity : int
        Most samples one call may take (at least ``4 window`` are allowed).
    """

    def __init__(self, window: int, alpha: float, method: RunningMethod,
                 n_channels: int, capacity: int = 4096) -> None:
        self.window, self.method, self.n_channels = window, method, n_channels
        self.capacity = max(4 * window, int(capacity))
        """Most samples one call may take."""
        self._b = np.array([alpha])
        self._a = np.array([1.0, alpha - 1.0])
        self.reset()

    def reset(self) -> None:
        """Forget the history (as if preceded by silence)."""
        self._buf = np.zeros((self.n_channels, self.window + self.capacity))
        self._p = self.window
        self._zi = np.zeros((self.n_channels, 1))

    def slot(self, n: int) -> FloatArray:
        """
        Space for the next ``n <= capacity`` squared samples (linear).

        Parameters
        ----------
        n : int
            Samples of the next block.

        Returns
        -------
        ndarray, shape (n_channels, n)
            A view to fill with the squared weighted acceleration [(m/s²)²] before
            :meth:`linear_extremes`.
        """
        w, p = self.window, self._p
        if p + n > self._buf.shape[1]:
            keep = self._buf[:, p - w:p]
            self._buf[:, :w] = keep - keep[:, :1]
            self._p = p = w
        return self._buf[:, p:p + n]

    def linear_extremes(self, n: int) -> tuple[FloatArray, FloatArray]:
        """
        Advance by the ``n`` samples written to :meth:`slot`.

        Parameters
        ----------
        n : int
            Samples written.

        Returns
        -------
        (ndarray, ndarray), shape (n_channels,) each
            Largest and last mean square over the block [(m/s²)²] (the running r.m.s. is
            their square root; both maps are monotonic, so the maximum commutes).
        """
        w, p = self.window, self._p
        run = self._buf[:, p - 1:p + n]
        np.add.accumulate(run, axis=1, out=run)  # cumulative sums from the last one
        self._p = p + n
        s = run[:, 1:] - self._buf[:, p - w:p - w + n]
        return _MAX(s, axis=1) / w, s[:, -1] / w

    def exponential_extremes(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """
        Advance by a block (exponential).

        Parameters
        ----------
        q : ndarray, shape (n_channels, n)
            Squared weighted acceleration [(m/s²)²].

        Returns
        -------
        (ndarray, ndarray), shape (n_channels,) each
            Largest and last mean square over the block [(m/s²)²].
        """
        mean_sq, self._zi = scipy.signal.lfilter(self._b, self._a, q, axis=1, zi=self._zi)
        return _MAX(mean_sq, axis=1), mean_sq[:, -1].copy()
