# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The 3-D start strategy (core.fit.start): global fit from the all-ones start."""

from __future__ import annotations

import numpy as np
import pytest

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.fit import (
    default_free,
    identify,
    IdentifyOptions,
    prediction_error,
    start as fit_start,
)
from wbv_ros.core.fit.synthetic import synthetic_frf
from wbv_ros.core.models import build_model


@pytest.fixture(scope='module')
def rigid3d():
    """A simulated 3-input recording of the supine 3-D model (the product's simulate path)."""
    truth = build_model('supine_3d_rigid', 75.0, 1.78)
    return truth, synthetic_frf(truth, 150.0, seed=3, source='subject')


def test_decompose_supine_3d_into_planar_axes():
    # x, y, z sub-models of 14 parameters each; each moves only its own axis' 3 channels
    m = build_model('supine_3d_rigid')
    groups = fit_start.decompose(m, default_free(m))
    assert len(groups) == 3
    assert sorted(len(g.free) for g in groups) == [14, 14, 14]
    for g in groups:
        axes = {o.split('.')[1] for o, _ in g.channels} | {i.split('.')[1] for _, i in g.channels}
        assert len(axes) == 1 and len(g.channels) == 3
    # the z sub-model holds the sagittal rotation springs (thesis planar model: kr1, kr2)
    z = next(g for g in groups if g.channels[0][1] == 'platform.z')
    assert {'kz1', 'kry1', 'kry2', 'ktz1'} <= set(z.free)
    lit = build_model('supine_3d_litter')
    assert sorted(len(g.free) for g in fit_start.decompose(lit, default_free(lit))) == \
        [6, 6, 6]
    # the seated 3-D head-neck (full joint matrices) does not decompose
    seat = build_model('seated_headneck_3d_passive')
    assert len(fit_start.decompose(seat, default_free(seat))) == 1


def test_all_ones_start_reaches_the_reference_objective(rigid3d):
    truth, rec = rigid3d
    free = default_free(truth)
    ones = {k: 1.0 for k in free}
    ref = prediction_error(truth, rec)['thesis_objective']
    res = identify(build_model('supine_3d_rigid'), rec, IdentifyOptions(start=ones))
    assert res.thesis_objective <= 1.10 * ref, (res.thesis_objective, ref)
    assert any(n.startswith('staged start') for n in res.notes)
    assert res.model.stability_report()['stable']
    # without the strategy the same fit stalls far above it (the local minimum of issue 14)
    plain = identify(build_model('supine_3d_rigid'), rec, IdentifyOptions(
        start=ones, starts=1, start_strategy='none'))
    assert plain.thesis_objective > 10 * ref


def test_strategy_is_deterministic():
    # one sub-model (the x axis of the 3-D litter): the Sobol screening path, twice
    truth = build_model('supine_3d_litter')
    rec = synthetic_frf(truth, 60.0, seed=5, inputs=('platform.x',))
    free = tuple(k for k in default_free(truth) if k.endswith('x1') or k.endswith('x2')
                 or k.endswith('x3'))
    start = {k: 0.5 for k in free}
    opt = IdentifyOptions(start=start, start_strategy='staged', seed=4)
    kw = dict(n_screen=8, n_keep=1, screen_nfev=10)
    a, notes_a = fit_start.global_start(truth, [rec], free, (0.5, 20.0), opt, **kw)
    b, notes_b = fit_start.global_start(truth, [rec], free, (0.5, 20.0), opt, **kw)
    assert a == b and notes_a == notes_b
    assert any('Sobol' in n for n in notes_a)
    assert a != start


def test_strategy_option_checked():
    with pytest.raises(ConfigError):
        fit_start.applies(build_model('supine_3d_rigid'), 'sobol')
    assert not fit_start.applies(build_model('supine_planar_rigid'), 'auto')
    assert fit_start.applies(build_model('supine_planar_rigid'), 'staged')
    with pytest.raises(ConfigError):       # and as an option of identify
        identify(build_model('supine_planar_rigid'), [], IdentifyOptions(start_strategy='x'))


def test_standard_errors_cover_the_truth():
    # per-subject 3-D fits from a perturbed start (bench_identify's coverage, 2 subjects):
    # the determined parameters lie within 2 SE of the truth about 95 % of the time; the
    # refit of the determined ones (undetermined fixed) keeps the marginal SE
    rng = np.random.default_rng(1)
    inside = total = 0
    for i, (mass, height) in enumerate(((62.0, 1.65), (92.0, 1.88))):
        truth = build_model('supine_3d_rigid', mass, height)
        free = default_free(truth)
        start = {k: truth.params[k].value * float(np.exp(rng.normal(0.0, 0.5))) for k in free}
        rec = synthetic_frf(truth, 300.0, seed=10 + 6 * i)
        res = identify(truth, rec, IdentifyOptions(start=start))
        for k in res.free:
            if k not in res.undetermined:
                total += 1
                inside += abs(res.values[k] - truth.params[k].value) <= \
                    2 * res.standard_errors[k]
    assert total >= 40
    assert inside / total >= 0.9, (inside, total)
