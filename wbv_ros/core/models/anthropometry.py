# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Anthropometric scaling used by the catalog (thesis Table 12, de Leva 1996, Winter 2009).

All functions take the subject's body mass [kg] and stature [m] and return SI values. The
constants carry their source; see research/thesis_check.md sections 1, 3, 4 and 5 for how the
thesis' (unpublished) anthropometry was reconstructed.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    'DELEVA_HEADNECK_CM_FROM_VERTEX', 'DELEVA_HEADNECK_LENGTH', 'DELEVA_HEADNECK_R',
    'HEAD_MASS_FRACTION', 'HeadNeck1Dof', 'headneck_1dof', 'headneck_3d_inertia',
    'HEADNECK_MASS_FRACTION', 'NECK_MASS_FRACTION', 'SEATED_3D_SUBJECT', 'SEATED_PLANAR_SUBJECT',
    'supine_segments', 'SUPINE_SUBJECT', 'SupineSegments', 'TABLE12_GYRATION', 'TABLE12_LENGTH',
    'TABLE12_MASS', 'TABLE12_PROXIMAL_LA', 'TABLE12_PROXIMAL_LB', 'WINTER_C7_EAR',
    'WINTER_HEADNECK_R_COM'
]

#: Thesis subject means used as catalog defaults (mass [kg], stature [m]).
SEATED_PLANAR_SUBJECT = (78.075, 1.810)   # Table 2, subjects 1-4 (identification set)
SEATED_3D_SUBJECT = (75.182, 1.788)       # Table 8 average
SUPINE_SUBJECT = (81.0, 1.82)             # Sec. 4.2 mean of eight participants

#: Head-neck mass fraction (Dempster and Gaughran 1967; Winter 1979), used by the thesis.
HEADNECK_MASS_FRACTION = 0.081
#: de Leva (1996) male head (+ neck) segment VERT-CERV, mm at the reference stature 1741 mm.
DELEVA_HEADNECK_LENGTH = 242.9 / 1741.0
#: de Leva male head CM position from the vertex, fraction of VERT-CERV.
DELEVA_HEADNECK_CM_FROM_VERTEX = 0.5002
#: de Leva male head radii of gyration about the transverse, sagittal, longitudinal axes.
DELEVA_HEADNECK_R = (0.315, 0.303, 0.261)
#: de Leva head / Dempster neck mass split used for the 2-DOF model (sums to 8.1 %).
HEAD_MASS_FRACTION = 0.0694
NECK_MASS_FRACTION = 0.0116
#: Drillis-Contini C7 -> ear canal (Winter's head-neck COM): (0.936 - 0.818) of stature.
WINTER_C7_EAR = 0.936 - 0.818
WINTER_HEADNECK_R_COM = 0.495

#: Thesis Table 12 (Dempster/Winter via Drillis-Contini): head+neck, torso+arms, pelvis+legs.
TABLE12_MASS = (0.081, 0.455, 0.464)
TABLE12_LENGTH = (0.182, 0.288, 0.53)
TABLE12_PROXIMAL_LA = (None, 0.63, 0.105)
TABLE12_PROXIMAL_LB = (0.118, 0.37, 0.895)
TABLE12_GYRATION = (0.495, 0.496, 0.326)


@dataclass(frozen=True)
class HeadNeck1Dof:
    """
    Lumped head-neck link for the 1-DOF model.

    Attributes
    ----------
    mass : float
        Head-neck mass [kg].
    l0 : float
        C7 to head-neck centre of mass (= C0 in the thesis) [m].
    i_c : float
        Centroidal moment of inertia about the flexion axis [kg m^2].
    """

    mass: float
    l0: float
    i_c: float


def headneck_1dof(body_mass: float, stature: float, dataset: str = 'deleva') -> HeadNeck1Dof:
    """
    Head-neck segment of the 1-DOF model.

    Parameters
    ----------
    body_mass : float
        Body mass [kg].
    stature : float
        Stature [m].
    dataset : {'deleva', 'winter'}
        'deleva': VERT-CERV length scaled by stature, CM 50.02 % from the vertex, r_trans
        31.5 % (78.075 kg, 1.81 m give l0 = 0.1262 m, I_c = 0.0400 kg m^2). 'winter': COM at the
        ear canal, l0 = 0.118 H, I_c = m (0.495 l0)^2.
    """
    mass = HEADNECK_MASS_FRACTION * body_mass
    if dataset == 'deleva':
        seg = DELEVA_HEADNECK_LENGTH * stature
        l0 = (1.0 - DELEVA_HEADNECK_CM_FROM_VERTEX) * seg
        i_c = mass * (DELEVA_HEADNECK_R[0] * seg) ** 2
    elif dataset == 'winter':
        l0 = WINTER_C7_EAR * stature
        i_c = mass * (WINTER_HEADNECK_R_COM * l0) ** 2
    else:
        raise ValueError(dataset)
    return HeadNeck1Dof(mass, l0, i_c)


def headneck_3d_inertia(body_mass: float, stature: float) -> tuple[float, float, float]:
    """De Leva centroidal inertias (transverse, sagittal, longitudinal) [kg m^2]."""
    mass = HEADNECK_MASS_FRACTION * body_mass
    seg = DELEVA_HEADNECK_LENGTH * stature
    r_t, r_s, r_l = DELEVA_HEADNECK_R
    return (mass * (r_t * seg) ** 2, mass * (r_s * seg) ** 2, mass * (r_l * seg) ** 2)


@dataclass(frozen=True)
class SupineSegments:
    """
    Table 12 segments (head+neck, torso+arms, pelvis+legs).

    Attributes
    ----------
    mass : tuple of float
        Segment masses [kg].
    length : tuple of float
        Segment lengths [m].
    inertia : tuple of float
        I = m (rho L)^2 about the segment centre [kg m^2].
    lb1x, la2x, lb2x, la3x : float
        Joint vectors from the segment centres along the body axis x (head -> feet) [m].
    """

    mass: tuple[float, float, float]
    length: tuple[float, float, float]
    inertia: tuple[float, float, float]
    lb1x: float
    la2x: float
    lb2x: float
    la3x: float


def supine_segments(body_mass: float, stature: float, lb1x_reading: str = 'stature'
                    ) -> SupineSegments:
    """
    Thesis Table 12 scaled to a subject.

    Parameters
    ----------
    body_mass : float
        Body mass [kg].
    stature : float
        Stature [m].
    lb1x_reading : {'stature', 'literal'}
        The head's "Lb/L = 0.118" read as a fraction of stature (C7 -> ear canal,
        0.2148 m at 1.82 m; thesis_check recommendation) or literally of the head length
        (0.0391 m).
    """
    mass = tuple(f * body_mass for f in TABLE12_MASS)
    length = tuple(f * stature for f in TABLE12_LENGTH)
    inertia = tuple(m * (r * ln) ** 2 for m, r, ln in zip(mass, TABLE12_GYRATION, length))
    if lb1x_reading == 'stature':
        lb1x = TABLE12_PROXIMAL_LB[0] * stature
    elif lb1x_reading == 'literal':
        lb1x = TABLE12_PROXIMAL_LB[0] * length[0]
    else:
        raise ValueError(lb1x_reading)
    return SupineSegments(
        (mass[0], mass[1], mass[2]), (length[0], length[1], length[2]),
        (inertia[0], inertia[1], inertia[2]), lb1x,
        -0.63 * length[1], 0.37 * length[1], -0.105 * length[2])
