# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The transmissibility pipeline: timestamped IMU samples in, H1/H2/coherence out.

The live node and bag replay feed the same :class:`TransmissibilityPipeline`; only the code
that turns messages into ``(t_ns, acc)`` arrays differs. Timing always comes from
``header.stamp``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.align import AlignConfig, AlignedBlock, Event, StreamAligner
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.spectral import (
    Averaging,
    CrossSpectra,
    CrossSpectralAccumulator,
    find_peaks,
    parse_averaging,
    Peak,
    Transmissibility,
    transmissibility,
    WelchConfig,
)

__all__ = ['analytic_peaks', 'AXES', 'ChannelSummary', 'PipelineConfig', 'PLATFORM', 'summarize',
           'TransmissibilityPipeline', 'underdetermined_note']

AXES = ('x', 'y', 'z')
PLATFORM = 'platform'


@dataclass(frozen=True)
class PipelineConfig:
    """
    Everything the pipeline needs; validated on construction.

    Parameters
    ----------
    fs : float
        Common grid rate the streams are resampled to [Hz].
    segments : tuple of str
        Body segments (outputs), e.g. ``('head', 'sternum', 'pelvis')``.
    input_axes, output_axes : tuple of str
        Platform axes used as inputs and body axes used as outputs (subsets of x, y, z).
    nperseg, noverlap, window, detrend, averaging, n_sliding, tau_segments
        Welch settings, see :class:`~wbv_ros.core.spectral.WelchConfig`.
    max_bridge_s, gap_factor, saturation_mps2, rate_tolerance, max_lag_s
        Alignment settings, see :class:`~wbv_ros.core.align.AlignConfig`.
    band_hz : tuple of float
        Band for peaks and mean coherence [Hz].
    """

    fs: float = 200.0
    segments: tuple[str, ...] = ('head', 'sternum', 'pelvis')
    input_axes: tuple[str, ...] = AXES
    output_axes: tuple[str, ...] = AXES
    nperseg: int = 1024
    noverlap: int = 512
    window: str = 'hann'
    detrend: str = 'constant'
    averaging: Averaging = Averaging.CUMULATIVE
    n_sliding: int = 32
    tau_segments: float = 16.0
    max_bridge_s: float = 0.05
    gap_factor: float = 2.5
    saturation_mps2: float = 156.9
    rate_tolerance: float = 0.2
    max_lag_s: float = 30.0
    band_hz: tuple[float, float] = (0.5, 20.0)

    def __post_init__(self) -> None:
        """Normalize the sequences to tuples and check the values (ConfigError, one line)."""
        object.__setattr__(self, 'segments', tuple(self.segments))
        object.__setattr__(self, 'input_axes', tuple(self.input_axes))
        object.__setattr__(self, 'output_axes', tuple(self.output_axes))
        object.__setattr__(self, 'band_hz', tuple(float(b) for b in self.band_hz))
        object.__setattr__(self, 'averaging', parse_averaging(self.averaging))
        if not self.segments:
            raise ConfigError('segments must name at least one body segment')
        bad = [s for s in self.segments
               if not isinstance(s, str) or not s or not s.replace('_', '').isalnum()]
        if bad or PLATFORM in self.segments or len(set(self.segments)) != len(self.segments):
            raise ConfigError(f'segments={list(self.segments)!r}: names must be distinct, '
                              f"alphanumeric and not '{PLATFORM}'")
        for name in ('input_axes', 'output_axes'):
            axes = getattr(self, name)
            if not axes or any(a not in AXES for a in axes) or len(set(axes)) != len(axes):
                raise ConfigError(f'{name}={list(axes)!r} must be distinct axes from {AXES}')
        lo, hi = self.band_hz if len(self.band_hz) == 2 else (math.nan, math.nan)
        if not (0 <= lo < hi):
            raise ConfigError(f'band_hz={list(self.band_hz)!r} must be [lo, hi] with 0 <= lo < hi')
        if hi > self.fs / 2:
            raise ConfigError(f'band_hz upper edge {hi} Hz is above the Nyquist frequency '
                              f'{self.fs / 2} Hz of fs={self.fs}')
        self.welch()
        self.align()

    def welch(self) -> WelchConfig:
        """Return the Welch part of the configuration."""
        return WelchConfig(fs=self.fs, nperseg=self.nperseg, noverlap=self.noverlap,
                           window=self.window, detrend=self.detrend, averaging=self.averaging,
                           n_sliding=self.n_sliding, tau_segments=self.tau_segments)

    def align(self) -> AlignConfig:
        """Return the alignment part of the configuration."""
        return AlignConfig(fs=self.fs, max_bridge_s=self.max_bridge_s,
                           gap_factor=self.gap_factor, saturation_mps2=self.saturation_mps2,
                           rate_tolerance=self.rate_tolerance, max_lag_s=self.max_lag_s)

    @property
    def streams(self) -> tuple[str, ...]:
        """Stream names: the platform first, then the body segments."""
        return (PLATFORM,) + self.segments

    @property
    def input_labels(self) -> tuple[str, ...]:
        """Input channel names, e.g. ``platform.z``."""
        return tuple(f'{PLATFORM}.{a}' for a in self.input_axes)

    @property
    def output_labels(self) -> tuple[str, ...]:
        """Output channel names, e.g. ``head.z``."""
        return tuple(f'{s}.{a}' for s in self.segments for a in self.output_axes)

    def as_dict(self) -> dict[str, Any]:
        """Plain values (for JSON)."""
        d = asdict(self)
        d['averaging'] = self.averaging.value
        return d


@dataclass(frozen=True)
class ChannelSummary:
    """Per-channel summary of a transmissibility estimate."""

    output: str
    input: str
    peak_frequency_hz: float
    peak_magnitude: float
    mean_coherence: float
    peaks: tuple[Peak, ...] = field(default=())


class TransmissibilityPipeline:
    """
    Align streams, accumulate cross-spectra and derive transmissibility.

    Parameters
    ----------
    config : PipelineConfig
        Validated settings.
    """

    def __init__(self, config: PipelineConfig) -> None:
        self.config = config
        self._aligner = StreamAligner(config.align(), config.streams)
        self._acc = CrossSpectralAccumulator(config.welch(), len(config.input_axes),
                                             len(config.output_labels))
        ax = {a: i for i, a in enumerate(AXES)}
        self._x_cols = np.array([ax[a] for a in config.input_axes])
        self._y_cols = np.array([3 * (1 + s) + ax[a] for s in range(len(config.segments))
                                 for a in config.output_axes])
        self.samples = 0
        self.discarded_samples = 0
        self.restarts = 0
        self.block_listeners: list[Callable[[AlignedBlock], None]] = []
        # called at each break / restart, in stream order with the blocks (after the
        # pipeline's own reaction)
        self.event_listeners: list[Callable[[Event], None]] = []

    def reset(self) -> None:
        """Forget everything: buffers, averages, counters."""
        self._aligner.reset()
        self._acc.reset()
        self.samples = self.discarded_samples = self.restarts = 0

    def push(self, stream: str, t_ns: ArrayLike, acc: ArrayLike) -> int:
        """
        Add samples of one stream and process whatever is now aligned.

        Parameters
        ----------
        stream : str
            'platform' or a body segment.
        t_ns : array_like of int (n,)
            Sample stamps [ns].
        acc : array_like (n, 3)
            Accelerations [m/s²] (x, y, z; gravity included is fine).

        Returns
        -------
        int
            New Welch segments averaged.
        """
        self._aligner.push(stream, t_ns, acc)
        return self._drain()

    def _drain(self) -> int:
        added = 0
        for item in self._aligner.pull():
            if isinstance(item, Event):
                if item.kind == 'restart':
                    self.restarts += 1
                    self._acc.reset()
                else:
                    self.discarded_samples += self._acc.discard_partial()
                for on_event in self.event_listeners:
                    on_event(item)
                continue
            v = item.values
            self.samples += v.shape[0]
            added += self._acc.push(v[:, self._x_cols], v[:, self._y_cols])
            for listener in self.block_listeners:
                listener(item)
        return added

    def next_segment_due_ns(self) -> int | None:
        """
        Stamp of the grid sample that will complete the next Welch segment [ns].

        None before the grid has started. A caller that buffers samples can push them once
        every stream has passed this stamp (plus the interpolation stencil) and so publish an
        update as soon as it exists.
        """
        k = self._aligner.next_k
        if k is None:
            return None
        need = self.config.nperseg - self._acc.pending
        return int(round((k + need - 1) * 1e9 / self.config.fs))

    def steady(self) -> bool:
        """Tell whether the aligner's rates are settled and in force (``StreamAligner.steady``)."""
        return self._aligner.steady()

    def slowest_rate_hz(self) -> float:
        """Lowest measured stream rate [Hz] (the grid rate until rates are known)."""
        rates = [c.rate_hz for c in self._aligner.counters().values()]
        known = [r for r in rates if math.isfinite(r) and r > 0]
        return min(known) if len(known) == len(rates) else self.config.fs

    @property
    def n_segments(self) -> int:
        """Segments averaged since the last reset."""
        return self._acc.n_segments

    @property
    def version(self) -> int:
        """Changes whenever :meth:`estimate` would (the accumulator's version)."""
        return self._acc.version

    @property
    def n_averages(self) -> float:
        """Averages in the current estimate."""
        return self._acc.n_averages

    @property
    def ready(self) -> bool:
        """True once one segment has been averaged."""
        return self._acc.n_averages > 0

    @property
    def underdetermined(self) -> bool:
        """
        True while there are fewer averages than inputs.

        The input cross-spectral matrix Gxx (p × p) of fewer than p segments is singular, so
        H1, H2 and the coherences are not determined (NaN) until then.
        """
        return self.ready and self._acc.n_averages < len(self.config.input_axes)

    def estimate_note(self) -> str:
        """Why the current estimate is not usable yet ('' when it is, or before any)."""
        if not self.underdetermined:
            return ''
        return underdetermined_note(self._acc.n_averages, len(self.config.input_axes))

    def cross_spectra(self) -> CrossSpectra:
        """Return the averaged cross-spectral matrices (DataError before the first segment)."""
        return self._acc.estimate()

    def estimate(self) -> Transmissibility:
        """Estimate the current H1, H2 and coherence (DataError before the first segment)."""
        cs = self._acc.estimate()
        return transmissibility(cs, self.config.input_labels, self.config.output_labels)

    def summaries(self, tr: Transmissibility | None = None,
                  all_peaks: bool = True) -> list[ChannelSummary]:
        """Peak frequency, peak |H1| and mean coherence in band for every channel."""
        tr = self.estimate() if tr is None else tr
        return summarize(tr, self.config.band_hz, all_peaks)

    def health(self) -> dict[str, Any]:
        """Counters per stream plus pipeline totals."""
        return {
            'streams': {n: c.as_dict() for n, c in self._aligner.counters().items()},
            'aligned_samples': self.samples,
            'discarded_samples': self.discarded_samples,
            'restarts': self.restarts,
            'n_averages': self.n_averages,
            'n_segments': self._acc.n_segments,
            'underdetermined': self.underdetermined,
        }


def underdetermined_note(n_averages: float, n_inputs: int) -> str:
    """
    Word the message of an estimate with fewer averages than inputs (its values are NaN).

    Parameters
    ----------
    n_averages : float
        Averages of the estimate.
    n_inputs : int
        Inputs (columns of Gxx).
    """
    return (f'undetermined: {n_averages:g} average(s) for {n_inputs} inputs (Gxx singular); '
            f'needs at least {n_inputs} averages (a longer recording or a shorter nperseg)')


def summarize(tr: Transmissibility, band_hz: Sequence[float],
              all_peaks: bool = True) -> list[ChannelSummary]:
    """
    Per-channel summary of a transmissibility estimate (outputs outer, inputs inner).

    The peak of a channel is its largest local maximum of |H1| in ``band_hz``, refined by a
    parabola through the bin and its neighbours (as :func:`find_peaks`); it is found for all
    channels at once. ``all_peaks`` also lists every prominent peak per channel (offline
    reports); the live node leaves it out, because it costs more than the estimate itself.
    """
    band = (float(band_hz[0]), float(band_hz[1]))
    f = tr.f
    nf, q, p = tr.h1.shape
    mag = np.abs(tr.h1).reshape(nf, q * p)
    sel = (f >= band[0]) & (f <= band[1])
    inner = np.zeros(nf, dtype=bool)
    inner[1:-1] = sel[1:-1] & sel[:-2] & sel[2:]
    with np.errstate(invalid='ignore'):
        local = np.zeros_like(mag, dtype=bool)
        local[1:-1] = (mag[1:-1] > mag[:-2]) & (mag[1:-1] >= mag[2:])
        local &= inner[:, None] & np.isfinite(mag)
        y0, y1, y2 = np.roll(mag, 1, axis=0), mag, np.roll(mag, -1, axis=0)
        den = y0 - 2 * y1 + y2
        d = np.where(den < 0, 0.5 * (y0 - y2) / np.where(den < 0, den, -1.0), 0.0)
        d = np.clip(d, -1.0, 1.0)
        top = y1 - 0.25 * (y0 - y2) * d
    df = f[1] - f[0] if f.size > 1 else 0.0
    score = np.where(local, top, -np.inf)
    k = np.argmax(score, axis=0)
    has = np.isfinite(score[k, np.arange(q * p)])
    coh = tr.coherence.reshape(nf, q * p)
    mean_coh = np.nanmean(np.where(sel[:, None], coh, np.nan), axis=0) if np.any(sel) \
        else np.full(q * p, math.nan)
    out = []
    for c, (o, inp) in enumerate(tr.channel_labels()):
        if has[c]:
            pf, pm = float(f[k[c]] + d[k[c], c] * df), float(top[k[c], c])
        else:
            inband = sel & np.isfinite(mag[:, c])
            kk = int(np.argmax(np.where(inband, mag[:, c], -np.inf))) if np.any(inband) else 0
            pf = float(f[kk])
            pm = float(mag[kk, c]) if np.any(inband) else math.nan
        peaks = tuple(find_peaks(f, mag[:, c], band)) if all_peaks else ()
        out.append(ChannelSummary(o, inp, pf, pm, float(mean_coh[c]), peaks))
    return out


def analytic_peaks(f: NDArray[np.float64], h: NDArray[np.complex128],
                   band: Sequence[float] = (0.5, 20.0)) -> list[Peak]:
    """Peaks of an analytic |H| on a fine grid (for comparisons with estimates)."""
    return find_peaks(f, np.abs(h), (float(band[0]), float(band[1])), min_prominence=0.0)
