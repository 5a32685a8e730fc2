# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Platform-to-body metrics: SEAT values, weighted transmissibility, timestamped location meters.

SEAT (seat effective amplitude transmissibility, ISO 10326-1 convention)
-----------------------------------------------------------------------
Per axis, the ratio of a body location's frequency-weighted value to the platform's:
``SEAT_rms = a_w,body / a_w,platform`` and, for shocks, ``SEAT_vdv = VDV_body / VDV_platform``
(a ratio, not a percentage: 1.0 = 100 %). Both meters should use the same weightings (the
node and ``wbv-ros analyze`` give every location the same posture preset); the result says
whether they did. A platform value of zero gives ``nan``.

Weighted transmissibility
-------------------------
From the spectral core (H1 of the platform -> body pair and the platform's auto-spectrum
``Gxx``), with ``W`` the analog ISO 2631-1 weighting of the input axis::

    T_w = sqrt( integral |H(f)|**2 W(f)**2 Gxx(f) df / integral W(f)**2 Gxx(f) df )

over 0.5-80 Hz (capped at the Nyquist frequency of the spectra). It is the ratio of the
weighted r.m.s. of the output part that is coherent with the input to the weighted r.m.s. of
the input, i.e. the SEAT value a linear transfer function predicts; bins where H is not
finite are left out of both integrals. :class:`InputSpectrum` accumulates ``Gxx`` from the same
aligned blocks the :class:`~wbv_ros.core.pipeline.TransmissibilityPipeline` averages.

Timestamped meters
------------------
:class:`LocationMeter` wraps :class:`~wbv_ros.core.comfort.ComfortMeter` for samples that
carry ``header.stamp`` (live node, bags, CSV files): it measures the sensor's rate from the
first stamps (unless given), screens the samples with the aligner's own
:func:`~wbv_ros.core.align.screen_samples` (duplicate, out-of-order, non-finite and clipped
samples are dropped, the same rules and clipping level for every consumer), keeps the ISO
8041-1 overload indication of each axis that reached the clipping level, counts gaps, and -
when a weighting cannot be realised at that rate - keeps the refusal reason instead of
failing. Samples are used at the sensor's own rate (no resampling); the duration is the number
of accepted samples over the rate.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.align import AlignedBlock, SATURATION_MPS2, screen_samples
from wbv_ros.core.comfort import (additional_methods_reasons, ComfortMeter, ComfortMetrics,
                                  EAV_A8, EAV_VDV, ELV_A8, ELV_VDV, ExposureLimits,
                                  LocationPreset, preset,
                                  RunningMethod, RunningRms, T0_S, Triple)
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.files import json_safe
from wbv_ros.core.pipeline import AXES, TransmissibilityPipeline
from wbv_ros.core.spectral import CrossSpectralAccumulator, Transmissibility
from wbv_ros.core.weighting import analog_response, WeightingFilter

FloatArray = NDArray[np.float64]

WEIGHTED_BAND_HZ = (0.5, 80.0)
"""Integration band of the weighted transmissibility (ISO 2631-1 comfort range) [Hz]."""
RATE_INTERVALS = 64
"""Stamp intervals whose median gives a stream's rate when it is not configured."""
GAP_FACTOR = 2.5
"""An interval longer than this many periods counts as a gap."""


def _ratio3(num: Sequence[float], den: Sequence[float]) -> Triple:
    out = []
    for n, d in zip(num, den):
        out.append(float(n) / float(d) if d > 0.0 and math.isfinite(d) else math.nan)
    return (out[0], out[1], out[2])


@dataclass(frozen=True)
class SeatValues:
    """
    SEAT ratios of one body location against the platform, per axis x, y, z.

    Attributes
    ----------
    aw : tuple of 3 float
        ``a_w,body / a_w,platform`` [-].
    vdv : tuple of 3 float
        ``VDV_body / VDV_platform`` [-].
    weightings_match : bool
        Both locations used the same weighting on every axis.
    """

    aw: Triple
    vdv: Triple
    weightings_match: bool


def seat_values(body: ComfortMetrics, platform: ComfortMetrics) -> SeatValues:
    """
    SEAT values of a body location from two meters' metrics.

    Parameters
    ----------
    body, platform : ComfortMetrics
        Metrics of the body location and of the platform (same time span).

    Returns
    -------
    SeatValues
    """
    return SeatValues(aw=_ratio3(body.a_w, platform.a_w), vdv=_ratio3(body.vdv, platform.vdv),
                      weightings_match=body.preset.weightings == platform.preset.weightings)


def weighted_transmissibility(f: ArrayLike, h: ArrayLike, gxx: ArrayLike, weighting: str,
                              band_hz: Sequence[float] = WEIGHTED_BAND_HZ) -> float:
    """
    Weighted transmissibility of one channel (module docstring).

    Parameters
    ----------
    f : array_like, shape (nf,)
        Frequencies, uniformly spaced [Hz].
    h : array_like, shape (nf,)
        Transfer function body / platform (H1) [-].
    gxx : array_like, shape (nf,)
        Input auto-spectral density [(m/s²)²/Hz].
    weighting : str
        ISO 2631-1 weighting of the input axis ('Wk', 'Wd', ...).
    band_hz : (float, float)
        Integration band [Hz].

    Returns
    -------
    float
        ``T_w`` [-]; nan when the band holds no usable bin or no input power.
    """
    f = np.asarray(f, dtype=np.float64)
    mag2 = np.abs(np.asarray(h, dtype=np.complex128)) ** 2
    g = np.real(np.asarray(gxx, dtype=np.complex128))
    if not (f.shape == mag2.shape == g.shape):
        raise DataError(f'f, h and gxx must have one shape, got {f.shape}, {mag2.shape}, '
                        f'{g.shape}')
    sel = (f >= band_hz[0]) & (f <= band_hz[1]) & (f > 0.0) & np.isfinite(mag2) \
        & np.isfinite(g)
    if not np.any(sel):
        return math.nan
    w2g = np.abs(analog_response(weighting, f[sel])) ** 2 * np.maximum(g[sel], 0.0)
    den = float(np.sum(w2g))
    if not den > 0.0:
        return math.nan
    return math.sqrt(float(np.sum(mag2[sel] * w2g)) / den)


def weighted_transmissibilities(tr: Transmissibility, gxx: ArrayLike,
                                weightings: Mapping[str, str],
                                band_hz: Sequence[float] = WEIGHTED_BAND_HZ
                                ) -> dict[str, float]:
    """
    Weighted transmissibility of every same-axis channel of an estimate.

    Parameters
    ----------
    tr : Transmissibility
        H1 estimate; labels like ``head.z`` / ``platform.z``.
    gxx : array_like, shape (nf, p)
        Auto-spectra of the inputs, in the order of ``tr.input_labels``
        [(m/s²)²/Hz].
    weightings : mapping
        Axis ('x', 'y', 'z') -> weighting of that platform axis.
    band_hz : (float, float)
        Integration band [Hz].

    Returns
    -------
    dict
        ``'head.z'`` -> ``T_w`` of ``head.z / platform.z`` [-].
    """
    g = np.asarray(gxx)
    out = {}
    for j, o in enumerate(tr.output_labels):
        for i, inp in enumerate(tr.input_labels):
            axis = inp.split('.')[-1]
            if o.split('.')[-1] != axis or axis not in weightings:
                continue
            out[o] = weighted_transmissibility(tr.f, tr.h1[:, j, i], g[:, i],
                                               weightings[axis], band_hz)
    return out


class InputSpectrum:
    """
    Platform auto-spectra accumulated beside a transmissibility pipeline.

    Registers a block listener on ``pipeline`` and averages the input axes' auto-spectra with
    the pipeline's Welch settings. Call :meth:`sync` after each ``pipeline.push`` so that
    restarts and breaks of the pipeline restart / cut this estimate too.

    Parameters
    ----------
    pipeline : TransmissibilityPipeline
        The pipeline whose aligned blocks are used.
    """

    def __init__(self, pipeline: TransmissibilityPipeline) -> None:
        self.pipeline = pipeline
        cfg = pipeline.config
        self._cols = np.array([AXES.index(a) for a in cfg.input_axes])
        self._acc = CrossSpectralAccumulator(cfg.welch(), len(self._cols), 0)
        self._restarts = pipeline.restarts
        self._discarded = pipeline.discarded_samples
        pipeline.block_listeners.append(self._on_block)

    def _on_block(self, block: AlignedBlock) -> None:
        self._acc.push(block.values[:, self._cols])

    def sync(self) -> None:
        """Follow the pipeline's restarts (reset) and breaks (drop the partial segment)."""
        if self.pipeline.restarts != self._restarts:
            self._restarts = self.pipeline.restarts
            self._acc.reset()
        if self.pipeline.discarded_samples != self._discarded:
            self._discarded = self.pipeline.discarded_samples
            self._acc.discard_partial()

    def reset(self) -> None:
        """Forget the averages."""
        self._acc.reset()

    @property
    def ready(self) -> bool:
        """True once a segment has been averaged."""
        return self._acc.n_averages > 0

    def gxx(self) -> FloatArray:
        """
        Current input auto-spectra.

        Returns
        -------
        ndarray, shape (nf, p)
            [(m/s²)²/Hz], inputs in the pipeline's ``input_axes`` order.
        """
        cs = self._acc.estimate()
        return np.real(np.einsum('kii->ki', cs.gxx))


@dataclass
class StreamCounters:
    """Sample counters of a :class:`LocationMeter`."""

    received: int = 0
    accepted: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    non_finite: int = 0
    saturated: int = 0
    gaps: int = 0

    def as_dict(self) -> dict[str, int]:
        """Plain values."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class MeterSettings:
    """
    Settings shared by the :class:`LocationMeter` of every location.

    Attributes
    ----------
    posture : str
        'seated', 'standing' or 'recumbent'.
    location : str or None
        Preset location within the posture (None: its default).
    fs_hz : float or None
        Sensor rate [Hz]; None measures it from the stamps.
    running : {'linear', 'exponential'}
        Running r.m.s. method.
    tau_s : float
        Running r.m.s. time constant [s].
    exposure_duration_s : float or None
        Daily exposure duration for A(8) [s]; None uses the measured duration.
    motion_sickness : bool
        Also compute MSDV_z.
    dc_window_s : float
        Start segment whose mean primes the filters [s].
    saturation_mps2 : float
        Clipping level [m/s²]: a sample with any axis at or beyond it is dropped and marks an
        overload on that axis (0 = no check); the aligner's default.
    """

    posture: str = 'seated'
    location: str | None = None
    fs_hz: float | None = None
    running: RunningMethod = 'linear'
    tau_s: float = 1.0
    exposure_duration_s: float | None = None
    motion_sickness: bool = True
    dc_window_s: float = 1.0
    saturation_mps2: float = SATURATION_MPS2

    def __post_init__(self) -> None:
        preset(self.posture, self.location)  # ConfigError for an unknown preset
        if self.fs_hz is not None and not (math.isfinite(self.fs_hz) and self.fs_hz > 0.0):
            raise ConfigError(f'fs_hz={self.fs_hz!r} must be positive (or None: measured)')
        if self.running not in ('linear', 'exponential'):
            raise ConfigError(f"running={self.running!r} must be 'linear' or 'exponential'")
        if not (math.isfinite(self.tau_s) and self.tau_s > 0.0):
            raise ConfigError(f'tau_s={self.tau_s!r} must be > 0')
        if self.exposure_duration_s is not None and not self.exposure_duration_s > 0.0:
            raise ConfigError(f'exposure_duration_s={self.exposure_duration_s!r} must be > 0')
        if not (math.isfinite(self.dc_window_s) and self.dc_window_s >= 0.0):
            raise ConfigError(f'dc_window_s={self.dc_window_s!r} must be >= 0')
        if not (math.isfinite(self.saturation_mps2) and self.saturation_mps2 >= 0.0):
            raise ConfigError(f'saturation_mps2={self.saturation_mps2!r} must be >= 0')

    def meter_preset(self) -> LocationPreset:
        """The preset of every location metered with these settings."""
        return preset(self.posture, self.location)

    def meter(self, fs: float) -> ComfortMeter:
        """A :class:`ComfortMeter` at rate ``fs`` (ConfigError if a weighting is refused)."""
        return ComfortMeter(fs, self.posture, self.location, running=self.running,
                            tau=self.tau_s, exposure_duration_s=self.exposure_duration_s,
                            motion_sickness=self.motion_sickness,
                            dc_window_s=self.dc_window_s)


class LocationMeter:
    """
    ISO 2631-1 meter of one location fed with timestamped samples (module docstring).

    Parameters
    ----------
    name : str
        Location name ('platform', 'head', 'predicted/head', ...).
    settings : MeterSettings
        Preset and meter options.
    absent_axes_allowed : bool
        An axis that is non-finite in every sample so far (a model that does not predict it)
        is metered as zero and reported absent (:attr:`absent_axes`) instead of dropping
        every sample; the other axes are metered.
    """

    def __init__(self, name: str, settings: MeterSettings | None = None,
                 absent_axes_allowed: bool = False) -> None:
        self.name = name
        self.settings = settings if settings is not None else MeterSettings()
        self.absent_axes_allowed = absent_axes_allowed
        self.reset()

    def reset(self) -> None:
        """Start a new measurement (the rate is measured again unless configured)."""
        self.counters = StreamCounters()
        self.meter: ComfortMeter | None = None
        self.refused: str | None = None
        self.fs: float | None = self.settings.fs_hz
        self.t_first_ns: int | None = None
        self.t_last_ns: int | None = None
        self._pending_t: list[NDArray[np.int64]] = []
        self._pending_a: list[FloatArray] = []
        self._last_accepted: int | None = None
        self.overload_samples = np.zeros(3, dtype=np.int64)
        """Samples at or beyond the clipping level per axis x, y, z (dropped)."""
        self._seen_finite = np.zeros(3, dtype=bool)
        if self.fs is not None:
            self._start(self.fs)

    @property
    def absent_axes(self) -> tuple[str, ...]:
        """Axes metered as zero because no finite value came (``absent_axes_allowed``)."""
        if not self.absent_axes_allowed or self.counters.received == 0:
            return ()
        return tuple(a for a, seen in zip(AXES, self._seen_finite) if not seen)

    @property
    def axes(self) -> tuple[str, ...]:
        """Axes really measured."""
        absent = self.absent_axes
        return tuple(a for a in AXES if a not in absent)

    @property
    def overload(self) -> tuple[bool, bool, bool]:
        """ISO 8041-1 overload indication per axis since the last reset."""
        o = self.overload_samples > 0
        return (bool(o[0]), bool(o[1]), bool(o[2]))

    def _start(self, fs: float) -> None:
        self.fs = fs
        try:
            self.meter = self.settings.meter(fs)
        except ConfigError as err:
            self.refused = str(err)

    @property
    def started(self) -> bool:
        """The rate is known (a meter runs, or the location was refused)."""
        return self.meter is not None or self.refused is not None

    def push(self, t_ns: ArrayLike, acc: ArrayLike) -> int:
        """
        Add samples.

        Parameters
        ----------
        t_ns : array_like of int, shape (n,)
            ``header.stamp`` [ns].
        acc : array_like, shape (n, 3)
            Acceleration x, y, z, gravity included [m/s²].

        Returns
        -------
        int
            Samples accepted.
        """
        if self.absent_axes_allowed:
            acc = np.array(acc, dtype=np.float64).reshape(-1, 3)
            if acc.shape[0]:
                self._seen_finite |= np.any(np.isfinite(acc), axis=0)
            acc[:, ~self._seen_finite] = 0.0  # an axis the source never gives: zero
        sc = screen_samples(self.name, t_ns, acc, self.t_last_ns, self.settings.saturation_mps2)
        sc.count(self.counters)
        if sc.saturated:
            self.overload_samples += np.asarray(sc.saturated_axes, dtype=np.int64)
        self.t_last_ns = sc.last_t
        t, a = sc.t, sc.v
        if t.size == 0:
            return 0
        if self.t_first_ns is None:
            self.t_first_ns = int(t[0])
        if not self.started:
            self._pending_t.append(t)
            self._pending_a.append(a)
            tt = np.concatenate(self._pending_t)
            if tt.size <= RATE_INTERVALS:
                return int(t.size)
            fs = 1e9 / float(np.median(np.diff(tt)))
            self._start(float(np.round(fs, 6)))
            t, a = tt, np.concatenate(self._pending_a)
            self._pending_t, self._pending_a = [], []
            self._count_gaps(t, None)
        else:
            self._count_gaps(t, self._last_accepted)
        self._last_accepted = int(t[-1])
        if self.meter is not None:
            self.meter.update(a)
        return int(t.size)

    def _count_gaps(self, t: NDArray[np.int64], before: int | None) -> None:
        assert self.fs is not None
        full = t if before is None else np.concatenate([[before], t])
        limit = GAP_FACTOR * 1e9 / self.fs
        self.counters.gaps += int(np.count_nonzero(np.diff(full) > limit))

    def metrics(self) -> ComfortMetrics | None:
        """Current metrics, or None before the first samples reach the meter / if refused."""
        if self.meter is None or self.meter.duration_s <= 0.0:
            return None
        self.meter.mark_overload(self.overload_samples > 0)
        return self.meter.metrics()

    def status(self) -> str:
        """One line: 'ok', 'waiting for samples', 'refused: ...' or 'reduced bandwidth'."""
        if self.refused is not None:
            return f'refused: {self.refused}'
        if self.meter is None:
            return 'waiting for samples (measuring the rate)' if self.counters.accepted \
                else 'no data yet'
        bws = self.meter.bandwidth
        if any(b.reduced for b in bws):
            lim = min(b.tolerance_limit_hz for b in bws)
            return f'ok, reduced bandwidth: ISO 8041-1 tolerance holds up to {lim:.3g} Hz'
        return 'ok'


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


def metrics_dict(m: ComfortMetrics | None, *, reason: str | None = None,
                 posture: str = 'seated', axes: Sequence[str] = AXES) -> dict[str, Any]:
    """
    The JSON form of one location's metrics (``wbv_ros.analysis/1`` "comfort" entry).

    Parameters
    ----------
    m : ComfortMetrics or None
        Metrics; None for a refused location (values null, ``refused`` holds ``reason``).
    reason : str, optional
        Refusal reason.
    posture : str
        Posture reported when ``m`` is None.
    axes : sequence of str
        Axes really measured; the others are reported as null.

    Returns
    -------
    dict
        Plain JSON values (no nan / inf: null instead).
    """
    fin = json_safe  # NaN/inf → None

    def xyz(t: Sequence[float] | None) -> dict[str, float | None]:
        return {a: (fin(t[i]) if t is not None and a in axes else None)
                for i, a in enumerate(AXES)}

    if m is None:
        return {'posture': posture, 'aw': xyz(None), 'vector_sum': None, 'vdv': xyz(None),
                'mtvv': xyz(None), 'crest_factor': xyz(None), 'label': None,
                'overload': dict.fromkeys(AXES, False), 'refused': reason}
    h = m.health
    health = None if h is None else {
        'exposure_duration_s': fin(h.exposure_duration_s), 'a8': fin(h.a8),
        'a8_axis': AXES[h.a8_axis], 'a8_basis': fin(h.a8_basis),
        'time_to_eav_s': fin(h.time_to_eav_s), 'time_to_elv_s': fin(h.time_to_elv_s),
        'vdv_axis': AXES[h.vdv_axis], 'vdv_exposure': fin(h.vdv_exposure),
        'time_to_vdv_eav_s': fin(h.time_to_vdv_eav_s),
        'time_to_vdv_elv_s': fin(h.time_to_vdv_elv_s),
        'eav_exceeded': h.eav_exceeded, 'elv_exceeded': h.elv_exceeded}
    reasons = [r for r in additional_methods_reasons(m) if r.split()[-4] in axes]
    return {
        'posture': m.preset.posture, 'preset_location': m.preset.location,
        'weightings': dict(zip(AXES, m.preset.weightings)),
        'k_comfort': dict(zip(AXES, m.preset.k_comfort)),
        'k_health': None if m.preset.k_health is None else dict(zip(AXES, m.preset.k_health)),
        'fs_hz': m.fs, 'duration_s': m.duration_s, 'axes': list(axes),
        'aw': xyz(m.a_w), 'vector_sum': fin(m.vector_sum), 'vdv': xyz(m.vdv),
        'mtvv': xyz(m.mtvv), 'crest_factor': xyz(m.crest_factor), 'peak': xyz(m.peak),
        'mtvv_ratio': xyz(m.mtvv_ratio), 'vdv_ratio': xyz(m.vdv_ratio),
        'additional_methods_advised': {
            'crest_factor': dict(zip(AXES, m.flags.crest_factor)),
            'mtvv_ratio': dict(zip(AXES, m.flags.mtvv_ratio)),
            'vdv_ratio': dict(zip(AXES, m.flags.vdv_ratio))},
        'additional_methods': {'advised': bool(reasons), 'reasons': reasons},
        'overload': {a: bool(o) for a, o in zip(AXES, m.overload)},
        'running_rms': {'method': m.running_method, 'tau_s': m.tau_s},
        'label': m.label, 'labels': list(m.labels), 'health': health,
        'msdv_z': fin(m.msdv), 'vomiting_percent': fin(m.vomiting_percent),
        'bandwidth_hz': fin(m.bandwidth_hz), 'reduced_bandwidth': m.reduced_bandwidth,
    }


AXIS_METRICS = ('aw', 'running_rms', 'mtvv', 'vdv', 'peak', 'crest_factor', 'mtvv_ratio',
                'vdv_ratio')
"""Per-axis metrics of a location (keys ``<metric>_x`` ...)."""
BODY_METRICS = ('seat_aw', 'seat_vdv', 'weighted_transmissibility')
"""Per-axis metrics of a body location against the platform."""
SCALAR_METRICS = ('vector_sum', 'duration_s', 'fs_hz', 'a8', 'time_to_eav_s', 'time_to_elv_s',
                  'vdv_exposure', 'time_to_vdv_eav_s', 'time_to_vdv_elv_s', 'msdv_z')
"""Scalar numeric metrics of a location."""
NUMERIC_KEYS = tuple(f'{m}_{a}' for m in AXIS_METRICS + BODY_METRICS for a in AXES) \
    + SCALAR_METRICS
"""Every numeric key of :func:`location_values` (the names the Float64 topics may use)."""


@dataclass(frozen=True)
class ExposureValues(ExposureLimits):
    """
    Daily exposure of a location against Directive 2002/44/EC, with a reference duration.

    Attributes
    ----------
    reference_s : float
        Reference duration T0 of A(T0) [s] (8 h for A(8)).
    a8 : float
        ``k a_w,max sqrt(T / T0)`` [m/s²], T the exposure duration.
    a8_basis : float
        Worst-axis ``k a_w`` [m/s²].
    a8_axis : str
        Its axis.
    time_to_eav_s, time_to_elv_s : float
        Exposure time for A(T0) to reach 0.5 / 1.15 m/s² [s].
    vdv_exposure : float
        Worst-axis ``k VDV`` scaled to the exposure duration [m/s^1.75].
    time_to_vdv_eav_s, time_to_vdv_elv_s : float
        Exposure time for the VDV to reach 9.1 / 21 m/s^1.75 [s].
    """

    reference_s: float
    a8: float
    a8_basis: float
    a8_axis: str
    time_to_eav_s: float
    time_to_elv_s: float
    vdv_exposure: float
    time_to_vdv_eav_s: float
    time_to_vdv_elv_s: float


def exposure_values(m: ComfortMetrics, reference_s: float | None = None
                    ) -> ExposureValues | None:
    """
    Daily exposure of a metrics snapshot with a reference duration other than 8 h.

    ``A(T0) = A(8) sqrt(8 h / T0)``; the times to the action / limit values scale by
    ``T0 / 8 h``; the VDV exposure has no reference duration and is unchanged. With
    ``reference_s`` = 8 h (default) this is ``m.health``.

    Parameters
    ----------
    m : ComfortMetrics
        Snapshot.
    reference_s : float, optional
        Reference duration T0 [s] (default 8 h).

    Returns
    -------
    ExposureValues or None
        None when the preset has no health factors.
    """
    h = m.health
    if h is None:
        return None
    ref = T0_S if reference_s is None else float(reference_s)
    if not ref > 0.0:
        raise ConfigError(f'reference_s={reference_s!r} must be > 0')
    scale = ref / T0_S
    return ExposureValues(
        reference_s=ref, a8=h.a8 / math.sqrt(scale), a8_basis=h.a8_basis,
        a8_axis=AXES[h.a8_axis], time_to_eav_s=h.time_to_eav_s * scale,
        time_to_elv_s=h.time_to_elv_s * scale, vdv_exposure=h.vdv_exposure,
        time_to_vdv_eav_s=h.time_to_vdv_eav_s, time_to_vdv_elv_s=h.time_to_vdv_elv_s)


def location_values(m: ComfortMetrics, exposure: ExposureValues | None = None,
                    seat: SeatValues | None = None,
                    weighted: Mapping[str, float] | None = None,
                    axes: Sequence[str] = AXES) -> dict[str, Any]:
    """
    Flat key/values of one location (the ``/wbv/comfort`` status values).

    Parameters
    ----------
    m : ComfortMetrics
        Snapshot of the location.
    exposure : ExposureValues, optional
        Daily exposure (:func:`exposure_values`).
    seat : SeatValues, optional
        SEAT against the platform (body locations).
    weighted : mapping, optional
        Axis -> weighted transmissibility (body locations).
    axes : sequence of str
        Axes really measured: the per-axis values of the others are nan (``axes`` says
        which were metered, e.g. 'z' for a model that predicts only z).

    Returns
    -------
    dict
        Keys of :data:`NUMERIC_KEYS` (floats, nan where undefined) plus text keys
        ``label``, ``labels``, ``posture``, ``preset_location``, ``weightings``, ``axes``,
        ``running_method``, ``reduced_bandwidth``, ``bandwidth_hz``,
        ``additional_methods_advised`` ('no' or e.g. 'crest_factor_z'),
        ``additional_methods_reasons`` ('none' or e.g. 'crest factor z 17.6 > 9'),
        ``overload`` ('no' or the overloaded axes, e.g. 'z'), ``overload_x`` ... (ISO 8041-1),
        ``a8_axis``, ``eav_exceeded``, ``elv_exceeded``, ``seat_weightings_match``.
    """
    nan = math.nan
    out: dict[str, Any] = {
        'posture': m.preset.posture, 'preset_location': m.preset.location,
        'weightings': ','.join(m.preset.weightings), 'fs_hz': m.fs,
        'duration_s': m.duration_s, 'label': m.label, 'labels': '; '.join(m.labels),
        'vector_sum': m.vector_sum}
    per_axis = {'aw': m.a_w, 'running_rms': m.running_rms, 'mtvv': m.mtvv, 'vdv': m.vdv,
                'peak': m.peak, 'crest_factor': m.crest_factor, 'mtvv_ratio': m.mtvv_ratio,
                'vdv_ratio': m.vdv_ratio}
    for name, values in per_axis.items():
        for a, v in zip(AXES, values):
            out[f'{name}_{a}'] = v if a in axes else nan
    out['axes'] = ','.join(axes)
    out['running_method'] = f'{m.running_method}, tau {m.tau_s:g} s'
    kinds = (('crest_factor', m.flags.crest_factor), ('mtvv_ratio', m.flags.mtvv_ratio),
             ('vdv_ratio', m.flags.vdv_ratio))
    flagged = [f'{kind}_{a}' for kind, fl in kinds for a, f in zip(AXES, fl) if f]
    out['additional_methods_advised'] = ','.join(flagged) if flagged else 'no'
    out['additional_methods_reasons'] = '; '.join(additional_methods_reasons(m)) or 'none'
    for a, o in zip(AXES, m.overload):
        out[f'overload_{a}'] = bool(o)
    over = [a for a, o in zip(AXES, m.overload) if o]
    out['overload'] = ','.join(over) if over else 'no'
    e = exposure
    out.update({
        'a8': e.a8 if e else nan, 'a8_axis': e.a8_axis if e else 'none',
        'exposure_reference_s': e.reference_s if e else nan,
        'time_to_eav_s': e.time_to_eav_s if e else nan,
        'time_to_elv_s': e.time_to_elv_s if e else nan,
        'vdv_exposure': e.vdv_exposure if e else nan,
        'time_to_vdv_eav_s': e.time_to_vdv_eav_s if e else nan,
        'time_to_vdv_elv_s': e.time_to_vdv_elv_s if e else nan,
        'eav_exceeded': bool(e.eav_exceeded) if e else False,
        'elv_exceeded': bool(e.elv_exceeded) if e else False,
        'msdv_z': m.msdv if m.msdv is not None else nan,
        'bandwidth_hz': m.bandwidth_hz, 'reduced_bandwidth': m.reduced_bandwidth})
    if seat is not None:
        for a, v in zip(AXES, seat.aw):
            out[f'seat_aw_{a}'] = v
        for a, v in zip(AXES, seat.vdv):
            out[f'seat_vdv_{a}'] = v
        out['seat_weightings_match'] = seat.weightings_match
    if weighted is not None:
        for a in AXES:
            out[f'weighted_transmissibility_{a}'] = float(weighted.get(a, nan))
    return out


def alarm(m: ComfortMetrics, exposure: ExposureValues | None, comfort_warn_mps2: float = 0.0,
          comfort_error_mps2: float = 0.0) -> tuple[int, list[str]]:
    """
    Diagnostic level of a location and the reasons: 0 OK, 1 WARN, 2 ERROR.

    WARN when the exposure action value (A(T0) 0.5 m/s² or VDV 9.1 m/s^1.75) or the
    comfort warning threshold (vector sum) is reached; ERROR for the limit value (1.15 m/s²,
    21 m/s^1.75) or the comfort error threshold. A threshold of 0 is off.

    Parameters
    ----------
    m : ComfortMetrics
        Snapshot.
    exposure : ExposureValues or None
        Daily exposure.
    comfort_warn_mps2, comfort_error_mps2 : float
        Vector-sum thresholds [m/s²].

    Returns
    -------
    (int, list of str)
    """
    level, why = 0, []
    if exposure is not None:
        ref = f'A({exposure.reference_s / 3600.0:g} h)' if exposure.reference_s != T0_S \
            else 'A(8)'
        if exposure.a8 > ELV_A8:
            level, why = 2, why + [f'{ref} {exposure.a8:.3g} m/s² above the limit value '
                                   f'{ELV_A8} m/s²']
        elif exposure.a8 > EAV_A8:
            level, why = max(level, 1), why + [f'{ref} {exposure.a8:.3g} m/s² above the '
                                               f'action value {EAV_A8} m/s²']
        if exposure.vdv_exposure > ELV_VDV:
            level, why = 2, why + [f'VDV {exposure.vdv_exposure:.3g} m/s^1.75 above the '
                                   f'limit value {ELV_VDV}']
        elif exposure.vdv_exposure > EAV_VDV:
            level, why = max(level, 1), why + [f'VDV {exposure.vdv_exposure:.3g} m/s^1.75 '
                                               f'above the action value {EAV_VDV}']
    a_v = m.vector_sum
    if comfort_error_mps2 > 0.0 and a_v >= comfort_error_mps2:
        level, why = 2, why + [f'vector sum {a_v:.3g} m/s² ({m.label}) >= '
                               f'{comfort_error_mps2:g}']
    elif comfort_warn_mps2 > 0.0 and a_v >= comfort_warn_mps2:
        level, why = max(level, 1), why + [f'vector sum {a_v:.3g} m/s² ({m.label}) >= '
                                           f'{comfort_warn_mps2:g}']
    return level, why


@dataclass(frozen=True)
class ComfortConfig:
    """
    Validated configuration of the comfort node (:func:`wbv_ros.core.params.comfort_config`).

    Attributes
    ----------
    meter : MeterSettings
        Settings of every location's meter.
    segments : tuple of str
        Body segments.
    predicted : bool
        Also meter the predicted streams.
    exposure_reference_s : float
        Reference duration of A(T0) [s].
    comfort_warn_mps2, comfort_error_mps2 : float
        Vector-sum thresholds (0 = off) [m/s²].
    float_topics : tuple of str
        Metrics published as Float64 per location.
    transmissibility : PipelineConfig or None
        Pipeline of each body location's weighted transmissibility (one body stream
        named 'body'), or None when disabled.
    daily_duration_s : float or None
        Daily exposure time the partial exposures are projected to [s] (None: measured).
    persist : bool
        Keep the exposure record in ``state_file`` across restarts.
    state_file : str
        Exposure record path ('' = the node's default).
    state_period_s : float
        Period of writing the record [s].
    max_age_s : float
        A record older than this is a previous shift [s].
    reset_enabled : bool
        Offer the ``~/reset`` service.
    """

    meter: MeterSettings
    segments: tuple[str, ...]
    predicted: bool
    exposure_reference_s: float
    comfort_warn_mps2: float
    comfort_error_mps2: float
    float_topics: tuple[str, ...]
    transmissibility: Any = None
    daily_duration_s: float | None = None
    persist: bool = False
    state_file: str = ''
    state_period_s: float = 5.0
    max_age_s: float = 57600.0
    reset_enabled: bool = False
