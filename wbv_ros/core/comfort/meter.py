# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
ISO 2631-1 comfort and exposure metrics: a whole-body vibration meter in software.

Definitions (ISO 2631-1:1997 clause 6, Annexes B-D; ISO 8041-1)
-----------------------------------------------------------------
With ``a(t)`` the frequency-weighted acceleration [m/s²] (:mod:`wbv_ros.core.weighting`):

* weighted r.m.s. ``a_w = sqrt(mean(a**2))`` (Eq. 1);
* running r.m.s., linear (Eq. 2): ``sqrt(sum of a**2 over the last tau) / tau``, a window of
  ``round(tau * fs)`` samples (samples before the start count as zero); exponential
  (Eq. 3): ``I[n] = (1 - alpha) I[n-1] + alpha a[n]**2``, ``alpha = 1 - exp(-1 / (tau fs))``
  (unit DC gain). ``tau`` = 1 s (default), 0.125 s or 8 s (ISO 8041-1);
* MTVV: the maximum of the running r.m.s. over the record (Eq. 4);
* VDV: ``(sum(a**4) / fs) ** 0.25`` [m/s^1.75] (Eq. 5); peak ``max|a|``; crest factor
  ``peak / a_w``;
* MSDV_z: ``sqrt(sum(a_f**2) / fs)`` with Wf on the vertical axis [m/s^1.5]
  (Annex D); the percentage who may vomit is ``K_m * MSDV_z``, ``K_m = 1/3`` (mixed adults;
  value from memory of the standard, iso2631.md §2);
* vector sum ``a_v = sqrt(sum((k_i a_w,i)**2))`` (Eq. 10).

The additional methods of 6.3 are advised (flags) when the crest factor exceeds 9,
``MTVV / a_w > 1.5`` or ``VDV / (a_w T**0.25) > 1.75``.

Daily exposure (Directive 2002/44/EC): ``A(8) = max_i(k_i a_w,i) sqrt(T / 8 h)`` with the
health factors (1.4, 1.4, 1) - the worst axis, not the vector sum - against the action value
0.5 m/s² and the limit value 1.15 m/s²; VDV: ``max_i(k_i VDV_i) (T_e / T_m)**0.25`` against
9.1 and 21 m/s^1.75. The time to reach a value is the total daily exposure time at the
measured level (``8 h (value / A)**2``, ``T_m (value / VDV)**4``).

Comfort label (Annex C): the printed bands overlap on purpose. :func:`comfort_labels` returns
every band holding the value; :func:`comfort_label` picks one with disjoint thresholds at the
*lower* edge of each next band (0.315, 0.5, 0.8, 1.25, 2.0 m/s²), i.e. it reports the harsher
reaction as soon as the value enters that band. The standard sets no comfort limit.

Axes, posture and DC
--------------------
Input blocks are (n, 3) accelerations [m/s²] in x, y, z of the measuring frame, gravity
included. For seated and standing people x is fore-aft, y lateral, z vertical (basicentric).
For recumbent people the presets keep the *platform* frame (z vertical): ISO 2631-1 calls the
vertical axis of a lying body x_b, and it gets Wk under the pelvis or Wj under the head; the
horizontal axes get Wd. Gravity and offsets are removed by each weighting's high-pass
(0.4 Hz; 0.08 Hz for Wf): :class:`ComfortMeter` waits for the first ``dc_window_s`` (1 s) of
samples, starts every filter in the steady state of their mean, then processes them, so the
gravity step does not ring through the high-pass. This depends only on the first samples, so
any split into blocks gives the one-shot result.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
import math
from typing import Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.signal

from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.weighting import (analog_response, band_edges, Bandwidth, third_octave_bands,
                                    WeightingFilter)

FloatArray = NDArray[np.float64]
Triple = tuple[float, float, float]
RunningMethod = Literal['linear', 'exponential']
DcMode = Literal['mean', 'first', 'zero']

T0_S = 8.0 * 3600.0
"""Reference duration of the daily exposure A(8) [s]."""
EAV_A8 = 0.5
"""Directive 2002/44/EC exposure action value, A(8) [m/s²]."""
ELV_A8 = 1.15
"""Directive 2002/44/EC exposure limit value, A(8) [m/s²]."""
EAV_VDV = 9.1
"""Directive 2002/44/EC exposure action value, VDV [m/s^1.75]."""
ELV_VDV = 21.0
"""Directive 2002/44/EC exposure limit value, VDV [m/s^1.75]."""
CREST_FACTOR_LIMIT = 9.0
"""Crest factor above which the basic r.m.s. method may underestimate (ISO 2631-1 6.2.1)."""
MTVV_RATIO_LIMIT = 1.5
"""MTVV / a_w above which additional methods are advised (ISO 2631-1 6.3.3)."""
VDV_RATIO_LIMIT = 1.75
"""VDV / (a_w T^1/4) above which additional methods are advised (ISO 2631-1 6.3.3)."""
K_MOTION_SICKNESS = 1.0 / 3.0
"""K_m, percent who may vomit per m/s^1.5 of MSDV_z (mixed adult population)."""
MSDV_MIN_DURATION_S = 100.0
"""MSDV is reported only after 10 periods of 0.1 Hz, the bottom of the Wf range [s]."""
RUNNING_TAUS_S = (0.125, 1.0, 8.0)
"""Running r.m.s. time constants of ISO 8041-1 [s]."""

COMFORT_BANDS: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, 'not uncomfortable'),
    (0.315, 0.63, 'a little uncomfortable'),
    (0.5, 1.0, 'fairly uncomfortable'),
    (0.8, 1.6, 'uncomfortable'),
    (1.25, 2.5, 'very uncomfortable'),
    (2.0, math.inf, 'extremely uncomfortable'),
)
"""ISO 2631-1 Annex C reactions in public transport: (low, high, label) [m/s²], overlapping."""

_CHUNK = 65536

try:  # the compiled kernel of scipy.signal.sosfilt (private; see _sosfilt_inplace)
    from scipy.signal._sosfilt import _sosfilt as _SOSFILT_KERNEL
except ImportError:  # pragma: no cover - other SciPy layouts
    _SOSFILT_KERNEL = None

_ADD, _MAX, _MIN = np.add.reduce, np.maximum.reduce, np.minimum.reduce


@dataclass(frozen=True)
class LocationPreset:
    """
    Weightings and multiplying factors of one measuring location (ISO 2631-1 Table 1).

    Attributes
    ----------
    posture : str
        'seated', 'standing', 'recumbent' or 'custom'.
    location : str
        Contact surface: 'seat', 'backrest', 'feet', 'floor', 'pelvis', 'head', ...
    weightings : tuple of 3 str
        Weighting of the x, y, z input axes.
    k_comfort : tuple of 3 float
        Multiplying factors of the comfort vector sum (clause 8) [-].
    k_health : tuple of 3 float or None
        Factors of the health / daily-exposure basis (clause 7, Directive 2002/44/EC), or
        None where ISO 2631-1 gives no health guidance for the location.
    note : str
        Source and caveats.
    """

    posture: str
    location: str
    weightings: tuple[str, str, str]
    k_comfort: Triple
    k_health: Triple | None
    note: str


PRESETS: dict[tuple[str, str], LocationPreset] = {
    (p.posture, p.location): p
    for p in (
        LocationPreset('seated', 'seat', ('Wd', 'Wd', 'Wk'), (1.0, 1.0, 1.0), (1.4, 1.4, 1.0),
                       'seat pan; health k 1.4/1.4/1 (7.2.3, Annex B), comfort k 1 (8.2.2)'),
        LocationPreset('seated', 'backrest', ('Wc', 'Wd', 'Wd'), (0.8, 0.5, 0.4), None,
                       'seat back, comfort only (8.2.2); the optional health x Wc 0.8 is not '
                       'applied'),
        LocationPreset('seated', 'feet', ('Wk', 'Wk', 'Wk'), (0.25, 0.25, 0.4), None,
                       'floor under the feet of a seated person, comfort only (8.2.2)'),
        LocationPreset('standing', 'floor', ('Wd', 'Wd', 'Wk'), (1.0, 1.0, 1.0),
                       (1.4, 1.4, 1.0),
                       'floor under the feet; health k as the Directive applies them to '
                       'standing work (Annex B of ISO 2631-1 covers seated people only)'),
        LocationPreset('recumbent', 'pelvis', ('Wd', 'Wd', 'Wk'), (1.0, 1.0, 1.0), None,
                       'lying, under the pelvis; input z is vertical (body x_b), Wk; the '
                       'horizontal axes Wd; comfort only'),
        LocationPreset('recumbent', 'head', ('Wd', 'Wd', 'Wj'), (1.0, 1.0, 1.0), None,
                       'lying, under the head; input z is vertical (body x_b), Wj; comfort '
                       'only'),
    )
}
"""Presets by (posture, location)."""

DEFAULT_LOCATION = {'seated': 'seat', 'standing': 'floor', 'recumbent': 'pelvis'}
"""Location used when only a posture is given."""
_POSTURE_ALIASES = {'supine': 'recumbent', 'lying': 'recumbent'}


def preset(posture: str = 'seated', location: str | None = None) -> LocationPreset:
    """
    Look up a posture / location preset.

    Parameters
    ----------
    posture : str
        'seated', 'standing', 'recumbent' (alias 'supine').
    location : str, optional
        Location (default :data:`DEFAULT_LOCATION` of the posture).

    Returns
    -------
    LocationPreset

    Raises
    ------
    ConfigError
        Unknown combination (the message lists the known ones).
    """
    posture = _POSTURE_ALIASES.get(posture, posture)
    location = location if location is not None else DEFAULT_LOCATION.get(posture, '')
    try:
        return PRESETS[(posture, location)]
    except KeyError:
        known = ', '.join(f'{p}/{loc}' for p, loc in PRESETS)
        raise ConfigError(f'no preset for {posture=} {location=}; known: {known}') from None


def custom_preset(weightings: Sequence[str], k_comfort: Sequence[float] = (1.0, 1.0, 1.0),
                  k_health: Sequence[float] | None = None,
                  location: str = 'custom') -> LocationPreset:
    """
    Build a user-defined preset.

    Parameters
    ----------
    weightings : sequence of 3 str
        Weighting names of x, y, z.
    k_comfort : sequence of 3 float
        Vector-sum factors [-], each >= 0.
    k_health : sequence of 3 float, optional
        Health / exposure factors [-]; None disables A(8) and the VDV exposure.
    location : str
        Label of the location.

    Returns
    -------
    LocationPreset
    """
    def triple(values: Sequence[float], what: str) -> Triple:
        arr = np.asarray(values, dtype=np.float64)
        if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0.0):
            raise ConfigError(f'{what} must be three finite values >= 0, got {values!r}')
        return (float(arr[0]), float(arr[1]), float(arr[2]))

    names = tuple(weightings)
    if len(names) != 3:
        raise ConfigError(f'weightings must name three axes, got {weightings!r}')
    return LocationPreset('custom', location, (names[0], names[1], names[2]),
                          triple(k_comfort, 'k_comfort'),
                          None if k_health is None else triple(k_health, 'k_health'),
                          'user defined')


def comfort_labels(a: float) -> tuple[str, ...]:
    """
    Every ISO 2631-1 Annex C band holding a value (the bands overlap).

    Parameters
    ----------
    a : float
        Weighted r.m.s. or vector sum [m/s²].

    Returns
    -------
    tuple of str
        Labels, mildest first.
    """
    return tuple(label for low, high, label in COMFORT_BANDS if low <= a < high
                 or (low < a <= high and math.isinf(high)))


def comfort_label(a: float) -> str:
    """
    One Annex C label with disjoint thresholds 0.315, 0.5, 0.8, 1.25, 2.0 m/s².

    Parameters
    ----------
    a : float
        Weighted r.m.s. or vector sum [m/s²].

    Returns
    -------
    str
        The label of the harshest band whose lower edge ``a`` has reached.
    """
    if not math.isfinite(a) or a < 0.0:
        raise DataError(f'comfort value must be finite and >= 0, got {a!r}')
    label = COMFORT_BANDS[0][2]
    for low, _, name in COMFORT_BANDS[1:]:
        if a >= low:
            label = name
    return label


def vector_sum(a_w: ArrayLike, k: ArrayLike = (1.0, 1.0, 1.0)) -> float:
    """
    Vector sum of per-axis values, ISO 2631-1 Eq. (10).

    Parameters
    ----------
    a_w : array_like, shape (3,)
        Per-axis weighted values [m/s²].
    k : array_like, shape (3,)
        Multiplying factors [-].

    Returns
    -------
    float
        ``sqrt(sum((k a_w)**2))`` [m/s²].
    """
    return float(np.sqrt(np.sum((np.asarray(k, dtype=np.float64)
                                 * np.asarray(a_w, dtype=np.float64)) ** 2)))


def daily_exposure(a_w: float, duration_s: float) -> float:
    """
    Daily exposure ``A(8) = a_w sqrt(T / 8 h)``.

    Parameters
    ----------
    a_w : float
        k-weighted r.m.s. of the worst axis [m/s²].
    duration_s : float
        Daily exposure duration [s].

    Returns
    -------
    float
        A(8) [m/s²].
    """
    return float(a_w) * math.sqrt(max(float(duration_s), 0.0) / T0_S)


def combined_daily_exposure(partials: ArrayLike) -> float:
    """
    Combine partial exposures of several operations, ``sqrt(sum(A_i(8)**2))``.

    Parameters
    ----------
    partials : array_like
        A_i(8) of each operation [m/s²].

    Returns
    -------
    float
        Daily A(8) [m/s²].
    """
    return float(np.sqrt(np.sum(np.asarray(partials, dtype=np.float64) ** 2)))


def time_to_a8(a_w: float, value: float) -> float:
    """
    Daily exposure time after which ``A(8)`` reaches ``value``.

    Parameters
    ----------
    a_w : float
        k-weighted r.m.s. [m/s²].
    value : float
        Target, e.g. :data:`EAV_A8` [m/s²].

    Returns
    -------
    float
        ``8 h (value / a_w)**2`` [s]; ``inf`` for ``a_w == 0``.
    """
    return math.inf if a_w <= 0.0 else T0_S * (value / a_w) ** 2


def vdv_for_exposure(vdv_measured: float, measured_s: float, exposure_s: float) -> float:
    """
    Scale a measured VDV to an exposure duration, ``VDV (T_e / T_m)**0.25``.

    Parameters
    ----------
    vdv_measured : float
        VDV of the sample [m/s^1.75].
    measured_s : float
        Sample duration [s].
    exposure_s : float
        Exposure duration [s].

    Returns
    -------
    float
        VDV of the exposure [m/s^1.75].
    """
    if measured_s <= 0.0:
        return 0.0
    return float(vdv_measured) * float((exposure_s / measured_s) ** 0.25)


def time_to_vdv(vdv_measured: float, measured_s: float, value: float) -> float:
    """
    Exposure time after which the VDV reaches ``value`` at the measured level.

    Parameters
    ----------
    vdv_measured : float
        VDV of the sample [m/s^1.75].
    measured_s : float
        Sample duration [s].
    value : float
        Target, e.g. :data:`EAV_VDV` [m/s^1.75].

    Returns
    -------
    float
        ``T_m (value / VDV)**4`` [s]; ``inf`` for ``VDV == 0``.
    """
    return math.inf if vdv_measured <= 0.0 else measured_s * (value / vdv_measured) ** 4


def _sosfilt_inplace(sos: FloatArray, x: FloatArray, zi: FloatArray) -> None:
    """
    Filter the rows of ``x`` in place, carrying ``zi``.

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        Second-order sections, C-contiguous float64.
    x : ndarray, shape (n_signals, n)
        Signals, one per row (C-contiguous rows); overwritten by the output.
    zi : ndarray, shape (n_signals, n_sections, 2)
        State, updated in place.

    Notes
    -----
    The compiled kernel behind ``scipy.signal.sosfilt`` (same arithmetic, so the same
    result) without the ~100 µs of argument handling per call that dominates live-sized
    blocks; the public function is used if the private kernel is not available.
    """
    if _SOSFILT_KERNEL is not None:
        _SOSFILT_KERNEL(sos, x, zi)
        return
    out, zf = scipy.signal.sosfilt(sos, x, axis=1, zi=zi.transpose(1, 0, 2))
    x[...] = out
    zi[...] = np.transpose(zf, (1, 0, 2))


class _MeanSquare:
    """
    Running mean square of channel-major squared signals, for :class:`ComfortBank`.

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
    """

    def __init__(self, window: int, alpha: float, method: RunningMethod,
                 n_channels: int) -> None:
        self.window, self.method, self.n_channels = window, method, n_channels
        self.capacity = max(4 * window, 4096)
        """Most samples one call may take."""
        self._sos = np.array([[alpha, 0.0, 0.0, 1.0, alpha - 1.0, 0.0]])
        self.reset()

    def reset(self) -> None:
        """Forget the history (as if preceded by silence)."""
        self._buf = np.zeros((self.n_channels, self.window + self.capacity))
        self._p = self.window
        self._zi = np.zeros((self.n_channels, 1, 2))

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
            Squared weighted acceleration [(m/s²)²], C-contiguous; overwritten.

        Returns
        -------
        (ndarray, ndarray), shape (n_channels,) each
            Largest and last mean square over the block [(m/s²)²].
        """
        _sosfilt_inplace(self._sos, q, self._zi)
        return _MAX(q, axis=1), q[:, -1].copy()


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


@dataclass(frozen=True)
class AdditionalMethodFlags:
    """
    ISO 2631-1 6.2/6.3 criteria for using more than the basic r.m.s. method, per axis.

    Attributes
    ----------
    crest_factor : tuple of 3 bool
        Crest factor > 9.
    mtvv_ratio : tuple of 3 bool
        MTVV / a_w > 1.5.
    vdv_ratio : tuple of 3 bool
        VDV / (a_w T^1/4) > 1.75.
    """

    crest_factor: tuple[bool, bool, bool]
    mtvv_ratio: tuple[bool, bool, bool]
    vdv_ratio: tuple[bool, bool, bool]

    @property
    def any(self) -> bool:
        """True if any criterion holds on any axis."""
        return any(self.crest_factor) or any(self.mtvv_ratio) or any(self.vdv_ratio)


class ExposureLimits:
    """EU 2002/44/EC action/limit checks of anything with ``a8`` and ``vdv_exposure``."""

    a8: float
    vdv_exposure: float

    @property
    def eav_exceeded(self) -> bool:
        """A(8) or the VDV exceeds the exposure action value."""
        return self.a8 > EAV_A8 or self.vdv_exposure > EAV_VDV

    @property
    def elv_exceeded(self) -> bool:
        """A(8) or the VDV exceeds the exposure limit value."""
        return self.a8 > ELV_A8 or self.vdv_exposure > ELV_VDV


@dataclass(frozen=True)
class HealthExposure(ExposureLimits):
    """
    Daily exposure against Directive 2002/44/EC (worst k-weighted axis).

    Attributes
    ----------
    exposure_duration_s : float
        Daily exposure duration used (given, else the measured duration) [s].
    a8_axis : int
        Axis (0 x, 1 y, 2 z) with the largest ``k a_w``.
    a8_basis : float
        That ``k a_w`` [m/s²].
    a8 : float
        A(8) [m/s²].
    time_to_eav_s, time_to_elv_s : float
        Exposure time for A(8) to reach 0.5 and 1.15 m/s² [s].
    vdv_axis : int
        Axis with the largest ``k VDV``.
    vdv_basis : float
        That ``k VDV`` over the measurement [m/s^1.75].
    vdv_exposure : float
        ``k VDV`` scaled to the exposure duration [m/s^1.75].
    time_to_vdv_eav_s, time_to_vdv_elv_s : float
        Exposure time for the VDV to reach 9.1 and 21 m/s^1.75 [s].
    """

    exposure_duration_s: float
    a8_axis: int
    a8_basis: float
    a8: float
    time_to_eav_s: float
    time_to_elv_s: float
    vdv_axis: int
    vdv_basis: float
    vdv_exposure: float
    time_to_vdv_eav_s: float
    time_to_vdv_elv_s: float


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
    Streaming ISO 2631-1 meter of one measuring location (three axes).

    Parameters
    ----------
    fs : float
        Sample rate [Hz].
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
        self.fs = float(fs)
        # One design (and ISO 8041-1 check, ~5 ms) per distinct weighting; axes that share
        # it get copies (the state is set by prime(), so copies are independent).
        made: dict[str, WeightingFilter] = {}
        self._filters = []
        for name in self.preset.weightings:
            if name in made:
                self._filters.append(copy.copy(made[name]))
            else:
                self._filters.append(made.setdefault(
                    name, WeightingFilter(name, fs, 1, initial='zero')))
        self._wf = WeightingFilter('Wf', fs, 1, initial='zero') if motion_sickness else None
        self._running = RunningRms(fs, tau, running, 3)
        if exposure_duration_s is not None and not exposure_duration_s > 0.0:
            raise ConfigError(f'exposure_duration_s must be > 0, got {exposure_duration_s}')
        self.exposure_duration_s = exposure_duration_s
        if dc_window_s is not None and not (math.isfinite(dc_window_s) and dc_window_s >= 0.0):
            raise ConfigError(f'dc_window_s must be >= 0 or None, got {dc_window_s}')
        self._n_dc = 0 if dc_window_s is None else max(1, int(round(dc_window_s * self.fs)))
        self.reset()

    @property
    def bandwidth(self) -> tuple[Bandwidth, ...]:
        """:class:`~wbv_ros.core.weighting.Bandwidth` of the x, y, z filters."""
        return tuple(f.bandwidth for f in self._filters)

    @property
    def duration_s(self) -> float:
        """Duration received so far [s]."""
        return float(self._n + sum(int(b.shape[0]) for b in self._pending)) / self.fs

    def reset(self) -> None:
        """Start a new measurement."""
        for f in self._filters:
            f.reset()
        if self._wf is not None:
            self._wf.reset()
        self._running.reset()
        self._pending: list[FloatArray] = []
        self._primed = self._n_dc == 0
        if self._primed:
            self._prime(np.zeros(3))
        self._n = 0
        self._sum2 = np.zeros(3)
        self._sum4 = np.zeros(3)
        self._peak = np.zeros(3)
        self._mtvv = np.zeros(3)
        self._current = np.zeros(3)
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
        for i, f in enumerate(self._filters):
            f.prime(level[i:i + 1])
        if self._wf is not None:
            self._wf.prime(level[2:3])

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
        if not np.all(np.isfinite(arr)):
            raise DataError('non-finite samples in the block')
        if arr.shape[0] == 0:
            return
        if not self._primed:
            self._pending.append(arr)
            if sum(b.shape[0] for b in self._pending) < self._n_dc:
                return
            self._flush()
            return
        self._process(arr)

    def _flush(self) -> None:
        data = np.concatenate(self._pending, axis=0)
        self._pending = []
        self._prime(np.mean(data[:self._n_dc], axis=0))
        self._primed = True
        self._process(data)

    def _process(self, arr: FloatArray) -> None:
        for start in range(0, arr.shape[0], _CHUNK):  # bounded memory for long records
            self._process_chunk(arr[start:start + _CHUNK])

    def _process_chunk(self, arr: FloatArray) -> None:
        y = np.column_stack([f.process(arr[:, i]) for i, f in enumerate(self._filters)])
        self._n += y.shape[0]
        y2 = y * y
        self._sum2 += np.sum(y2, axis=0)
        self._sum4 += np.sum(y2 * y2, axis=0)
        self._peak = np.maximum(self._peak, np.max(np.abs(y), axis=0))
        run = self._running.process(y)
        self._mtvv = np.maximum(self._mtvv, np.max(run, axis=0))
        self._current = run[-1]
        if self._wf is not None:
            self._sum2_f += float(np.sum(self._wf.process(arr[:, 2]) ** 2))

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
        crest = _ratio(self._peak, a_w)
        mtvv_ratio = _ratio(self._mtvv, a_w)
        vdv_ratio = _ratio(vdv, a_w * t ** 0.25)
        flags = AdditionalMethodFlags(_bools(crest > CREST_FACTOR_LIMIT),
                                      _bools(mtvv_ratio > MTVV_RATIO_LIMIT),
                                      _bools(vdv_ratio > VDV_RATIO_LIMIT))
        a_v = vector_sum(a_w, self.preset.k_comfort)
        msdv = None
        if self._wf is not None and t >= MSDV_MIN_DURATION_S:
            msdv = math.sqrt(self._sum2_f / self.fs)
        bws = [f.bandwidth for f in self._filters]
        return ComfortMetrics(
            fs=self.fs, preset=self.preset, duration_s=t, a_w=_triple(a_w), vector_sum=a_v,
            running_rms=_triple(self._current), running_method=self._running.method,
            tau_s=self._running.tau, mtvv=_triple(self._mtvv), vdv=_triple(vdv),
            peak=_triple(self._peak), crest_factor=_triple(crest),
            mtvv_ratio=_triple(mtvv_ratio), vdv_ratio=_triple(vdv_ratio), flags=flags,
            label=comfort_label(a_v), labels=comfort_labels(a_v),
            health=self._health(a_w, vdv, t), msdv=msdv,
            vomiting_percent=None if msdv is None else K_MOTION_SICKNESS * msdv,
            bandwidth_hz=min(b.tolerance_limit_hz for b in bws),
            reduced_bandwidth=any(b.reduced for b in bws), overload=_bools(self._overload))

    def _health(self, a_w: FloatArray, vdv: FloatArray, t: float) -> HealthExposure | None:
        return _health(self.preset, a_w.tolist(), vdv.tolist(), t, self.exposure_duration_s)


class ComfortBank:
    """
    Streaming ISO 2631-1 meters of several locations sampled together, vectorized.

    Every location has three axes; all channels sharing a weighting (over all locations) are
    filtered in one call per block, and the sums behind a_w, VDV, the peak, the running
    r.m.s. / MTVV and MSDV are updated for all channels at once. Each location's metrics equal
    those of its own :class:`ComfortMeter` fed the same samples (to rounding), for any split
    into blocks.

    Parameters
    ----------
    fs : float
        Sample rate of every location [Hz].
    locations : int or sequence of LocationPreset
        Number of locations with the preset of ``posture`` / ``location``, or one preset per
        location (:func:`preset`, :func:`custom_preset`).
    posture : str
        'seated', 'standing' or 'recumbent' (:data:`PRESETS`) when ``locations`` is a number.
    location : str, optional
        Location within the posture (default :data:`DEFAULT_LOCATION`).
    running : {'linear', 'exponential'}
        Running r.m.s. used for the running value and MTVV.
    tau : float
        Its time constant [s].
    exposure_duration_s : float, optional
        Daily exposure duration for A(8) and the VDV exposure [s]; default the measured
        duration.
    motion_sickness : bool
        Also compute MSDV_z with Wf on each location's z axis.
    dc_window_s : float or None
        Length of the start segment whose mean primes the filters [s]; 0 uses the first
        sample; None starts the filters at rest.
    batch_samples : int
        Blocks are collected until this many samples wait (or :meth:`metrics` is called) and
        then processed at once: the fixed cost of a call (~50 µs) dominates live-sized
        blocks, and the results do not depend on the split. 1 processes every block as it
        comes.

    Raises
    ------
    ConfigError
        Invalid settings, or ``fs`` too low for a weighting.

    Notes
    -----
    Blocks are (n, 3 L) arrays, columns x, y, z of location 0, then of location 1, ... (an
    (n, L, 3) array is accepted too).
    """

    def __init__(self, fs: float, locations: int | Sequence[LocationPreset] = 1,
                 posture: str = 'seated', location: str | None = None, *,
                 running: RunningMethod = 'linear', tau: float = 1.0,
                 exposure_duration_s: float | None = None, motion_sickness: bool = True,
                 dc_window_s: float | None = 1.0, batch_samples: int = 1000) -> None:
        if int(batch_samples) != batch_samples or batch_samples < 1:
            raise ConfigError(f'batch_samples must be a positive integer, got {batch_samples}')
        self.batch_samples = int(batch_samples)
        if isinstance(locations, LocationPreset):
            locations = [locations]
        if isinstance(locations, (int, np.integer)):
            if locations < 1:
                raise ConfigError(f'need at least one location, got {locations}')
            presets = [preset(posture, location)] * int(locations)
        else:
            presets = list(locations)
            if not presets or not all(isinstance(p, LocationPreset) for p in presets):
                raise ConfigError('locations must be a count or a sequence of LocationPreset')
        self.presets: tuple[LocationPreset, ...] = tuple(presets)
        self.fs = float(fs)
        self.n_locations = len(presets)
        if exposure_duration_s is not None and not exposure_duration_s > 0.0:
            raise ConfigError(f'exposure_duration_s must be > 0, got {exposure_duration_s}')
        self.exposure_duration_s = exposure_duration_s
        if dc_window_s is not None and not (math.isfinite(dc_window_s) and dc_window_s >= 0.0):
            raise ConfigError(f'dc_window_s must be >= 0 or None, got {dc_window_s}')
        self._n_dc = 0 if dc_window_s is None else max(1, int(round(dc_window_s * self.fs)))
        self.motion_sickness = bool(motion_sickness)
        m = 3 * self.n_locations
        names = [w for p in presets for w in p.weightings]
        # Rows of the filtered block: the metric channels grouped by weighting, then Wf.
        groups: list[tuple[str, list[int]]] = []
        for c, name in enumerate(names):
            for g_name, cols in groups:
                if g_name == name:
                    cols.append(c)
                    break
            else:
                groups.append((name, [c]))
        if self.motion_sickness:
            groups.append(('Wf', [3 * i + 2 for i in range(self.n_locations)]))
        self._groups: list[tuple[int, int, FloatArray, FloatArray]] = []
        self._bw: dict[str, Bandwidth] = {}
        perm: list[int] = []
        for name, cols in groups:
            filt = WeightingFilter(name, self.fs, len(cols), initial='zero')  # checks fs
            self._bw[name] = filt.bandwidth
            sos = np.ascontiguousarray(filt.sos, dtype=np.float64)
            zi_unit = scipy.signal.sosfilt_zi(sos)  # (n_sections, 2)
            self._groups.append((len(perm), len(perm) + len(cols), sos, zi_unit))
            perm.extend(cols)
        self._perm = np.array(perm, dtype=np.intp)
        self._m = m
        row_of = np.empty(m, dtype=np.intp)
        row_of[self._perm[:m]] = np.arange(m)
        self._rows = [row_of[3 * i:3 * i + 3] for i in range(self.n_locations)]
        self._bw_limits = [(min(b.tolerance_limit_hz for b in self.bandwidth(i)),
                            any(b.reduced for b in self.bandwidth(i)))
                           for i in range(self.n_locations)]
        rr = RunningRms(self.fs, tau, running)  # checks tau and the method
        self.running_method, self.tau = rr.method, rr.tau
        self._ms = _MeanSquare(rr.window, rr.alpha, rr.method, m)
        self.reset()

    @property
    def duration_s(self) -> float:
        """Duration received so far [s]."""
        return float(self._n + self._n_pending) / self.fs

    def bandwidth(self, i: int = 0) -> tuple[Bandwidth, ...]:
        """:class:`~wbv_ros.core.weighting.Bandwidth` of location ``i``'s x, y, z filters."""
        return tuple(self._bw[w] for w in self.presets[i].weightings)

    def reset(self) -> None:
        """Start a new measurement of every location."""
        m = self._m
        self._ms.reset()
        self._zi = [np.zeros((b - a, sos.shape[0], 2)) for a, b, sos, _ in self._groups]
        self._pending: list[FloatArray] = []
        self._n_pending = 0
        self._primed = self._n_dc == 0
        self._n = 0
        self._sum2 = np.zeros(m)
        self._sum4 = np.zeros(m)
        self._peak2 = np.zeros(m)
        self._mtvv2 = np.zeros(m)
        self._current2 = np.zeros(m)
        self._sum2_f = np.zeros(self.n_locations)

    def _prime(self, level: FloatArray) -> None:
        lv = level[self._perm]
        for k, (a, b, _, zi_unit) in enumerate(self._groups):
            self._zi[k] = zi_unit[None, :, :] * lv[a:b, None, None]

    def update(self, block: ArrayLike) -> None:
        """
        Add the next block of samples of every location.

        Parameters
        ----------
        block : array_like, shape (n, 3 L) or (n, L, 3)
            x, y, z acceleration of each location, gravity included [m/s²].

        Raises
        ------
        DataError
            Wrong shape or non-finite values (nothing is added).
        """
        arr = np.asarray(block, dtype=np.float64)
        if arr.ndim == 3 and arr.shape[1:] == (self.n_locations, 3):
            arr = arr.reshape(arr.shape[0], self._m)
        if arr.ndim != 2 or arr.shape[1] != self._m:
            raise DataError(f'expected an (n, {self._m}) block, got shape {np.shape(block)}')
        # A finite sum proves every sample finite; otherwise check them one by one (overflow).
        if not math.isfinite(_ADD(_ADD(arr, axis=0))) and not np.all(np.isfinite(arr)):
            raise DataError('non-finite samples in the block')
        if arr.shape[0] == 0:
            return
        self._pending.append(arr)
        self._n_pending += arr.shape[0]
        if self._n_pending >= (self.batch_samples if self._primed else self._n_dc):
            self._flush()

    def _flush(self) -> None:
        data = self._pending[0] if len(self._pending) == 1 else \
            np.concatenate(self._pending, axis=0)
        self._pending, self._n_pending = [], 0
        if not self._primed:
            self._prime(np.mean(data[:self._n_dc], axis=0))
            self._primed = True
        step = min(_CHUNK, self._ms.capacity)
        for start in range(0, data.shape[0], step):  # bounded memory for long records
            self._process_chunk(data[start:start + step])

    def _process_chunk(self, arr: FloatArray) -> None:
        rows = arr.T.take(self._perm, axis=0)  # (channels, n), C-contiguous
        for (a, b, sos, _), zi in zip(self._groups, self._zi):
            _sosfilt_inplace(sos, rows[a:b], zi)
        n = arr.shape[0]
        y = rows[:self._m]
        self._n += n
        linear = self._ms.method == 'linear'
        y2 = self._ms.slot(n) if linear else np.empty_like(y)
        np.multiply(y, y, out=y2)
        self._sum2 += _ADD(y2, axis=1)
        self._sum4 += np.einsum('ij,ij->i', y2, y2)
        np.maximum(self._peak2, _MAX(y2, axis=1), out=self._peak2)
        top, self._current2 = self._ms.linear_extremes(n) if linear \
            else self._ms.exponential_extremes(y2)
        np.maximum(self._mtvv2, top, out=self._mtvv2)
        if self.motion_sickness:
            f = rows[self._m:]
            self._sum2_f += np.einsum('ij,ij->i', f, f)

    def metrics(self, i: int = 0) -> ComfortMetrics:
        """
        Return the current value of every metric of location ``i`` (does not change the state).

        Parameters
        ----------
        i : int
            Location index.

        Returns
        -------
        ComfortMetrics
        """
        return self._snapshots([i])[0]

    def metrics_all(self) -> list[ComfortMetrics]:
        """
        Current metrics of every location.

        Returns
        -------
        list of ComfortMetrics
            One per location, in order.
        """
        return self._snapshots(range(self.n_locations))

    def _snapshots(self, which: Sequence[int]) -> list[ComfortMetrics]:
        if self._pending:
            if not self._primed:  # priming needs the whole DC window: use a copy
                clone = copy.deepcopy(self)
                clone._flush()
                return clone._snapshots(which)
            self._flush()  # same results for any split into blocks
        s2, s4 = self._sum2.tolist(), self._sum4.tolist()
        pk = np.sqrt(self._peak2).tolist()
        mt = np.sqrt(np.maximum(self._mtvv2, 0.0)).tolist()
        cur = np.sqrt(np.maximum(self._current2, 0.0)).tolist()
        out = []
        for i in which:
            r = self._rows[i].tolist()
            out.append(_snapshot(
                self.presets[i], self.fs, self._n, [s2[j] for j in r], [s4[j] for j in r],
                [pk[j] for j in r], [mt[j] for j in r], [cur[j] for j in r],
                float(self._sum2_f[i]) if self.motion_sickness else None,
                self.running_method, self.tau, self._bw_limits[i], self.exposure_duration_s))
        return out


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


def _snapshot(p: LocationPreset, fs: float, n: int, sum2: Sequence[float],
              sum4: Sequence[float], peak: Sequence[float], mtvv_: Sequence[float],
              current: Sequence[float], sum2_f: float | None, method: str, tau: float,
              bandwidth: tuple[float, bool], exposure_duration_s: float | None
              ) -> ComfortMetrics:
    """
    Build the metrics of one location from its sums (x, y, z values).

    Same formulas as :meth:`ComfortMeter.metrics`, on Python floats (tens of µs less than
    small numpy operations); ``bandwidth`` is (lowest tolerance limit [Hz], any reduced).
    """
    t = n / fs
    a_w = tuple(math.sqrt(v / n) for v in sum2) if n else (0.0, 0.0, 0.0)
    vdv_ = tuple((v / fs) ** 0.25 for v in sum4)
    pk, mt = tuple(peak), tuple(mtvv_)
    crest, mtvv_ratio, vdv_ratio, flags = _additional_methods(pk, mt, vdv_, a_w, t)
    ka = [k * a for k, a in zip(p.k_comfort, a_w)]
    a_v = math.sqrt(ka[0] * ka[0] + ka[1] * ka[1] + ka[2] * ka[2])
    msdv_ = None
    if sum2_f is not None and t >= MSDV_MIN_DURATION_S:
        msdv_ = math.sqrt(sum2_f / fs)
    return ComfortMetrics(
        fs=fs, preset=p, duration_s=t, a_w=a_w, vector_sum=a_v,  # type: ignore[arg-type]
        running_rms=tuple(current), running_method=method,  # type: ignore[arg-type]
        tau_s=tau, mtvv=mt, vdv=vdv_, peak=pk, crest_factor=crest,  # type: ignore[arg-type]
        mtvv_ratio=mtvv_ratio, vdv_ratio=vdv_ratio, flags=flags,  # type: ignore[arg-type]
        label=comfort_label(a_v), labels=comfort_labels(a_v),
        health=_health(p, a_w, vdv_, t, exposure_duration_s), msdv=msdv_,
        vomiting_percent=None if msdv_ is None else K_MOTION_SICKNESS * msdv_,
        bandwidth_hz=bandwidth[0], reduced_bandwidth=bandwidth[1])


def _health(p: LocationPreset, a_w: Sequence[float], vdv_: Sequence[float], t: float,
            exposure_duration_s: float | None) -> HealthExposure | None:
    if p.k_health is None or t <= 0.0:
        return None
    exposure = exposure_duration_s if exposure_duration_s is not None else t
    return health_exposure(p.k_health, [(a_w, vdv_, t, exposure)])


def health_exposure(k_health: Sequence[float],
                    parts: Sequence[tuple[Sequence[float], Sequence[float], float, float]]
                    ) -> HealthExposure | None:
    """
    Daily exposure from partial exposures (ISO 2631-1 Annex B, Directive 2002/44/EC).

    Part i was measured for ``t_i`` with per-axis ``a_w,i`` and ``VDV_i`` and stands for an
    exposure time ``T_i``. Per axis, with the health factors k::

        A(8) = sqrt(sum((k a_w,i)**2 T_i) / 8 h)            (energy sum)
        VDV  = (sum((k VDV_i)**4 T_i / t_i)) ** 0.25         (fourth-power sum)

    and the worst axis of each is reported. With one part this is ``k a_w sqrt(T / 8 h)``
    and ``k VDV (T / t)**0.25``; with ``T_i = t_i`` the VDV is ``(sum VDV_i**4)**0.25``.
    The times to the action / limit values are total daily times at the mix of levels.

    Parameters
    ----------
    k_health : sequence of 3 float
        Health factors of x, y, z [-].
    parts : sequence of (a_w, vdv, t_i, T_i)
        Per-axis a_w [m/s²] and VDV [m/s^1.75], measured duration [s], exposure time [s].

    Returns
    -------
    HealthExposure or None
        None when no part has a duration.
    """
    k = np.asarray(k_health, dtype=np.float64)
    ok = [(np.asarray(a, float), np.asarray(v, float), float(t), float(e))
          for a, v, t, e in parts if t > 0.0 and e > 0.0]
    if not ok:
        return None
    total = sum(e for _, _, _, e in ok)
    energy = sum((k * a) ** 2 * e for a, _, _, e in ok)  # (m/s²)² s per axis
    dose = sum((k * v) ** 4 * (e / t) for _, v, t, e in ok)  # m^4/s^7 per axis
    measured = sum((k * v) ** 4 for _, v, _, _ in ok)
    ia, iv = int(np.argmax(energy)), int(np.argmax(dose))
    basis = math.sqrt(float(energy[ia]) / total)  # energy-equivalent k a_w of the day's mix
    vdv_e = float(dose[iv]) ** 0.25
    return HealthExposure(
        exposure_duration_s=total, a8_axis=ia, a8_basis=basis,
        a8=math.sqrt(float(energy[ia]) / T0_S),
        time_to_eav_s=time_to_a8(basis, EAV_A8), time_to_elv_s=time_to_a8(basis, ELV_A8),
        vdv_axis=iv, vdv_basis=float(measured[iv]) ** 0.25, vdv_exposure=vdv_e,
        time_to_vdv_eav_s=time_to_vdv(vdv_e, total, EAV_VDV),
        time_to_vdv_elv_s=time_to_vdv(vdv_e, total, ELV_VDV))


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
    Build a :class:`ComfortMetrics` from its primary values (the ratios, flags, vector sum,
    labels and - unless given - the exposure are derived as in :meth:`ComfortMeter.metrics`).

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
