# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Building blocks for assembling M, C, K from geometry.

``Assembly`` accumulates the linearised Lagrangian of rigid bodies on a moving platform:
kinetic energy ``1/2 m |v_platform + J_c r'|^2 + 1/2 w^T I w`` gives ``M += m J_c^T J_c +
J_w^T I J_w`` and the inertial forcing ``B -= m J_c^T``; gravity ``m g z_c(r)`` gives
``K += m g Hess(z_c)``; a spring/damper on a deflection ``delta = G r`` gives
``K += G^T k G`` and ``C += G^T c G``. Sensors read ``y = u + J_p r''``.

``ParamSet`` resolves parameter values (defaults with provenance, user overrides, checks) so
every catalog builder records exactly what went into its matrices.
"""

from __future__ import annotations

from collections.abc import Sequence
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models.model import Parameter

__all__ = ['Assembly', 'FloatArray', 'GRAVITY', 'ParamSet', 'planar_point', 'skew', 'unit']

FloatArray = NDArray[np.float64]

#: Standard gravity [m/s^2].
GRAVITY = 9.81


class ParamSet:
    """
    Parameter and option resolution for one build.

    Parameters
    ----------
    overrides : dict, optional
        Values given by the caller (model file, ``--set k=v``); keys are parameter or option
        names. Every key must be consumed by the builder, otherwise ``finish()`` raises.
    """

    def __init__(self, overrides: dict[str, Any] | None = None) -> None:
        self.overrides = dict(overrides or {})
        self.used: set[str] = set()
        self.params: dict[str, Parameter] = {}
        self.options: dict[str, Any] = {}

    def value(self, name: str, default: float, unit: str, source: str, description: str = '',
              derived: bool = False, positive: bool = False, nonnegative: bool = False) -> float:
        """
        Resolve one numeric parameter.

        Raises
        ------
        ModelError
            The value is not a finite number or violates its sign constraint; the message
            names the parameter.
        """
        if name in self.overrides:
            raw = self.overrides[name]
            self.used.add(name)
            source = 'override'
            derived = False
        else:
            raw = default
        if isinstance(raw, bool) or not isinstance(raw, (int, float, np.floating, np.integer)):
            raise ModelError(f'parameter {name!r} must be a number, got {raw!r}')
        val = float(raw)
        if not math.isfinite(val):
            raise ModelError(f'parameter {name!r} must be finite, got {val}')
        if positive and val <= 0.0:
            raise ModelError(f'parameter {name!r} must be positive, got {val} {unit}')
        if nonnegative and val < 0.0:
            raise ModelError(f'parameter {name!r} must be >= 0, got {val} {unit}')
        self.params[name] = Parameter(val, unit, source, description, derived)
        return val

    def option(self, name: str, default: Any, choices: Sequence[Any] | None = None,
               kind: type | None = None) -> Any:
        """
        Resolve one structural option.

        Raises
        ------
        ModelError
            Not one of ``choices`` or not of type ``kind``; the message names the option.
        """
        if name in self.overrides:
            val = self.overrides[name]
            self.used.add(name)
        else:
            val = default
        if kind is bool and not isinstance(val, bool):
            raise ModelError(f'option {name!r} must be true or false, got {val!r}')
        if kind in (int, float) and (isinstance(val, bool)
                                     or not isinstance(val, (int, float))):
            raise ModelError(f'option {name!r} must be a number, got {val!r}')
        if kind is float:
            val = float(val)
            if not math.isfinite(val) or val < 0.0:
                raise ModelError(f'option {name!r} must be finite and >= 0, got {val!r}')
        if choices is not None and val not in choices:
            raise ModelError(f'option {name!r} must be one of {list(choices)}, got {val!r}')
        self.options[name] = val
        return val

    def finish(self) -> None:
        """Refuse overrides that no builder step consumed."""
        unknown = sorted(set(self.overrides) - self.used)
        if unknown:
            raise ModelError(f'unknown parameter or option {unknown[0]!r} '
                             f'(known: {sorted(set(self.params) | set(self.options))})')


class Assembly:
    """
    Accumulator for M, C, K, B and the sensor maps of a linearised multibody model.

    Parameters
    ----------
    dof_labels : sequence of str
        Generalised coordinates (relative to the platform).
    input_labels : sequence of str
        Platform acceleration inputs, e.g. ('platform.x', 'platform.z').
    """

    def __init__(self, dof_labels: Sequence[str], input_labels: Sequence[str]) -> None:
        self.dof_labels = tuple(dof_labels)
        self.input_labels = tuple(input_labels)
        n, m = len(self.dof_labels), len(self.input_labels)
        self.mass = np.zeros((n, n))
        self.stiffness = np.zeros((n, n))
        self.damping = np.zeros((n, n))
        self.b_input = np.zeros((n, m))
        self.sensor_labels: list[str] = []
        self._sq: list[FloatArray] = []
        self._su: list[FloatArray] = []

    @property
    def ndof(self) -> int:
        """Number of coordinates."""
        return len(self.dof_labels)

    def add_body(self, mass: float, jac: ArrayLike, input_map: ArrayLike,
                 inertia: ArrayLike | None = None, jac_rot: ArrayLike | None = None) -> None:
        """
        Add a rigid body.

        Parameters
        ----------
        mass : float
            Mass [kg].
        jac : array_like
            Jacobian of the centre of mass w.r.t. r, shape (d, ndof) (d translational axes).
        input_map : array_like
            Which platform acceleration drives each of the d axes, shape (d, ninputs).
        inertia : array_like, optional
            Rotational inertia (q, q) [kg m^2] for the angular velocity ``w = J_w r'``.
        jac_rot : array_like, optional
            J_w, shape (q, ndof).
        """
        j = np.atleast_2d(np.asarray(jac, dtype=np.float64))
        emap = np.atleast_2d(np.asarray(input_map, dtype=np.float64))
        self.mass += mass * j.T @ j
        self.b_input -= mass * j.T @ emap
        if inertia is not None and jac_rot is not None:
            jr = np.atleast_2d(np.asarray(jac_rot, dtype=np.float64))
            self.mass += jr.T @ np.atleast_2d(np.asarray(inertia, dtype=np.float64)) @ jr

    def add_inertia(self, mat: ArrayLike) -> None:
        """Add a generalised inertia matrix directly (ndof, ndof)."""
        self.mass += np.asarray(mat, dtype=np.float64)

    def add_gravity(self, mass: float, hess_z: ArrayLike, gravity: float = GRAVITY) -> None:
        """``K += m g Hess(z_c)`` (potential m g z_c of a centre of mass)."""
        self.stiffness += mass * gravity * np.asarray(hess_z, dtype=np.float64)

    def add_element(self, grad: ArrayLike, k: ArrayLike, c: ArrayLike) -> None:
        """
        Spring/damper acting on the deflection ``delta = G r``.

        Parameters
        ----------
        grad : array_like
            G, shape (ndof,) for a scalar element or (q, ndof).
        k, c : array_like
            Stiffness and damping, scalar or (q, q) (or a length-q diagonal).
        """
        g = np.atleast_2d(np.asarray(grad, dtype=np.float64))
        self.stiffness += g.T @ _as_square(k, g.shape[0]) @ g
        self.damping += g.T @ _as_square(c, g.shape[0]) @ g

    def add_joint_matrices(self, k: ArrayLike, c: ArrayLike) -> None:
        """Add full joint stiffness and damping matrices on r directly (ndof, ndof)."""
        self.stiffness += np.asarray(k, dtype=np.float64)
        self.damping += np.asarray(c, dtype=np.float64)

    def add_sensor(self, label: str, jac: ArrayLike, input_row: ArrayLike) -> None:
        """
        Absolute acceleration of a body point: ``y = input_row . u + jac . r''``.

        Parameters
        ----------
        label : str
            Channel name, e.g. 'head.z'.
        jac : array_like
            Point Jacobian along the sensor axis, shape (ndof,).
        input_row : array_like
            Platform acceleration seen along the sensor axis, shape (ninputs,).
        """
        self.sensor_labels.append(label)
        self._sq.append(np.asarray(jac, dtype=np.float64).reshape(self.ndof))
        self._su.append(np.asarray(input_row, dtype=np.float64).reshape(len(self.input_labels)))

    @property
    def s_q(self) -> FloatArray:
        """Sensor map on r'' (noutputs, ndof)."""
        return np.array(self._sq).reshape(len(self._sq), self.ndof)

    @property
    def s_u(self) -> FloatArray:
        """Sensor map on u (noutputs, ninputs)."""
        return np.array(self._su).reshape(len(self._su), len(self.input_labels))

    def symmetrize(self) -> None:
        """Remove rounding asymmetry of M, K, C."""
        for attr in ('mass', 'stiffness', 'damping'):
            mat = getattr(self, attr)
            setattr(self, attr, 0.5 * (mat + mat.T))


def _as_square(val: ArrayLike, q: int) -> FloatArray:
    arr = np.asarray(val, dtype=np.float64)
    if arr.ndim == 0:
        return arr * np.eye(q)
    if arr.ndim == 1:
        return np.diag(arr)
    return arr


def unit(n: int, i: int) -> FloatArray:
    """Return the i-th unit vector of length n."""
    out = np.zeros(n)
    out[i] = 1.0
    return out


def planar_point(phi: Sequence[float], lengths: Sequence[float], link: int, dist: float
                 ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """
    Point on a planar chain with absolute link angles measured from the vertical.

    ``x = sum_{j<i} L_j sin(phi_j) + d sin(phi_i)``, ``z = sum_{j<i} L_j cos(phi_j) +
    d cos(phi_i)`` (thesis Eqs. A.2, 2.29-2.31).

    Parameters
    ----------
    phi : sequence of float
        Link angles at the posture [rad] (positive = forward lean).
    lengths : sequence of float
        Full link lengths [m].
    link : int
        Link carrying the point.
    dist : float
        Distance of the point from the link's proximal joint [m].

    Returns
    -------
    (jx, jz, hess_z) : tuple of numpy.ndarray
        Jacobian rows of x and z w.r.t. the angle perturbations, and the Hessian of z.
    """
    n = len(phi)
    jx = np.zeros(n)
    jz = np.zeros(n)
    hz = np.zeros((n, n))
    for j in range(link + 1):
        arm = lengths[j] if j < link else dist
        jx[j] = arm * math.cos(phi[j])
        jz[j] = -arm * math.sin(phi[j])
        hz[j, j] = -arm * math.cos(phi[j])
    return jx, jz, hz


def skew(v: ArrayLike) -> FloatArray:
    """Cross-product matrix [v]x, so that [v]x w = v x w."""
    x, y, z = np.asarray(v, dtype=np.float64)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
