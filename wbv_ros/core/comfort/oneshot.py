# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
One-shot ISO 2631-1 metrics of whole records.

a_w, VDV, running r.m.s., MTVV, MSDV, one-third-octave spectra and the time histories the
reports plot.

Every function starts the weighting filters like :class:`~wbv_ros.core.comfort.meter.
ComfortMeter` (``dc='mean'``: the steady state of the mean of the first ``dc_window_s``), so
the values equal the streaming meter's.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.comfort.iso import preset
from wbv_ros.core.comfort.location import MeterSettings
from wbv_ros.core.comfort.meter import ComfortMeter, ComfortMetrics
from wbv_ros.core.comfort.running import RunningMethod, RunningRms
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.weighting import analog_response, band_edges, third_octave_bands, WeightingFilter

__all__ = ['comfort_history', 'comfort_metrics', 'DcMode', 'FloatArray', 'msdv', 'mtvv',
           'running_rms', 'third_octave_spectrum', 'ThirdOctaveSpectrum', 'vdv', 'weighted_rms']

FloatArray = NDArray[np.float64]
DcMode = Literal['mean', 'first', 'zero']


def comfort_metrics(acc: ArrayLike, fs: float, **kwargs: object) -> ComfortMetrics:
    """
    One-shot metrics of a whole (n, 3) record.

    Parameters
    ----------
    acc : array_like, shape (n, 3)
        Acceleration, gravity included [m/s²].
    fs : float
        Sample rate [Hz].
    **kwargs
        :class:`ComfortMeter` options.

    Returns
    -------
    ComfortMetrics
    """
    meter = ComfortMeter(fs, **kwargs)  # type: ignore[arg-type]
    meter.update(acc)
    return meter.metrics()


def _columns(x: ArrayLike, min_rows: int = 1) -> FloatArray:
    """Return a finite (n,) or (n, c) record as (n, c) columns."""
    arr = np.asarray(x, dtype=np.float64)
    cols = arr[:, None] if arr.ndim == 1 else arr
    if cols.ndim != 2 or cols.shape[0] < min_rows or not np.all(np.isfinite(cols)):
        raise DataError(f'expected a finite (n,) or (n, c) record with n >= {min_rows}, '
                        f'got shape {np.shape(x)}')
    return cols


def _weighted(x: ArrayLike, fs: float, weighting: str | None, dc: DcMode,
              dc_window_s: float) -> FloatArray:
    """Weight a record column-wise; returns (n, c)."""
    cols = _columns(x)
    if weighting is None:
        return cols
    if dc not in ('mean', 'first', 'zero'):
        raise ConfigError(f"dc must be 'mean', 'first' or 'zero', got {dc!r}")
    filt = WeightingFilter(weighting, fs, cols.shape[1], initial='zero')
    n_dc = max(1, int(round(dc_window_s * fs)))
    if dc == 'mean':
        level = np.mean(cols[:n_dc], axis=0)
    else:
        level = cols[0] if dc == 'first' else np.zeros(cols.shape[1])
    filt.prime(level)
    return filt.process(cols)


def _shape_like(x: ArrayLike, values: FloatArray) -> float | FloatArray:
    return float(values[0]) if np.ndim(x) == 1 else values


def weighted_rms(x: ArrayLike, fs: float, weighting: str | None = 'Wk', *, dc: DcMode = 'mean',
                 dc_window_s: float = 1.0) -> float | FloatArray:
    """
    Weighted r.m.s. ``a_w`` of a record, ISO 2631-1 Eq. (1).

    Parameters
    ----------
    x : array_like, shape (n,) or (n, c)
        Acceleration [m/s²] (already weighted if ``weighting`` is None).
    fs : float
        Sample rate [Hz].
    weighting : str or None
        Weighting name, or None for an already weighted signal.
    dc : {'mean', 'first', 'zero'}
        Filter start: steady state of the mean of the first ``dc_window_s``, of the first
        sample, or at rest.
    dc_window_s : float
        Start segment for ``dc='mean'`` [s].

    Returns
    -------
    float or ndarray
        a_w [m/s²], one per column for 2-D input.
    """
    y = _weighted(x, fs, weighting, dc, dc_window_s)
    return _shape_like(x, np.sqrt(np.mean(y * y, axis=0)))


def vdv(x: ArrayLike, fs: float, weighting: str | None = 'Wk', *, dc: DcMode = 'mean',
        dc_window_s: float = 1.0) -> float | FloatArray:
    """
    Vibration dose value ``(integral of a_w**4 dt)**0.25``, ISO 2631-1 Eq. (5).

    Parameters
    ----------
    x, fs, weighting, dc, dc_window_s
        As :func:`weighted_rms`.

    Returns
    -------
    float or ndarray
        VDV [m/s^1.75].
    """
    y = _weighted(x, fs, weighting, dc, dc_window_s)
    return _shape_like(x, (np.sum(y ** 4, axis=0) / fs) ** 0.25)


def running_rms(x: ArrayLike, fs: float, weighting: str | None = 'Wk', *, tau: float = 1.0,
                method: RunningMethod = 'linear', dc: DcMode = 'mean',
                dc_window_s: float = 1.0) -> FloatArray:
    """
    Compute the running r.m.s. at every sample, ISO 2631-1 Eqs. (2) and (3).

    Parameters
    ----------
    x, fs, weighting, dc, dc_window_s
        As :func:`weighted_rms`.
    tau : float
        Integration time / time constant [s].
    method : {'linear', 'exponential'}
        Integration.

    Returns
    -------
    ndarray
        Running r.m.s., shape of ``x`` [m/s²].
    """
    y = _weighted(x, fs, weighting, dc, dc_window_s)
    out = RunningRms(fs, tau, method, y.shape[1]).process(y)
    return out[:, 0] if np.ndim(x) == 1 else out


def mtvv(x: ArrayLike, fs: float, weighting: str | None = 'Wk', *, tau: float = 1.0,
         method: RunningMethod = 'linear', dc: DcMode = 'mean',
         dc_window_s: float = 1.0) -> float | FloatArray:
    """
    Maximum transient vibration value, the maximum running r.m.s. (ISO 2631-1 Eq. 4).

    Parameters
    ----------
    x, fs, weighting, tau, method, dc, dc_window_s
        As :func:`running_rms`.

    Returns
    -------
    float or ndarray
        MTVV [m/s²].
    """
    run = running_rms(x, fs, weighting, tau=tau, method=method, dc=dc, dc_window_s=dc_window_s)
    return _shape_like(x, np.atleast_1d(np.max(run, axis=0)))


def msdv(x: ArrayLike, fs: float, *, dc: DcMode = 'mean',
         dc_window_s: float = 1.0) -> float | FloatArray:
    """
    Motion sickness dose value ``(integral of a_f**2 dt)**0.5`` with Wf (ISO 2631-1 Annex D).

    Parameters
    ----------
    x : array_like, shape (n,) or (n, c)
        Vertical acceleration [m/s²].
    fs, dc, dc_window_s
        As :func:`weighted_rms`.

    Returns
    -------
    float or ndarray
        MSDV_z [m/s^1.5].
    """
    y = _weighted(x, fs, 'Wf', dc, dc_window_s)
    return _shape_like(x, np.sqrt(np.sum(y * y, axis=0) / fs))


@dataclass(frozen=True)
class ThirdOctaveSpectrum:
    """
    One-third-octave band r.m.s. values of a record.

    Attributes
    ----------
    nominal_hz : ndarray
        Nominal band centres (labels) [Hz].
    centre_hz : ndarray
        Exact centres ``10**(n / 10)`` [Hz].
    rms : ndarray, shape (n_bands,) or (n_bands, c)
        Band r.m.s. [m/s²] (weighted by the factor at the exact centre if a weighting was
        given); nan for a band holding no FFT bin (record too short).
    weighting : str or None
        Weighting applied.
    """

    nominal_hz: FloatArray
    centre_hz: FloatArray
    rms: FloatArray
    weighting: str | None

    def total(self) -> float | FloatArray:
        """Overall value from the bands, ISO 2631-1 Eq. (9) [m/s²] (nan bands skipped)."""
        total = np.sqrt(np.nansum(self.rms ** 2, axis=0))
        return float(total) if total.ndim == 0 else np.asarray(total, dtype=np.float64)


def third_octave_spectrum(x: ArrayLike, fs: float, f_lo: float = 0.5, f_hi: float = 80.0,
                          weighting: str | None = None) -> ThirdOctaveSpectrum:
    """
    Band r.m.s. in one-third-octave bands, by summing FFT power (Parseval).

    The mean is removed first. A bin at frequency f belongs to the band with
    ``lower <= f < upper`` (edges ``10**((n -+ 0.5) / 10)`` Hz); only bands whose upper edge
    is below Nyquist are returned.

    Parameters
    ----------
    x : array_like, shape (n,) or (n, c)
        Acceleration [m/s²].
    fs : float
        Sample rate [Hz].
    f_lo, f_hi : float
        Range of band centres [Hz] (default the ISO 2631-1 0.5-80 Hz range).
    weighting : str, optional
        Multiply each band by the analog weighting factor at its exact centre.

    Returns
    -------
    ThirdOctaveSpectrum
    """
    cols = _columns(x, min_rows=2)
    n = cols.shape[0]
    if not (0.0 < f_lo <= f_hi):
        raise ConfigError(f'need 0 < f_lo <= f_hi, got {f_lo=} {f_hi=}')
    spec = np.fft.rfft(cols - np.mean(cols, axis=0), axis=0)
    power = np.abs(spec) ** 2 / float(n) ** 2
    power[1:] *= 2.0
    if n % 2 == 0:
        power[-1] /= 2.0
    freqs = np.fft.rfftfreq(n, d=1.0 / fs)
    bands, nominal, centre = third_octave_bands(f_lo, f_hi)
    lower, upper = band_edges(bands)
    keep = upper <= fs / 2.0
    nominal, centre = nominal[keep], centre[keep]
    rms = np.full((centre.size, cols.shape[1]), math.nan)
    for i, (low, high) in enumerate(zip(lower[keep], upper[keep])):
        sel = (freqs >= low) & (freqs < high)
        if sel.any():
            rms[i] = np.sqrt(np.sum(power[sel], axis=0))
    if weighting is not None:
        rms = rms * np.abs(analog_response(weighting, centre))[:, None]
    return ThirdOctaveSpectrum(nominal, centre, rms[:, 0] if np.ndim(x) == 1 else rms, weighting)


def comfort_history(acc: ArrayLike, fs: float, settings: MeterSettings | None = None,
                    step_s: float = 0.1) -> dict[str, FloatArray]:
    """
    Time histories of one location for plots: running r.m.s. and the growing VDV.

    The filters start like :class:`~wbv_ros.core.comfort.ComfortMeter` (steady state of the
    mean of the first ``dc_window_s``), so the last VDV and the maximum running value equal
    the meter's VDV and MTVV (up to the decimation of the running value).

    Parameters
    ----------
    acc : array_like, shape (n, 3)
        Acceleration, gravity included [m/s²].
    fs : float
        Sample rate [Hz].
    settings : MeterSettings, optional
        Preset and running r.m.s. options.
    step_s : float
        Spacing of the returned points [s].

    Returns
    -------
    dict
        ``t_s`` (m,) [s], ``running_rms`` (m, 3) [m/s²], ``vdv`` (m, 3) [m/s^1.75],
        ``mtvv`` (3,) and ``mtvv_t_s`` (3,) (exact maximum of the running value and its time).
    """
    s = settings if settings is not None else MeterSettings()
    a = np.asarray(acc, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] < 2:
        raise DataError(f'expected an (n, 3) record, got shape {a.shape}')
    p = preset(s.posture, s.location)
    n_dc = max(1, int(round(s.dc_window_s * fs)))
    level = np.mean(a[:n_dc], axis=0)
    y = np.empty_like(a)
    for i, name in enumerate(p.weightings):
        filt = WeightingFilter(name, fs, 1, initial='zero')
        filt.prime(level[i:i + 1])
        y[:, i] = filt.process(a[:, i])
    run = RunningRms(fs, s.tau_s, s.running, 3).process(y)
    vdv = (np.cumsum(y ** 4, axis=0) / fs) ** 0.25
    step = max(1, int(round(step_s * fs)))
    idx = np.arange(step - 1, a.shape[0], step)
    i_max = np.argmax(run, axis=0)
    return {'t_s': (idx + 1) / fs, 'running_rms': run[idx], 'vdv': vdv[idx],
            'mtvv': run[i_max, np.arange(3)], 'mtvv_t_s': (i_max + 1) / fs}
