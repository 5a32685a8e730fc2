# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
What a metered location reports.

The JSON entry of ``wbv-ros analyze``, the flat status values of the comfort node, the daily
exposure against a reference duration, the alarm level, and the comfort node's validated
configuration.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping, Sequence, TYPE_CHECKING

from wbv_ros.core.comfort.iso import EAV_A8, EAV_VDV, ELV_A8, ELV_VDV, ExposureLimits, T0_S
from wbv_ros.core.comfort.location import MeterSettings
from wbv_ros.core.comfort.meter import additional_methods_reasons, ComfortMetrics
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.files import json_safe
from wbv_ros.core.pipeline import AXES

__all__ = ['alarm', 'AXIS_METRICS', 'BODY_METRICS', 'ComfortConfig', 'exposure_values',
           'ExposureValues', 'location_values', 'metrics_dict', 'NUMERIC_KEYS', 'SCALAR_METRICS']

if TYPE_CHECKING:  # seat.py builds on the meters; only its type is needed here
    from wbv_ros.core.seat import SeatValues


def metrics_dict(m: ComfortMetrics | None, *, reason: str | None = None,
                 posture: str = 'seated', axes: Sequence[str] = AXES) -> dict[str, Any]:
    """
    Build the JSON form of one location's metrics (``wbv_ros.analysis/1`` "comfort" entry).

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
    level = 0
    why: list[str] = []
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
