# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Every catalog model runs in the predictor the prediction node uses (or is refused)."""

from __future__ import annotations

import numpy as np
import pytest

from wbv_ros.core.models import list_models
from wbv_ros.core.params import defaults
from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params


@pytest.mark.parametrize('name', list_models())
def test_catalog_model_predicts_gravity_and_motion(name):
    vals = defaults(PREDICTION_PARAMS)
    vals['model'] = name
    pred = predictor_from_params(vals, 200.0)
    t = 1_700_000_000 * 10 ** 9 + np.arange(2000) * 5_000_000
    rng = np.random.default_rng(0)
    acc = np.zeros((t.size, 3))
    acc[:, 2] = 9.80665
    acc += 0.3 * rng.standard_normal(acc.shape)
    out = pred.predict(t, acc)
    assert set(out) == set(pred.segments)
    for seg, block in out.items():
        z = block.acc[:, 2]
        assert np.all(np.isfinite(z)), (name, seg)
        # |H(0)| = 1: the mean of the predicted specific force is gravity.
        assert abs(np.mean(z[200:]) - 9.80665) < 0.1, (name, seg)
        assert 0.01 < np.std(z[200:]) < 10.0, (name, seg)
