# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Catalog models against research/thesis_check.md numbers and closed forms.

Expected values are the thesis_check REG numbers (section 7) and the tables of sections 1-6;
tolerances are the ones stated there (0.1 Hz / 0.02 for supine peaks, 0.005-0.02 Hz for the
1-DOF, 0.01 Hz for the 2-DOF modes) unless noted.
"""

from __future__ import annotations

import json
import math

import numpy as np
from numpy.testing import assert_allclose
import pytest

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import anthropometry as anth, build_model, list_models, model_summary

CATALOG = [
    'seated_headneck_1dof_passive', 'seated_headneck_1dof_muscle',
    'seated_headneck_2dof_passive', 'seated_headneck_2dof_muscle',
    'seated_headneck_3d_passive', 'seated_headneck_3d_muscle',
    'supine_planar_rigid', 'supine_planar_litter', 'supine_3d_rigid', 'supine_3d_litter',
]
F_BAND = np.geomspace(0.5, 20.0, 300)


@pytest.fixture(scope='module')
def models() -> dict[str, object]:
    return {name: build_model(name) for name in CATALOG}


def _peaks(summary: dict, output: str, inp: str) -> list[tuple[float, float]]:
    for ch in summary['channels']:
        if ch['output'] == output and ch['input'] == inp:
            return [(p['frequency_hz'], p['magnitude']) for p in ch['peaks']]
    raise AssertionError(f'no channel {output}/{inp}')


def _close_peak(peaks: list[tuple[float, float]], f: float, mag: float, tol_f: float = 0.1,
                tol_m: float = 0.02) -> None:
    best = min(peaks, key=lambda p: abs(p[0] - f))
    assert abs(best[0] - f) <= tol_f, (peaks, f)
    assert abs(best[1] - mag) <= tol_m, (peaks, mag)


def test_list_models_is_the_design_catalog() -> None:
    assert list_models() == CATALOG


# ------------------------------------------------------------------ generic properties
@pytest.mark.parametrize('name', CATALOG)
def test_matrix_properties_and_stability(models: dict, name: str) -> None:
    m = models[name]
    assert_allclose(m.mass, m.mass.T, atol=1e-12 * np.abs(m.mass).max())
    assert np.linalg.eigvalsh(m.mass).min() > 0
    assert_allclose(m.stiffness, m.stiffness.T, atol=1e-9 * np.abs(m.stiffness).max())
    assert_allclose(m.damping, m.damping.T, atol=1e-9 * np.abs(m.damping).max())
    rep = m.stability_report()
    assert rep['stable'], rep
    # nominal structures are statically stable and (after projection) passive
    scale_k = np.abs(m.stiffness).max()
    assert rep['stiffness_min_eig'] > -1e-12 * scale_k
    assert rep['damping_min_eig'] > -1e-9 * np.abs(m.damping).max()


@pytest.mark.parametrize('name', CATALOG)
def test_state_space_equals_direct_response(models: dict, name: str) -> None:
    """Passive models: exact; muscle models: same magnitude (all-pass realization)."""
    m = models[name]
    h_direct = m.frequency_response(F_BAND)
    h_ss = m.state_space().frequency_response(F_BAND)
    scale = np.maximum(np.abs(h_direct).max(axis=2, keepdims=True), 1e-6)
    if m.muscles:
        assert np.max(np.abs(np.abs(h_ss) - np.abs(h_direct)) / scale) < 1e-8
    else:
        assert np.max(np.abs(h_ss - h_direct) / scale) < 1e-9


@pytest.mark.parametrize('name', [n for n in CATALOG if n.startswith('supine')])
def test_supine_static_limit(models: dict, name: str) -> None:
    m = models[name]
    h0 = m.frequency_response([1e-4])[:, :, 0]
    for o, out in enumerate(m.output_labels):
        j = m.input_labels.index('platform.' + out.split('.')[1])
        assert abs(abs(h0[o, j]) - 1.0) < 1e-4


# ------------------------------------------------------------------ supine planar (section 4)
def test_supine_anthropometry_m4_3_4() -> None:
    seg = anth.supine_segments(81.0, 1.82)
    assert_allclose(seg.mass, (6.561, 36.855, 37.584), atol=1e-3)
    assert_allclose(seg.inertia, (0.1764, 2.4911, 3.7165), atol=1e-3)
    assert_allclose([seg.lb1x, seg.la2x, seg.lb2x, seg.la3x],
                    [0.2148, -0.3302, 0.1939, -0.1013], atol=1e-4)


def test_supine_rigid_peaks_m4_6(models: dict) -> None:
    s = model_summary(models['supine_planar_rigid'])
    _close_peak(_peaks(s, 'head.z', 'platform.z'), 15.1, 2.67)
    _close_peak(_peaks(s, 'sternum.z', 'platform.z'), 10.2, 1.37)
    _close_peak(_peaks(s, 'pelvis.z', 'platform.z'), 11.7, 1.74)
    assert_allclose(models['supine_planar_rigid'].undamped_frequencies_hz(),
                    [3.25, 12.26, 13.15, 15.50, 22.66, 95.99], atol=0.006)


def test_supine_litter_peaks_m4_7(models: dict) -> None:
    s = model_summary(models['supine_planar_litter'])
    head = _peaks(s, 'head.z', 'platform.z')
    _close_peak(head, 5.4, 2.07)
    _close_peak(head, 11.6, 1.88)
    _close_peak(_peaks(s, 'sternum.z', 'platform.z'), 5.5, 3.41)
    _close_peak(_peaks(s, 'pelvis.z', 'platform.z'), 5.5, 2.80)


def test_supine_litter_table15_as_printed_is_discriminated() -> None:
    """Table 15 as printed gives a 4.5 Hz / 2.1 sternum peak and misses the 5.4/3.5 measured."""
    m = build_model('supine_planar_litter', overrides={'litter_mu': 'table15_printed'})
    stern = _peaks(model_summary(m), 'sternum.z', 'platform.z')
    _close_peak(stern, 4.5, 2.08, tol_f=0.1, tol_m=0.03)
    assert abs(stern[0][1] - 3.5) / 3.5 > 0.2   # EXP check M4-12 fails, as it must


def test_supine_literal_lb1x_reading() -> None:
    m = build_model('supine_planar_rigid', overrides={'lb1x_reading': 'literal'})
    _close_peak(_peaks(model_summary(m), 'head.z', 'platform.z'), 14.5, 2.47, tol_m=0.03)


def test_supine_printed_matrices_with_corrections_m4_5(models: dict) -> None:
    """Printed Eqs. 4.18/4.19 with the six thesis_check corrections equal the assembly."""
    m = models['supine_planar_rigid']
    p = {k: v.value for k, v in m.params.items()}
    lb1, la2, lb2, la3 = p['lb1x_m'], p['la2x_m'], p['lb2x_m'], p['la3x_m']

    def printed(x: str) -> np.ndarray:  # x = 'k' or 'c'
        e1, e2, e3 = p[f'{x}1'], p[f'{x}2'], p[f'{x}3']
        t1, t2, r1, r2 = p[f'{x}t1'], p[f'{x}t2'], p[f'{x}r1'], p[f'{x}r2']
        if x == 'k':
            e1, e2, e3 = e1, e2, e3
        return np.array([
            [e1 + t1, -t1, 0, t1 * lb1, -t1 * la2, 0],
            [-t1, e2 + t1 + t2, -t2, -t1 * lb1, t1 * la2 + t2 * lb2, -t2 * la3],
            [0, -t2, e3 + t2, 0, -t2 * lb2, t2 * la3],
            [t1 * lb1, -t1 * lb1, 0, t1 * lb1 ** 2 + r1, -t1 * lb1 * la2 - r1, 0],
            [-t1 * la2, t1 * la2 + t2 * lb2, -t2 * lb2, -t1 * lb1 * la2 - r1,
             t1 * la2 ** 2 + t2 * lb2 ** 2 + r1 + r2, -t2 * lb2 * la3 - r2],
            [0, -t2 * la3, t2 * la3, 0, -r2 - t2 * lb2 * la3, t2 * la3 ** 2 + r2]])

    assert_allclose(m.stiffness, printed('k'), rtol=1e-12, atol=1e-9)
    assert_allclose(m.damping, printed('c'), rtol=1e-12, atol=1e-9)


# ------------------------------------------------------------------ seated 1-DOF (section 1)
def test_1dof_anthropometry_m1_2() -> None:
    seg = anth.headneck_1dof(78.075, 1.81)
    assert_allclose([seg.mass, seg.l0, seg.i_c], [6.324, 0.1262, 0.0400], atol=5e-4)


def test_1dof_table4_implied_inertia_m1_1() -> None:
    assert abs(9.14 / (2 * math.pi * 2.493) ** 2 - 0.03725) < 5e-5


@pytest.mark.parametrize('posture,k_eff,fn_c,fn_p', [
    ('neutral', 2.272, 1.199, 0.64), ('flexion', 4.019, 1.595, 0.85)])
def test_1dof_k_eff_and_fn_m1_4_5(posture: str, k_eff: float, fn_c: float, fn_p: float) -> None:
    cen = build_model('seated_headneck_1dof_passive', posture=posture,
                      overrides={'inertia': 'centroidal'})
    assert abs(cen.stiffness[0, 0] - k_eff) < 0.005
    assert abs(cen.undamped_frequencies_hz()[0] - fn_c) < 0.005
    # 1-DOF closed form fn = sqrt(k_eff/J)/2pi, J = I_c (+ m l0^2), from the pole magnitude
    p = {k: v.value for k, v in cen.params.items()}
    assert_allclose(cen.modes()[0].frequency_hz,
                    math.sqrt(cen.stiffness[0, 0] / p['i_c']) / (2 * math.pi), rtol=1e-10)
    piv = build_model('seated_headneck_1dof_passive', posture=posture)
    j_piv = p['i_c'] + p['m_kg'] * p['l0_m'] ** 2
    assert_allclose(piv.modes()[0].frequency_hz,
                    math.sqrt(piv.stiffness[0, 0] / j_piv) / (2 * math.pi), rtol=1e-10)
    assert abs(piv.modes()[0].frequency_hz - fn_p) < 0.01


@pytest.mark.parametrize('posture,f_peak', [('neutral', 1.15), ('flexion', 1.37)])
def test_1dof_tx_peak_thesis_reading_m1_6(posture: str, f_peak: float) -> None:
    m = build_model('seated_headneck_1dof_passive', posture=posture,
                    overrides={'inertia': 'centroidal', 'delay_s': 0.01})
    peaks = _peaks(model_summary(m), 'head.x', 'platform.x')
    assert abs(peaks[0][0] - f_peak) <= 0.02


def test_1dof_closed_form_transmissibility() -> None:
    """T_x(s) = 1 - l0 cos(t0) m l0 cos(t0) s^2 / (J s^2 + c s + k_eff) vs state space."""
    m = build_model('seated_headneck_1dof_passive')
    p = {k: v.value for k, v in m.params.items()}
    th = math.radians(p['theta0_deg'])
    j = p['i_c'] + p['m_kg'] * p['l0_m'] ** 2
    k_eff = p['k'] - p['m_kg'] * 9.81 * p['l0_m'] * math.cos(th)
    s = 2j * np.pi * F_BAND
    den = j * s * s + p['c'] * s + k_eff
    tx = 1 - (p['l0_m'] * math.cos(th)) ** 2 * p['m_kg'] * s ** 2 / den
    h = m.state_space().frequency_response(F_BAND)
    assert_allclose(h[0, 0], tx, rtol=1e-9, atol=1e-12)
    # high-frequency limit M1-8: 1 - m l0^2 cos^2 / J = 0.4494 (pivot J, neutral)
    assert abs(m.frequency_response([1e5])[0, 0, 0].real - 0.4494) < 1e-4
    assert abs(m.frequency_response([1e-5])[0, 0, 0] - 1.0) < 1e-4


def test_1dof_winter_is_statically_unstable_m1_9() -> None:
    m = build_model('seated_headneck_1dof_passive', overrides={'anthropometry': 'winter'})
    rep = m.stability_report()
    assert m.stiffness[0, 0] < 0 and not rep['stable']
    assert any('statically unstable' in n for n in rep['notes'])
    with pytest.raises(ModelError, match='unstable'):
        m.require_stable()


def test_1dof_delay_exact_vs_pade() -> None:
    m = build_model('seated_headneck_1dof_passive', overrides={'delay_s': 0.01})
    h_exact = m.frequency_response(F_BAND)
    h_pade = m.state_space().frequency_response(F_BAND)
    assert np.max(np.abs(h_pade - h_exact)) < 1e-6   # order-4 Pade over 0.5-20 Hz


# ------------------------------------------------------------------ muscle (section 2)
def test_muscle_impedance_m2_1() -> None:
    m = build_model('seated_headneck_3d_muscle')
    z = m.muscles[0].z(np.array([2j * np.pi * 2.0]))[0]
    assert abs(z - (57.679 + 0.903j)) < 1e-3


def test_muscle_thesis_form_rhp_root_m2_2() -> None:
    """Centroidal J, neutral: exactly one RHP root of the muscle characteristic polynomial."""
    m = build_model('seated_headneck_1dof_muscle', overrides={'inertia': 'centroidal'})
    rep = m.stability_report()
    assert not rep['thesis_form_stable']
    assert len(rep['thesis_form_rhp_poles']) == 1
    assert abs(rep['thesis_form_rhp_poles'][0] - 5.96) < 0.01
    assert rep['stable']
    real = rep['realization']
    assert real['method'] == 'allpass_reflection' and real['max_magnitude_error'] < 1e-9


@pytest.mark.parametrize('name', ['seated_headneck_1dof_muscle', 'seated_headneck_2dof_muscle',
                                  'seated_headneck_3d_muscle'])
def test_muscle_realization_report(models: dict, name: str) -> None:
    rep = models[name].stability_report()
    assert rep['stable'] and not rep['thesis_form_stable']
    real = rep['realization']
    assert real['band_hz'] == [0.5, 20.0]
    assert real['max_magnitude_error'] < 1e-8
    assert real['max_phase_deviation_rad'] > 0.0    # the price: phase is not the thesis'


# ------------------------------------------------------------------ seated 2-DOF (section 3)
def test_2dof_modes_m3_1_m3_2() -> None:
    printed = build_model('seated_headneck_2dof_passive',
                          overrides={'L1_m': 0.10, 'L2_m': 0.05, 'i2_in_i11': True})
    assert_allclose(printed.undamped_frequencies_hz(), [2.48, 7.26], atol=0.01)
    derived = build_model('seated_headneck_2dof_passive', overrides={'L1_m': 0.10, 'L2_m': 0.05})
    assert_allclose(derived.undamped_frequencies_hz(), [2.62, 8.95], atol=0.01)
    base = build_model('seated_headneck_2dof_passive', overrides={'i2_in_i11': True})
    assert_allclose(base.undamped_frequencies_hz(), [1.78, 6.80], atol=0.01)


def test_2dof_matrices_equal_printed_eq_2_33_2_36() -> None:
    m = build_model('seated_headneck_2dof_passive', posture='flexion',
                    overrides={'i2_in_i11': True})
    p = {k: v.value for k, v in m.params.items()}
    t1, t2 = math.radians(p['theta10_deg']), math.radians(p['theta20_deg'])
    m1, m2, l1, l2, i1, i2 = (p['m1_kg'], p['m2_kg'], p['L1_m'], p['L2_m'], p['i1'], p['i2'])
    g = 9.81
    mass = [[m1 * l1 ** 2 / 4 + i1 + i2 + l1 ** 2 * m2, l1 * l2 * m2 * math.cos(t1 - t2)],
            [l1 * l2 * m2 * math.cos(t1 - t2), m2 * l2 ** 2 + i2]]
    stiff = [[-0.5 * g * l1 * m1 * math.cos(t1) - g * l1 * m2 * math.cos(t1) + p['k1'] + p['k2'],
              -p['k2']], [-p['k2'], p['k2'] - g * l2 * m2 * math.cos(t2)]]
    alpha = [-math.cos(t1) * l1 / 2 * m1 - math.cos(t1) * l1 * m2, -math.cos(t2) * l2 * m2]
    assert_allclose(m.mass, mass, rtol=1e-12)
    assert_allclose(m.stiffness, stiff, rtol=1e-12)
    assert_allclose(m.b_input[:, 0], alpha, rtol=1e-12)


# ------------------------------------------------------------------ seated 3D (section 5)
@pytest.mark.parametrize('posture', ['neutral', 'flexion', 'lateral_flexion', 'rotation'])
def test_3d_headneck_resonances_below_5hz_m5_2(posture: str) -> None:
    m = build_model('seated_headneck_3d_passive', posture=posture)
    fn = m.undamped_frequencies_hz()
    assert np.all(fn > 0) and np.all(fn < 5.0)
    assert max(m.natural_frequencies_hz()) < 5.0


def test_3d_headneck_printed_inertia_and_gravity_m5_1() -> None:
    m = build_model('seated_headneck_3d_passive', posture='lateral_flexion',
                    overrides={'inertia_form': 'printed'})
    p = {k: v.value for k, v in m.params.items()}
    t1, t2 = math.radians(p['theta1_deg']), math.radians(p['theta2_deg'])
    lc, ll, mm = p['Lc_m'], p['L_m'], p['m_kg']
    b33 = (3 * ll * lc * mm / 4 - mm * math.cos(2 * t1) * ll * lc / 4
           - mm * math.cos(2 * (t1 - t2)) * ll * lc / 8 - mm * math.cos(2 * t2) * ll * lc / 4
           - mm * math.cos(2 * (t1 + t2)) * lc * ll / 8 + p['i33'])
    i_s = [[ll * lc * mm * math.cos(t2) ** 2 + p['i11'], 0,
            -0.5 * lc * mm * ll * math.cos(t1) * math.sin(2 * t2)],
           [0, lc * mm * ll + p['i22'], lc * mm * ll * math.sin(t1)],
           [-0.5 * lc * mm * ll * math.cos(t1) * math.sin(2 * t2), lc * mm * ll * math.sin(t1),
            b33]]
    assert_allclose(m.mass, i_s, rtol=1e-10, atol=1e-14)
    g = 9.81
    kg = np.array([[-g * lc * mm * math.cos(t1) * math.cos(t2),
                    g * lc * mm * math.sin(t1) * math.sin(t2), 0],
                   [g * lc * mm * math.sin(t1) * math.sin(t2),
                    -g * lc * mm * math.cos(t1) * math.cos(t2), 0], [0, 0, 0]])
    kt9 = np.array([[7.41, 2.09, 0.19], [2.09, 8.04, 1.36], [0.19, 1.36, 0.49]])
    assert_allclose(m.stiffness, kt9 + kg, rtol=1e-10, atol=1e-12)


def test_3d_table9_damping_indefinite_m5_3_4() -> None:
    m = build_model('seated_headneck_3d_passive')
    rep = m.stability_report()
    assert abs(rep['printed_damping_min_eig'] - (-0.1315)) < 1e-4
    raw = build_model('seated_headneck_3d_passive', overrides={'damping': 'as_printed'})
    rep_raw = raw.stability_report()
    assert not rep_raw['thesis_form_stable'] and rep_raw['stable']
    assert_allclose(np.linalg.eigvalsh(raw.damping), [-0.1315, -0.0195, 0.9729], atol=1e-4)


# ------------------------------------------------------------------ supine 3D (section 6)
def test_supine_3d_litter_peaks_m6_4(models: dict) -> None:
    s = model_summary(models['supine_3d_litter'])
    head = _peaks(s, 'head.z', 'platform.z')
    _close_peak(head, 5.28, 1.94, tol_m=0.03)
    _close_peak(head, 11.32, 1.86, tol_m=0.03)
    _close_peak(_peaks(s, 'sternum.z', 'platform.z'), 5.15, 5.92, tol_m=0.05)
    _close_peak(_peaks(s, 'pelvis.z', 'platform.z'), 5.13, 9.80, tol_m=0.1)


def test_supine_3d_rigid_peaks_and_roll_mechanism(models: dict) -> None:
    s = model_summary(models['supine_3d_rigid'])
    _close_peak(_peaks(s, 'head.z', 'platform.z'), 16.9, 3.04, tol_m=0.03)
    _close_peak(_peaks(s, 'sternum.z', 'platform.z'), 6.2, 1.72, tol_m=0.03)
    _close_peak(_peaks(s, 'pelvis.z', 'platform.z'), 5.9, 2.69, tol_m=0.03)
    full = build_model('supine_3d_rigid', overrides={'roll_support_nm_per_rad': 0.0})
    assert full.ndof == 17   # the free roll (M6-2: 2 zero poles) was eliminated
    supported = build_model('supine_3d_rigid', overrides={'roll_support_nm_per_rad': 100.0})
    assert supported.ndof == 18 and supported.state_space().is_stable()


# ------------------------------------------------------------------ summary layout
def test_model_summary_layout(models: dict) -> None:
    s = model_summary(models['supine_planar_litter'])
    assert set(s) == {'model', 'stable', 'natural_frequencies_hz', 'channels'}
    assert s['model'] == 'supine_planar_litter' and s['stable'] is True
    json.dumps(s)
    for ch in s['channels']:
        assert set(ch) == {'output', 'input', 'peaks'}
        mags = [p['magnitude'] for p in ch['peaks']]
        assert mags == sorted(mags, reverse=True)
        for p in ch['peaks']:
            assert 0.5 < p['frequency_hz'] < 20.0
            # a refined local maximum: neighbours are lower
            h = np.abs(models['supine_planar_litter'].frequency_response(
                [p['frequency_hz'] * 0.999, p['frequency_hz'] * 1.001]))
            o = models['supine_planar_litter'].output_labels.index(ch['output'])
            assert np.all(h[o, 0] <= p['magnitude'] + 1e-12)


def test_build_refuses_bad_input() -> None:
    with pytest.raises(ModelError, match='unknown model family'):
        build_model('seated_headneck_4dof')
    with pytest.raises(ModelError, match='posture'):
        build_model('seated_headneck_1dof_passive', posture='rotation')
    with pytest.raises(ModelError, match="'kk'"):
        build_model('seated_headneck_1dof_passive', overrides={'kk': 1.0})
    with pytest.raises(ModelError, match="'m_kg' must be positive"):
        build_model('seated_headneck_1dof_passive', overrides={'m_kg': -1.0})
    with pytest.raises(ModelError, match='mass_kg'):
        build_model('supine_planar_rigid', mass_kg=-80.0)
    with pytest.raises(ModelError, match="'inertia'"):
        build_model('seated_headneck_1dof_passive', overrides={'inertia': 'wrong'})


def test_1dof_damping_ratio_closed_form() -> None:
    m = build_model('seated_headneck_1dof_passive', posture='flexion')
    p = {k: v.value for k, v in m.params.items()}
    j = p['i_c'] + p['m_kg'] * p['l0_m'] ** 2
    zeta = p['c'] / (2 * math.sqrt(m.stiffness[0, 0] * j))
    assert_allclose(m.modes()[0].damping_ratio, zeta, rtol=1e-10)


def test_3d_damping_projection_is_reported() -> None:
    rep = build_model('seated_headneck_3d_passive').stability_report()
    proj = rep['damping_projection']
    assert proj['band_hz'] == [0.5, 20.0]
    assert 0.0 < proj['max_magnitude_rel_deviation'] < 1.0
    assert any('nearest PSD' in n for n in rep['notes'])


def test_realized_form_equals_state_space(models: dict) -> None:
    m = models['seated_headneck_2dof_muscle']
    assert_allclose(m.frequency_response(F_BAND, form='realized'),
                    m.state_space().frequency_response(F_BAND), rtol=0, atol=0)
    with pytest.raises(ModelError, match='form'):
        m.frequency_response(F_BAND, form='nope')
