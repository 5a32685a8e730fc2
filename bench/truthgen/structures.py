# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The thesis structures as :class:`~truthgen.mechanics.Mechanism` objects.

Each hidden effect is a physical element (or a change of geometry) of the mechanism.

Parameters come as a *subject sheet*: a plain dict of segment masses, inertias, lengths,
posture angles and passive element values (the catalog's parameter names, which the suite
reads off the catalog as a lab reads an anthropometry table; no model-building code is
shared). Supine bodies move in x (fore-aft, along the body from head to feet), y (lateral)
and z with a pitch angle; the fore-aft and lateral contact and joint values the planar model
lacks come from the thesis' 3-D Table 17 (copied numbers).

Effects (``effects`` dict, all optional):

- ``wobble``: ``{'segment', 'm', 'f_hz', 'zeta'}`` a soft-tissue mass on a vertical
  spring-damper at the segment centre;
- ``board``: ``{'m', 'k_scale', 'c_scale'}`` the contacts act on a litter board (vertical
  DOF) riding on the Table 14 springs (compliant support);
- ``cushion``: ``{'m', 'f_hz', 'zeta'}`` a foam layer with its own mass under torso and pelvis;
- ``incline_deg``: the support plane pitched about y (body and its IMUs inclined; gravity and
  the platform motion project on the body axes);
- ``contact_skew_deg``: the torso and pelvis contacts act along axes turned by this angle in
  the x-z plane (an asymmetric, wedge-shaped contact: couples fore-aft and vertical);
- ``reflex``: ``{'gain', 'delay_s', 'kd'}`` a delayed neuromuscular torque on a joint
  (seated: the neck; supine: the neck's relative pitch), inside the loop;
- ``hill``: ``{'k_se', 'c_ce', 'k_pe', 'i_m'}`` a Hill-type muscle on the (first) neck joint:
  series elastic spring, contractile damper parallel to a parallel elastic spring, muscle
  inertia (seated);
- ``stiffness_scale`` / ``damping_scale``: all passive tissue values scaled (amplitude
  softening is a run-dependent scale).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from truthgen.mechanics import Body, Element, G, Mechanism, Sensor, Vec

#: Thesis Table 17 fore-aft (X) and lateral (Y) contact and translational-joint springs
#: [N/m] and dampers [N s/m] (head, torso, pelvis; TJ-1, TJ-2).
T17_XY = {
    'head': ((21042.4687, 6.23607), (24968.69, 1.87634)),
    'torso': ((13626.3, 230.75564), (8756.3798, 425.6895)),
    'pelvis': ((9147.712, 487.42307), (6041.9735, 319.2810)),
    'tj1': ((31967.1758, 14335.4643), (14553.6, 591.9361)),
    'tj2': ((38485.4276, 273.85106), (22719.85, 66.5209)),
}
#: Thesis Table 14 litter board springs / dampers.
T14 = {'kb': (61269.92, 44843.74, 62264.61), 'cb': (126.77, 361.24, 645.83)}
SEGMENTS = ('head', 'torso', 'pelvis')
SUPINE_SENSORS = {'head': 0, 'sternum': 1, 'pelvis': 2}


def _rot_y(angle: float) -> Vec:
    """Rotation about y by ``angle`` [rad]: x towards +z for positive pitch (z = x sin)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def support_rotation(effects: dict[str, Any]) -> Vec:
    """Support (body) frame -> world rotation (inclined support)."""
    return _rot_y(math.radians(effects.get('incline_deg', 0.0)))


def supine(sheet: dict[str, float], effects: dict[str, Any] | None = None,
           offsets: dict[str, tuple[float, float]] | None = None) -> Mechanism:
    """
    Supine planar three-segment body (head+neck, torso+arms, pelvis+legs) on a support.

    Coordinates per segment ``x, y, z, pitch`` relative to the support; extra ones for the
    effects (``board.z``, ``cushion.z``, ``wobble.z``). ``offsets``: sensor lever arm
    ``{sensor: (along x, above z)}`` [m] in the segment frame.
    """
    fx = effects or {}
    ks = fx.get('stiffness_scale', 1.0)
    cs = fx.get('damping_scale', 1.0)
    coords = [f'{s}.{a}' for s in SEGMENTS for a in ('x', 'y', 'z', 'pitch')]
    if 'board' in fx:
        coords.append('board.z')
    if 'cushion' in fx:
        coords.append('cushion.z')
    if 'wobble' in fx:
        coords.append('wobble.z')
    mech = Mechanism(tuple(coords))
    rot = support_rotation(fx)
    mech.gravity = rot.T @ np.array([0.0, 0.0, -G])
    lb1x, la2x, lb2x, la3x = (sheet[k] for k in ('lb1x_m', 'la2x_m', 'lb2x_m', 'la3x_m'))
    x_ref = [0.0, lb1x - la2x, lb1x - la2x + lb2x - la3x]

    def seg(q: Vec, i: int) -> tuple[Vec, float]:
        b = 4 * i
        return np.array([x_ref[i] + q[b], q[b + 1], q[b + 2]]), q[b + 3]

    def point(q: Vec, i: int, d: Vec) -> Vec:
        c, th = seg(q, i)
        return c + _rot_y(th) @ d            # z of a point at +d_x rises with +pitch

    for i, s in enumerate(SEGMENTS):
        mech.bodies.append(Body(
            s, sheet[f'm{i + 1}_kg'], [sheet[f'i{i + 1}']],
            lambda q, i=i: seg(q, i)[0], lambda q, i=i: np.array([seg(q, i)[1]])))
    iz = {c: mech.index(c) for c in coords}

    def support_z(q: Vec, i: int) -> float:
        if 'board' in fx:
            return q[iz['board.z']]
        if 'cushion' in fx and i > 0:
            return q[iz['cushion.z']]
        return 0.0

    skew = math.radians(fx.get('contact_skew_deg', 0.0))
    for i, s in enumerate(SEGMENTS):
        (kx, cx), (ky, cy) = T17_XY[s]
        kz, cz = sheet[f'k{i + 1}'] * ks, sheet[f'c{i + 1}'] * cs
        ang = skew if i > 0 else 0.0

        def gap(q: Vec, i: int = i, ang: float = ang) -> Vec:
            c, _ = seg(q, i)
            rel = np.array([c[0] - x_ref[i], c[1], c[2] - support_z(q, i)])
            return _rot_y(ang) @ rel
        mech.elements.append(Element(f'contact.{s}', gap, [kx * ks, ky * ks, kz],
                                     [cx * cs, cy * cs, cz]))
    for j, (pa, pb, la, lb) in enumerate(((0, 1, lb1x, la2x), (1, 2, lb2x, la3x)), start=1):
        (tkx, tcx), (tky, tcy) = T17_XY[f'tj{j}']

        def jgap(q: Vec, pa: int = pa, pb: int = pb, la: float = la, lb: float = lb) -> Vec:
            return point(q, pb, np.array([lb, 0.0, 0.0])) - point(q, pa, np.array([la, 0, 0]))
        mech.elements.append(Element(
            f'joint{j}.t', jgap, [tkx * ks, tky * ks, sheet[f'kt{j}'] * ks],
            [tcx * cs, tcy * cs, sheet[f'ct{j}'] * cs]))
        mech.elements.append(Element(
            f'joint{j}.r', lambda q, pa=pa, pb=pb: np.array([q[4 * pb + 3] - q[4 * pa + 3]]),
            [sheet[f'kr{j}'] * ks], [sheet[f'cr{j}'] * cs]))
    if 'board' in fx:
        bd = fx['board']
        mech.bodies.append(Body('board', bd['m'], [],
                                lambda q: np.array([0.0, 0.0, q[iz['board.z']]])))
        kb = sum(T14['kb']) * bd.get('k_scale', 1.0)
        cb = sum(T14['cb']) * bd.get('c_scale', 1.0)
        mech.elements.append(Element('board', lambda q: np.array([q[iz['board.z']]]),
                                     [kb], [cb], passive=False))
    if 'cushion' in fx:
        cu = fx['cushion']
        m_c = cu['m']
        m_on = sheet['m2_kg'] + sheet['m3_kg'] + m_c
        w = 2 * math.pi * cu['f_hz']
        mech.bodies.append(Body('cushion', m_c, [],
                                lambda q: np.array([0.0, 0.0, q[iz['cushion.z']]])))
        mech.elements.append(Element('cushion', lambda q: np.array([q[iz['cushion.z']]]),
                                     [m_on * w * w], [2 * cu['zeta'] * m_on * w],
                                     passive=False))
    if 'wobble' in fx:
        wb = fx['wobble']
        i = SEGMENTS.index(wb['segment'])
        w = 2 * math.pi * wb['f_hz']
        mech.bodies.append(Body('wobble', wb['m'], [],
                                lambda q: np.array([x_ref[i], 0.0, q[iz['wobble.z']]])))
        mech.elements.append(Element(
            'wobble', lambda q, i=i: np.array([q[iz['wobble.z']] - seg(q, i)[0][2]]),
            [wb['m'] * w * w], [2 * wb['zeta'] * wb['m'] * w], passive=False))
    offs = offsets or {}
    for name, i in SUPINE_SENSORS.items():
        ox, oz = offs.get(name, (0.0, 0.0))
        mech.sensors.append(Sensor(
            name, lambda q, i=i, ox=ox, oz=oz: point(q, i, np.array([ox, 0.0, oz])),
            lambda q, i=i: seg(q, i)[1]))
    return mech


def seated_1dof(sheet: dict[str, float], effects: dict[str, Any] | None = None,
                offsets: dict[str, tuple[float, float]] | None = None) -> Mechanism:
    """
    Build the seated head-neck inverted pendulum on C7 (thesis Ch. 2).

    Flexion angle from vertical ``theta0 + q``, lateral flexion about the fore-aft axis; head
    centre of mass (and IMU) at ``l0``; gravity acts on the head. Effects: ``hill``, ``reflex``,
    scales.
    """
    fx = effects or {}
    ks = fx.get('stiffness_scale', 1.0)
    cs = fx.get('damping_scale', 1.0)
    coords = ['headneck.pitch', 'headneck.roll'] + (['muscle.ce'] if 'hill' in fx else [])
    mech = Mechanism(tuple(coords))
    th0 = math.radians(sheet['theta0_deg'])
    l0, m, i_c = sheet['l0_m'], sheet['m_kg'], sheet['i_c']

    def head(q: Vec, extra: float = 0.0, up: float = 0.0) -> Vec:
        th, ph = th0 + q[0], q[1]
        radial = np.array([math.sin(th) * math.cos(ph), math.sin(ph),
                           math.cos(th) * math.cos(ph)])
        tang = np.array([math.cos(th), 0.0, -math.sin(th)])
        return (l0 + up) * radial + extra * tang

    mech.bodies.append(Body('head', m, [i_c, i_c], head, lambda q: np.array([q[0], q[1]])))
    mech.elements.append(Element('neck', lambda q: np.array([q[0], q[1]]),
                                 [sheet['k'] * ks, sheet['k'] * ks],
                                 [sheet['c'] * cs, sheet['c'] * cs]))
    _muscle(mech, fx, 0)
    ox, oz = (offsets or {}).get('head', (0.0, 0.0))
    mech.sensors.append(Sensor('head', lambda q: head(q, ox, oz), lambda q: q[0]))
    return mech


def seated_2dof(sheet: dict[str, float], effects: dict[str, Any] | None = None,
                offsets: dict[str, tuple[float, float]] | None = None) -> Mechanism:
    """
    Build the seated two-link head-neck (thesis Sec. 2.6).

    Neck link C7-C1 (centre of mass at L1/2) and head link (centre of mass and IMU at L2 from the
    head-neck joint), absolute angles from vertical; joint springs on the neck angle and on the
    head-neck relative angle; a lateral flexion of the whole head-neck about C7 (stiffness of the
    neck joint).
    """
    fx = effects or {}
    ks = fx.get('stiffness_scale', 1.0)
    cs = fx.get('damping_scale', 1.0)
    coords = ['neck.pitch', 'head.pitch', 'headneck.roll'] + (
        ['muscle.ce'] if 'hill' in fx else [])
    mech = Mechanism(tuple(coords))
    p10, p20 = math.radians(sheet['theta10_deg']), math.radians(sheet['theta20_deg'])
    l1, l2 = sheet['L1_m'], sheet['L2_m']

    def unit(a: float, ph: float) -> Vec:
        return np.array([math.sin(a) * math.cos(ph), math.sin(ph), math.cos(a) * math.cos(ph)])

    def neck_c(q: Vec) -> Vec:
        return 0.5 * l1 * unit(p10 + q[0], q[2])

    def head_c(q: Vec, extra: float = 0.0, up: float = 0.0) -> Vec:
        a2 = p20 + q[1]
        return (l1 * unit(p10 + q[0], q[2]) + (l2 + up) * unit(a2, q[2])
                + extra * np.array([math.cos(a2), 0.0, -math.sin(a2)]))

    mech.bodies.append(Body('neck', sheet['m1_kg'], [sheet['i1'], sheet['i1']], neck_c,
                            lambda q: np.array([q[0], q[2]])))
    mech.bodies.append(Body('head', sheet['m2_kg'], [sheet['i2'], sheet['i2']], head_c,
                            lambda q: np.array([q[1], q[2]])))
    mech.elements.append(Element('C7', lambda q: np.array([q[0]]), [sheet['k1'] * ks],
                                 [sheet['c1'] * cs]))
    mech.elements.append(Element('C0', lambda q: np.array([q[1] - q[0]]), [sheet['k2'] * ks],
                                 [sheet['c2'] * cs]))
    mech.elements.append(Element('lateral', lambda q: np.array([q[2]]),
                                 [(sheet['k1'] + sheet['k2']) * ks], [sheet['c1'] * cs]))
    _muscle(mech, fx, 0)
    ox, oz = (offsets or {}).get('head', (0.0, 0.0))
    mech.sensors.append(Sensor('head', lambda q: head_c(q, ox, oz), lambda q: q[1]))
    return mech


def _muscle(mech: Mechanism, fx: dict[str, Any], joint: int) -> None:
    """Hill-type muscle on coordinate ``joint``: SE spring to the CE, CE damper || PE."""
    if 'hill' not in fx:
        return
    h = fx['hill']
    ce = mech.index('muscle.ce')
    mech.bodies.append(Body('muscle', 0.0, [h['i_m']], lambda q: np.zeros(3),
                            lambda q: np.array([q[ce]])))
    mech.elements.append(Element('muscle.se', lambda q: np.array([q[joint] - q[ce]]),
                                 [h['k_se']], [0.0], passive=False))
    mech.elements.append(Element('muscle.ce_pe', lambda q: np.array([q[ce]]),
                                 [h['k_pe']], [h['c_ce']], passive=False))


def reflex_feedback(mech: Mechanism, fx: dict[str, Any]) -> tuple[Vec, float] | None:
    """
    Return the reflex's generalised-force gain ``(n, 2n)`` and its delay [s].

    The gain acts on the delayed state ``[q, q']``: torque ``-gain (g - kd g')`` on the neck gap
    ``g``.
    """
    if 'reflex' not in fx:
        return None
    r = fx['reflex']
    n = mech.n
    sel = np.zeros(n)
    if 'headneck.pitch' in mech.coords:
        sel[mech.index('headneck.pitch')] = 1.0
    elif 'neck.pitch' in mech.coords:
        sel[mech.index('neck.pitch')] = 1.0
    else:
        sel[mech.index('torso.pitch')] = 1.0
        sel[mech.index('head.pitch')] = -1.0
    gain = np.zeros((n, 2 * n))
    gain[:, :n] = -r['gain'] * np.outer(sel, sel)
    gain[:, n:] = -r['gain'] * r.get('kd', 0.0) * np.outer(sel, sel)
    return gain, float(r['delay_s'])


BUILDERS = {'supine_planar_rigid': supine, 'supine_planar_litter': supine,
            'seated_headneck_1dof': seated_1dof, 'seated_headneck_2dof': seated_2dof}
