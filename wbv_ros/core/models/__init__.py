# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Biodynamic model catalog of Wang (2012) with state-space conversion (no rclpy).

Public API::

    list_models() -> list[str]
    build_model(name, mass_kg=None, height_m=None, posture=None, overrides=None)
        -> BiodynamicModel
    model_summary(model) -> dict                       # the `wbv-ros model --json` layout
    load_model_file(path) -> BiodynamicModel; save_model_file(model, path)
    StateSpace(a, b, c, d, dt=0.0, input_labels, output_labels, name)
    BlockSimulator(sys_d).step(u_block) / .reset(); simulate(sys_d, u)
"""

from wbv_ros.core.models.catalog import build_model, catalog_entry, list_models, model_summary
from wbv_ros.core.models.model import BiodynamicModel, Mode, MuscleImpedance, Parameter
from wbv_ros.core.models.modelfile import (
    load_model_file,
    model_from_dict,
    model_to_dict,
    save_model_file,
    SCHEMA,
)
from wbv_ros.core.models.statespace import BlockSimulator, pade_delay, simulate, StateSpace

__all__ = [
    'BiodynamicModel', 'BlockSimulator', 'Mode', 'MuscleImpedance', 'Parameter', 'SCHEMA',
    'StateSpace', 'build_model', 'catalog_entry', 'list_models', 'load_model_file',
    'model_from_dict', 'model_summary', 'model_to_dict', 'pade_delay', 'save_model_file',
    'simulate',
]
