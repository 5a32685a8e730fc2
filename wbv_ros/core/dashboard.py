# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The numerics and data shaping behind ``dashboard_node`` (rclpy-free).

* :data:`DASHBOARD_PARAMS`: the node's parameters;
* :class:`TraceDecimator`: block means of several IMU streams on one absolute time grid (the
  prediction node's measured-vs-predicted ``predicted/trace`` topic);
* :func:`spectrum_view`: |H1| with its 95 % band, phase and coherence of one channel from the
  transmissibility arrays, and :func:`model_response` the model's FRF on the same grid;
* :class:`History`: a bounded, thinned time history (running r.m.s. per location);
* :func:`finite`: numbers → JSON-safe values (NaN and ±inf become ``None``).
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
import scipy.stats

from wbv_ros.core.comfort import EAV_A8, ELV_A8
from wbv_ros.core.errors import DataError
from wbv_ros.core.files import json_safe  # also served from here to the dashboard node
from wbv_ros.core.params import Param

__all__ = [
    'AXES', 'channel_names', 'DASHBOARD_PARAMS', 'finite', 'FloatArray', 'gauge', 'History',
    'json_safe', 'model_response', 'RESTART_NS', 'spectrum_view', 'TraceDecimator'
]

FloatArray = NDArray[np.float64]
AXES = ('x', 'y', 'z')
RESTART_NS = 5_000_000_000  # a trace stamp this far behind the grid restarts it

DASHBOARD_PARAMS: tuple[Param, ...] = (
    Param('host', '127.0.0.1', 'Address the web server listens on (0.0.0.0 only on purpose: '
          'the page has no authentication)', read_only=True),
    Param('port', 8765, 'TCP port of the web page (0 = any free port; the URL is logged and '
          'published on dashboard/url)', 0, 65535, read_only=True),
    Param('refresh_period_s', 0.5, 'How often the page asks for new data [s]', 0.05, 10.0),
    Param('transmissibility_prefix', 'transmissibility', 'Prefix of the transmissibility '
          'topics (frequency, h1, coherence, multiple_coherence, summary)', read_only=True),
    Param('comfort_topic', 'comfort', 'Comfort DiagnosticArray topic', read_only=True),
    Param('alarms_topic', 'comfort/alarms', 'Exposure alarms DiagnosticArray topic',
          read_only=True),
    Param('diagnosis_topic', 'diagnosis', 'Live diagnosis DiagnosticArray topic',
          read_only=True),
    Param('trace_topic', 'predicted/trace', "The prediction node's decimated trace",
          read_only=True),
    Param('prediction_node', 'wbv_prediction', 'Prediction node whose model parameters give '
          'the model curve (relative names are in this node\'s namespace)', read_only=True),
    Param('comfort_node', 'wbv_comfort', 'Comfort node: its ~/reset service is offered when '
          'it exists', read_only=True),
    Param('model', '', "Model of the predicted FRF ('' = the prediction node's model)"),
    Param('trace_follow_page', True, "Set the prediction node's trace_segments to the segment "
          'the page shows (one measured 1 kHz subscription instead of one per segment)'),
    Param('confidence', 0.95, 'Confidence level of the |H1| band', 0.5, 0.999),
    Param('history_s', 600.0, 'Running r.m.s. history kept per location [s]', 10.0, 86400.0),
    Param('trace_window_s', 10.0, 'Trace history shown [s]', 1.0, 600.0),
)


def finite(v: Any, digits: int | None = None) -> Any:
    """
    Make a number or array JSON-safe: NaN / ±inf → ``None``; other values pass through.

    Parameters
    ----------
    v : float, array_like or other
        Value; arrays become (nested) lists.
    digits : int, optional
        Round to this many significant digits (the plots need no more; smaller JSON).
    """
    if isinstance(v, (bool, str)) or v is None:
        return v
    if isinstance(v, (int, np.integer)):
        return int(v)
    arr = np.asarray(v, dtype=np.float64)
    if digits is not None and arr.size:
        with np.errstate(divide='ignore', invalid='ignore'):
            mag = np.where(np.isfinite(arr) & (arr != 0), np.abs(arr), 1.0)
            scale = 10.0 ** (digits - 1 - np.floor(np.log10(mag)))
            arr = np.where(np.isfinite(arr), np.round(arr * scale) / scale, arr)
    if arr.ndim == 0:
        return json_safe(float(arr))
    obj = arr.astype(object)
    obj[~np.isfinite(arr)] = None
    return obj.tolist()


# -- spectra -----------------------------------------------------------------------------------
def spectrum_view(f: FloatArray, h1: FloatArray, coherence: FloatArray, n_averages: float,
                  channel: int, n_inputs: int, multiple_coherence: FloatArray | None = None,
                  confidence: float = 0.95) -> dict[str, FloatArray]:
    """
    One channel of the transmissibility arrays, ready to plot.

    Parameters
    ----------
    f : ndarray (F,)
        Frequencies [Hz] (``transmissibility/frequency``).
    h1 : ndarray (C, F, 2)
        H1 with re/im last (``transmissibility/h1``), channels outputs outer, inputs inner.
    coherence : ndarray (C, F)
        Ordinary coherence.
    n_averages : float
        Averages behind the estimate (from the summary).
    channel : int
        Channel index.
    n_inputs : int
        Inputs p (the band uses ``n − p + 1`` degrees of freedom).
    multiple_coherence : ndarray (Q, F), optional
        Multiple coherence per output (needed for the band when p > 1).
    confidence : float
        Two-sided level of the |H1| band.

    Returns
    -------
    dict
        ``mag``, ``lo``, ``hi`` (|H1| and its band, the random-error band of
        :meth:`wbv_ros.core.spectral.Transmissibility.magnitude_band`, Bendat & Piersol),
        ``phase_deg`` and ``coherence``, each (F,).

    Raises
    ------
    DataError
        Shapes that do not fit together, or a channel out of range.
    """
    f = np.asarray(f, dtype=np.float64)
    h1 = np.asarray(h1, dtype=np.float64)
    coherence = np.asarray(coherence, dtype=np.float64)
    if h1.ndim != 3 or h1.shape[1:] != (f.size, 2) or coherence.shape != h1.shape[:2]:
        raise DataError(f'h1 {h1.shape} / coherence {coherence.shape} do not fit '
                        f'{f.size} frequencies')
    if not 0 <= channel < h1.shape[0]:
        raise DataError(f'channel {channel} of {h1.shape[0]}')
    h = h1[channel, :, 0] + 1j * h1[channel, :, 1]
    mag = np.abs(h)
    p = max(int(n_inputs), 1)
    if p > 1:
        if multiple_coherence is None:
            raise DataError('multiple coherence needed for the band of a multi-input H1')
        mc = np.asarray(multiple_coherence, dtype=np.float64)
        g2 = mc[channel // p]
    else:
        g2 = coherence[channel]
    dof = n_averages - p + 1
    if dof > 0:
        z = scipy.stats.norm.ppf(0.5 + 0.5 * confidence)
        g2 = np.clip(g2, 1e-12, 1.0)
        eps = np.sqrt((1.0 - g2) / (2.0 * dof * g2))
        lo, hi = np.maximum(mag * (1 - z * eps), 0.0), mag * (1 + z * eps)
    else:
        lo, hi = np.full_like(mag, np.nan), np.full_like(mag, np.nan)
    return {'mag': mag, 'lo': lo, 'hi': hi, 'phase_deg': np.degrees(np.angle(h)),
            'coherence': coherence[channel]}


def model_response(system: Any, f: FloatArray, channels: Sequence[str]
                   ) -> dict[str, NDArray[np.complex128]]:
    """
    Evaluate a model's transmissibility at ``f`` for the channels it has.

    Parameters
    ----------
    system : StateSpace
        Continuous model (``wbv_ros.core.predict.prediction_system``) with labelled inputs
        (``platform.z``) and outputs (``head.z``).
    f : ndarray (F,)
        Frequencies [Hz].
    channels : sequence of str
        Channel names ``output/input`` (``head.z/platform.z``).

    Returns
    -------
    dict
        Channel name → complex H (F,), only for channels whose output and input the model has.
    """
    outs, ins = list(system.output_labels), list(system.input_labels)
    wanted = [(c, *c.split('/', 1)) for c in channels if '/' in c]
    wanted = [(c, o, i) for c, o, i in wanted if o in outs and i in ins]
    if not wanted:
        return {}
    h = system.frequency_response(np.asarray(f, dtype=np.float64))  # (q, p, F)
    return {c: h[outs.index(o), ins.index(i)] for c, o, i in wanted}


def channel_names(summary_names: Iterable[str]) -> tuple[list[str], int]:
    """Channel names in order and the number of inputs p (from the summary statuses)."""
    names = list(summary_names)
    ins = list(dict.fromkeys(n.split('/', 1)[-1] for n in names))
    return names, max(len(ins), 1)


# -- exposure ----------------------------------------------------------------------------------
def gauge(a8: float, action: float = EAV_A8, limit: float = ELV_A8) -> dict[str, Any]:
    """
    Where A(8) stands against the EU 2002/44/EC action and limit values.

    Returns
    -------
    dict
        ``fraction`` of the gauge's full scale (1.5 × the limit value), ``action`` and
        ``limit`` as fractions, ``zone`` ('below action', 'above action', 'above limit', or
        'no data').
    """
    full = 1.5 * limit
    if not math.isfinite(a8):
        zone, frac = 'no data', 0.0
    else:
        zone = 'above limit' if a8 > limit else 'above action' if a8 > action else \
            'below action'
        frac = min(max(a8 / full, 0.0), 1.0)
    return {'fraction': frac, 'action': action / full, 'limit': limit / full, 'zone': zone,
            'action_mps2': action, 'limit_mps2': limit}


class History:
    """
    A time history of a few values, at most ``max_points`` over the last ``span_s``.

    When full, every second point of the older half is dropped, so a long exposure keeps
    its shape at a coarser step and the recent part stays fine.
    """

    def __init__(self, columns: Sequence[str], span_s: float, max_points: int = 400) -> None:
        self.columns = tuple(columns)
        self.span_s = float(span_s)
        self.max_points = int(max_points)
        self.t: list[float] = []
        self.rows: list[tuple[float, ...]] = []

    def append(self, t_s: float, values: Mapping[str, float]) -> None:
        """Add one point (a time earlier than the last one starts a new history)."""
        if self.t and t_s < self.t[-1]:
            self.clear()
        if self.t and t_s == self.t[-1]:
            return
        self.t.append(float(t_s))
        self.rows.append(tuple(float(values.get(c, math.nan)) for c in self.columns))
        start = self.t[-1] - self.span_s
        while self.t and self.t[0] < start:
            self.t.pop(0)
            self.rows.pop(0)
        if len(self.t) > self.max_points:
            half = len(self.t) // 2
            self.t = self.t[:half:2] + self.t[half:]
            self.rows = self.rows[:half:2] + self.rows[half:]

    def clear(self) -> None:
        """Forget every point."""
        self.t, self.rows = [], []

    def as_dict(self, digits: int = 5) -> dict[str, Any]:
        """``{'t': [...], column: [...]}`` with JSON-safe values."""
        cols = np.array(self.rows, dtype=np.float64).reshape(len(self.rows), len(self.columns))
        out: dict[str, Any] = {'t': finite(np.array(self.t), 10)}
        for k, c in enumerate(self.columns):
            out[c] = finite(cols[:, k], digits)
        return out


# -- decimated traces --------------------------------------------------------------------------
class TraceDecimator:
    """
    Block means of several 3-axis streams on one absolute grid of ``1 / rate_hz`` bins.

    Bin ``k`` covers stamps ``[k, k + 1) / rate_hz``; its time is the bin centre. A block
    mean is a crude low-pass (first null at ``rate_hz``), enough for a display and cheap.
    A bin goes out once every stream that has data has passed it, or ``max_lag_s`` after
    the newest stamp passed it (a stream that stopped does not hold the others); a stream
    with no sample in a bin gives NaN there.

    Parameters
    ----------
    streams : sequence of str
        Stream names (columns ``<stream>.x``, ``.y``, ``.z`` in this order).
    rate_hz : float
        Output rate [Hz].
    max_lag_s : float
        Longest wait for a late stream [s].
    """

    def __init__(self, streams: Sequence[str], rate_hz: float, max_lag_s: float = 1.0) -> None:
        if not rate_hz > 0:
            raise DataError(f'trace rate {rate_hz!r} must be > 0')
        self.streams = tuple(streams)
        self.bin_ns = int(round(1e9 / rate_hz))
        self.max_lag_ns = int(max_lag_s * 1e9)
        self._pending: dict[str, list[tuple[NDArray[np.int64], FloatArray]]] = \
            {s: [] for s in self.streams}
        self._latest: dict[str, int] = {}
        self._next_bin: int | None = None

    @property
    def columns(self) -> list[str]:
        """Column names of :meth:`pop` rows after the time ``t``."""
        return [f'{s}.{a}' for s in self.streams for a in AXES]

    def push(self, stream: str, t_ns: NDArray[np.int64], acc: FloatArray) -> None:
        """Add samples (stamps [ns], accelerations (n, 3) [m/s²]) of one stream."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        if not t_ns.size:
            return
        newest = int(t_ns.max())
        if self._next_bin is not None and newest < self._next_bin * self.bin_ns - RESTART_NS:
            self.reset()  # time went back (a bag played again): start over
        self._pending[stream].append((t_ns, np.asarray(acc, dtype=np.float64).reshape(-1, 3)))
        self._latest[stream] = max(self._latest.get(stream, newest), newest)

    def reset(self) -> None:
        """Forget every pending sample and the grid position."""
        self._pending = {s: [] for s in self.streams}
        self._latest = {}
        self._next_bin = None

    def pop(self) -> FloatArray:
        """
        Take the bins that are complete, as rows ``[t_s, <stream>.x, .y, .z, ...]``.

        Returns
        -------
        ndarray (n, 1 + 3 S)
            Possibly empty; only bins where some stream has a sample.
        """
        ncol = 1 + 3 * len(self.streams)
        if not self._latest:
            return np.empty((0, ncol))
        newest = max(self._latest.values())
        done = max(min(self._latest.values()), newest - self.max_lag_ns)
        end_bin = (done + 1) // self.bin_ns  # bins < end_bin are complete
        if self._next_bin is not None and end_bin <= self._next_bin:
            return np.empty((0, ncol))
        chunks: dict[str, tuple[NDArray[np.int64], FloatArray]] = {}
        for s, parts in self._pending.items():
            if not parts:
                continue
            t = np.concatenate([p[0] for p in parts])
            a = np.concatenate([p[1] for p in parts])
            b = t // self.bin_ns
            keep = b >= end_bin
            self._pending[s] = [(t[keep], a[keep])] if keep.any() else []
            use = ~keep
            if self._next_bin is not None:
                use &= b >= self._next_bin  # late samples of bins already out: dropped
            if use.any():
                chunks[s] = (b[use], a[use])
        self._next_bin = end_bin
        if not chunks:
            return np.empty((0, ncol))
        bins = np.unique(np.concatenate([c[0] for c in chunks.values()]))
        n = bins.size
        out = np.full((n, ncol), np.nan)
        out[:, 0] = (bins + 0.5) * self.bin_ns / 1e9
        for k, s in enumerate(self.streams):
            if s not in chunks:
                continue
            b, a = chunks[s]
            idx = np.searchsorted(bins, b)
            cnt = np.bincount(idx, minlength=n).astype(np.float64)
            with np.errstate(invalid='ignore', divide='ignore'):
                for ax in range(3):
                    tot = np.bincount(idx, weights=a[:, ax], minlength=n)
                    out[:, 1 + 3 * k + ax] = np.where(cnt > 0, tot / cnt, np.nan)
        return out
