# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Seated head-neck models of the thesis (Ch. 2 and 3): 1-DOF, 2-DOF sagittal, 3-DOF one-link 3D.

Coordinates are joint-angle perturbations about the posture (inputs of the builders); the
platform (C7) translations are the inputs. M, K, B and the sensor maps come from the linearised
Lagrangian of the links (``elements.Assembly``), never from the printed matrices. Readings and
typos follow research/thesis_check.md sections 1, 2, 3 and 5.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import anthropometry as anth
from wbv_ros.core.models.elements import Assembly, GRAVITY, ParamSet, planar_point, unit
from wbv_ros.core.models.model import BiodynamicModel, MuscleImpedance, psd_damping

__all__ = [
    'build_1dof', 'build_2dof', 'build_3d', 'headneck_3d_kinematics', 'POSTURES_3D', 'TABLE10',
    'TABLE3', 'TABLE4', 'TABLE6_AVERAGE', 'TABLE7', 'TABLE9_C', 'TABLE9_K'
]

#: Thesis Table 3, single-DOF initial angles [deg] of subjects 1..5 (neutral, flexion).
TABLE3 = {
    'neutral': (-30.8366, -33.9879, -27.9489, -22.0417, -40.6571),
    'flexion': (-54.2591, -45.2006, -52.947, -44.2037, -51.9272),
}
#: Thesis Table 6 "Average" row [deg]: (theta10, theta20) per posture.
TABLE6_AVERAGE = {'neutral': (-42.12, 2.43), 'flexion': (-57.99, -5.34)}
#: Assumed 3D postures [deg] (theta1 flexion, theta2 lateral flexion, theta3 rotation); the
#: thesis does not publish them (thesis_check section 5).
POSTURES_3D = {
    'neutral': (-31.0, 0.0, 0.0),
    'flexion': (-50.0, 0.0, 0.0),
    'lateral_flexion': (-31.0, 20.0, 0.0),
    'rotation': (-31.0, 0.0, 45.0),
}
#: Table 4 (1-DOF passive).
TABLE4 = {'k': 9.14, 'c': 0.36}
#: Table 7 (2-DOF passive).
TABLE7 = {'k1': 65.81563, 'c1': 2.303879, 'k2': 37.04744, 'c2': 0.0927099}
#: Table 9 (3D passive), symmetric K [N m/rad] and C [N m s/rad] upper triangles.
TABLE9_K = {'k11': 7.41, 'k12': 2.09, 'k13': 0.19, 'k22': 8.04, 'k23': 1.36, 'k33': 0.49}
TABLE9_C = {'c11': 0.091, 'c12': 0.304, 'c13': 0.0785, 'c22': 0.780, 'c23': 0.272,
            'c33': -0.0491}
#: Table 10 (3D muscle): C_m [N m s/rad], P [s^2], K_a [N m/rad] for i = 1, 2, 3.
TABLE10 = {'c_m': (0.0073, 0.0621, 0.1067), 'p': (0.0560, 0.0058, 0.1084),
           'k_a': (5.8598, 2.5889, 3.1404)}

_SRC_T4 = 'Wang 2012 Table 4'
_SRC_T7 = 'Wang 2012 Table 7'
_SRC_T9 = 'Wang 2012 Table 9'
_SRC_T10 = 'Wang 2012 Table 10'
_SRC_T10_TRANSFER = 'Wang 2012 Table 10 i=1, transferred (none published for this model)'
_PLANAR_POSTURES = ('neutral', 'flexion')


def _common_options(ps: ParamSet) -> tuple[float, int]:
    delay = ps.option('delay_s', 0.0, kind=float)
    order = ps.option('pade_order', 4, choices=tuple(range(1, 11)))
    return delay, order


def _planar_posture(posture: str) -> None:
    if posture not in _PLANAR_POSTURES:
        raise ModelError(f'posture {posture!r} is not available for a sagittal model '
                         f'(use one of {list(_PLANAR_POSTURES)})')


def build_1dof(name: str, family: str, subject: dict[str, Any], ps: ParamSet,
               muscle: bool) -> BiodynamicModel:
    """
    1-DOF inverted-pendulum head-neck model (Sec. 2.4/2.5, Eqs. 2.14, 2.25, App. A).

    Options: ``inertia`` 'pivot' (I_c + m l0^2, Eq. 2.12/A.9, default) or 'centroidal' (the
    reading under which Table 4's fn = 2.493 Hz holds); ``gravity`` (default true);
    ``forcing_sign`` 'lagrangian' (-m l0 cos theta0, default) or 'printed' (+, Eq. 2.14);
    ``anthropometry`` 'deleva' (default) or 'winter'; ``delay_s`` (thesis T_d = 0.01 s, default
    0); ``pade_order``.
    """
    posture = subject['posture']
    _planar_posture(posture)
    mass_b, height = subject['mass_kg'], subject['height_m']
    inertia_opt = ps.option('inertia', 'pivot', choices=('pivot', 'centroidal'))
    gravity_on = ps.option('gravity', True, kind=bool)
    sign_opt = ps.option('forcing_sign', 'lagrangian', choices=('lagrangian', 'printed'))
    dataset = ps.option('anthropometry', 'deleva', choices=('deleva', 'winter'))
    delay, order = _common_options(ps)
    seg = anth.headneck_1dof(mass_b, height, dataset)
    src_anth = f'{dataset} anthropometry scaled to subject'
    k = ps.value('k', TABLE4['k'], 'N m/rad', _SRC_T4, 'joint stiffness Kb', nonnegative=True)
    c = ps.value('c', TABLE4['c'], 'N m s/rad', _SRC_T4, 'joint damping Cb', nonnegative=True)
    theta0 = ps.value('theta0_deg', float(np.mean(TABLE3[posture][:4])), 'deg',
                      'Wang 2012 Table 3, mean of subjects 1-4', 'posture angle from vertical',
                      derived=True)
    m = ps.value('m_kg', seg.mass, 'kg', src_anth, 'head-neck mass (8.1 %)', derived=True,
                 positive=True)
    l0 = ps.value('l0_m', seg.l0, 'm', src_anth, 'C7 to head centre of mass', derived=True,
                  positive=True)
    i_c = ps.value('i_c', seg.i_c, 'kg m^2', src_anth, 'centroidal inertia', derived=True,
                   positive=True)
    th = math.radians(theta0)
    asm = Assembly(('headneck.pitch',), ('platform.x', 'platform.z'))
    jx, jz, hz = planar_point([th], [l0], 0, l0)
    jac = np.vstack([jx, jz])
    sign = -1.0 if sign_opt == 'lagrangian' else 1.0
    if inertia_opt == 'pivot':
        asm.add_body(m, jac, np.eye(2))
        asm.add_inertia([[i_c]])
    else:
        asm.add_inertia([[i_c]])
        asm.b_input -= m * jac.T
    if sign_opt == 'printed':
        asm.b_input *= -1.0
    if gravity_on:
        asm.add_gravity(m, hz)
    asm.add_element([1.0], k, c)
    asm.add_sensor('head.x', jx, [1.0, 0.0])
    asm.add_sensor('head.z', jz, [0.0, 1.0])
    k_eff = k - (m * GRAVITY * l0 * math.cos(th) if gravity_on else 0.0)
    notes = [f'inertia={inertia_opt}, gravity={gravity_on}, forcing sign={sign:+.0f} '
             f'({sign_opt}), k_eff = {k_eff:.4g} N m/rad']
    muscles: tuple[MuscleImpedance, ...] = ()
    if muscle:
        k_a = ps.value('k_a', TABLE10['k_a'][0], 'N m/rad', _SRC_T10_TRANSFER, 'muscle CC spring',
                       nonnegative=True)
        c_m = ps.value('c_m', TABLE10['c_m'][0], 'N m s/rad', _SRC_T10_TRANSFER,
                       'muscle CC damper', nonnegative=True)
        p = ps.value('P', TABLE10['p'][0], 's^2', _SRC_T10_TRANSFER, 'I_m / k_b',
                     nonnegative=True)
        muscles = (MuscleImpedance(np.array([1.0]), k_a, c_m, p),)
        notes.append('muscle law Z(jw) = (k_a + jw c_m)(1 + P w^2) (Eq. 2.24, form A)')
    ps.finish()
    return BiodynamicModel(
        name, family, dict(subject), ps.params, ps.options, asm.dof_labels, asm.mass,
        asm.damping, asm.stiffness, asm.b_input, asm.s_q, asm.s_u, asm.input_labels,
        tuple(asm.sensor_labels), muscles, delay, order, tuple(notes))


def build_2dof(name: str, family: str, subject: dict[str, Any], ps: ParamSet,
               muscle: bool) -> BiodynamicModel:
    """
    2-DOF sagittal head-neck model (Sec. 2.6, Eqs. 2.29-2.39) with absolute link angles.

    Link 1 = neck (C7-C1, COM at L1/2, rod inertia), link 2 = head (COM and sensor at C0, L2
    from the head-neck joint). Options: ``i2_in_i11`` (the printed "+I2" in I11, default false:
    inconsistent with absolute angles), ``gravity``, ``delay_s``, ``pade_order``.
    """
    posture = subject['posture']
    _planar_posture(posture)
    mass_b, height = subject['mass_kg'], subject['height_m']
    i2_in_i11 = ps.option('i2_in_i11', False, kind=bool)
    gravity_on = ps.option('gravity', True, kind=bool)
    delay, order = _common_options(ps)
    k1 = ps.value('k1', TABLE7['k1'], 'N m/rad', _SRC_T7, 'C7 joint stiffness', nonnegative=True)
    c1 = ps.value('c1', TABLE7['c1'], 'N m s/rad', _SRC_T7, 'C7 joint damping', nonnegative=True)
    k2 = ps.value('k2', TABLE7['k2'], 'N m/rad', _SRC_T7, 'head-neck joint stiffness',
                  nonnegative=True)
    c2 = ps.value('c2', TABLE7['c2'], 'N m s/rad', _SRC_T7, 'head-neck joint damping',
                  nonnegative=True)
    t10 = ps.value('theta10_deg', TABLE6_AVERAGE[posture][0], 'deg', 'Wang 2012 Table 6 average',
                   'neck angle from vertical', derived=True)
    t20 = ps.value('theta20_deg', TABLE6_AVERAGE[posture][1], 'deg', 'Wang 2012 Table 6 average',
                   'head angle from vertical', derived=True)
    src = 'assumed (thesis_check M3-3: L1 0.12 m, L2 0.094 m at 1.81 m), scaled by stature'
    m1 = ps.value('m1_kg', anth.NECK_MASS_FRACTION * mass_b, 'kg', 'neck 1.16 % of body mass',
                  'neck mass', derived=True, positive=True)
    m2 = ps.value('m2_kg', anth.HEAD_MASS_FRACTION * mass_b, 'kg', 'de Leva head 6.94 %',
                  'head mass', derived=True, positive=True)
    l1 = ps.value('L1_m', 0.12 * height / 1.81, 'm', src, 'neck link length', derived=True,
                  positive=True)
    l2 = ps.value('L2_m', 0.094 * height / 1.81, 'm', src, 'head-neck joint to C0',
                  derived=True, positive=True)
    i1 = ps.value('i1', m1 * l1 ** 2 / 12.0, 'kg m^2', 'uniform rod m1 L1^2/12', 'neck inertia',
                  derived=True, positive=True)
    i2 = ps.value('i2', m2 * (anth.DELEVA_HEADNECK_R[0] * anth.DELEVA_HEADNECK_LENGTH
                              * height) ** 2, 'kg m^2', 'de Leva r_trans', 'head inertia',
                  derived=True, positive=True)
    phi = [math.radians(t10), math.radians(t20)]
    lengths = [l1, l2]
    asm = Assembly(('neck.pitch', 'head.pitch'), ('platform.x', 'platform.z'))
    jx1, jz1, hz1 = planar_point(phi, lengths, 0, l1 / 2.0)
    jx2, jz2, hz2 = planar_point(phi, lengths, 1, l2)
    asm.add_body(m1, np.vstack([jx1, jz1]), np.eye(2))
    asm.add_body(m2, np.vstack([jx2, jz2]), np.eye(2))
    asm.add_inertia(np.diag([i1 + (i2 if i2_in_i11 else 0.0), i2]))
    if gravity_on:
        asm.add_gravity(m1, hz1)
        asm.add_gravity(m2, hz2)
    asm.add_element([1.0, 0.0], k1, c1)
    asm.add_element([-1.0, 1.0], k2, c2)
    asm.add_sensor('head.x', jx2, [1.0, 0.0])
    asm.add_sensor('head.z', jz2, [0.0, 1.0])
    notes = [f'absolute link angles; i2_in_i11={i2_in_i11}; anthropometry L1/L2 assumed']
    muscles: tuple[MuscleImpedance, ...] = ()
    if muscle:
        mus = []
        for j in (1, 2):
            k_a = ps.value(f'k_a{j}', TABLE10['k_a'][0], 'N m/rad', _SRC_T10_TRANSFER,
                           f'muscle CC spring, joint {j}', nonnegative=True)
            c_m = ps.value(f'c_m{j}', TABLE10['c_m'][0], 'N m s/rad', _SRC_T10_TRANSFER,
                           f'muscle CC damper, joint {j}', nonnegative=True)
            p = ps.value(f'P{j}', TABLE10['p'][0], 's^2', _SRC_T10_TRANSFER,
                         f'I_m / k_b, joint {j}', nonnegative=True)
            mus.append(MuscleImpedance(unit(2, j - 1), k_a, c_m, p))
        muscles = tuple(mus)
        notes.append('muscle law on each absolute angle (Eq. 2.39, form A)')
    ps.finish()
    return BiodynamicModel(
        name, family, dict(subject), ps.params, ps.options, asm.dof_labels, asm.mass,
        asm.damping, asm.stiffness, asm.b_input, asm.s_q, asm.s_u, asm.input_labels,
        tuple(asm.sensor_labels), muscles, delay, order, tuple(notes))


def _rz(psi: float) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(psi), math.sin(psi)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    drot = np.array([[-s, -c, 0.0], [c, -s, 0.0], [0.0, 0.0, 0.0]])
    return rot, drot


def headneck_3d_kinematics(t1: float, t2: float, t3: float
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Compute the unit vector C7 -> C0 ``u = Rz(t3) [sin t1 cos t2, sin t2, cos t1 cos t2]``.

    Returns
    -------
    (u, jac, hess_uz)
        u (3,), du/dtheta (3, 3), and the Hessian of u_z (3, 3); angles in rad.
    """
    rot, drot = _rz(t3)
    v = np.array([math.sin(t1) * math.cos(t2), math.sin(t2), math.cos(t1) * math.cos(t2)])
    dv1 = np.array([math.cos(t1) * math.cos(t2), 0.0, -math.sin(t1) * math.cos(t2)])
    dv2 = np.array([-math.sin(t1) * math.sin(t2), math.cos(t2), -math.cos(t1) * math.sin(t2)])
    jac = np.column_stack([rot @ dv1, rot @ dv2, drot @ v])
    c1c2 = math.cos(t1) * math.cos(t2)
    s1s2 = math.sin(t1) * math.sin(t2)
    hess = np.array([[-c1c2, s1s2, 0.0], [s1s2, -c1c2, 0.0], [0.0, 0.0, 0.0]])
    return rot @ v, jac, hess


def build_3d(name: str, family: str, subject: dict[str, Any], ps: ParamSet,
             muscle: bool) -> BiodynamicModel:
    """
    3-DOF one-link 3D head-neck model (Sec. 3.3, Eqs. 3.11-3.18, Tables 9/10).

    Options: ``geometry`` 'printed' (L_n = 0.10, L_h = 0.05 m at 1.788 m, L_c from the
    printed formula; default, statically stable with Table 9) or 'lumped' (L = L_c = de Leva
    head-neck COM; statically unstable with Table 9, thesis_check section 5); ``inertia_form``
    'physical' (m L_c^2 J^T J + diag I, consistent with the derived forcing -m L_c J^T) or
    'printed' (L L_c m J^T J + diag I, Eq. 3.12); ``damping`` 'psd_projection' (nearest PSD of
    Table 9's indefinite C, default) or 'as_printed' (realized by all-pass reflection).
    """
    posture = subject['posture']
    if posture not in POSTURES_3D:
        raise ModelError(f'posture {posture!r} is not one of {list(POSTURES_3D)}')
    mass_b, height = subject['mass_kg'], subject['height_m']
    geometry = ps.option('geometry', 'printed', choices=('printed', 'lumped'))
    inertia_form = ps.option('inertia_form', 'physical', choices=('physical', 'printed'))
    damping_opt = ps.option('damping', 'psd_projection', choices=('psd_projection', 'as_printed'))
    delay, order = _common_options(ps)
    kmat, cmat = _table9(ps)
    src_post = 'assumed posture (not published; thesis_check section 5)'
    angles = [ps.value(f'theta{i + 1}_deg', POSTURES_3D[posture][i], 'deg', src_post,
                       ('flexion', 'lateral flexion', 'axial rotation')[i], derived=True)
              for i in range(3)]
    m = ps.value('m_kg', anth.HEADNECK_MASS_FRACTION * mass_b, 'kg', 'head-neck 8.1 %',
                 'head-neck mass', derived=True, positive=True)
    big_l, lc = _lengths_3d(ps, mass_b, height, geometry)
    inert = anth.headneck_3d_inertia(mass_b, height)
    ivals = [ps.value(f'i{j + 1}{j + 1}', inert[j], 'kg m^2', 'de Leva r_trans/r_sag/r_long',
                      'centroidal inertia', derived=True, positive=True) for j in range(3)]
    _, jac, hess = headneck_3d_kinematics(*[math.radians(a) for a in angles])
    asm = Assembly(('headneck.flexion', 'headneck.lateral', 'headneck.rotation'),
                   ('platform.x', 'platform.y', 'platform.z'))
    if inertia_form == 'physical':
        asm.add_body(m, lc * jac, np.eye(3))
    else:
        asm.add_inertia(big_l * lc * m * jac.T @ jac)
        asm.b_input -= m * lc * jac.T
    asm.add_inertia(np.diag(ivals))
    asm.add_gravity(m * lc, hess)
    printed_c = cmat.copy()
    notes = [f'geometry={geometry}, inertia_form={inertia_form}; forcing -m L_c J^T derived '
             '(printed alpha of Eq. 3.15 has sign typos)']
    if damping_opt == 'psd_projection':
        cmat, note = psd_damping(cmat)
        notes.append(note)
    else:
        notes.append('damping as printed (indefinite): thesis form has RHP poles')
    asm.add_joint_matrices(kmat, cmat)
    for ax, lab in enumerate(('head.x', 'head.y', 'head.z')):
        asm.add_sensor(lab, big_l * jac[ax], unit(3, ax))
    muscles = _muscles_3d(ps, notes) if muscle else ()
    ps.finish()
    asm.symmetrize()
    return BiodynamicModel(
        name, family, dict(subject), ps.params, ps.options, asm.dof_labels, asm.mass,
        asm.damping, asm.stiffness, asm.b_input, asm.s_q, asm.s_u, asm.input_labels,
        tuple(asm.sensor_labels), muscles, delay, order, tuple(notes),
        printed_damping=printed_c if damping_opt == 'psd_projection' else None)


def _table9(ps: ParamSet) -> tuple[np.ndarray, np.ndarray]:
    """Read the symmetric Table 9 joint stiffness [N m/rad] and damping [N m s/rad] (3, 3)."""
    kmat = np.zeros((3, 3))
    cmat = np.zeros((3, 3))
    for key, val in TABLE9_K.items():
        i, j = int(key[1]) - 1, int(key[2]) - 1
        kmat[i, j] = kmat[j, i] = ps.value(key, val, 'N m/rad', _SRC_T9, 'joint stiffness')
    for key, val in TABLE9_C.items():
        i, j = int(key[1]) - 1, int(key[2]) - 1
        cmat[i, j] = cmat[j, i] = ps.value(key, val, 'N m s/rad', _SRC_T9, 'joint damping')
    return kmat, cmat


def _lengths_3d(ps: ParamSet, mass_b: float, height: float, geometry: str
                ) -> tuple[float, float]:
    """
    Read the lengths C7 -> C0 (sensor) ``L`` and C7 -> COM ``L_c`` [m] of the 3D model.

    ``geometry`` is 'printed' (L_n, L_h scaled by stature) or 'lumped' (de Leva COM).
    """
    seg1 = anth.headneck_1dof(mass_b, height, 'deleva')
    if geometry == 'printed':
        scale = height / anth.SEATED_3D_SUBJECT[1]
        l_n, l_h = 0.10 * scale, 0.05 * scale
        m_n = anth.NECK_MASS_FRACTION * mass_b
        m_h = anth.HEAD_MASS_FRACTION * mass_b
        src_g = 'printed formula L_c = (m_n L_n + m_h L_h)/m, L_n 0.10 m, L_h 0.05 m (assumed)'
        big_l0, lc0 = l_n + l_h, (m_n * l_n + m_h * l_h) / (m_n + m_h)
    else:
        src_g = 'de Leva head-neck COM (lumped: L = L_c)'
        big_l0 = lc0 = seg1.l0
    big_l = ps.value('L_m', big_l0, 'm', src_g, 'C7 to C0 (sensor)', derived=True,
                     positive=True)
    lc = ps.value('Lc_m', lc0, 'm', src_g, 'C7 to head-neck COM', derived=True, positive=True)
    return big_l, lc


def _muscles_3d(ps: ParamSet, notes: list[str]) -> tuple[MuscleImpedance, ...]:
    """Read the Table 10 muscle law per axis (Eq. 3.18, form A); append its note to ``notes``."""
    mus = []
    for j in range(3):
        k_a = ps.value(f'k_a{j + 1}', TABLE10['k_a'][j], 'N m/rad', _SRC_T10,
                       'muscle CC spring', nonnegative=True)
        c_m = ps.value(f'c_m{j + 1}', TABLE10['c_m'][j], 'N m s/rad', _SRC_T10,
                       'muscle CC damper', nonnegative=True)
        p = ps.value(f'P{j + 1}', TABLE10['p'][j], 's^2', _SRC_T10, 'I_m / K_b',
                     nonnegative=True)
        mus.append(MuscleImpedance(unit(3, j), k_a, c_m, p))
    muscles = tuple(mus)
    notes.append('muscle law per axis (Eq. 3.18 first line, form A)')
    return muscles
