# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Band-limited and log-binned transmissibility spectra for plotting tools (rclpy-free).

The transmissibility node publishes, per channel, the full-resolution |H1| and coherence in
the ``plot.band_hz`` band (for Foxglove, whose Plot panel draws one array against another)
and a summary of at most ``plot.bins`` log-spaced bins (for PlotJuggler, which turns every
array element into a time series of its own and, by default, skips arrays longer than 100
elements). This module does the numerics of both; ``wbv_ros/nodes/plotting_msgs.py`` turns
them into messages and quotes what each tool reads.

Binning
-------
The band ``[lo, hi]`` is cut into ``n`` bins with log-spaced edges
``e_j = lo (hi/lo)^(j/n)``. Every estimate bin ``f_k`` in the band belongs to exactly one
bin; bins that hold no estimate bin (at low frequency a log bin can be narrower than the
Welch resolution ``fs/nperseg``) are left out, so the result has at most ``n`` bins and never
an empty or invented one. For each bin of the merged set ``S``:

* frequency: the mean of the merged ``f_k`` (the centroid; strictly increasing);
* magnitude: the mean of ``|H1(f_k)|`` (a magnitude average: averaging the complex H1
  would also lower |H| where the phase turns quickly, i.e. at a resonance);
* phase: the angle of the mean complex ``H1(f_k)`` (a circular mean weighted by |H1|) [deg];
* coherence: the mean of the ordinary coherence.

Non-finite values (bins where ``Gxx`` is singular) are left out of the means; a bin with no
finite value is NaN.

How faithful: the binned peak lies within one bin width of the true peak, and a mean over a
bin of width ``w`` lowers a resonance of damping ζ at ``f_n`` by at most
``w² / (6 (ζ f_n)²)`` (the peak at a bin edge; a quarter of that when centred). With the
default 100 bins over 0.5--30 Hz a bin is 4.2 % of its frequency wide (0.21 Hz at 5 Hz, about
one Welch bin at fs = 200 Hz, nperseg = 1024), so below 12 Hz the binned peak of the default
estimate is its full-resolution peak within 2 %; test/test_plotbins.py checks both against a
closed-form resonance and against the rig's estimate.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.spectral import Transmissibility

__all__ = [
    'band_index', 'bin_labels', 'bin_spectrum', 'BinnedSpectrum', 'FloatArray', 'log_groups',
    'MAX_BINS', 'plot_settings', 'PLOTJUGGLER_DEFAULT_MAX_ARRAY', 'PlotSettings'
]

FloatArray = NDArray[np.float64]

# PlotJuggler's ROS 2 subscriber skips (by default) any array longer than 100 elements
# (plotjuggler-ros-plugins plugins/parser_configuration.cpp, rosx_introspection Parser);
# newer loaders default to 500 and clamp. The binned topic stays within both by default.
PLOTJUGGLER_DEFAULT_MAX_ARRAY = 100
MAX_BINS = 500


@dataclass(frozen=True)
class PlotSettings:
    """
    Validated ``plot.*`` parameters.

    Attributes
    ----------
    enabled : bool
        Publish the plotting topics.
    bins : int
        Most bins of the log-binned summary.
    band_hz : tuple of float
        ``(lo, hi)`` band of both plotting topics [Hz]; ``hi`` is clipped to the estimate's
        highest frequency (so a lower ``fs_hz`` never makes the default invalid).
    """

    enabled: bool = True
    bins: int = PLOTJUGGLER_DEFAULT_MAX_ARRAY
    band_hz: tuple[float, float] = (0.5, 30.0)


def plot_settings(vals: Mapping[str, Any]) -> PlotSettings:
    """
    Validate the ``plot.*`` parameter values.

    Raises
    ------
    ConfigError
        Naming the parameter and the reason.
    """
    bins = vals['plot.bins']
    if isinstance(bins, bool) or not isinstance(bins, (int, np.integer)) \
            or not 2 <= int(bins) <= MAX_BINS:
        raise ConfigError(f'plot.bins={bins!r} must be an integer within [2, {MAX_BINS}]')
    band = vals['plot.band_hz']
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise ConfigError(f'plot.band_hz={band!r} must be [lo, hi] in Hz') from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        # Log-spaced bins need lo > 0.
        raise ConfigError(f'plot.band_hz={list(band)!r} must be [lo, hi] with 0 < lo < hi')
    return PlotSettings(enabled=bool(vals['plot.enabled']), bins=int(bins), band_hz=(lo, hi))


def band_index(f: FloatArray, band_hz: Sequence[float]) -> NDArray[np.intp]:
    """Return the indices of the frequencies within ``band_hz`` (inclusive), increasing."""
    lo, hi = float(band_hz[0]), float(band_hz[1])
    return np.flatnonzero((f >= lo) & (f <= hi))


def log_groups(f: FloatArray, band_hz: Sequence[float], n_bins: int) -> NDArray[np.intp]:
    """
    Bin number (0 … n_bins − 1) of every frequency, −1 outside the band.

    Edges are log-spaced from ``lo`` to ``hi``; ``hi`` itself goes into the last bin.
    """
    lo, hi = float(band_hz[0]), float(band_hz[1])
    out = np.full(f.shape, -1, dtype=np.intp)
    sel = (f >= lo) & (f <= hi)
    with np.errstate(divide='ignore', invalid='ignore'):
        pos = np.log(f[sel] / lo) / math.log(hi / lo) * n_bins
    out[sel] = np.clip(np.floor(pos), 0, n_bins - 1).astype(np.intp)
    return out


@dataclass(frozen=True)
class BinnedSpectrum:
    """
    Log-binned summary of a transmissibility estimate (see the module docstring).

    Arrays are indexed ``[bin, output, input]`` like :class:`Transmissibility`.

    Attributes
    ----------
    f : ndarray (m,)
        Centroid frequency of each bin [Hz], strictly increasing.
    f_lo, f_hi : ndarray (m,)
        Lowest and highest estimate frequency merged into each bin [Hz].
    count : ndarray of int (m,)
        Estimate bins merged.
    magnitude : ndarray (m, q, p)
        Mean |H1|.
    phase_deg : ndarray (m, q, p)
        Angle of the mean complex H1 [deg].
    coherence : ndarray (m, q, p)
        Mean ordinary coherence.
    """

    f: FloatArray
    f_lo: FloatArray
    f_hi: FloatArray
    count: NDArray[np.intp]
    magnitude: FloatArray
    phase_deg: FloatArray
    coherence: FloatArray


def _group_nanmean(values: NDArray[Any], starts: NDArray[np.intp]) -> NDArray[Any]:
    """Mean over consecutive groups starting at ``starts`` (axis 0), ignoring non-finite."""
    ok = np.isfinite(values)
    total = np.add.reduceat(np.where(ok, values, 0), starts, axis=0)
    n = np.add.reduceat(ok.astype(np.int64), starts, axis=0)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(n > 0, total / np.maximum(n, 1), np.nan)


def bin_spectrum(tr: Transmissibility, band_hz: Sequence[float],
                 n_bins: int) -> BinnedSpectrum:
    """
    Log-bin the H1 magnitude, phase and coherence of ``tr`` within ``band_hz``.

    Parameters
    ----------
    tr : Transmissibility
        The estimate.
    band_hz : sequence of float
        ``(lo, hi)`` [Hz], ``0 < lo < hi``.
    n_bins : int
        Most bins returned (≥ 1).

    Returns
    -------
    BinnedSpectrum
        Empty (0 bins) when no estimate frequency lies in the band.
    """
    if n_bins < 1:
        raise ConfigError(f'n_bins={n_bins} must be at least 1')
    groups = log_groups(tr.f, band_hz, n_bins)
    idx = np.flatnonzero(groups >= 0)
    q, p = tr.h1.shape[1:]
    if idx.size == 0:
        empty = np.empty((0, q, p))
        return BinnedSpectrum(np.empty(0), np.empty(0), np.empty(0), np.empty(0, np.intp),
                              empty, empty.copy(), empty.copy())
    g = groups[idx]
    # Groups are non-decreasing along frequency: each run is one bin.
    starts = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    f = tr.f[idx]
    h = tr.h1[idx]
    count = np.diff(np.r_[starts, idx.size]).astype(np.intp)
    mean_h = _group_nanmean(h, starts)
    return BinnedSpectrum(
        f=np.add.reduceat(f, starts) / count,
        f_lo=f[starts], f_hi=f[np.r_[starts[1:], idx.size] - 1], count=count,
        magnitude=_group_nanmean(np.abs(h), starts),
        phase_deg=np.degrees(np.angle(mean_h)),
        coherence=_group_nanmean(tr.coherence[idx], starts))


def bin_labels(f: FloatArray) -> list[str]:
    """
    Name bins uniquely, such as ``'05.08Hz'``, so that the names sort in frequency order.

    The integer part is zero-padded to the widest one and the decimals are the fewest (≥ 2)
    that keep the names distinct, so PlotJuggler's tree lists them in frequency order.
    """
    if f.size == 0:
        return []
    width = len(str(int(np.max(f))))
    for decimals in range(2, 10):
        names = [f'{x:0{width + 1 + decimals}.{decimals}f}Hz' for x in f]
        if len(set(names)) == len(names):
            return names
    return [f'{x!r}Hz' for x in f]
