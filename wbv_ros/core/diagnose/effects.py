# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Physical augmentations of a biodynamic model: the elements the diagnosis can add.

Each function takes a :class:`~wbv_ros.core.models.model.BiodynamicModel` and returns a new
one with the element assembled into M, C, K, B and the sensor maps (coordinates stay relative
to the platform, DESIGN.md "Models"), so the result has a state space, modes and a stability
report like any catalog model.

- :func:`add_support_compliance`: the whole modelled body rides on a support mass ``m_b``
  (litter board, cushion, plus any body mass the model does not carry) that sits on a
  spring-damper ``k_s``, ``c_s`` on the platform along one input axis. Body coordinates become
  relative to the board; the board coordinate ``b`` (relative to the platform) is appended.
  From the Lagrangian (absolute velocity of a body point ``v_p + b' e + J r'``):

      [ M      -B_e ] [r'']   [C  0 ] [r']   [K  0 ] [r]   [ B          ]
      [ -B_e^T  m_t ] [b''] + [0 c_s] [b'] + [0 k_s] [b] = [ -m_t e^T   ] u

  with ``B_e`` the model's input column of that axis, ``m_t = m_b + m_body`` and
  ``m_body = B_e^T M^-1 B_e`` (the body mass that translates with the support; exact when the
  rigid translation lies in the coordinates, as for the supine models). Sensors read
  ``u + b'' e + J r''``. At 0 Hz the transmissibility stays 1.
- :func:`add_wobbling_mass`: a soft-tissue mass ``m_w`` on a spring-damper ``k_w``, ``c_w``
  attached at a sensor point along the sensor axis; its reaction force loads the segment.
  The sensor reads the segment, not the wobbling mass.
- :func:`add_partial_support`: a compliant layer (cushion, mattress) with its own mass
  ``m_c`` under *some* of the body's contacts only (the trunk on a cushion, the head on the
  rigid support): those contact elements act between their segment and the layer, the layer
  sits on a spring-damper ``k_s``, ``c_s`` on the platform. Coordinates stay relative to the
  platform; the layer's ``b`` is appended (kinetic energy ``m_c (u + b')^2 / 2``).
- :func:`add_hill_muscle`: a Hill-type muscle (series elastic spring to a contractile
  damper parallel to a parallel elastic spring, small muscle inertia) on a joint coordinate.
- :func:`add_reflex_loop`: a neuromuscular reflex inside the loop: an active joint torque
  ``-(k_r + c_r s) e^(-s T) q_j``, fed back from the joint's own motion with the latency
  ``T`` (stretch reflex, vestibulo-collic loop). Only its delayed part differs from a
  passive spring-damper, so a passive re-fit cannot absorb it; the loop's stability is
  checked on a Pade [4/4] closed loop.
- Delay, sensor lever arm and amplitude softening are catalog options / parameters
  (``delay_s``, ``px*_m``, the stiffness and damping values) and need no new element.
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
from math import factorial

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models.model import BiodynamicModel, MuscleImpedance, Parameter
from wbv_ros.core.models.realization import polynomial_poles

__all__ = ['add_hill_muscle', 'add_partial_support', 'add_reflex_loop', 'add_support_compliance',
           'add_wobbling_mass', 'body_mass_on_axis', 'Contact', 'REFLEX_PADE_ORDER',
           'ReflexLoop', 'reflex_poles']

#: Order of the Pade approximant of the reflex latency in the closed-loop stability check.
REFLEX_PADE_ORDER = 4


def _one_more_dof(a: np.ndarray) -> np.ndarray:
    """Border ``a`` (n, n) by a zero row and column: the matrix of one added coordinate."""
    return np.pad(np.asarray(a, dtype=float), ((0, 1), (0, 1)))


def body_mass_on_axis(model: BiodynamicModel, axis: str = 'platform.z') -> float:
    """
    Mass of the modelled body that translates with the support along ``axis`` [kg].

    ``B_e^T M^-1 B_e`` for the input column ``B_e`` of ``axis``.

    Raises
    ------
    ModelError
        ``axis`` is not an input of the model.
    """
    if axis not in model.input_labels:
        raise ModelError(f'{model.name}: no input {axis!r} (inputs {list(model.input_labels)})')
    be = model.b_input[:, model.input_labels.index(axis)]
    return float(be @ np.linalg.solve(model.mass, be))


def add_support_compliance(model: BiodynamicModel, m_b: float, k_s: float, c_s: float,
                           axis: str = 'platform.z') -> BiodynamicModel:
    """
    Put the model on a compliant support (support mass on a spring-damper along ``axis``).

    Parameters
    ----------
    model : BiodynamicModel
        Model on rigid support (passive: no muscle law).
    m_b : float
        Support mass (board + unmodelled body mass on it) [kg], > 0.
    k_s : float
        Support stiffness [N/m], > 0.
    c_s : float
        Support damping [N s/m], >= 0.
    axis : str
        Platform input axis the support moves along.

    Returns
    -------
    BiodynamicModel
        One more coordinate, ``support.<axis>``; parameters ``support_m_kg``,
        ``support_k``, ``support_c`` recorded with provenance 'diagnosis'.

    Raises
    ------
    ModelError
        Non-physical values, a model with muscle elements or an unknown axis.
    """
    if not (m_b > 0 and k_s > 0 and c_s >= 0):
        raise ModelError(f'support compliance needs m_b > 0, k_s > 0, c_s >= 0 '
                         f'(got {m_b}, {k_s}, {c_s})')
    if model.muscles:
        raise ModelError('support compliance is assembled on passive models only')
    j = model.input_labels.index(axis) if axis in model.input_labels else -1
    if j < 0:
        raise ModelError(f'{model.name}: no input {axis!r}')
    n = model.ndof
    be = model.b_input[:, j]
    m_t = float(m_b) + body_mass_on_axis(model, axis)
    mass = _one_more_dof(model.mass)
    mass[:n, n] = mass[n, :n] = -be
    mass[n, n] = m_t
    damp = _one_more_dof(model.damping)
    damp[n, n] = c_s
    stiff = _one_more_dof(model.stiffness)
    stiff[n, n] = k_s
    b_in = np.vstack([model.b_input, np.zeros((1, model.b_input.shape[1]))])
    b_in[n, j] = -m_t
    s_q = np.hstack([model.s_q, model.s_u[:, j:j + 1]])
    params = dict(model.params)
    src = 'diagnosis: support compliance'
    params['support_m_kg'] = Parameter(float(m_b), 'kg', src, 'support mass')
    params['support_k'] = Parameter(float(k_s), 'N/m', src, 'support stiffness')
    params['support_c'] = Parameter(float(c_s), 'N s/m', src, 'support damping')
    return dataclasses.replace(
        model, params=params, dof_labels=model.dof_labels + (f'support.{axis.split(".")[-1]}',),
        mass=mass, damping=damp, stiffness=stiff, b_input=b_in, s_q=s_q,
        printed_damping=None,
        notes=model.notes + (f'compliant support along {axis}: m_b={m_b:.4g} kg, '
                             f'k_s={k_s:.4g} N/m, c_s={c_s:.4g} N s/m',))


def add_wobbling_mass(model: BiodynamicModel, output: str, m_w: float, k_w: float,
                      c_w: float) -> BiodynamicModel:
    """
    Attach a wobbling (soft-tissue) mass at the sensor point of ``output``.

    Parameters
    ----------
    model : BiodynamicModel
        Base model.
    output : str
        Output label whose sensor point and axis carry the mass, e.g. 'sternum.z'.
    m_w : float
        Wobbling mass [kg], > 0.
    k_w : float
        Attachment stiffness [N/m], > 0.
    c_w : float
        Attachment damping [N s/m], >= 0.

    Returns
    -------
    BiodynamicModel
        One more coordinate ``wobble.<output>``; parameters ``wobble_m_kg``, ``wobble_k``,
        ``wobble_c``.

    Raises
    ------
    ModelError
        Unknown output or non-physical values.
    """
    if output not in model.output_labels:
        raise ModelError(f'{model.name}: no output {output!r}')
    if not (m_w > 0 and k_w > 0 and c_w >= 0):
        raise ModelError(f'wobbling mass needs m_w > 0, k_w > 0, c_w >= 0 '
                         f'(got {m_w}, {k_w}, {c_w})')
    o = model.output_labels.index(output)
    n = model.ndof
    g = np.concatenate([-model.s_q[o], [1.0]])
    mass = _one_more_dof(model.mass)
    mass[n, n] = m_w
    damp = _one_more_dof(model.damping)
    damp += c_w * np.outer(g, g)
    stiff = _one_more_dof(model.stiffness)
    stiff += k_w * np.outer(g, g)
    b_in = np.vstack([model.b_input, -m_w * model.s_u[o:o + 1]])
    s_q = np.hstack([model.s_q, np.zeros((model.s_q.shape[0], 1))])
    muscles = tuple(dataclasses.replace(mu, g=np.concatenate([mu.g, [0.0]]))
                    for mu in model.muscles)
    params = dict(model.params)
    src = 'diagnosis: wobbling mass'
    params['wobble_m_kg'] = Parameter(float(m_w), 'kg', src, f'wobbling mass at {output}')
    params['wobble_k'] = Parameter(float(k_w), 'N/m', src, 'wobbling-mass stiffness')
    params['wobble_c'] = Parameter(float(c_w), 'N s/m', src, 'wobbling-mass damping')
    return dataclasses.replace(
        model, params=params, dof_labels=model.dof_labels + (f'wobble.{output}',),
        mass=mass, damping=damp, stiffness=stiff, b_input=b_in, s_q=s_q, muscles=muscles,
        printed_damping=None,
        notes=model.notes + (f'wobbling mass at {output}: m_w={m_w:.4g} kg, '
                             f'k_w={k_w:.4g} N/m, c_w={c_w:.4g} N s/m',))


def add_hill_muscle(model: BiodynamicModel, joint: int, k_se: float, c_ce: float,
                    k_pe: float, i_m: float) -> BiodynamicModel:
    """
    Add a Hill-type muscle on a joint coordinate: causal, stable, physical phase.

    The series elastic element ``k_se`` connects the joint angle ``q_j`` to the contractile
    element's angle ``xi`` (a new coordinate with a small muscle inertia ``i_m``); the
    contractile damper ``c_ce`` acts on ``xi`` in parallel with the parallel elastic spring
    ``k_pe``. Its joint impedance ``k_se (k_pe + s c_ce + s^2 i_m) / (k_se + k_pe + s c_ce +
    s^2 i_m)`` moves from the series spring of ``k_se`` and ``k_pe`` at 0 Hz to ``k_se`` when
    the contractile element locks: the stiffening with frequency of a real muscle, with the
    phase of a passive network (the thesis jerk form keeps only its |H|).

    Parameters
    ----------
    model : BiodynamicModel
        Passive model.
    joint : int
        Index of the joint coordinate.
    k_se, c_ce, k_pe, i_m : float
        [N m/rad], [N m s/rad], [N m/rad], [kg m^2]; ``k_se > 0``, ``i_m > 0``, the others
        >= 0.

    Raises
    ------
    ModelError
        Non-physical values or an unknown joint.
    """
    if not (k_se > 0 and c_ce >= 0 and k_pe >= 0 and i_m > 0):
        raise ModelError(f'Hill muscle needs k_se > 0, c_ce >= 0, k_pe >= 0, i_m > 0 '
                         f'(got {k_se}, {c_ce}, {k_pe}, {i_m})')
    if model.muscles:
        raise ModelError('a Hill muscle is assembled on passive models only')
    n = model.ndof
    if not 0 <= joint < n:
        raise ModelError(f'{model.name}: no coordinate {joint}')
    g = np.zeros(n + 1)
    g[joint] = 1.0
    g[n] = -1.0
    mass = _one_more_dof(model.mass)
    mass[n, n] = i_m
    damp = _one_more_dof(model.damping)
    damp[n, n] = c_ce
    stiff = _one_more_dof(model.stiffness)
    stiff += k_se * np.outer(g, g)
    stiff[n, n] += k_pe
    b_in = np.vstack([model.b_input, np.zeros((1, model.b_input.shape[1]))])
    s_q = np.hstack([model.s_q, np.zeros((model.s_q.shape[0], 1))])
    params = dict(model.params)
    src = 'diagnosis: Hill-type muscle'
    for name, val, unit, what in (('hill_k_se', k_se, 'N m/rad', 'series elastic element'),
                                  ('hill_c_ce', c_ce, 'N m s/rad', 'contractile damper'),
                                  ('hill_k_pe', k_pe, 'N m/rad', 'parallel elastic element'),
                                  ('hill_i_m', i_m, 'kg m^2', 'muscle inertia')):
        params[name] = Parameter(float(val), unit, src, what)
    return dataclasses.replace(
        model, params=params, dof_labels=model.dof_labels + ('muscle.ce',), mass=mass,
        damping=damp, stiffness=stiff, b_input=b_in, s_q=s_q, printed_damping=None,
        notes=model.notes + (f'Hill muscle on {model.dof_labels[joint]}: k_se={k_se:.4g}, '
                             f'c_ce={c_ce:.4g}, k_pe={k_pe:.4g}, i_m={i_m:.3g}',))


@dataclass(frozen=True)
class Contact:
    """
    One contact element of a model (a spring-damper between a body point and the support).

    Attributes
    ----------
    name : str
        Segment (or parameter) it belongs to, for the notes.
    gap : numpy.ndarray
        (ndof,) the element's gap as a combination of the coordinates (relative to the support).
    k, c : float
        Its stiffness [N/m] and damping [N s/m].
    """

    name: str
    gap: NDArray[np.float64]
    k: float
    c: float


def add_partial_support(model: BiodynamicModel, contacts: Sequence[Contact], m_c: float,
                        k_s: float, c_s: float, axis: str = 'platform.z') -> BiodynamicModel:
    """
    Put some of the body's contacts on a compliant layer with its own mass (a cushion).

    Parameters
    ----------
    model : BiodynamicModel
        Passive model whose ``contacts`` act between body and platform.
    contacts : sequence of Contact
        The contact elements that rest on the layer (the others stay on the platform).
    m_c : float
        Layer mass moving with it [kg], > 0.
    k_s, c_s : float
        Layer stiffness [N/m] (> 0) and damping [N s/m] (>= 0) to the platform.
    axis : str
        Platform input axis the layer moves along.

    Returns
    -------
    BiodynamicModel
        One more coordinate, ``cushion.<axis>``; parameters ``cushion_m_kg``, ``cushion_k``,
        ``cushion_c``.

    Raises
    ------
    ModelError
        Non-physical values, no contact, a model with muscle elements or an unknown axis.
    """
    if not (m_c > 0 and k_s > 0 and c_s >= 0):
        raise ModelError(f'a compliant layer needs m_c > 0, k_s > 0, c_s >= 0 '
                         f'(got {m_c}, {k_s}, {c_s})')
    if not contacts:
        raise ModelError('a compliant layer needs at least one contact on it')
    if model.muscles:
        raise ModelError('a compliant layer is assembled on passive models only')
    if axis not in model.input_labels:
        raise ModelError(f'{model.name}: no input {axis!r}')
    j = model.input_labels.index(axis)
    n = model.ndof
    mass = _one_more_dof(model.mass)
    mass[n, n] = m_c
    damp = _one_more_dof(model.damping)
    stiff = _one_more_dof(model.stiffness)
    for ct in contacts:
        e = np.concatenate([np.asarray(ct.gap, float), [0.0]])
        g = e.copy()
        g[n] = -1.0          # gap to the layer instead of the platform
        stiff += ct.k * (np.outer(g, g) - np.outer(e, e))
        damp += ct.c * (np.outer(g, g) - np.outer(e, e))
    stiff[n, n] += k_s
    damp[n, n] += c_s
    b_in = np.vstack([model.b_input, np.zeros((1, model.b_input.shape[1]))])
    b_in[n, j] = -m_c
    s_q = np.hstack([model.s_q, np.zeros((model.s_q.shape[0], 1))])
    params = dict(model.params)
    src = 'diagnosis: compliant layer under part of the body'
    params['cushion_m_kg'] = Parameter(float(m_c), 'kg', src, 'layer (cushion) mass')
    params['cushion_k'] = Parameter(float(k_s), 'N/m', src, 'layer stiffness')
    params['cushion_c'] = Parameter(float(c_s), 'N s/m', src, 'layer damping')
    on = ', '.join(ct.name for ct in contacts)
    return dataclasses.replace(
        model, params=params, dof_labels=model.dof_labels + (f'cushion.{axis.split(".")[-1]}',),
        mass=mass, damping=damp, stiffness=stiff, b_input=b_in, s_q=s_q, printed_damping=None,
        notes=model.notes + (f'compliant layer under {on} along {axis}: m_c={m_c:.4g} kg, '
                             f'k_s={k_s:.4g} N/m, c_s={c_s:.4g} N s/m',))


@dataclass(frozen=True)
class ReflexLoop(MuscleImpedance):
    """
    Delayed proportional-derivative joint torque of a reflex: ``Z(s) = (k_a + c_m s) e^(-s T)``.

    A :class:`~wbv_ros.core.models.model.MuscleImpedance` with ``p = 0`` and the loop latency
    ``delay_s``; its undelayed part is a passive spring-damper (the catalog's poles of the
    thesis law see only that part, the closed loop's are :func:`reflex_poles`).
    """

    delay_s: float = 0.0

    def z(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """Impedance [N m/rad] at complex frequencies ``s`` [1/s]."""
        out: NDArray[np.complex128] = (self.k_a + self.c_m * s) * np.exp(-s * self.delay_s)
        return out


def _pade_coefficients(delay_s: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Ascending numerator and denominator coefficients of the [n/n] Pade ``e^(-s T)``."""
    q = np.array([factorial(2 * order - k) * factorial(order)
                  / (factorial(2 * order) * factorial(k) * factorial(order - k)) * delay_s ** k
                  for k in range(order + 1)])
    return q * (-1.0) ** np.arange(order + 1), q


def reflex_poles(model: BiodynamicModel, order: int = REFLEX_PADE_ORDER
                 ) -> NDArray[np.complex128]:
    """
    Poles of the closed loop of a model with reflex loops (latency as a Pade [n/n]) [1/s].

    ``det((M s^2 + C s + K) Q(s) + sum g g^T (k_r + c_r s) N(s)) = 0`` with ``N / Q`` the
    Pade approximant of ``e^(-s T)``, one common latency per model (the largest).
    """
    loops = [mu for mu in model.muscles if isinstance(mu, ReflexLoop)]
    delay = max((mu.delay_s for mu in loops), default=0.0)
    num, den = _pade_coefficients(delay, order) if delay > 0 else (np.ones(1), np.ones(1))
    deg = len(den) + 2
    n = model.ndof
    coeffs = [np.zeros((n, n)) for _ in range(deg)]
    for k, qk in enumerate(den):
        coeffs[k] += model.stiffness * qk
        coeffs[k + 1] += model.damping * qk
        coeffs[k + 2] += model.mass * qk
    for mu in loops:
        gg = np.outer(mu.g, mu.g)
        for k, nk in enumerate(num):
            coeffs[k] += gg * mu.k_a * nk
            coeffs[k + 1] += gg * mu.c_m * nk
    return polynomial_poles(coeffs)


def add_reflex_loop(model: BiodynamicModel, joint: int, k_r: float, c_r: float,
                    delay_s: float, static: bool = False) -> BiodynamicModel:
    """
    Add a delayed reflex torque on a joint coordinate (feedback inside the loop).

    Parameters
    ----------
    model : BiodynamicModel
        Passive model.
    joint : int
        Index of the joint coordinate whose own motion the reflex feeds back.
    k_r : float
        Reflex (position) gain [N m/rad], >= 0.
    c_r : float
        Reflex velocity gain [N m s/rad], >= 0.
    delay_s : float
        Loop latency [s], >= 0.
    static : bool
        The model's joint stiffness and damping already hold the reflex's undelayed part
        (its static stiffness is measured with the reflex active): the passive joint is the
        model's minus ``k_r``, ``c_r``, and the reflex adds ``(k_r + c_r s)(e^(-s T) - 1)``.

    Returns
    -------
    BiodynamicModel
        Same coordinates; the loop as a :class:`ReflexLoop` joint impedance; parameters
        ``reflex_k``, ``reflex_c``, ``reflex_delay_s``.

    Raises
    ------
    ModelError
        Non-physical values, an unknown joint, a model with muscle elements, or a closed
        loop that is unstable (a real subject's reflex loop is stable).
    """
    if not (k_r >= 0 and c_r >= 0 and delay_s >= 0):
        raise ModelError(f'a reflex loop needs k_r, c_r, delay >= 0 (got {k_r}, {c_r}, '
                         f'{delay_s})')
    if model.muscles:
        raise ModelError('a reflex loop is assembled on passive models only')
    if not 0 <= joint < model.ndof:
        raise ModelError(f'{model.name}: no coordinate {joint}')
    g = np.zeros(model.ndof)
    g[joint] = 1.0
    loop = ReflexLoop(g, float(k_r), float(c_r), 0.0, float(delay_s))
    if static:
        # the model's joint values are the joint's total (passive + undelayed reflex): only the
        # delay's dynamic part is new, so the re-fitted passive values stay where they are
        stiff = model.stiffness - k_r * np.outer(g, g)
        damp = model.damping - c_r * np.outer(g, g)
        model = dataclasses.replace(model, stiffness=stiff, damping=damp)
    params = dict(model.params)
    src = 'diagnosis: reflex loop'
    for name, val, unit, what in (('reflex_k', k_r, 'N m/rad', 'reflex position gain'),
                                  ('reflex_c', c_r, 'N m s/rad', 'reflex velocity gain'),
                                  ('reflex_delay_s', delay_s, 's', 'reflex loop latency')):
        params[name] = Parameter(float(val), unit, src, what)
    out = dataclasses.replace(
        model, params=params, muscles=(loop,), printed_damping=None,
        notes=model.notes + (f'reflex loop on {model.dof_labels[joint]}: k_r={k_r:.4g}, '
                             f'c_r={c_r:.4g}, T={1e3 * delay_s:.3g} ms',))
    poles = reflex_poles(out)
    if poles.size and float(np.max(poles.real)) >= 0.0:
        raise ModelError(f'reflex loop unstable (pole {poles[np.argmax(poles.real)]:.3g} /s)')
    return out
