# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
ISO 2631-1 constants, location presets, comfort labels and daily exposure.

Definitions (ISO 2631-1:1997 clause 6, Annexes B-D; ISO 8041-1)
-----------------------------------------------------------------
With ``a(t)`` the frequency-weighted acceleration [m/s²] (:mod:`wbv_ros.core.weighting`):
vector sum ``a_v = sqrt(sum((k_i a_w,i)**2))`` (Eq. 10). The additional methods of 6.3 are
advised (flags) when the crest factor exceeds 9, ``MTVV / a_w > 1.5`` or
``VDV / (a_w T**0.25) > 1.75``.

Daily exposure (Directive 2002/44/EC): ``A(8) = max_i(k_i a_w,i) sqrt(T / 8 h)`` with the
health factors (1.4, 1.4, 1) - the worst axis, not the vector sum - against the action value
0.5 m/s² and the limit value 1.15 m/s²; VDV: ``max_i(k_i VDV_i) (T_e / T_m)**0.25`` against
9.1 and 21 m/s^1.75. The time to reach a value is the total daily exposure time at the
measured level (``8 h (value / A)**2``, ``T_m (value / VDV)**4``).

Comfort label (Annex C): the printed bands overlap on purpose. :func:`comfort_labels` returns
every band holding the value; :func:`comfort_label` picks one with disjoint thresholds at the
*lower* edge of each next band (0.315, 0.5, 0.8, 1.25, 2.0 m/s²), i.e. it reports the harsher
reaction as soon as the value enters that band. The standard sets no comfort limit.

Axes and posture
----------------
For seated and standing people x is fore-aft, y lateral, z vertical (basicentric). For
recumbent people the presets keep the *platform* frame (z vertical): ISO 2631-1 calls the
vertical axis of a lying body x_b, and it gets Wk under the pelvis or Wj under the head; the
horizontal axes get Wd.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.errors import ConfigError, DataError

__all__ = ['AdditionalMethodFlags', 'combined_daily_exposure', 'COMFORT_BANDS', 'comfort_label',
           'comfort_labels', 'CREST_FACTOR_LIMIT', 'custom_preset', 'daily_exposure',
           'DEFAULT_LOCATION', 'EAV_A8', 'EAV_VDV', 'ELV_A8', 'ELV_VDV', 'ExposureLimits',
           'FloatArray', 'health_exposure', 'HealthExposure', 'K_MOTION_SICKNESS',
           'LocationPreset', 'MSDV_MIN_DURATION_S', 'MTVV_RATIO_LIMIT', 'preset', 'PRESETS',
           'RUNNING_TAUS_S', 'T0_S', 'time_to_a8', 'time_to_vdv', 'Triple', 'vdv_for_exposure',
           'VDV_RATIO_LIMIT', 'vector_sum']

FloatArray = NDArray[np.float64]
Triple = tuple[float, float, float]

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
