# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model-mismatch diagnosis: locate where a re-fitted model fails, name the missing physics.

``from wbv_ros.core.diagnose import diagnose, EFFECTS`` gives the entry point. The modules,
in the order a diagnosis runs through them:

- :mod:`~wbv_ros.core.diagnose.objective`: records prepared with their noise model, the
  likelihood (standardised log residual), its Jacobian and the fit of a structure;
- :mod:`~wbv_ros.core.diagnose.locate`: the mismatch map (band scan, level trend) and the
  live monitor;
- :mod:`~wbv_ros.core.diagnose.candidates`: the effects library (structures with one added
  element; :mod:`~wbv_ros.core.diagnose.effects` holds the element matrices) and the typed
  :class:`Candidate` / :class:`Evidence`;
- :mod:`~wbv_ros.core.diagnose.cross`: the channels the model predicts as zero;
- :mod:`~wbv_ros.core.diagnose.verdict`: the decision, the words and :func:`diagnose`.
"""

from wbv_ros.core.diagnose.candidates import Candidate, Evidence, HeldOutCheck
from wbv_ros.core.diagnose.locate import LiveCheck, LiveMonitor
from wbv_ros.core.diagnose.objective import ALPHA, interpolation_margin
from wbv_ros.core.diagnose.verdict import diagnose, Diagnosis, EFFECTS, SCHEMA
from wbv_ros.core.frf import frf_with_halves

__all__ = ['ALPHA', 'Candidate', 'diagnose', 'Diagnosis', 'EFFECTS', 'Evidence',
           'frf_with_halves', 'HeldOutCheck', 'interpolation_margin', 'LiveCheck',
           'LiveMonitor', 'SCHEMA']
