# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The streaming ISO 2631-1 meter of one measuring location, and its metrics.

Definitions (ISO 2631-1:1997 clause 6, Annex D; ISO 8041-1)
------------------------------------------------------------
With ``a(t)`` the frequency-weighted acceleration [m/s²] (:mod:`wbv_ros.core.weighting`):

* weighted r.m.s. ``a_w = sqrt(mean(a**2))`` (Eq. 1);
* running r.m.s. and MTVV (Eqs. 2-4, :mod:`wbv_ros.core.comfort.running`);
* VDV: ``(sum(a**4) / fs) ** 0.25`` [m/s^1.75] (Eq. 5); peak ``max|a|``; crest factor
  ``peak / a_w``;
* MSDV_z: ``sqrt(sum(a_f**2) / fs)`` with Wf on the vertical axis [m/s^1.5]
  (Annex D); the percentage who may vomit is ``K_m * MSDV_z``, ``K_m = 1/3`` (mixed adults;
  value from memory of the standard, iso2631.md §2).

One code path, vectorized across the axes
------------------------------------------
:class:`ComfortMeter` is the only meter: the comfort node, ``wbv-ros analyze`` and the
one-shot functions all run it (through :class:`~wbv_ros.core.comfort.location.LocationMeter`
for timestamped samples). Per block, the channels of a location that share a weighting are
filtered in one public ``scipy.signal.sosfilt`` call (with its state ``zi``; Wf of the z axis
is one more channel), and the sums behind a_w, VDV, the peak, the running r.m.s. / MTVV and
MSDV are updated for all channels at once. Each location keeps its own sensor rate: there is
no resampling.

DC
--
Input blocks are (n, 3) accelerations [m/s²] in x, y, z of the measuring frame, gravity
included. Gravity and offsets are removed by each weighting's high-pass (0.4 Hz; 0.08 Hz for
Wf): the meter waits for the first ``dc_window_s`` (1 s) of samples, starts every filter in
the steady state of their mean, then processes them, so the gravity step does not ring through
the high-pass. This depends only on the first samples, so any split into blocks gives the
one-shot result.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.signal

from wbv_ros.core.comfort.iso import (
    AdditionalMethodFlags,
    comfort_label,
    comfort_labels,
    CREST_FACTOR_LIMIT,
    health_exposure,
    HealthExposure,
    K_MOTION_SICKNESS,
    LocationPreset,
    MSDV_MIN_DURATION_S,
    MTVV_RATIO_LIMIT,
    preset,
    Triple,
    VDV_RATIO_LIMIT,
    vector_sum,
)
from wbv_ros.core.comfort.running import RunningExtremes, RunningMethod, RunningRms
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.weighting import Bandwidth, WeightingFilter

__all__ = ['additional_methods_reasons', 'CHUNK', 'combine_metrics', 'ComfortMeter',
           'ComfortMetrics', 'FloatArray', 'metrics_from_values', 'split_exposure']

FloatArray = NDArray[np.float64]

CHUNK = 32768
"""Most samples filtered per ``sosfilt`` call: bounded memory for long records, and long
enough that the ~0.1 ms of argument handling per public call is a small part of the cost."""

_ADD, _MAX = np.add.reduce, np.maximum.reduce


@dataclass(frozen=True)
class ComfortMetrics:
    """
    Snapshot of a :class:`ComfortMeter` (per-axis tuples are x, y, z).

    Attributes
    ----------
    fs : float
        Sample rate [Hz].
    preset : LocationPreset
        Posture, location, weightings and k factors.
    duration_s : float
        Measured duration T [s].
    a_w : tuple of 3 float
        Weighted r.m.s. [m/s²].
    vector_sum : float
        Comfort vector sum a_v with ``preset.k_comfort`` [m/s²].
    running_rms : tuple of 3 float
        Current running r.m.s. [m/s²].
    running_method : str
        'linear' or 'exponential'.
    tau_s : float
        Running r.m.s. time constant [s].
    mtvv : tuple of 3 float
        Maximum transient vibration value [m/s²].
    vdv : tuple of 3 float
        Vibration dose value [m/s^1.75].
    peak : tuple of 3 float
        Peak of the weighted signal [m/s²].
    crest_factor : tuple of 3 float
        ``peak / a_w`` [-] (nan when a_w is 0).
    mtvv_ratio, vdv_ratio : tuple of 3 float
        ``MTVV / a_w`` and ``VDV / (a_w T^1/4)`` [-].
    flags : AdditionalMethodFlags
        ISO 2631-1 criteria for additional methods.
    label : str
        Annex C label of the vector sum (:func:`comfort_label`).
    labels : tuple of str
        Every overlapping Annex C band holding the vector sum.
    health : HealthExposure or None
        Daily exposure, when the preset has health factors.
    msdv : float or None
        Motion sickness dose value of the vertical axis (Wf) [m/s^1.5], once the record is
        at least :data:`MSDV_MIN_DURATION_S` long and if enabled.
    vomiting_percent : float or None
        ``K_m MSDV_z`` [%].
    bandwidth_hz : float
        Lowest ISO 8041-1 tolerance limit over the three axis filters [Hz].
    reduced_bandwidth : bool
        Some axis filter does not meet the tolerance up to ft4 at this rate.
    overload : tuple of 3 bool
        ISO 8041-1 overload indication per axis: some input sample of that axis was at or
        beyond the clipping level (and was left out), so every metric of that axis - and the
        vector sum and exposure built from it - was computed over an overload.
    parts : int
        Partial exposures combined into these values (:func:`combine_metrics`).
    """

    fs: float
    preset: LocationPreset
    duration_s: float
    a_w: Triple
    vector_sum: float
    running_rms: Triple
    running_method: str
    tau_s: float
    mtvv: Triple
    vdv: Triple
    peak: Triple
    crest_factor: Triple
    mtvv_ratio: Triple
    vdv_ratio: Triple
    flags: AdditionalMethodFlags
    label: str
    labels: tuple[str, ...]
    health: HealthExposure | None
    msdv: float | None
    vomiting_percent: float | None
    bandwidth_hz: float
    reduced_bandwidth: bool
    overload: tuple[bool, bool, bool] = (False, False, False)
    parts: int = 1


def _triple(values: FloatArray) -> Triple:
    return (float(values[0]), float(values[1]), float(values[2]))


def _bools(values: NDArray[np.bool_]) -> tuple[bool, bool, bool]:
    return (bool(values[0]), bool(values[1]), bool(values[2]))


def _ratio(num: FloatArray, den: FloatArray) -> FloatArray:
    with np.errstate(divide='ignore', invalid='ignore'):
        return np.where(den > 0.0, num / np.where(den > 0.0, den, 1.0), math.nan)


class ComfortMeter:
    """
    Streaming ISO 2631-1 meter of one measuring location (three axes, vectorized).

    Parameters
    ----------
    fs : float
        Sample rate the weighting filters are designed for [Hz]; also the time base of the
        durations and doses until :meth:`set_rate` changes it.
    posture : str
        'seated', 'standing' or 'recumbent' (:data:`PRESETS`); ignored with ``custom``.
    location : str, optional
        Location within the posture (default :data:`DEFAULT_LOCATION`).
    custom : LocationPreset, optional
        User-defined weightings and factors (:func:`custom_preset`).
    running : {'linear', 'exponential'}
        Running r.m.s. used for the running value and MTVV.
    tau : float
        Its time constant [s] (1 s; ISO 8041-1 also uses 0.125 and 8 s).
    exposure_duration_s : float, optional
        Daily exposure duration for A(8) and the VDV exposure [s]; default the measured
        duration.
    motion_sickness : bool
        Also compute MSDV_z with Wf on the z axis.
    dc_window_s : float or None
        Length of the start segment whose mean primes the filters [s]; 0 uses the first
        sample; None starts the filters at rest (for signals that start at zero).

    Raises
    ------
    ConfigError
        Invalid settings, or ``fs`` too low for a weighting (see
        :mod:`wbv_ros.core.weighting`).
    """

    def __init__(self, fs: float, posture: str = 'seated', location: str | None = None, *,
                 custom: LocationPreset | None = None, running: RunningMethod = 'linear',
                 tau: float = 1.0, exposure_duration_s: float | None = None,
                 motion_sickness: bool = True, dc_window_s: float | None = 1.0) -> None:
        self.preset = custom if custom is not None else preset(posture, location)
        self.design_fs = float(fs)
        """Rate the weighting filters are designed for [Hz]."""
        self.fs = self.design_fs
        """Time base of durations and doses [Hz] (:meth:`set_rate`)."""
        if exposure_duration_s is not None and not exposure_duration_s > 0.0:
            raise ConfigError(f'exposure_duration_s must be > 0, got {exposure_duration_s}')
        self.exposure_duration_s = exposure_duration_s
        if dc_window_s is not None and not (math.isfinite(dc_window_s) and dc_window_s >= 0.0):
            raise ConfigError(f'dc_window_s must be >= 0 or None, got {dc_window_s}')
        self._n_dc = 0 if dc_window_s is None else max(1, int(round(dc_window_s * self.fs)))
        self.motion_sickness = bool(motion_sickness)
        # One sosfilt call per run of neighbouring axes that share a weighting (x, y of every
        # preset), then Wf of z; one design (and ISO 8041-1 check, ~5 ms) per weighting.
        names = self.preset.weightings
        merged: list[tuple[int, int]] = []
        for a in range(3):
            if merged and names[merged[-1][0]] == names[a]:
                merged[-1] = (merged[-1][0], a + 1)
            else:
                merged.append((a, a + 1))
        specs = [(names[a], a, b) for a, b in merged]
        if self.motion_sickness:
            specs.append(('Wf', 2, 3))
        self._groups: list[tuple[int, int, FloatArray, FloatArray]] = []
        self._bw: dict[str, Bandwidth] = {}
        designed: dict[str, WeightingFilter] = {}
        for name, a, b in specs:
            if name not in designed:
                designed[name] = WeightingFilter(name, self.fs, 1, initial='zero')  # checks fs
            sos = np.ascontiguousarray(designed[name].sos, dtype=np.float64)
            self._bw.setdefault(name, designed[name].bandwidth)
            self._groups.append((a, b, sos, scipy.signal.sosfilt_zi(sos)))
        self._n_metric = len(merged)  # the first groups feed the metrics, the last one MSDV
        rr = RunningRms(self.fs, tau, running)  # checks tau and the method
        self._running = RunningExtremes(rr.window, rr.alpha, rr.method, 3, CHUNK)
        self.running_method, self.tau = rr.method, rr.tau
        self.reset()

    @property
    def bandwidth(self) -> tuple[Bandwidth, ...]:
        """:class:`~wbv_ros.core.weighting.Bandwidth` of the x, y, z filters."""
        return tuple(self._bw[w] for w in self.preset.weightings)

    @property
    def samples(self) -> int:
        """Samples received so far (processed or waiting for the DC window)."""
        return self._n + sum(int(b.shape[0]) for b in self._pending)

    @property
    def duration_s(self) -> float:
        """Duration received so far, ``samples / fs`` [s]."""
        return float(self.samples) / self.fs

    def set_rate(self, fs: float) -> None:
        """
        Change the time base of durations and doses (a rate tracked from the stamps).

        The filters keep their design rate (:attr:`design_fs`); the duration becomes
        ``samples / fs``, and VDV and MSDV integrate with ``dt = 1 / fs``.

        Parameters
        ----------
        fs : float
            Mean sample rate of the stream [Hz].
        """
        if not (math.isfinite(fs) and fs > 0.0):
            raise ConfigError(f'fs must be positive, got {fs!r}')
        self.fs = float(fs)

    def reset(self) -> None:
        """Start a new measurement (the time base returns to the design rate)."""
        self.fs = self.design_fs
        self._running.reset()
        self._zi = [np.zeros((sos.shape[0], 2, b - a)) for a, b, sos, _ in self._groups]
        self._pending: list[FloatArray] = []
        self._primed = self._n_dc == 0
        self._n = 0
        self._sum2 = np.zeros(3)
        self._sum4 = np.zeros(3)
        self._peak2 = np.zeros(3)
        self._mtvv2 = np.zeros(3)
        self._current2 = np.zeros(3)
        self._sum2_f = 0.0
        self._overload = np.zeros(3, dtype=bool)

    def mark_overload(self, axes: ArrayLike) -> None:
        """
        Record an ISO 8041-1 overload on some axes (it stays until :meth:`reset`).

        Parameters
        ----------
        axes : array_like of 3 bool
            Axes x, y, z whose input reached the clipping level.
        """
        self._overload |= np.asarray(axes, dtype=bool).reshape(3)

    def _prime(self, level: FloatArray) -> None:
        for k, (a, b, _, zi_unit) in enumerate(self._groups):
            self._zi[k] = zi_unit[:, :, None] * level[None, None, a:b]

    def update(self, block: ArrayLike) -> None:
        """
        Add the next block of samples.

        Parameters
        ----------
        block : array_like, shape (n, 3)
            x, y, z acceleration, gravity included [m/s²].

        Raises
        ------
        DataError
            Wrong shape or non-finite values (nothing is added).
        """
        arr = np.asarray(block, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise DataError(f'expected an (n, 3) block, got shape {np.shape(block)}')
        # A finite sum proves every sample finite; otherwise check them one by one (overflow).
        if not math.isfinite(float(np.sum(arr))) and not np.all(np.isfinite(arr)):
            raise DataError('non-finite samples in the block')
        if arr.shape[0] == 0:
            return
        if not self._primed:
            self._pending.append(arr)
            if sum(b.shape[0] for b in self._pending) >= self._n_dc:
                self._flush()
            return
        self._process(arr)

    def _flush(self) -> None:
        data = self._pending[0] if len(self._pending) == 1 else \
            np.concatenate(self._pending, axis=0)
        self._pending = []
        self._prime(np.mean(data[:self._n_dc], axis=0))
        self._primed = True
        self._process(data)

    def _process(self, arr: FloatArray) -> None:
        step = min(CHUNK, self._running.capacity)
        for start in range(0, arr.shape[0], step):  # bounded memory for long records
            self._process_chunk(arr[start:start + step])

    def _process_chunk(self, arr: FloatArray) -> None:
        n = arr.shape[0]
        linear = self._running.method == 'linear'
        y2 = self._running.slot(n) if linear else np.empty((3, n))
        for k, (a, b, sos, _) in enumerate(self._groups):
            # axis 0: sosfilt makes its channel-major copy anyway; y.T is that C array
            y, self._zi[k] = scipy.signal.sosfilt(sos, arr[:, a:b], axis=0, zi=self._zi[k])
            yt = y.T
            if k < self._n_metric:
                np.multiply(yt, yt, out=y2[a:b])
            else:  # Wf of the z axis: only its energy is needed
                self._sum2_f += float(np.vdot(yt, yt))
        self._n += n
        self._sum2 += _ADD(y2, axis=1)
        self._sum4 += np.einsum('ij,ij->i', y2, y2)
        np.maximum(self._peak2, _MAX(y2, axis=1), out=self._peak2)
        top, self._current2 = self._running.linear_extremes(n) if linear \
            else self._running.exponential_extremes(y2)
        np.maximum(self._mtvv2, top, out=self._mtvv2)

    def metrics(self) -> ComfortMetrics:
        """
        Return the current value of every metric (does not change the state).

        Returns
        -------
        ComfortMetrics
        """
        if not self._primed and self._pending:
            clone = copy.deepcopy(self)
            clone._flush()
            return clone.metrics()
        t = self._n / self.fs
        a_w = np.sqrt(self._sum2 / self._n) if self._n else np.zeros(3)
        vdv = (self._sum4 / self.fs) ** 0.25
        peak = np.sqrt(self._peak2)
        mtvv = np.sqrt(np.maximum(self._mtvv2, 0.0))
        current = np.sqrt(np.maximum(self._current2, 0.0))
        crest = _ratio(peak, a_w)
        mtvv_ratio = _ratio(mtvv, a_w)
        vdv_ratio = _ratio(vdv, a_w * t ** 0.25)
        flags = AdditionalMethodFlags(_bools(crest > CREST_FACTOR_LIMIT),
                                      _bools(mtvv_ratio > MTVV_RATIO_LIMIT),
                                      _bools(vdv_ratio > VDV_RATIO_LIMIT))
        a_v = vector_sum(a_w, self.preset.k_comfort)
        msdv = None
        if self.motion_sickness and t >= MSDV_MIN_DURATION_S:
            msdv = math.sqrt(self._sum2_f / self.fs)
        bws = self.bandwidth
        return ComfortMetrics(
            fs=self.fs, preset=self.preset, duration_s=t, a_w=_triple(a_w), vector_sum=a_v,
            running_rms=_triple(current), running_method=self.running_method,
            tau_s=self.tau, mtvv=_triple(mtvv), vdv=_triple(vdv),
            peak=_triple(peak), crest_factor=_triple(crest),
            mtvv_ratio=_triple(mtvv_ratio), vdv_ratio=_triple(vdv_ratio), flags=flags,
            label=comfort_label(a_v), labels=comfort_labels(a_v),
            health=_health(self.preset, a_w.tolist(), vdv.tolist(), t,
                           self.exposure_duration_s), msdv=msdv,
            vomiting_percent=None if msdv is None else K_MOTION_SICKNESS * msdv,
            bandwidth_hz=min(b.tolerance_limit_hz for b in bws),
            reduced_bandwidth=any(b.reduced for b in bws), overload=_bools(self._overload))


def _div(num: float, den: float) -> float:
    return num / den if den > 0.0 else math.nan


def _additional_methods(peak: Sequence[float], mtvv_: Sequence[float], vdv_: Sequence[float],
                        a_w: Sequence[float], duration_s: float
                        ) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...],
                                   AdditionalMethodFlags]:
    """Crest factors, MTVV/a_w and VDV/(a_w T^1/4) per axis, and the ISO 2631-1 6.3 flags."""
    t4 = duration_s ** 0.25
    crest = tuple(_div(x, a) for x, a in zip(peak, a_w))
    mtvv_ratio = tuple(_div(x, a) for x, a in zip(mtvv_, a_w))
    vdv_ratio = tuple(_div(x, a * t4) for x, a in zip(vdv_, a_w))
    flags = AdditionalMethodFlags(
        tuple(v > CREST_FACTOR_LIMIT for v in crest),  # type: ignore[arg-type]
        tuple(v > MTVV_RATIO_LIMIT for v in mtvv_ratio),  # type: ignore[arg-type]
        tuple(v > VDV_RATIO_LIMIT for v in vdv_ratio))  # type: ignore[arg-type]
    return crest, mtvv_ratio, vdv_ratio, flags


def _health(p: LocationPreset, a_w: Sequence[float], vdv_: Sequence[float], t: float,
            exposure_duration_s: float | None) -> HealthExposure | None:
    if p.k_health is None or t <= 0.0:
        return None
    exposure = exposure_duration_s if exposure_duration_s is not None else t
    return health_exposure(p.k_health, [(a_w, vdv_, t, exposure)])


def metrics_from_values(p: LocationPreset, fs: float, duration_s: float, a_w: Sequence[float],
                        vdv_: Sequence[float], peak: Sequence[float], mtvv_: Sequence[float],
                        *, running_rms_: Sequence[float] = (0.0, 0.0, 0.0),
                        running_method: str = 'linear', tau_s: float = 1.0,
                        msdv_: float | None = None, bandwidth: tuple[float, bool] = (math.nan,
                                                                                     False),
                        overload: Sequence[bool] = (False, False, False),
                        health: HealthExposure | None = None,
                        exposure_duration_s: float | None = None,
                        parts: int = 1) -> ComfortMetrics:
    """
    Build a :class:`ComfortMetrics` from its primary values.

    The ratios, flags, vector sum, labels and - unless given - the exposure are derived as in
    :meth:`ComfortMeter.metrics`.

    Used for values read back (exposure records) and for combined partial exposures.

    Parameters
    ----------
    p : LocationPreset
        Preset.
    fs, duration_s : float
        Sample rate [Hz] and measured duration [s].
    a_w, vdv_, peak, mtvv_ : sequence of 3 float
        Per-axis a_w [m/s²], VDV [m/s^1.75], weighted peak and MTVV [m/s²].
    running_rms_, running_method, tau_s, msdv_, bandwidth, overload
        As the :class:`ComfortMetrics` attributes (bandwidth: (limit [Hz], reduced)).
    health : HealthExposure, optional
        Exposure; default from the values over ``exposure_duration_s``.
    exposure_duration_s : float, optional
        Exposure duration [s] (default the measured duration).
    parts : int
        Partial exposures behind the values.

    Returns
    -------
    ComfortMetrics
    """
    a_w, vdv_ = tuple(float(v) for v in a_w), tuple(float(v) for v in vdv_)
    pk, mt = tuple(float(v) for v in peak), tuple(float(v) for v in mtvv_)
    crest, mtvv_ratio, vdv_ratio, flags = _additional_methods(pk, mt, vdv_, a_w,
                                                              duration_s)
    a_v = vector_sum(a_w, p.k_comfort)
    if health is None:
        health = _health(p, a_w, vdv_, duration_s, exposure_duration_s)
    return ComfortMetrics(
        fs=float(fs), preset=p, duration_s=float(duration_s), a_w=a_w,  # type: ignore[arg-type]
        vector_sum=a_v, running_rms=tuple(running_rms_),  # type: ignore[arg-type]
        running_method=running_method, tau_s=float(tau_s), mtvv=mt,  # type: ignore[arg-type]
        vdv=vdv_, peak=pk, crest_factor=crest, mtvv_ratio=mtvv_ratio,  # type: ignore[arg-type]
        vdv_ratio=vdv_ratio, flags=flags, label=comfort_label(a_v),  # type: ignore[arg-type]
        labels=comfort_labels(a_v), health=health, msdv=msdv_,
        vomiting_percent=None if msdv_ is None else K_MOTION_SICKNESS * msdv_,
        bandwidth_hz=float(bandwidth[0]), reduced_bandwidth=bool(bandwidth[1]),
        overload=_bools(np.asarray(overload, dtype=bool)), parts=int(parts))


def split_exposure(durations_s: Sequence[float], exposure_s: float | Sequence[float] | None
                   ) -> list[float]:
    """
    Exposure time of each part: measured, given per part, or a total shared out.

    Parameters
    ----------
    durations_s : sequence of float
        Measured duration of each part [s].
    exposure_s : float, sequence of float or None
        None: each part stands for its own measured duration; one number: the total daily
        exposure time, shared in proportion to the measured durations (the parts are samples
        of the day's mix); one number per part: each part's exposure time [s].

    Returns
    -------
    list of float
        ``T_i`` [s].

    Raises
    ------
    ConfigError
        Wrong count or a value that is not > 0.
    """
    t = [float(d) for d in durations_s]
    if exposure_s is None:
        return t
    if isinstance(exposure_s, (int, float)):
        if not (math.isfinite(exposure_s) and exposure_s > 0.0):
            raise ConfigError(f'exposure time {exposure_s!r} must be > 0 s')
        total = sum(t)
        if len(t) == 1:
            return [float(exposure_s)]  # exactly the given time
        return [float(exposure_s) * d / total if total > 0 else 0.0 for d in t]
    values = [float(e) for e in exposure_s]
    if len(values) != len(t):
        raise ConfigError(f'{len(values)} exposure times for {len(t)} recordings: give one '
                          'total or one per recording')
    if not all(math.isfinite(e) and e > 0.0 for e in values):
        raise ConfigError(f'exposure times {values!r} must all be > 0 s')
    return values


def combine_metrics(parts: Sequence[ComfortMetrics],
                    exposure_s: float | Sequence[float] | None = None) -> ComfortMetrics:
    """
    Combine the metrics of partial exposures of one location (ISO 2631-1, 2002/44/EC).

    ``a_w = sqrt(sum(a_i**2 t_i) / sum(t_i))`` (energy-equivalent), ``VDV = (sum
    VDV_i**4)**0.25``, MTVV and peak the maximum, the overload of any part marks the whole,
    MSDV ``sqrt(sum MSDV_i**2)`` when every part has one; the exposure with
    :func:`health_exposure` (``A(8) = sqrt(sum a_i**2 T_i / 8 h)``). The running value is
    the last part's.

    Parameters
    ----------
    parts : sequence of ComfortMetrics
        One location's partial exposures, same weightings.
    exposure_s : float, sequence of float or None
        Exposure times (:func:`split_exposure`).

    Returns
    -------
    ComfortMetrics

    Raises
    ------
    ConfigError
        No parts, different weightings, or bad exposure times.
    """
    if not parts:
        raise ConfigError('no partial exposure to combine')
    p = parts[-1].preset
    if any(q.preset.weightings != p.weightings or q.preset.k_health != p.k_health
           for q in parts):
        raise ConfigError('partial exposures with different weightings or factors cannot be '
                          'combined')
    t = [q.duration_s for q in parts]
    e = split_exposure(t, exposure_s)
    total = sum(t)
    a_w = [math.sqrt(sum(q.a_w[i] ** 2 * q.duration_s for q in parts) / total) if total > 0
           else 0.0 for i in range(3)]
    vdv_ = [sum(q.vdv[i] ** 4 for q in parts) ** 0.25 for i in range(3)]
    peak = [max(q.peak[i] for q in parts) for i in range(3)]
    mt = [max(q.mtvv[i] for q in parts) for i in range(3)]
    msdvs = [q.msdv for q in parts]
    msdv_ = math.sqrt(sum(m * m for m in msdvs if m is not None)) \
        if all(m is not None for m in msdvs) else None
    health = None if p.k_health is None else health_exposure(
        p.k_health, [(q.a_w, q.vdv, q.duration_s, ei) for q, ei in zip(parts, e)])
    last = parts[-1]
    return metrics_from_values(
        p, last.fs, total, a_w, vdv_, peak, mt, running_rms_=last.running_rms,
        running_method=last.running_method, tau_s=last.tau_s, msdv_=msdv_,
        bandwidth=(min(q.bandwidth_hz for q in parts), any(q.reduced_bandwidth for q in parts)),
        overload=[any(q.overload[i] for q in parts) for i in range(3)], health=health,
        parts=sum(q.parts for q in parts))


def additional_methods_reasons(m: ComfortMetrics) -> list[str]:
    """
    Why ISO 2631-1 advises the additional methods (6.3), one phrase per criterion and axis.

    Parameters
    ----------
    m : ComfortMetrics
        Snapshot.

    Returns
    -------
    list of str
        E.g. ``'crest factor z 17.6 > 9'``; empty when the basic method suffices.
    """
    out = []
    for name, flags, values, limit in (
            ('crest factor', m.flags.crest_factor, m.crest_factor, CREST_FACTOR_LIMIT),
            ('MTVV/a_w', m.flags.mtvv_ratio, m.mtvv_ratio, MTVV_RATIO_LIMIT),
            ('VDV/(a_w T^1/4)', m.flags.vdv_ratio, m.vdv_ratio, VDV_RATIO_LIMIT)):
        for axis, flag, value in zip('xyz', flags, values):
            if flag:
                out.append(f'{name} {axis} {value:.3g} > {limit:g}')
    return out
