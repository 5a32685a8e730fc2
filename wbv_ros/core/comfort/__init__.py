# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
ISO 2631-1 comfort and exposure metering: a whole-body vibration meter in software.

Modules
-------
:mod:`~wbv_ros.core.comfort.iso`
    ISO 2631-1 / Directive 2002/44/EC constants, location presets, Annex C labels, daily
    exposure.
:mod:`~wbv_ros.core.comfort.running`
    Running r.m.s. (Eqs. 2-3) at every sample or as block extremes.
:mod:`~wbv_ros.core.comfort.meter`
    :class:`ComfortMeter`, the one streaming meter (vectorized across a location's axes),
    its :class:`ComfortMetrics` and the combination of partial exposures.
:mod:`~wbv_ros.core.comfort.oneshot`
    One-shot functions of whole records (a_w, VDV, MTVV, MSDV, one-third octaves, plots).
:mod:`~wbv_ros.core.comfort.location`
    :class:`LocationMeter`: timestamped samples, the shared sample screen, rate tracking.
:mod:`~wbv_ros.core.comfort.values`
    JSON entries, status values, alarms and the comfort node's configuration.

Every public name is importable from this package (``from wbv_ros.core.comfort import X``).
"""

from wbv_ros.core.comfort.iso import (
                                      AdditionalMethodFlags,
                                      combined_daily_exposure,
                                      COMFORT_BANDS,
                                      comfort_label,
                                      comfort_labels,
                                      CREST_FACTOR_LIMIT,
                                      custom_preset,
                                      daily_exposure,
                                      DEFAULT_LOCATION,
                                      EAV_A8,
                                      EAV_VDV,
                                      ELV_A8,
                                      ELV_VDV,
                                      ExposureLimits,
                                      health_exposure,
                                      HealthExposure,
                                      K_MOTION_SICKNESS,
                                      LocationPreset,
                                      MSDV_MIN_DURATION_S,
                                      MTVV_RATIO_LIMIT,
                                      preset,
                                      PRESETS,
                                      RUNNING_TAUS_S,
                                      T0_S,
                                      time_to_a8,
                                      time_to_vdv,
                                      Triple,
                                      vdv_for_exposure,
                                      VDV_RATIO_LIMIT,
                                      vector_sum,
)
from wbv_ros.core.comfort.location import (
                                      GAP_FACTOR,
                                      LocationMeter,
                                      MeterCounters,
                                      MeterSettings,
                                      RATE_INTERVALS,
                                      RATE_TOLERANCE,
)
from wbv_ros.core.comfort.meter import (
                                      additional_methods_reasons,
                                      combine_metrics,
                                      ComfortMeter,
                                      ComfortMetrics,
                                      metrics_from_values,
                                      split_exposure,
)
from wbv_ros.core.comfort.oneshot import (
                                      comfort_history,
                                      comfort_metrics,
                                      DcMode,
                                      msdv,
                                      mtvv,
                                      running_rms,
                                      third_octave_spectrum,
                                      ThirdOctaveSpectrum,
                                      vdv,
                                      weighted_rms,
)
from wbv_ros.core.comfort.running import RunningExtremes, RunningMethod, RunningRms
from wbv_ros.core.comfort.values import (
                                      alarm,
                                      AXIS_METRICS,
                                      BODY_METRICS,
                                      ComfortConfig,
                                      exposure_values,
                                      ExposureValues,
                                      location_values,
                                      metrics_dict,
                                      NUMERIC_KEYS,
                                      SCALAR_METRICS,
)

__all__ = [
    # iso
    'AdditionalMethodFlags', 'combined_daily_exposure', 'COMFORT_BANDS', 'comfort_label',
    'comfort_labels', 'CREST_FACTOR_LIMIT', 'custom_preset', 'daily_exposure',
    'DEFAULT_LOCATION', 'EAV_A8', 'EAV_VDV', 'ELV_A8', 'ELV_VDV', 'ExposureLimits',
    'health_exposure', 'HealthExposure', 'K_MOTION_SICKNESS', 'LocationPreset',
    'MSDV_MIN_DURATION_S', 'MTVV_RATIO_LIMIT', 'preset', 'PRESETS', 'RUNNING_TAUS_S', 'T0_S',
    'time_to_a8', 'time_to_vdv', 'Triple', 'VDV_RATIO_LIMIT', 'vdv_for_exposure',
    'vector_sum',
    # running
    'RunningExtremes', 'RunningMethod', 'RunningRms',
    # meter
    'additional_methods_reasons', 'combine_metrics', 'ComfortMeter', 'ComfortMetrics',
    'metrics_from_values', 'split_exposure',
    # oneshot
    'comfort_history', 'comfort_metrics', 'DcMode', 'msdv', 'mtvv', 'running_rms',
    'third_octave_spectrum', 'ThirdOctaveSpectrum', 'vdv', 'weighted_rms',
    # location
    'GAP_FACTOR', 'LocationMeter', 'MeterSettings', 'RATE_INTERVALS', 'RATE_TOLERANCE',
    'MeterCounters',
    # values
    'alarm', 'AXIS_METRICS', 'BODY_METRICS', 'ComfortConfig', 'exposure_values',
    'ExposureValues', 'location_values', 'metrics_dict', 'NUMERIC_KEYS', 'SCALAR_METRICS',
]
