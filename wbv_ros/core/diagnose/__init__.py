# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model-mismatch diagnosis: locate where a re-fitted model fails, name the missing physics.

``from wbv_ros.core.diagnose import diagnose, EFFECTS`` gives the entry point; the modules
are :mod:`~wbv_ros.core.diagnose.verdict` (the decision and the words),
:mod:`~wbv_ros.core.diagnose.effects` (the physical elements added to a structure) and
:mod:`~wbv_ros.core.diagnose.cross` (channels the model predicts as zero).
"""

from wbv_ros.core.diagnose.verdict import (ALPHA, diagnose, Diagnosis, EFFECTS,
                                           interpolation_margin, LiveMonitor, SCHEMA)
from wbv_ros.core.frf import frf_with_halves

__all__ = ['ALPHA', 'diagnose', 'Diagnosis', 'EFFECTS', 'frf_with_halves',
           'interpolation_margin', 'LiveMonitor', 'SCHEMA']
