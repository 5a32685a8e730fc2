# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Identification of catalog-model parameters from measured transmissibility.

``from wbv_ros.core.fit import identify, IdentifyOptions`` gives the fit. The modules:
:mod:`~wbv_ros.core.fit.params` (free parameters, bounds, transforms, the template model),
:mod:`~wbv_ros.core.fit.evaluate` (model FRF, residual, Jacobian, prediction error),
:mod:`~wbv_ros.core.fit.identify` (the fit and its result),
:mod:`~wbv_ros.core.fit.start` (the staged start of the 3-D fits) and
:mod:`~wbv_ros.core.fit.synthetic` (synthetic recordings for tests and benchmarks).
"""

from wbv_ros.core.fit.evaluate import prediction_error
from wbv_ros.core.fit.identify import (
    COMBINES,
    IdentificationResult,
    identify,
    IdentifyOptions,
    OBJECTIVES,
    SCHEMA,
)
from wbv_ros.core.fit.params import (
    default_free,
    default_free_all,
    derived_quantities,
    parameter_bounds,
    resolve_model,
    template_overrides,
    UNIT_BOUNDS,
)
from wbv_ros.core.frf import combine_geometric_mean, FrfData

__all__ = ['COMBINES', 'combine_geometric_mean', 'default_free', 'default_free_all',
           'derived_quantities', 'FrfData', 'IdentificationResult', 'identify',
           'IdentifyOptions', 'OBJECTIVES', 'parameter_bounds', 'prediction_error',
           'resolve_model', 'SCHEMA', 'template_overrides', 'UNIT_BOUNDS']
