# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Lagrangian mechanics of the truth generator, written from the energies (no product code).

A :class:`Mechanism` is a set of rigid bodies whose positions (in the support frame) and
pitch angles are *nonlinear* functions of generalised coordinates ``q`` (perturbations about
the posture, ``q = 0``), elements whose stored energy is ``1/2 sum_j k_j g_j(q)^2`` and
dissipation ``1/2 sum_j c_j (dg_j/dt)^2``, and gravity. The equations of motion about
``q = 0`` follow from Lagrange's equations with the support accelerating by ``a_s(t)``:

    M q'' + C q' + K q = -sum_i m_i J_i^T a_s + Q(t)

with ``M = sum m_i J_i^T J_i + I_i a_i^T a_i`` (``J_i = dp_i/dq``, ``a_i = dphi_i/dq``, central
differences of the nonlinear kinematics), ``K`` the Hessian of the potential (springs and
gravity, central second differences: the geometric stiffness of gravity on an inclined link
comes out of it), ``C = sum c_j G_j^T G_j``. Springs carry no pre-load at the posture (the
physical linearisation of the thesis).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
import scipy.linalg
import scipy.signal

Vec = NDArray[np.float64]
G = 9.80665
_H1 = 1e-6      # step of first derivatives [m or rad]
_H2 = 1e-4      # step of second derivatives


@dataclass
class Body:
    """A rigid body: mass [kg], inertias about its centre [kg m^2] per rotation angle."""

    name: str
    mass: float
    inertia: Sequence[float]
    position: Callable[[Vec], Vec]          # q -> (3,) centre in the support frame [m]
    angle: Callable[[Vec], Vec] | None = None   # q -> rotation angles [rad], one per inertia


@dataclass
class Element:
    """Spring-damper on a gap ``g(q)`` (vector, components with their own k and c)."""

    name: str
    gap: Callable[[Vec], Vec]
    k: Sequence[float]
    c: Sequence[float]
    passive: bool = True      # a passive tissue element (perturbed / softened by the suite)


@dataclass
class Sensor:
    """A body IMU: the point it sits on and the pitch angle of its segment."""

    name: str
    point: Callable[[Vec], Vec]
    angle: Callable[[Vec], float] | None = None


@dataclass
class Mechanism:
    """Coordinates, bodies, elements, sensors; gravity along -z of the world."""

    coords: tuple[str, ...]
    bodies: list[Body] = field(default_factory=list)
    elements: list[Element] = field(default_factory=list)
    sensors: list[Sensor] = field(default_factory=list)
    #: gravity vector in the support frame [m/s^2] (inclined support: rotated)
    gravity: Vec = field(default_factory=lambda: np.array([0.0, 0.0, -G]))

    @property
    def n(self) -> int:
        """Number of coordinates."""
        return len(self.coords)

    def index(self, name: str) -> int:
        """Index of a coordinate."""
        return self.coords.index(name)

    # -------------------------------------------------------------- derivatives
    def _jac(self, fun: Callable[[Vec], Vec | float]) -> Vec:
        n = self.n
        cols = []
        for j in range(n):
            e = np.zeros(n)
            e[j] = _H1
            cols.append((np.atleast_1d(fun(e)) - np.atleast_1d(fun(-e))) / (2 * _H1))
        return np.column_stack(cols)

    def potential(self, q: Vec) -> float:
        """Potential energy [J] (springs without pre-load, gravity)."""
        v = 0.0
        for el in self.elements:
            g = np.atleast_1d(el.gap(q))
            v += 0.5 * float(np.sum(np.asarray(el.k) * g * g))
        for b in self.bodies:
            v -= b.mass * float(self.gravity @ b.position(q))
        return v

    def _hessian(self, fun: Callable[[Vec], float]) -> Vec:
        n = self.n
        h = np.zeros((n, n))
        for i in range(n):
            for j in range(i, n):
                ei = np.zeros(n)
                ej = np.zeros(n)
                ei[i] = _H2
                ej[j] = _H2
                val = (fun(ei + ej) - fun(ei - ej) - fun(ej - ei) + fun(-ei - ej)) / (
                    4 * _H2 * _H2)
                h[i, j] = h[j, i] = val
        return h

    def matrices(self) -> tuple[Vec, Vec, Vec, Vec]:
        """
        Linearise ``(M, C, K, B)`` about ``q = 0``.

        ``B`` (n, 3) maps the support acceleration (support frame) to generalised forces.
        """
        n = self.n
        m = np.zeros((n, n))
        b = np.zeros((n, 3))
        for body in self.bodies:
            jac = self._jac(body.position)
            m += body.mass * jac.T @ jac
            b -= body.mass * jac.T
            if body.angle is not None:
                a = self._jac(body.angle)                     # (k, n)
                m += a.T @ (np.asarray(body.inertia, float)[:, None] * a)
        c = np.zeros((n, n))
        for el in self.elements:
            gj = self._jac(el.gap)
            c += gj.T @ (np.asarray(el.c, float)[:, None] * gj)
        # springs: exact Gauss-Newton part (no pre-load) + gravity Hessian
        k = np.zeros((n, n))
        for el in self.elements:
            gj = self._jac(el.gap)
            k += gj.T @ (np.asarray(el.k, float)[:, None] * gj)
        grav = self._hessian(lambda q: -sum(bd.mass * float(self.gravity @ bd.position(q))
                                            for bd in self.bodies))
        k += grav
        return m, 0.5 * (c + c.T), 0.5 * (k + k.T), b

    def sensor_maps(self) -> dict[str, tuple[Vec, Vec]]:
        """Per sensor: (J (3, n) of its point, a (n,) of its pitch angle)."""
        out = {}
        for s in self.sensors:
            jac = self._jac(s.point)
            ang = self._jac(lambda q, f=s.angle: np.array([f(q)]))[0] if s.angle \
                else np.zeros(self.n)
            out[s.name] = (jac, ang)
        return out


def frequency_response(mech: Mechanism, f_hz: Vec,
                       feedback: tuple[Vec, float] | None = None) -> dict[str, Vec]:
    """
    Compute the absolute sensor acceleration per unit support acceleration.

    ``{sensor: (nf, 3, 3)}`` (sensor axis x/y/z, support axis x/y/z), support frame, no sensor
    rotation. ``feedback = (F (n, 2n), delay s)``: generalised force ``F [q; q'](t - delay)``.
    """
    m, c, k, b = mech.matrices()
    maps = mech.sensor_maps()
    n = mech.n
    out = {name: np.zeros((len(f_hz), 3, 3), complex) for name in maps}
    for fi, f in enumerate(np.asarray(f_hz, float)):
        s = 2j * np.pi * f
        dyn = s * s * m + s * c + k
        if feedback is not None:
            fm, tau = feedback
            dyn = dyn - (fm[:, :n] + s * fm[:, n:]) * np.exp(-s * tau)
        x = np.linalg.solve(dyn, b)                           # q per unit a_s / s^2 (n, 3)
        for name, (jac, _) in maps.items():
            out[name][fi] = np.eye(3) + s * s * (jac @ x)
    return out


def foh_discretize(a: Vec, bmat: Vec, fs: float) -> tuple[Vec, Vec, Vec]:
    """
    Discretise ``x' = A x + B u`` exactly with a first-order hold.

    The input is linear between samples: ``x[k+1] = Ad x[k] + B0 u[k] + B1 u[k+1]``.
    """
    n, p = bmat.shape
    dt = 1.0 / fs
    big = np.zeros((n + 2 * p, n + 2 * p))
    big[:n, :n] = a * dt
    big[:n, n:n + p] = bmat * dt
    big[n:n + p, n + p:] = np.eye(p)
    e = scipy.linalg.expm(big)
    ad = e[:n, :n]
    g1 = e[:n, n:n + p]
    g2 = e[:n, n + p:]
    return ad, g1 - g2, g2


def simulate_linear(a: Vec, bmat: Vec, u: Vec, fs: float,
                    feedback: tuple[Vec, int] | None = None) -> Vec:
    """
    Simulate the states of ``x' = A x + B u`` on samples ``u`` (n_t, p) at ``fs``.

    FOH, exact for a piecewise-linear input. ``feedback = (F, d)`` adds ``F x(t - d/fs)`` to the
    state derivative (a delayed loop; explicit recursion). Without feedback the recursion runs mode
    by mode through ``scipy.signal.lfilter`` (diagonalised ``Ad``).
    """
    ad, b0, b1 = foh_discretize(a, bmat, fs)
    nt = u.shape[0]
    n = a.shape[0]
    if feedback is None:
        drive = u @ b0.T
        drive[:-1] += u[1:] @ b1.T
        lam, vec = np.linalg.eig(ad)
        w = np.linalg.solve(vec, drive.T.astype(complex))          # (n, nt)
        z = np.zeros_like(w)
        for i in range(n):
            # z[k+1] = lam z[k] + w[k]
            z[i, 1:] = scipy.signal.lfilter([1.0], [1.0, -lam[i]], w[i, :-1])
        return np.real(vec @ z).T
    fmat, d = feedback
    # delayed term enters as an extra input: x' = A x + B u + F x_d ; FOH on x_d too
    ad_f, b0_f, b1_f = foh_discretize(a, np.hstack([bmat, fmat]), fs)
    p = bmat.shape[1]
    x = np.zeros((nt, n))
    d = max(int(d), 1)
    for k in range(nt - 1):
        xd0 = x[k - d] if k - d >= 0 else np.zeros(n)
        xd1 = x[k + 1 - d] if k + 1 - d >= 0 else np.zeros(n)
        x[k + 1] = (ad_f @ x[k] + b0_f[:, :p] @ u[k] + b1_f[:, :p] @ u[k + 1]
                    + b0_f[:, p:] @ xd0 + b1_f[:, p:] @ xd1)
    return x
