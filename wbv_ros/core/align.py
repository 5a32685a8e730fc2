# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Align timestamped IMU streams on one common sample grid.

Each sensor runs on its own clock and rate; its samples carry ``header.stamp`` (ns). The
aligner resamples every stream onto the absolute grid ``t_k = k / fs`` (k integer, so the grid
does not depend on which message came first) by cubic Lagrange interpolation on the four
surrounding samples (linear at the edge of a piece). A grid point is emitted once every stream
has the samples its stencil needs, so the output does not depend on how the streams were
interleaved or split into blocks: live and replay give identical samples.

Reactions to bad input (each has a counter in :class:`StreamCounters`):

=====================  ==========================================================
input                  reaction
=====================  ==========================================================
duplicate stamp        **drop** the later sample (``duplicates``)
out-of-order stamp     **drop** the sample (``out_of_order``)
NaN / inf value        **drop** the sample (``non_finite``); the hole is a gap
saturated value        **drop** the sample (``saturated``: any axis at or beyond
                       ``saturation_mps2``); the hole is a gap
gap <= max_bridge_s    **bridge**: interpolate across it (``bridged_gaps``)
gap > max_bridge_s     **break**: no grid samples inside it, the partial Welch
                       segment is discarded, averages kept (``breaks``); a forward
                       stamp jump of any size is such a gap (nothing is allocated for
                       the grid instants inside it)
jump back in stamps    **drop** the samples until the stamps pass the newest one seen
                       (``out_of_order``), then **break** (``jumps_back``, ``breaks``):
                       a sensor or rig restarted back in time is not spliced; a
                       glitch (what was dropped spans <= max_bridge_s) is a gap
missing samples        **count** them (``missing``): a gap (over ``gap_factor`` nominal
                       periods, up to ``MISSING_MAX_S``) of n periods lost n - 1 samples
rate change            **restart the averages** from that stamp on (``rate_changes``):
                       the interpolation error changes with the rate, so old and new
                       segments would not average to one estimate. Judged with
                       hysteresis (see :data:`RATE_SPAN_S`): per-sample jitter and
                       second-to-second wander are no change, a sustained one is
buffer overflow        **drop** the oldest buffered samples when one stream runs more
                       than ``max_lag_s`` ahead of a silent one (``overflow``)
=====================  ==========================================================
"""

from __future__ import annotations

from bisect import bisect_left, insort
from dataclasses import dataclass, field
from fractions import Fraction
import math
from typing import Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.counters import ScreenCounters
from wbv_ros.core.errors import ConfigError, DataError

__all__ = ['AlignConfig', 'AlignedBlock', 'Event', 'LossCounter', 'MISSING_MAX_S',
           'RATE_CONFIRM_S', 'RATE_MAX_GROUPS', 'RATE_SPAN_S', 'RATE_WINDOW', 'SATURATION_MPS2',
           'screen_samples', 'Screened', 'StreamAligner', 'StreamCounters']

RATE_WINDOW = 64
"""Intervals per rate group (the median interval of each consecutive group of 64)."""
RATE_SPAN_S = 10.0
"""The nominal rate is the median of the group medians of the last 10 s of a stream [s]:
per-sample jitter and rates that wander from second to second (±30 %) average out in it."""
RATE_CONFIRM_S = 3.0
"""Hysteresis: a rate change is declared only once that median has stayed beyond
``rate_tolerance`` for 3 s of samples in a row [s]; a sustained change is declared after
about RATE_SPAN_S / 2 + RATE_CONFIRM_S."""
RATE_MAX_GROUPS = 4096
"""Bound of the groups kept for the median (a fast stream's 10 s)."""
MISSING_MAX_S = 5.0
"""Intervals up to this long count their missing samples; longer is a pause, not a loss [s]."""
SATURATION_MPS2 = 156.9
"""Default clipping level of every consumer's sample screen: 16 g, the range of common MEMS
IMUs [m/s²]. A sample with any axis at or beyond it is an overload (ISO 8041-1)."""


@dataclass(frozen=True)
class AlignConfig:
    """
    Settings of the stream aligner.

    Parameters
    ----------
    fs : float
        Common grid rate [Hz].
    max_bridge_s : float
        Longest hole in a stream that is interpolated across [s].
    gap_factor : float
        An interval longer than ``gap_factor`` × the stream's nominal period counts as a gap.
    saturation_mps2 : float
        A sample with any axis at or beyond this magnitude is clipped and dropped [m/s²];
        0 disables the check.
    rate_tolerance : float
        Relative change of a stream's median sample interval that counts as a rate change.
    max_lag_s : float
        Longest a stream may be buffered while waiting for a silent one [s].
    """

    fs: float
    max_bridge_s: float = 0.05
    gap_factor: float = 2.5
    saturation_mps2: float = SATURATION_MPS2
    rate_tolerance: float = 0.2
    max_lag_s: float = 30.0

    def __post_init__(self) -> None:
        """Check the values (ConfigError, one line)."""
        for name in ('fs', 'max_bridge_s', 'gap_factor', 'rate_tolerance', 'max_lag_s'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f'{name}={value!r} must be a positive number')
        if not (math.isfinite(self.saturation_mps2) and self.saturation_mps2 >= 0):
            raise ConfigError(f'saturation_mps2={self.saturation_mps2!r} must be >= 0')
        if self.gap_factor <= 1.0:
            raise ConfigError(f'gap_factor={self.gap_factor!r} must exceed 1')

    @property
    def period_ns(self) -> float:
        """Grid period [ns]."""
        return 1e9 / self.fs


@dataclass
class StreamCounters(ScreenCounters):
    """What happened to one stream's samples (every reaction of the module docstring)."""

    bridged_gaps: int = 0
    breaks: int = 0
    rate_changes: int = 0
    overflow: int = 0
    missing: int = 0
    jumps_back: int = 0
    rate_hz: float = math.nan


@dataclass(frozen=True)
class Screened:
    """
    The samples of one push that survive the per-sample checks, and what was dropped.

    Attributes
    ----------
    t, v : ndarray
        Kept stamps [ns] and accelerations (n, 3) [m/s²].
    last_t : int or None
        Newest stamp seen so far, kept or not (ordering is judged against it).
    received, non_finite, saturated, duplicates, out_of_order : int
        Counts of this push.
    saturated_axes : tuple of 3 int
        Finite samples at or beyond the clipping level, per axis x, y, z (the overload
        indication of ISO 8041-1: which axis' metrics are affected).
    """

    t: NDArray[np.int64]
    v: NDArray[np.float64]
    last_t: int | None
    received: int
    non_finite: int
    saturated: int
    duplicates: int
    out_of_order: int
    saturated_axes: tuple[int, int, int] = (0, 0, 0)

    def count(self, counters: object) -> None:
        """Add these counts to any counters object that has the same attribute names."""
        for name in ('received', 'non_finite', 'saturated', 'duplicates', 'out_of_order'):
            if hasattr(counters, name):
                setattr(counters, name, getattr(counters, name) + getattr(self, name))
        counters.accepted += int(self.t.size)  # type: ignore[attr-defined]


def screen_samples(stream: str, t_ns: ArrayLike, acc: ArrayLike, last_t: int | None,
                   saturation_mps2: float = SATURATION_MPS2) -> Screened:
    """
    Drop non-finite, saturated, duplicate and out-of-order samples of one stream.

    Shared by the aligner and the comfort meters so that every stream sees the same rules.

    Parameters
    ----------
    stream : str
        Stream name (for error messages).
    t_ns : array_like of int (n,)
        ``header.stamp`` [ns].
    acc : array_like (n, 3)
        Accelerations [m/s²].
    last_t : int or None
        Newest stamp seen before this push.
    saturation_mps2 : float
        Any axis at or beyond this magnitude is clipped (0: no check) [m/s²]; the default is
        the same for every consumer.
    """
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    v = np.asarray(acc, dtype=np.float64).reshape(-1, 3)
    if t.shape[0] != v.shape[0]:
        raise DataError(f'{stream}: {t.shape[0]} stamps but {v.shape[0]} samples')
    if t.size == 0:
        return Screened(t, v, last_t, 0, 0, 0, 0, 0)
    ok = np.all(np.isfinite(v), axis=1)
    non_finite = int(np.count_nonzero(~ok))
    saturated = 0
    sat_axes = (0, 0, 0)
    if saturation_mps2 > 0:
        over = ok[:, None] & (np.abs(v) >= saturation_mps2)
        sat = np.any(over, axis=1)
        saturated = int(np.count_nonzero(sat))
        if saturated:
            c = np.count_nonzero(over, axis=0)
            sat_axes = (int(c[0]), int(c[1]), int(c[2]))
        ok &= ~sat
    # Ordering is judged against every stamp seen before, accepted or not.
    start = last_t if last_t is not None else np.iinfo(np.int64).min
    prev = np.maximum.accumulate(np.concatenate([[start], t]))[:-1]
    dup = t == prev
    ooo = t < prev
    keep = ok & ~dup & ~ooo
    return Screened(t[keep], v[keep], int(max(prev[-1], t[-1])), int(t.size), non_finite,
                    saturated, int(np.count_nonzero(dup)), int(np.count_nonzero(ooo)), sat_axes)


class LossCounter:
    """
    Samples missing from one stream, told from its stamps: the aligner's ``missing`` rule.

    For a consumer without an aligner (the comfort meters): every gap of more than
    ``gap_factor`` nominal periods (up to :data:`MISSING_MAX_S`) of n periods lost n - 1
    samples; the nominal period is the median interval of the last :data:`RATE_SPAN_S`
    (group medians, as the aligner's, so rate wander does not count as loss).

    Parameters
    ----------
    gap_factor : float
        As :class:`AlignConfig`.
    """

    def __init__(self, gap_factor: float = 2.5) -> None:
        self.gap_factor = float(gap_factor)
        self.missing = 0
        self._last: int | None = None
        self._nominal: float | None = None
        self._pending: list[NDArray[np.int64]] = []
        self._n = 0
        self._rate = _RateTracker()

    def push(self, t_ns: ArrayLike) -> None:
        """Add the (screened or raw) stamps of one block [ns]; out-of-order ones are skipped."""
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        if t.size == 0:
            return
        full = t if self._last is None else np.concatenate([[self._last], t])
        dt = np.diff(full)
        dt = dt[dt > 0]
        self._last = int(max(full[-1], self._last if self._last is not None else full[-1]))
        nominal = self._nominal
        if nominal is None and dt.size >= 8:
            nominal = float(np.median(dt))  # before the first group: this block's (as align)
        if nominal is not None and dt.size:
            lost = (dt > self.gap_factor * nominal) & (dt <= MISSING_MAX_S * 1e9)
            if lost.any():
                self.missing += int(np.sum(np.rint(dt[lost] / nominal))
                                    - np.count_nonzero(lost))
        self._pending.append(dt)
        self._n += dt.size
        if self._n >= RATE_WINDOW:
            allv = np.concatenate(self._pending)
            k = allv.size // RATE_WINDOW
            groups = allv[:k * RATE_WINDOW].reshape(k, RATE_WINDOW)
            rest = allv[k * RATE_WINDOW:]
            self._pending, self._n = [rest], rest.size
            meds = np.median(groups, axis=1)  # every complete group at once (same values)
            durs = groups.sum(axis=1)
            for med, dur in zip(meds.tolist(), durs.tolist()):
                # the aligner's default tolerance: a sustained change moves the nominal
                self._nominal, _ = self._rate.add(med, dur, self._nominal, 0.2)


@dataclass(frozen=True)
class Event:
    """A break (discard the partial segment) or a restart (reset the averages) at a stamp."""

    t_ns: int
    kind: str  # 'break' | 'restart'
    stream: str


@dataclass
class _Stream:
    name: str
    t: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    v: NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    piece: NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    last_t: int | None = None
    n_piece: int = 0
    nominal_dt: float | None = None  # ns
    rate_buf: list[NDArray[np.int64]] = field(default_factory=list)
    rate_n: int = 0
    rate: '_RateTracker' = field(default_factory=lambda: _RateTracker())
    rejoin_after: int | None = None  # newest stamp before a jump back: the next is a break
    behind: int = 0  # samples dropped behind rejoin_after (a glitch is short, a restart long)
    counters: StreamCounters = field(default_factory=StreamCounters)


@dataclass
class _RateTracker:
    """
    Nominal interval of one stream from its group medians, with hysteresis.

    Settling (the first RATE_SPAN_S): the nominal follows the median of the groups so far,
    without restarts. Then a change is declared when the median of the last RATE_SPAN_S
    differs from the nominal by more than the tolerance for RATE_CONFIRM_S in a row.
    """

    meds: list[float] = field(default_factory=list)
    durs: list[int] = field(default_factory=list)
    span_ns: int = 0
    settled: bool = False
    off_ns: int = 0  # consecutive time the window median has been off the nominal
    off_groups: int = 0
    # meds kept sorted as well: the window median in O(log n) per group, not a partition of
    # the whole window (np.median's value exactly: the middle one, or the mean of two)
    ordered: list[float] = field(default_factory=list)

    def _median(self) -> float:
        o = self.ordered
        n = len(o)
        return o[n // 2] if n % 2 else (o[n // 2 - 1] + o[n // 2]) / 2

    def add(self, med: float, dur: int, nominal: float | None, tol: float
            ) -> tuple[float, bool]:
        """Add one group; return the nominal interval [ns] and whether the rate changed."""
        med = float(med)
        self.meds.append(med)
        self.durs.append(dur)
        insort(self.ordered, med)
        self.span_ns += dur
        span = int(RATE_SPAN_S * 1e9)
        while len(self.meds) > 1 and (self.span_ns - self.durs[0] >= span
                                      or len(self.meds) > RATE_MAX_GROUPS):
            self.span_ns -= self.durs.pop(0)
            del self.ordered[bisect_left(self.ordered, self.meds.pop(0))]
        wmed = self._median()
        if nominal is None or not self.settled:
            self.settled = self.span_ns >= span and len(self.meds) >= 3
            return wmed, False
        if abs(wmed / nominal - 1.0) <= tol:
            self.off_ns = self.off_groups = 0
            return nominal, False
        self.off_ns += dur
        self.off_groups += 1
        if self.off_ns < RATE_CONFIRM_S * 1e9:
            return nominal, False
        # Sustained: the new rate is that of the groups since it went off the nominal.
        keep = max(1, self.off_groups)
        self.meds, self.durs = self.meds[-keep:], self.durs[-keep:]
        self.ordered = sorted(self.meds)
        self.span_ns = sum(self.durs)
        self.off_ns = self.off_groups = 0
        return self._median(), True


@dataclass(frozen=True)
class AlignedBlock:
    """
    A run of consecutive grid samples.

    Attributes
    ----------
    k0 : int
        Grid index of the first sample (t = k0 / fs).
    values : ndarray (n, 3 * n_streams)
        Accelerations [m/s²], streams in the aligner's order, axes x, y, z.
    """

    k0: int
    values: NDArray[np.float64]


class StreamAligner:
    """
    Resample several timestamped 3-axis streams onto one grid.

    Parameters
    ----------
    config : AlignConfig
        Aligner settings.
    streams : sequence of str
        Stream names, e.g. ``('platform', 'head')``; output columns follow this order.
    """

    def __init__(self, config: AlignConfig, streams: Sequence[str]) -> None:
        if len(streams) < 1 or len(set(streams)) != len(streams):
            raise ConfigError(f'streams={list(streams)!r} must be distinct and not empty')
        self.config = config
        self.names = tuple(streams)
        # fs as num/den with num·1e9·den < 2^63 (the largest product in _grid_t); a rate that
        # is not such a ratio is approximated to ~1e-10 relative.
        frac = Fraction(config.fs).limit_denominator(max(1, math.isqrt(int(9e9 / config.fs))))
        self._grid_ratio = (frac.numerator, 1_000_000_000 * frac.denominator)
        self.reset()

    def reset(self) -> None:
        """Forget all buffered samples, counters and grid position."""
        self._streams = {n: _Stream(n) for n in self.names}
        self._next_k: int | None = None
        self._events: list[Event] = []

    def counters(self) -> dict[str, StreamCounters]:
        """Counters per stream."""
        return {n: s.counters for n, s in self._streams.items()}

    def steady(self) -> bool:
        """
        Tell whether every stream's rate is settled and in force (not off it, no jump back).

        Until a rate change is declared, the next samples are then judged with that nominal,
        whatever the sizes of their pushes (``wbv-ros analyze`` pushes longer chunks then).
        """
        return all(s.nominal_dt is not None and s.rate.settled and s.rate.off_ns == 0
                   and s.rejoin_after is None for s in self._streams.values())

    @property
    def next_k(self) -> int | None:
        """Grid index of the next sample to be emitted (None before the start)."""
        return self._next_k

    def push(self, stream: str, t_ns: ArrayLike, acc: ArrayLike) -> None:
        """
        Add samples of one stream.

        Parameters
        ----------
        stream : str
            Stream name.
        t_ns : array_like of int, shape (n,)
            ``header.stamp`` of each sample [ns].
        acc : array_like, shape (n, 3)
            Linear acceleration [m/s²].
        """
        st = self._streams.get(stream)
        if st is None:
            raise DataError(f'unknown stream {stream!r}; configured: {list(self.names)}')
        sc = screen_samples(stream, t_ns, acc, st.last_t, self.config.saturation_mps2)
        self._note_jumps_back(st, t_ns)
        sc.count(st.counters)
        st.last_t = sc.last_t
        if sc.t.size == 0:
            return
        t, v = sc.t, sc.v
        rejoin = None
        if st.rejoin_after is not None and t[-1] > st.rejoin_after:
            # The first kept sample after a jump back starts a new piece (a break) — unless
            # what was dropped behind spans less than a bridgeable gap: one bad stamp is a
            # glitch (its hole is bridged as any gap), a restarted clock is not spliced.
            period = st.nominal_dt or 0.0
            if st.behind * period > self.config.max_bridge_s * 1e9 or not period:
                rejoin = int(np.searchsorted(t, st.rejoin_after, side='right'))
            st.rejoin_after, st.behind = None, 0
        self._append(st, t, v, rejoin)

    def _note_jumps_back(self, st: _Stream, t_ns: ArrayLike) -> None:
        # A stamp further back than max_bridge_s behind the newest one: a clock step or a
        # restarted sensor. Remember the newest stamp before it: the samples are dropped as
        # out of order until they pass it, and the first one after is a break, not a splice.
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        if t.size == 0:
            return
        start = st.last_t if st.last_t is not None else int(t[0])
        run = np.maximum.accumulate(np.concatenate([[start], t]))[:-1]
        back = t < run - int(self.config.max_bridge_s * 1e9)
        if back.any():
            # each jump counts once: a sample back after one that was not
            st.counters.jumps_back += int(np.count_nonzero(back[1:] & ~back[:-1])
                                          + (1 if back[0] and st.rejoin_after is None else 0))
        first = int(np.argmax(back)) if back.any() else 0
        if back.any():
            st.rejoin_after = int(run[first]) if st.rejoin_after is None \
                else max(st.rejoin_after, int(run[first]))
        if st.rejoin_after is not None:
            st.behind += int(np.count_nonzero(t[first:] <= st.rejoin_after))

    def _append(self, st: _Stream, t: NDArray[np.int64], v: NDArray[np.float64],
                rejoin: int | None = None) -> None:
        cfg = self.config
        c = st.counters
        prev_t = st.t[-1] if st.t.size else None
        full_t = t if prev_t is None else np.concatenate([[prev_t], t])
        dt = np.diff(full_t)
        new_piece = dt > cfg.max_bridge_s * 1e9
        if rejoin is not None:
            i = rejoin if prev_t is not None else rejoin - 1  # interval ending at t[rejoin]
            if 0 <= i < new_piece.size:
                new_piece[i] = True
        self._rate_check(st, full_t[1:], dt, new_piece)
        nominal = st.nominal_dt
        if nominal is None and dt.size >= 8:
            nominal = float(np.median(dt))
        if nominal is not None:
            gaps = dt > cfg.gap_factor * nominal
            c.bridged_gaps += int(np.count_nonzero(gaps & ~new_piece))
            # Samples lost (DDS queue overflow, a dropped burst): whole periods missing in
            # a gap (shorter holes are not told apart from jitter and wander).
            lost = gaps & (dt <= MISSING_MAX_S * 1e9)
            if lost.any():
                c.missing += int(np.sum(np.rint(dt[lost] / nominal)) - np.count_nonzero(lost))
        c.breaks += int(np.count_nonzero(new_piece))
        inc = np.cumsum(new_piece)
        if prev_t is None:
            piece = np.full(t.size, st.n_piece, dtype=np.int64)
            piece[1:] += inc
        else:
            piece = st.n_piece + inc
        for idx in np.flatnonzero(new_piece):
            self._events.append(Event(int(full_t[idx + 1]), 'break', st.name))
        st.n_piece = int(piece[-1]) if piece.size else st.n_piece
        st.t = np.concatenate([st.t, t])
        st.v = np.concatenate([st.v, v])
        st.piece = np.concatenate([st.piece, piece])
        self._trim_overflow(st)

    def _rate_check(self, st: _Stream, t_end: NDArray[np.int64], dt: NDArray[np.int64],
                    new_piece: NDArray[np.bool_]) -> None:
        # The rate is judged on each consecutive group of RATE_WINDOW intervals (within a
        # piece), so the result does not depend on how the samples were split into pushes.
        c = st.counters
        intervals = dt[~new_piece]
        ends = t_end[~new_piece]
        st.rate_buf.append(np.stack([intervals, ends]) if intervals.size
                           else np.empty((2, 0), np.int64))
        st.rate_n += intervals.size
        if st.rate_n < RATE_WINDOW:
            return
        buf = np.concatenate(st.rate_buf, axis=1) if len(st.rate_buf) > 1 else st.rate_buf[0]
        k = st.rate_n // RATE_WINDOW
        groups = buf[:, :k * RATE_WINDOW].reshape(2, k, RATE_WINDOW)
        rest = buf[:, k * RATE_WINDOW:]
        st.rate_buf = [rest]
        st.rate_n = rest.shape[1]
        meds = np.median(groups[0], axis=1)  # every complete group at once (same values)
        durs = groups[0].sum(axis=1)
        for g in range(k):
            nominal, changed = st.rate.add(float(meds[g]), int(durs[g]), st.nominal_dt,
                                           self.config.rate_tolerance)
            st.nominal_dt = nominal
            if changed:
                c.rate_changes += 1
                # Restart at the group's last stamp: it arrived in this push, so no grid
                # sample after it has been emitted yet, whatever the block split was.
                self._events.append(Event(int(groups[1, g, -1]), 'restart', st.name))
            c.rate_hz = 1e9 / nominal

    def _trim_overflow(self, st: _Stream) -> None:
        # A stream far ahead of a silent one would grow without bound: drop its oldest samples.
        lag = self.config.max_lag_s * 1e9
        if st.t.size < 4:
            return
        if st.t[-1] - st.t[0] > lag:
            cut = int(np.searchsorted(st.t, st.t[-1] - lag))
            others = [o for o in self._streams.values() if o is not st]
            if all(o.t.size == 0 or o.t[-1] < st.t[cut] for o in others) and cut > 0:
                st.counters.overflow += cut
                st.t, st.v, st.piece = st.t[cut:], st.v[cut:], st.piece[cut:]

    def _horizon(self, st: _Stream) -> int | None:
        """Grid points with t < horizon have a fully known stencil in this stream."""
        n = st.t.size
        if n < 2:
            return None
        if st.piece[-1] != st.piece[-2]:
            return int(st.t[-1])
        return int(st.t[-2])

    def _grid_t(self, k: NDArray[np.int64]) -> NDArray[np.int64]:
        """
        Grid instants t_k = round(k · 1e9 / fs) [ns], in exact integer arithmetic.

        float64 would quantize epoch stamps (≈ 1.7e18 ns) to 256 ns. With fs = num/den and
        A = 1e9·den, k = a·num + b gives t_k = a·A + round(b·A / num), every term in int64.
        """
        num, a_ns = self._grid_ratio
        a, b = np.divmod(k, num)
        t: NDArray[np.int64] = a * a_ns + (b * a_ns + num // 2) // num
        return t

    def pull(self) -> Iterator[AlignedBlock | Event]:
        """
        Emit every grid sample that all streams now determine, with the events between them.

        Yields
        ------
        AlignedBlock or Event
            Runs of consecutive grid samples; an ``Event('break')`` wherever a stream has a
            long gap (or where grid samples had to be skipped), ``Event('restart')`` where a
            stream's rate changed.
        """
        horizons = [self._horizon(s) for s in self._streams.values()]
        if any(h is None for h in horizons):
            return
        horizon = min(h for h in horizons if h is not None)
        period = self.config.period_ns
        if self._next_k is None:
            start = max(int(s.t[0]) for s in self._streams.values())
            self._next_k = int(math.ceil(start / period - 1e-9))
        k_end = int(math.ceil(horizon / period - 1e-9))  # first k with t_k >= horizon
        while k_end > 0 and self._grid_t(np.array([k_end]))[0] >= horizon:
            k_end -= 1
        k_end += 1
        if k_end <= self._next_k:
            return
        # Only the grid instants where every stream has a piece: a stamp jump of any size
        # is a gap that costs nothing (no instant inside it is computed).
        ranges = self._covered(self._next_k, k_end)
        k = np.concatenate([np.arange(a, b, dtype=np.int64) for a, b in ranges]) \
            if ranges else np.empty(0, np.int64)
        events = sorted((e for e in self._events if e.t_ns < horizon), key=lambda e: e.t_ns)
        self._events = [e for e in self._events if e.t_ns >= horizon]
        self._next_k = k_end
        if k.size == 0:
            yield from events
            self._last_was_break = self._last_was_break or bool(events)
            return
        tk = self._grid_t(k)
        cols = []
        valid = np.ones(k.size, dtype=bool)
        for st in self._streams.values():
            vals, ok = _interp(st, tk)
            cols.append(vals)
            valid &= ok
        values = np.concatenate(cols, axis=1)
        # Split the run at invalid samples, at events and where the grid skips a gap.
        cut_at = np.searchsorted(tk, [e.t_ns for e in events]) if events else np.empty(0, int)
        cuts = list(zip(cut_at.tolist(), events))
        pos = 0
        for a, b in ranges[:-1]:
            pos += b - a
            cuts.append((pos, Event(int(tk[pos]), 'break', '')))
        yield from self._runs(k, values, valid, cuts)
        self._trim(tk[-1])

    def _covered(self, k0: int, k1: int) -> list[tuple[int, int]]:
        """
        Grid index ranges within [k0, k1) where every stream has samples of one piece.

        The ranges are one index wider than the pieces on each side (the interpolation
        marks the instants at the edges valid or not); their number is bounded by the
        number of pieces, whatever the stamps.
        """
        period = self.config.period_ns
        spans: list[tuple[float, float]] | None = None
        for st in self._streams.values():
            if st.t.size == 0:
                return []
            cut = np.flatnonzero(np.diff(st.piece)) + 1
            starts = np.concatenate([[0], cut])
            ends = np.concatenate([cut, [st.t.size]]) - 1
            mine = [(float(st.t[a]), float(st.t[b])) for a, b in zip(starts, ends) if b > a]
            spans = mine if spans is None else _intersect(spans, mine)
            if not spans:
                return []
        out: list[tuple[int, int]] = []
        for lo, hi in spans or []:
            a = max(k0, int(math.floor(lo / period)) - 1)
            b = min(k1, int(math.ceil(hi / period)) + 2)
            if b <= a:
                continue
            if out and a <= out[-1][1]:
                out[-1] = (out[-1][0], max(out[-1][1], b))
            else:
                out.append((a, b))
        return out

    def _runs(self, k: NDArray[np.int64], values: NDArray[np.float64],
              valid: NDArray[np.bool_], cuts: list[tuple[int, Event]]
              ) -> Iterator[AlignedBlock | Event]:
        pos = 0
        n = k.size
        boundaries = sorted(cuts, key=lambda c: c[0])
        bi = 0
        while pos < n:
            while bi < len(boundaries) and boundaries[bi][0] <= pos:
                yield boundaries[bi][1]
                bi += 1
            if not valid[pos]:
                nxt = pos + int(np.argmax(valid[pos:])) if valid[pos:].any() else n
                if nxt > pos and (not self._last_was_break):
                    yield Event(int(self._grid_t(k[pos:pos + 1])[0]), 'break', '')
                    self._last_was_break = True
                pos = nxt
                continue
            stop = n
            if bi < len(boundaries):
                stop = min(stop, boundaries[bi][0])
            inv = np.flatnonzero(~valid[pos:stop])
            if inv.size:
                stop = pos + int(inv[0])
            self._last_was_break = False
            yield AlignedBlock(int(k[pos]), values[pos:stop])
            pos = stop
        for _, ev in boundaries[bi:]:
            yield ev

    _last_was_break = False

    def _trim(self, t_last: int) -> None:
        # Keep what the next stencils can still need: from one sample before the last one
        # at or before the newest emitted grid time.
        for st in self._streams.values():
            i = int(np.searchsorted(st.t, t_last, side='right')) - 2
            if i > 0:
                st.t, st.v, st.piece = st.t[i:], st.v[i:], st.piece[i:]


def _intersect(a: list[tuple[float, float]], b: list[tuple[float, float]]
               ) -> list[tuple[float, float]]:
    """Intersection of two sorted lists of disjoint closed intervals."""
    out = []
    i = j = 0
    while i < len(a) and j < len(b):
        lo, hi = max(a[i][0], b[j][0]), min(a[i][1], b[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if a[i][1] < b[j][1]:
            i += 1
        else:
            j += 1
    return out


def _interp(st: _Stream, tk: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Cubic Lagrange (linear at piece edges) values of one stream at grid stamps ``tk``."""
    t, v, piece = st.t, st.v, st.piece
    n = t.size
    i = np.searchsorted(t, tk, side='right') - 1
    ok = (i >= 0) & (i + 1 < n)
    ic = np.minimum(np.maximum(i, 0), n - 2)  # np.clip, without its Python overhead
    ok &= piece[ic] == piece[ic + 1]
    im1 = np.minimum(np.maximum(ic - 1, 0), n - 1)
    ip2 = np.minimum(np.maximum(ic + 2, 0), n - 1)
    cubic = ok & (ic - 1 >= 0) & (ic + 2 < n) & (piece[im1] == piece[ic]) \
        & (piece[ip2] == piece[ic])
    every = bool(cubic.all())  # the usual case: no masks, no linear values to overwrite
    # Work in seconds relative to t_i: int64 differences are exact.
    t_i = t[ic]
    x = (tk - t_i).astype(np.float64) * 1e-9
    x0 = (t[im1] - t_i).astype(np.float64) * 1e-9
    x2 = (t[ic + 1] - t_i).astype(np.float64) * 1e-9
    x3 = (t[ip2] - t_i).astype(np.float64) * 1e-9
    out = np.empty((tk.size, 3))
    if not every:
        lin_w = x / x2
        out[:] = v[ic] + (v[ic + 1] - v[ic]) * lin_w[:, None]
    if every or np.any(cubic):
        c = cubic
        if every:
            xx, a, b, d, jm1, j0, jp2 = x, x0, x2, x3, im1, ic, ip2
        else:
            xx, a, b, d, jm1, j0, jp2 = x[c], x0[c], x2[c], x3[c], im1[c], ic[c], ip2[c]
        # Nodes a (i-1), 0 (i), b (i+1), d (i+2).
        la = xx * (xx - b) * (xx - d) / (a * (a - b) * (a - d))
        l0 = (xx - a) * (xx - b) * (xx - d) / ((-a) * (-b) * (-d))
        lb = (xx - a) * xx * (xx - d) / ((b - a) * b * (b - d))
        ld = (xx - a) * xx * (xx - b) / ((d - a) * d * (d - b))
        vals = (la[:, None] * v[jm1] + l0[:, None] * v[j0] + lb[:, None] * v[j0 + 1]
                + ld[:, None] * v[jp2])
        if every:
            out = vals
        else:
            out[c] = vals
    if not every:
        out[~ok] = np.nan
    return out, ok
