# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The diagnosis' cushion and reflex elements against the independent truth generator.

``add_partial_support`` (a compliant layer with its own mass under the trunk) and
``add_reflex_loop`` (a delayed reflex torque inside the loop) are compared with bench/truthgen's
own Lagrangian mechanisms of the same physics (``cushion``, ``reflex``), which share no
model-building code with the catalog.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))

from truthgen import mechanics as M, structures as S  # noqa: E402
from wbv_ros.core.diagnose.candidates import (  # noqa: E402
    candidate_structures,
    contact_elements,
    Family,
)
from wbv_ros.core.diagnose.effects import (  # noqa: E402
    add_partial_support,
    add_reflex_loop,
    reflex_poles,
)
from wbv_ros.core.errors import ModelError  # noqa: E402
from wbv_ros.core.models import build_model  # noqa: E402

F = np.geomspace(0.5, 20.0, 30)


def _sheet(model) -> dict:
    return {k: p.value for k, p in model.params.items() if isinstance(p.value, (int, float))}


def test_cushion_under_the_trunk_matches_the_truth_generator() -> None:
    cat = build_model('supine_planar_rigid', 70.0, 1.75)
    sheet = _sheet(cat)
    cu = {'m': 3.0, 'f_hz': 8.0, 'zeta': 0.3}
    h_truth = M.frequency_response(S.supine(sheet, {'cushion': cu}), F)
    m_on = sheet['m2_kg'] + sheet['m3_kg'] + cu['m']
    w = 2 * math.pi * cu['f_hz']
    trunk = [c for c in contact_elements(Family(cat)) if c.name in ('k2', 'k3')]
    assert [int(np.argmax(c.gap)) for c in trunk] == [1, 2]       # torso.z, pelvis.z
    model = add_partial_support(cat, trunk, cu['m'], m_on * w * w, 2 * cu['zeta'] * m_on * w)
    h = model.frequency_response(F)
    for oi, out in enumerate(model.output_labels):
        ht = h_truth[out.split('.')[0]][:, 2, 2]
        np.testing.assert_allclose(h[oi, 0], ht, rtol=5e-3, atol=1e-3 * np.abs(ht).max())
    # the cushion moves the trunk, not only the head: the rigid model is far off
    assert np.max(np.abs(cat.frequency_response(F)[1, 0] / h_truth['sternum'][:, 2, 2] - 1)) > 0.2


def test_reflex_loop_matches_the_truth_generators_delayed_feedback() -> None:
    cat = build_model('seated_headneck_1dof_passive', 70.0, 1.75)
    sheet = _sheet(cat)
    rx = {'gain': 4.0, 'kd': 0.05, 'delay_s': 0.04}
    mech = S.seated_1dof(sheet, {'reflex': rx})
    h_truth = M.frequency_response(mech, F, S.reflex_feedback(mech, {'reflex': rx}))
    model = add_reflex_loop(cat, 0, rx['gain'], rx['gain'] * rx['kd'], rx['delay_s'])
    h = model.frequency_response(F)
    for oi, out in enumerate(model.output_labels):
        seg, ax = out.split('.')
        for ii, inp in enumerate(model.input_labels):
            ht = h_truth[seg][:, 'xyz'.index(ax), 'xyz'.index(inp.split('.')[1])]
            np.testing.assert_allclose(h[oi, ii], ht, rtol=5e-3,
                                       atol=1e-3 * np.abs(ht).max())
    # 'static': the model's joint values are the total, the same loop then only adds the delay
    total = add_reflex_loop(
        build_model('seated_headneck_1dof_passive', 70.0, 1.75, overrides={
            'k': sheet['k'] + rx['gain'], 'c': sheet['c'] + rx['gain'] * rx['kd']}),
        0, rx['gain'], rx['gain'] * rx['kd'], rx['delay_s'], static=True)
    np.testing.assert_allclose(total.frequency_response(F), h, rtol=1e-9, atol=1e-12)


def test_reflex_poles_and_an_unstable_loop() -> None:
    cat = build_model('seated_headneck_1dof_passive', 70.0, 1.75)
    k_r, c_r, t = 3.0, 0.1, 0.05
    model = add_reflex_loop(cat, 0, k_r, c_r, t)
    # independent: roots of the scalar Pade [4/4] characteristic polynomial (numpy)
    q = [math.factorial(8 - k) * math.factorial(4)
         / (math.factorial(8) * math.factorial(k) * math.factorial(4 - k)) * t ** k
         for k in range(5)]
    den = np.array(q[::-1])
    num = np.array([(-1) ** k * q[k] for k in range(5)][::-1])
    m, c, k = cat.mass[0, 0], cat.damping[0, 0], cat.stiffness[0, 0]
    char = np.polyadd(np.polymul([m, c, k], den), np.polymul([c_r, k_r], num))
    np.testing.assert_allclose(np.sort_complex(reflex_poles(model)),
                               np.sort_complex(np.roots(char)), rtol=1e-6)
    with pytest.raises(ModelError, match='unstable'):
        add_reflex_loop(cat, 0, 50.0, 0.0, 0.15)


def test_library_offers_the_cushion_and_the_reflex_where_they_apply() -> None:
    sup = build_model('supine_planar_rigid', 70.0, 1.75)
    labels = [s.label for s in candidate_structures(
        Family(sup), ['k1', 'k2'], [('head.z', 'platform.z')], [None])[0]]
    assert 'support_compliance@cushion' in labels and 'time_delay@reflex' not in labels
    seat = build_model('seated_headneck_1dof_passive', 70.0, 1.75)
    labels = [s.label for s in candidate_structures(
        Family(seat), ['k', 'c'], [('head.x', 'platform.x')], [None])[0]]
    assert 'time_delay@reflex' in labels and 'support_compliance@cushion' not in labels
