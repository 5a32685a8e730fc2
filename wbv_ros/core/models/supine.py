# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Supine three-segment models of the thesis: planar 6-DOF (Sec. 4.3) and 3D 18-DOF (Sec. 5.5).

Segments head+neck, torso+arms, pelvis+legs (Table 12), body axis x from head to feet, z up.
Coordinates are displacements relative to the platform; contact springs/dampers act between
each segment centre and the platform (rigid support) or through the litter (series springs,
lumped as k_eq = mu^k k, c_eq = mu^c c, Eq. 4.26/5.32; the planar model also offers the
litter as a board mass in series, option ``litter_form: series``). Joint elements act on
the gap between the two joint points of adjacent segments and on their relative rotation.
K and C are assembled from these joint Jacobians (the printed Eqs. 4.18/4.19 and Appendix C
carry typos: research/thesis_check.md sections 4 and 6). The pre-load terms of Appendix C are
not used (physical linearisation with coincident joint points).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import anthropometry as anth
from wbv_ros.core.models.elements import Assembly, ParamSet, skew, unit
from wbv_ros.core.models.model import BiodynamicModel

__all__ = [
    'build_3d', 'build_planar', 'LITTER_BOARD_KG', 'TABLE13', 'TABLE14', 'TABLE15_PRINTED',
    'TABLE17', 'TABLE18'
]

#: Table 13: contact k/c per segment, joint elements (rotational r, translational t).
TABLE13 = {
    'k1': 55448.23, 'k2': 207185.39, 'k3': 242609.46,
    'c1': 172.94467, 'c2': 3449.5632, 'c3': 2155.1538,
    'kr1': 3132.58, 'kt1': 7578.2373, 'kr2': 540962.6422, 'kt2': 10195.0095,
    'cr1': 0.001058910, 'ct1': 147.39050, 'cr2': 48681.06650, 'ct2': 183.7761,
}
#: Table 14: litter-board springs [N/m] and dampers [N s/m].
TABLE14 = {'kb1': 61269.92, 'kb2': 44843.74, 'kb3': 62264.61,
           'cb1': 126.77, 'cb2': 361.24, 'cb3': 645.83}
#: Table 15 as printed (its mu^k and mu^c rows are swapped against Table 14).
TABLE15_PRINTED = {'mu_k1': 0.423, 'mu_k2': 0.0948, 'mu_k3': 0.2306,
                   'mu_c1': 0.5249, 'mu_c2': 0.1779, 'mu_c3': 0.2042}

#: Table 17 (3D): per axis (X, Y, Z) spring and damper of head, torso, pelvis contacts, the
#: rotational joints RJ-1/2 (axis = rotation axis) and translational joints TJ-1/2.
TABLE17 = {
    'head': ((21042.4687, 6.23607), (24968.69, 1.87634), (109881.9, 118.37436)),
    'torso': ((13626.3, 230.75564), (8756.3798, 425.6895), (83841.2631, 3574.1421)),
    'pelvis': ((9147.712, 487.42307), (6041.9735, 319.2810), (107865.1404, 0.15572)),
    'rj1': ((50005.3407, 1.0), (772.99260, 11.0276), (48964.02044, 2140.48901)),
    'rj2': ((50005.6369, 1.0), (18832.4420, 278.9596), (49596.62756, 4992.05973)),
    'tj1': ((31967.1758, 14335.4643), (14553.6, 591.9361), (122987.7866, 8.06080)),
    'tj2': ((38485.4276, 273.85106), (22719.85, 66.5209), (68341.0267, 46061.6181)),
}
#: Table 18 (3D litter): (mu^k, mu^c) per segment and axis.
TABLE18 = {
    1: ((0.999999, 0.00061), (0.856369, 0.48493), (0.392676, 0.9895818)),
    2: ((1.0, 0.69365), (0.83798, 0.79235), (0.00001, 0.136749)),
    3: ((0.531199, 0.94016), (1.0, 0.52112), (0.61578, 0.14479)),
}

#: Litter board mass [kg] of the series litter form. The thesis gives no board mass; assumed:
#: a rigid stretcher / spine board of the kind used in its litter experiments (6-10 kg).
LITTER_BOARD_KG = 8.0

_SRC_BOARD = 'assumption: rigid stretcher board 6-10 kg (no value in Wang 2012)'
_SRC13 = 'Wang 2012 Table 13'
_SRC14 = 'Wang 2012 Table 14'
_SRC17 = 'Wang 2012 Table 17'
_SEGMENTS = ('head', 'torso', 'pelvis')
_SENSORS = ('head', 'sternum', 'pelvis')
_AXES = 'xyz'


def _check_posture(subject: dict[str, Any]) -> None:
    if subject['posture'] not in ('supine',):
        raise ModelError(f"posture {subject['posture']!r} is not available for a supine model "
                         "(use 'supine')")


def _geometry(ps: ParamSet, subject: dict[str, Any]) -> dict[str, float]:
    reading = ps.option('lb1x_reading', 'stature', choices=('stature', 'literal'))
    seg = anth.supine_segments(subject['mass_kg'], subject['height_m'], reading)
    src = 'Wang 2012 Table 12 scaled to subject'
    geo: dict[str, float] = {}
    for i in range(3):
        geo[f'm{i + 1}'] = ps.value(f'm{i + 1}_kg', seg.mass[i], 'kg', src,
                                    f'{_SEGMENTS[i]} mass', derived=True, positive=True)
        geo[f'I{i + 1}'] = ps.value(f'i{i + 1}', seg.inertia[i], 'kg m^2', src,
                                    f'{_SEGMENTS[i]} inertia m (rho L)^2', derived=True,
                                    positive=True)
    lb_src = src + f" (Lb1x read as 0.118 x {'stature' if reading == 'stature' else 'L1'})"
    geo['lb1x'] = ps.value('lb1x_m', seg.lb1x, 'm', lb_src, 'head centre to joint 1',
                           derived=True)
    geo['la2x'] = ps.value('la2x_m', seg.la2x, 'm', src, 'torso centre to joint 1',
                           derived=True)
    geo['lb2x'] = ps.value('lb2x_m', seg.lb2x, 'm', src, 'torso centre to joint 2',
                           derived=True)
    geo['la3x'] = ps.value('la3x_m', seg.la3x, 'm', src, 'pelvis centre to joint 2',
                           derived=True)
    for i in range(3):
        geo[f'px{i + 1}'] = ps.value(f'px{i + 1}_m', 0.0, 'm',
                                     'nominal: sensor at the segment centre (no lever arm)',
                                     f'{_SENSORS[i]} sensor offset along x')
    return geo


def build_planar(name: str, family: str, subject: dict[str, Any], ps: ParamSet,
                 litter: bool) -> BiodynamicModel:
    """
    Planar supine 6-DOF model (Eqs. 4.3-4.26).

    Coordinates [z1, z2, z3, theta1, theta2, theta3] relative to the platform. Options:
    ``lb1x_reading`` ('stature' default), ``litter_mu`` 'table14' (mu from Table 14, i.e.
    Table 15 with its rows swapped; default) or 'table15_printed', ``delay_s``,
    ``pade_order``. On the litter, ``litter_form`` 'lumped' (default: the thesis'
    mu-softened contacts, Eq. 4.26) or 'series': the contacts act between each segment and a
    litter board mass ``mb_kg`` (coordinate ``board.z`` relative to the platform, vertical
    translation only) that rides on the Table 14 springs and dampers in parallel, a real
    extra degree of freedom (``litter_mu`` is then not used).
    """
    _check_posture(subject)
    delay = ps.option('delay_s', 0.0, kind=float)
    order = ps.option('pade_order', 4, choices=tuple(range(1, 11)))
    geo = _geometry(ps, subject)
    par = _planar_params(ps)
    mu_k = [1.0, 1.0, 1.0]
    mu_c = [1.0, 1.0, 1.0]
    notes = [f"rigid-support K, C assembled from joint Jacobians; "
             f"lb1x_reading={ps.options['lb1x_reading']}"]
    form = ps.option('litter_form', 'lumped', choices=('lumped', 'series')) if litter \
        else 'lumped'
    if form == 'lumped' and 'litter_form' not in ps.overrides:
        ps.options.pop('litter_form', None)     # the default form: model files stay as they were
    board: tuple[float, float, float] | None = None
    if litter and form == 'series':
        board = _series_board(ps, notes)
    elif litter:
        _lumped_litter_mu(ps, par, mu_k, mu_c, notes)
    asm = _planar_assembly(geo, par, mu_k, mu_c, board)
    ps.finish()
    return BiodynamicModel(
        name, family, dict(subject), ps.params, ps.options, asm.dof_labels, asm.mass,
        asm.damping, asm.stiffness, asm.b_input, asm.s_q, asm.s_u, asm.input_labels,
        tuple(asm.sensor_labels), (), delay, order, tuple(notes))


def _planar_params(ps: ParamSet) -> dict[str, float]:
    """Read the Table 13 contact and joint springs/dampers (SI units, rad for rotations)."""
    par = {}
    for key, val in TABLE13.items():
        rot_el = key[1] == 'r'
        unit_k = ('N m/rad' if rot_el else 'N/m') if key[0] == 'k' else (
            'N m s/rad' if rot_el else 'N s/m')
        what = {'r': 'rotational joint', 't': 'translational joint'}.get(key[1], 'contact')
        par[key] = ps.value(key, val, unit_k, _SRC13, what, nonnegative=True)
    return par


def _series_board(ps: ParamSet, notes: list[str]) -> tuple[float, float, float]:
    """
    Read the series litter board: mass [kg], summed springs [N/m] and dampers [N s/m].

    Appends the model note describing the series form to ``notes``.
    """
    kb_sum, cb_sum = 0.0, 0.0
    for i in range(3):
        kb_sum += ps.value(f'kb{i + 1}', TABLE14[f'kb{i + 1}'], 'N/m', _SRC14,
                           'litter spring', positive=True)
        cb_sum += ps.value(f'cb{i + 1}', TABLE14[f'cb{i + 1}'], 'N s/m', _SRC14,
                           'litter damper', positive=True)
    m_board = ps.value('mb_kg', LITTER_BOARD_KG, 'kg', _SRC_BOARD, 'litter board mass',
                       positive=True)
    notes.append('litter in series: contacts k_i, c_i act between each segment and a '
                 'board mass (vertical translation), the board rides on the Table 14 '
                 f'springs/dampers in parallel (sum k_b = {kb_sum:.4g} N/m, sum c_b = '
                 f'{cb_sum:.4g} N s/m); board mass {m_board:.3g} kg')
    return m_board, kb_sum, cb_sum


def _lumped_litter_mu(ps: ParamSet, par: dict[str, float], mu_k: list[float],
                      mu_c: list[float], notes: list[str]) -> None:
    """Fill the lumped litter softening factors mu^k, mu^c [1] in place (Eq. 4.26)."""
    mode = ps.option('litter_mu', 'table14', choices=('table14', 'table15_printed'))
    if mode == 'table14':
        for i in range(3):
            kb = ps.value(f'kb{i + 1}', TABLE14[f'kb{i + 1}'], 'N/m', _SRC14,
                          'litter spring', positive=True)
            cb = ps.value(f'cb{i + 1}', TABLE14[f'cb{i + 1}'], 'N s/m', _SRC14,
                          'litter damper', positive=True)
            mu_k[i] = kb / (par[f'k{i + 1}'] + kb)
            mu_c[i] = cb / (par[f'c{i + 1}'] + cb)
        notes.append('litter mu from Table 14 (k_b/(k+k_b), c_b/(c+c_b)) = Table 15 rows '
                     'swapped')
    else:
        for i in range(3):
            mu_k[i] = ps.value(f'mu_k{i + 1}', TABLE15_PRINTED[f'mu_k{i + 1}'], '1',
                               'Wang 2012 Table 15 as printed', 'spring softening',
                               positive=True)
            mu_c[i] = ps.value(f'mu_c{i + 1}', TABLE15_PRINTED[f'mu_c{i + 1}'], '1',
                               'Wang 2012 Table 15 as printed', 'damper softening',
                               positive=True)
        notes.append('litter mu from Table 15 as printed (rows swapped against Table 14: '
                     'does not reproduce the experiment)')


def _planar_assembly(geo: dict[str, float], par: dict[str, float], mu_k: list[float],
                     mu_c: list[float], board: tuple[float, float, float] | None
                     ) -> Assembly:
    """
    Assemble M, C, K, the input and the sensors of the planar model.

    ``board`` is (mass [kg], sum k_b [N/m], sum c_b [N s/m]) of the series litter board, or
    None for rigid support or the lumped litter.
    """
    series = board is not None
    dofs: tuple[str, ...] = ('head.z', 'torso.z', 'pelvis.z', 'head.pitch', 'torso.pitch',
                             'pelvis.pitch')
    if series:
        dofs = dofs + ('board.z',)
    ndof = len(dofs)
    asm = Assembly(dofs, ('platform.z',))
    e = [unit(ndof, i) for i in range(ndof)]
    for i in range(3):
        asm.add_body(geo[f'm{i + 1}'], e[i], [[1.0]])
        asm.add_inertia(geo[f'I{i + 1}'] * np.outer(e[3 + i], e[3 + i]))
        gap = e[i] - e[6] if series else e[i]
        asm.add_element(gap, mu_k[i] * par[f'k{i + 1}'], mu_c[i] * par[f'c{i + 1}'])
    if board is not None:
        m_board, kb_sum, cb_sum = board
        asm.add_body(m_board, e[6], [[1.0]])
        asm.add_element(e[6], kb_sum, cb_sum)
    g1 = e[1] - e[0] + geo['la2x'] * e[4] - geo['lb1x'] * e[3]
    g2 = e[2] - e[1] + geo['la3x'] * e[5] - geo['lb2x'] * e[4]
    asm.add_element(g1, par['kt1'], par['ct1'])
    asm.add_element(g2, par['kt2'], par['ct2'])
    asm.add_element(e[4] - e[3], par['kr1'], par['cr1'])
    asm.add_element(e[5] - e[4], par['kr2'], par['cr2'])
    for i, lab in enumerate(_SENSORS):
        asm.add_sensor(f'{lab}.z', e[i] + geo[f'px{i + 1}'] * e[3 + i], [1.0])
    return asm


def build_3d(name: str, family: str, subject: dict[str, Any], ps: ParamSet,
             litter: bool) -> BiodynamicModel:
    """
    3D supine 18-DOF model (Sec. 5.5, Tables 17/18), physical linearisation (no pre-load).

    Per segment [x, y, z, theta_x, theta_y, theta_z]; joint vectors along x (Table 12);
    contact springs at the centres. The whole-body roll about the long axis is unrestrained
    in the thesis (zero-frequency mode); it is removed by the option ``roll_support``
    (torsional support of each segment about x, default 'none' = eliminate the uncontrollable
    and unobservable common-roll coordinate, or a value [N m/rad]).
    """
    _check_posture(subject)
    delay = ps.option('delay_s', 0.0, kind=float)
    order = ps.option('pade_order', 4, choices=tuple(range(1, 11)))
    roll = ps.option('roll_support_nm_per_rad', 0.0, kind=float)
    geo = _geometry(ps, subject)
    contact_k, contact_c = _contacts_3d(ps)
    joint = _joints_3d(ps)
    mu_k, mu_c = _litter_mu_3d(ps, litter)
    asm = _assembly_3d(geo, mu_k * contact_k, mu_c * contact_c, joint, roll)
    notes = ['physical linearisation (no Appendix C pre-load terms); Table 18 as printed']
    mass, stiff, damp, b_in, s_q = asm.mass, asm.stiffness, asm.damping, asm.b_input, asm.s_q
    dofs = asm.dof_labels
    if roll == 0.0:
        reduced = _drop_common_roll(mass, stiff, damp, b_in, s_q)
        if reduced is not None:
            mass, stiff, damp, b_in, s_q = reduced
            dofs = tuple(f'reduced.{i}' for i in range(17))
            notes.append('unrestrained whole-body roll eliminated (mass-orthogonal complement)')
    ps.finish()
    return BiodynamicModel(
        name, family, dict(subject), ps.params, ps.options, dofs, 0.5 * (mass + mass.T),
        0.5 * (damp + damp.T), 0.5 * (stiff + stiff.T), b_in, s_q, asm.s_u, asm.input_labels,
        tuple(asm.sensor_labels), (), delay, order, tuple(notes))


def _contacts_3d(ps: ParamSet) -> tuple[np.ndarray, np.ndarray]:
    """Read the Table 17 contacts: (segment, axis) springs [N/m] and dampers [N s/m]."""
    contact_k = np.zeros((3, 3))
    contact_c = np.zeros((3, 3))
    for s_i, seg in enumerate(_SEGMENTS):
        for a_i, ax in enumerate(_AXES):
            kv, cv = TABLE17[seg][a_i]
            contact_k[s_i, a_i] = ps.value(f'k{ax}{s_i + 1}', kv, 'N/m', _SRC17,
                                           f'{seg} contact', nonnegative=True)
            contact_c[s_i, a_i] = ps.value(f'c{ax}{s_i + 1}', cv, 'N s/m', _SRC17,
                                           f'{seg} contact', nonnegative=True)
    return contact_k, contact_c


def _joints_3d(ps: ParamSet) -> dict[str, np.ndarray]:
    """Read the Table 17 joints: per-axis k/c of RJ-1/2 (rad) and TJ-1/2 (m), keyed 'kr1'."""
    joint: dict[str, np.ndarray] = {}
    for kind, unit_k, unit_c in (('r', 'N m/rad', 'N m s/rad'), ('t', 'N/m', 'N s/m')):
        for n in (1, 2):
            kk = np.zeros(3)
            cc = np.zeros(3)
            for a_i, ax in enumerate(_AXES):
                kv, cv = TABLE17[f'{kind}j{n}'][a_i]
                kk[a_i] = ps.value(f'k{kind}{ax}{n}', kv, unit_k, _SRC17, 'joint',
                                   nonnegative=True)
                cc[a_i] = ps.value(f'c{kind}{ax}{n}', cv, unit_c, _SRC17, 'joint',
                                   nonnegative=True)
            joint[f'k{kind}{n}'] = kk
            joint[f'c{kind}{n}'] = cc
    return joint


def _litter_mu_3d(ps: ParamSet, litter: bool) -> tuple[np.ndarray, np.ndarray]:
    """Read the Table 18 softening factors mu^k, mu^c [1] per (segment, axis); ones if rigid."""
    mu_k = np.ones((3, 3))
    mu_c = np.ones((3, 3))
    if litter:
        for s_i in range(3):
            for a_i, ax in enumerate(_AXES):
                mk, mc = TABLE18[s_i + 1][a_i]
                mu_k[s_i, a_i] = ps.value(f'mu_k{ax}{s_i + 1}', mk, '1', 'Wang 2012 Table 18',
                                          'litter spring softening', positive=True)
                mu_c[s_i, a_i] = ps.value(f'mu_c{ax}{s_i + 1}', mc, '1', 'Wang 2012 Table 18',
                                          'litter damper softening', positive=True)
    return mu_k, mu_c


def _tr(s_i: int) -> np.ndarray:
    """Select the translations (3, 18) of segment ``s_i``."""
    out = np.zeros((3, 18))
    out[:, 6 * s_i:6 * s_i + 3] = np.eye(3)
    return out


def _rot(s_i: int) -> np.ndarray:
    """Select the rotations (3, 18) of segment ``s_i``."""
    out = np.zeros((3, 18))
    out[:, 6 * s_i + 3:6 * s_i + 6] = np.eye(3)
    return out


def _point(s_i: int, vec: np.ndarray) -> np.ndarray:
    """Return the Jacobian (3, 18) of the point at ``vec`` [m] from the centre of ``s_i``."""
    # F + R(theta) L  ~  F + theta x L = F - [L]x theta
    jac: np.ndarray = _tr(s_i) - skew(vec) @ _rot(s_i)
    return jac


def _assembly_3d(geo: dict[str, float], contact_k: np.ndarray, contact_c: np.ndarray,
                 joint: dict[str, np.ndarray], roll: float) -> Assembly:
    """
    Assemble M, C, K, the inputs and the sensors of the 3D model.

    ``contact_k``/``contact_c`` are the (litter-softened) contacts per (segment, axis) [N/m,
    N s/m]; ``roll`` the torsional support about x [N m/rad] (0: none).
    """
    labels = []
    for seg in _SEGMENTS:
        labels += [f'{seg}.{ax}' for ax in _AXES] + [f'{seg}.r{ax}' for ax in _AXES]
    asm = Assembly(tuple(labels), ('platform.x', 'platform.y', 'platform.z'))
    seg_i = [geo['I1'], geo['I2'], geo['I3']]
    for s_i in range(3):
        asm.add_body(geo[f'm{s_i + 1}'], _tr(s_i), np.eye(3))
        asm.add_inertia(_rot(s_i).T @ (seg_i[s_i] * np.eye(3)) @ _rot(s_i))
        asm.add_element(_tr(s_i), contact_k[s_i], contact_c[s_i])
        if roll > 0.0:
            asm.add_element(_rot(s_i)[0], roll, 0.0)
    lvec = {k: np.array([geo[k], 0.0, 0.0]) for k in ('lb1x', 'la2x', 'lb2x', 'la3x')}
    gap1 = _point(1, lvec['la2x']) - _point(0, lvec['lb1x'])
    gap2 = _point(2, lvec['la3x']) - _point(1, lvec['lb2x'])
    asm.add_element(gap1, joint['kt1'], joint['ct1'])
    asm.add_element(gap2, joint['kt2'], joint['ct2'])
    asm.add_element(_rot(1) - _rot(0), joint['kr1'], joint['cr1'])
    asm.add_element(_rot(2) - _rot(1), joint['kr2'], joint['cr2'])
    for s_i, lab in enumerate(_SENSORS):
        pvec = np.array([geo[f'px{s_i + 1}'], 0.0, 0.0])
        jac = _point(s_i, pvec)
        for a_i, ax in enumerate(_AXES):
            asm.add_sensor(f'{lab}.{ax}', jac[a_i], unit(3, a_i))
    return asm


def _drop_common_roll(mass: np.ndarray, stiff: np.ndarray, damp: np.ndarray,
                      b_in: np.ndarray, s_q: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                 np.ndarray] | None:
    """
    Eliminate the common roll coordinate (mass-orthogonal complement, 17 DOF).

    Returns the reduced (M, K, C, B, Sq), or None when K, C, B or Sq do see the roll.
    """
    # common roll: theta_x of all three segments together; K, C, B, Sq do not see it
    phi = np.zeros(18)
    for s_i in range(3):
        phi[6 * s_i + 3] = 1.0
    resid = max(np.abs(stiff @ phi).max(), np.abs(damp @ phi).max(),
                np.abs(s_q @ phi).max(), np.abs(b_in.T @ phi).max())
    if not resid < 1e-9 * max(1.0, np.abs(stiff).max()):     # NaN: keep the full model
        return None
    basis = _complement(mass, phi)
    return (basis.T @ mass @ basis, basis.T @ stiff @ basis, basis.T @ damp @ basis,
            basis.T @ b_in, s_q @ basis)


def _complement(mass: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Basis (n, n-1) of the M-orthogonal complement of phi."""
    mphi = mass @ phi
    _, _, vt = np.linalg.svd(mphi[None, :])
    return vt[1:].T
