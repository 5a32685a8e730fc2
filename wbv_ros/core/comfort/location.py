# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Timestamped location meters: the comfort node's and ``wbv-ros analyze``'s view of one IMU.

:class:`LocationMeter` wraps :class:`~wbv_ros.core.comfort.meter.ComfortMeter` for samples
that carry ``header.stamp`` (live node, bags, CSV files):

* it screens the samples with the aligner's own :func:`~wbv_ros.core.align.screen_samples`
  (duplicate, out-of-order, non-finite and clipped samples are dropped and counted - the same
  rules and clipping level for every consumer), and keeps the ISO 8041-1 overload indication
  of each axis that reached the clipping level;
* it measures the sensor's rate from the first :data:`RATE_INTERVALS` stamp intervals
  (median; unless configured) and designs the weighting filters for it; when a weighting
  cannot be realised at that rate it keeps the refusal reason instead of failing;
* it then **tracks** the rate from the stamps: the time base of the durations and doses is
  the mean rate over every gap-free interval so far whenever that differs from the design
  rate by more than :data:`RATE_TOLERANCE` (a dead band: a steady stream keeps its first rate
  exactly). So the duration is the stamp time covered (to that tolerance) even for a rate that
  wanders, and - being a function of the samples so far, not of how they were pushed - the
  same live and offline. ``rate_changes`` counts the revisions of more than the tolerance;
* it counts gaps (an interval over :data:`GAP_FACTOR` periods); gap time is not exposure.

Samples are used at the sensor's own rate (no resampling): the duration is the number of
accepted samples over the tracked rate.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.align import SATURATION_MPS2, screen_samples
from wbv_ros.core.comfort.iso import LocationPreset, preset
from wbv_ros.core.comfort.meter import ComfortMeter, ComfortMetrics
from wbv_ros.core.comfort.running import RunningMethod
from wbv_ros.core.counters import ScreenCounters
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.pipeline import AXES

__all__ = ['FloatArray', 'GAP_FACTOR', 'LocationMeter', 'MeterSettings', 'RATE_INTERVALS',
           'RATE_TOLERANCE', 'MeterCounters']

FloatArray = NDArray[np.float64]

RATE_INTERVALS = 64
"""Stamp intervals whose median gives a stream's rate when it is not configured."""
GAP_FACTOR = 2.5
"""An interval longer than this many periods counts as a gap."""
RATE_TOLERANCE = 1e-4
"""Relative distance of the mean stamp rate from the design rate beyond which it becomes the
meter's time base [-] (well below the 0.1 % duration accuracy it serves, well above the
nanosecond rounding of a steady stream's stamps)."""


@dataclass
class MeterCounters(ScreenCounters):
    """Sample counters of a :class:`LocationMeter`."""

    gaps: int = 0
    rate_changes: int = 0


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
        """Check the settings (ConfigError naming the field)."""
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
        """Return the preset of every location metered with these settings."""
        return preset(self.posture, self.location)

    def meter(self, fs: float) -> ComfortMeter:
        """Build a :class:`ComfortMeter` at rate ``fs`` (ConfigError if a weighting is refused)."""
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
        self.counters = MeterCounters()
        self.meter: ComfortMeter | None = None
        self.refused: str | None = None
        self.fs: float | None = self.settings.fs_hz
        self.t_first_ns: int | None = None
        self.t_last_ns: int | None = None
        self._pending_t: list[NDArray[np.int64]] = []
        self._pending_a: list[FloatArray] = []
        self._last_accepted: int | None = None
        self._span_ns = 0  # stamp time of the gap-free intervals between accepted samples
        self._intervals = 0  # their number
        self._gap_ns = math.inf  # an interval longer than this is a gap (from the design rate)
        self._counted_fs = math.nan  # time base at the last counted rate change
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
        self._gap_ns = GAP_FACTOR * 1e9 / fs
        self._counted_fs = fs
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
            self._count_intervals(t, None)
        else:
            self._count_intervals(t, self._last_accepted)
        self._last_accepted = int(t[-1])
        if self.meter is not None:
            self.meter.update(a)
            self._track_rate()
        return int(t.size)

    def _count_intervals(self, t: NDArray[np.int64], before: int | None) -> None:
        full = t if before is None else np.concatenate([[before], t])
        dt = np.diff(full)
        gap = dt > self._gap_ns
        n_gaps = int(np.count_nonzero(gap))
        self.counters.gaps += n_gaps
        self._intervals += int(dt.size) - n_gaps
        self._span_ns += int(np.sum(dt[~gap])) if n_gaps else int(full[-1] - full[0])

    @property
    def mean_rate_hz(self) -> float:
        """Mean rate over the gap-free stamp intervals so far [Hz] (nan before two samples)."""
        return self._intervals * 1e9 / self._span_ns if self._span_ns > 0 else math.nan

    def _track_rate(self) -> None:
        """Set the meter's time base from the stamps so far (dead band around the design)."""
        assert self.meter is not None
        design = self.meter.design_fs
        mean = self.mean_rate_hz
        fs = design
        if self._intervals >= RATE_INTERVALS and abs(mean - design) > RATE_TOLERANCE * design:
            fs = mean
        if fs != self.meter.fs:
            self.meter.set_rate(fs)
            self.fs = fs
        if abs(fs - self._counted_fs) > RATE_TOLERANCE * self._counted_fs:
            self._counted_fs = fs
            self.counters.rate_changes += 1

    def metrics(self) -> ComfortMetrics | None:
        """Return the metrics, or None before the first samples reach the meter / if refused."""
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
