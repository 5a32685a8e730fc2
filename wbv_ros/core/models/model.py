# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The biodynamic model object shared by every catalog structure.

A model is a linear second-order system in coordinates *relative to the moving platform*
(platform translations are inputs, so no rigid-body drift):

    M r'' + C r' + K r = B u                  u: platform accelerations [m/s^2]
    y = Sq r'' + Su u                         y: absolute sensor accelerations [m/s^2]

plus optional frequency-dependent joint impedances (the thesis muscle law) and an optional
time delay on the body response. ``state_space()`` turns it into a stable continuous
``StateSpace`` (or says why it cannot), ``frequency_response()`` evaluates it directly on
``s = j 2 pi f`` (the independent path the tests compare against).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models.realization import (
    allpass_realization,
    AllpassReport,
    nearest_psd,
    polynomial_poles,
)
from wbv_ros.core.models.statespace import pade_delay, StateSpace

__all__ = [
    'BiodynamicModel', 'ComplexArray', 'FloatArray', 'Mode', 'MuscleImpedance', 'Parameter',
    'PEAK_BAND_HZ', 'psd_damping'
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Peak search band of ``model_summary`` and the realization reports [Hz].
PEAK_BAND_HZ = (0.5, 20.0)


@dataclass(frozen=True)
class Parameter:
    """
    One named model parameter.

    Attributes
    ----------
    value : float
        Value in ``unit``.
    unit : str
        SI unit, e.g. 'N/m', 'N m s/rad', 'kg m^2', 'm', 'deg', '1'.
    source : str
        Provenance: thesis table, anthropometric scaling, fit, or 'override'.
    description : str
        What the parameter is.
    derived : bool
        True when computed from the subject (anthropometry); derived values are not written
        to model files unless overridden.
    """

    value: float
    unit: str
    source: str
    description: str = ''
    derived: bool = False


@dataclass(frozen=True, eq=False)
class MuscleImpedance:
    """
    Thesis muscle moment on one joint coordinate, frequency-domain form A (Eq. 2.24/3.18).

    ``M_M = Z(s) (g . r)`` with ``Z(s) = (k_a + c_m s)(1 - P s^2)``, i.e. on the imaginary axis
    ``Z(jw) = (k_a + j w c_m)(1 + P w^2)``; the generalised force is ``-g M_M``.
    """

    g: FloatArray
    k_a: float
    c_m: float
    p: float

    def z(self, s: ComplexArray) -> ComplexArray:
        """Impedance [N m/rad] at complex frequencies ``s`` [1/s]."""
        return (self.k_a + self.c_m * s) * (1.0 - self.p * s * s)


@dataclass(frozen=True)
class Mode:
    """
    One mode from the poles of the realized system.

    Attributes
    ----------
    frequency_hz : float
        |p| / 2 pi (undamped natural frequency of the pole pair) [Hz].
    damping_ratio : float
        -Re(p) / |p|; 1 for a real pole, negative for an unstable one.
    damped_frequency_hz : float
        |Im p| / 2 pi [Hz].
    """

    frequency_hz: float
    damping_ratio: float
    damped_frequency_hz: float


@dataclass(frozen=True, eq=False)
class BiodynamicModel:
    """
    A catalog model built for one subject.

    Attributes
    ----------
    name, family : str
        Model name and catalog structure (one of ``list_models()``).
    subject : dict
        ``{'mass_kg', 'height_m', 'posture'}``.
    params : dict of str to Parameter
        Every parameter that entered the matrices, with units and provenance.
    options : dict
        Structural choices (inertia definition, litter reading, delay, ...).
    dof_labels : tuple of str
        Generalised coordinates r (relative to the platform), e.g. 'head.z', 'neck.pitch'.
    mass, damping, stiffness : numpy.ndarray
        M, C, K (ndof x ndof) in SI units of the coordinates.
    b_input : numpy.ndarray
        B (ndof x ninputs): generalised force per unit platform acceleration.
    s_q, s_u : numpy.ndarray
        Sensor maps (noutputs x ndof, noutputs x ninputs): y = Sq r'' + Su u.
    input_labels, output_labels : tuple of str
        'platform.x' ...; 'head.z', 'sternum.z', ...
    muscles : tuple of MuscleImpedance
        Frequency-domain muscle elements (realized by an all-pass reflection, see
        ``realization.allpass_realization``).
    delay_s : float
        Time delay on the body response (the thesis' T_d of Eq. 2.15), 0 = none [s].
    pade_order : int
        Order of the Pade approximation of the delay in ``state_space()``.
    notes : tuple of str
        Judgement calls made while building (readings, projections, warnings).
    printed_damping : numpy.ndarray or None
        The as-published damping matrix when ``damping`` is a projection of it.
    provenance : dict
        Free-form provenance carried by model files (source, notes, fit quality).
    """

    name: str
    family: str
    subject: dict[str, Any]
    params: dict[str, Parameter]
    options: dict[str, Any]
    dof_labels: tuple[str, ...]
    mass: FloatArray
    damping: FloatArray
    stiffness: FloatArray
    b_input: FloatArray
    s_q: FloatArray
    s_u: FloatArray
    input_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    muscles: tuple[MuscleImpedance, ...] = ()
    delay_s: float = 0.0
    pade_order: int = 4
    notes: tuple[str, ...] = ()
    printed_damping: FloatArray | None = field(default=None, repr=False)
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Check the matrices: shapes against the labels, finite, M symmetric positive definite."""
        n = len(self.dof_labels)
        p, m = len(self.output_labels), len(self.input_labels)
        shapes = {'M': (self.mass, (n, n)), 'C': (self.damping, (n, n)),
                  'K': (self.stiffness, (n, n)), 'B': (self.b_input, (n, m)),
                  'Sq': (self.s_q, (p, n)), 'Su': (self.s_u, (p, m))}
        for key, (arr, shp) in shapes.items():
            if np.shape(arr) != shp:
                raise ModelError(f'{key} must have shape {shp}, got {np.shape(arr)}')
            if not np.all(np.isfinite(arr)):
                raise ModelError(f'{key} has non-finite entries')
        if not np.allclose(self.mass, self.mass.T, rtol=1e-12, atol=0.0):
            raise ModelError('mass matrix M is not symmetric')
        if np.linalg.eigvalsh(0.5 * (self.mass + self.mass.T)).min() <= 0.0:
            raise ModelError('mass matrix M is not positive definite')
        if self.delay_s < 0.0:
            raise ModelError(f'delay_s must be >= 0, got {self.delay_s}')

    # ------------------------------------------------------------------ frequency domain
    @property
    def ndof(self) -> int:
        """Number of mechanical degrees of freedom."""
        return len(self.dof_labels)

    def dynamic_stiffness(self, s: ComplexArray) -> ComplexArray:
        """
        ``D(s) = M s^2 + C s + K + sum_i g_i g_i^T Z_i(s)`` for complex ``s`` (nf,).

        Returns
        -------
        numpy.ndarray
            Complex (nf, ndof, ndof).
        """
        s = np.atleast_1d(np.asarray(s, dtype=np.complex128))
        dyn = (self.mass[None] * (s * s)[:, None, None] + self.damping[None] * s[:, None, None]
               + self.stiffness[None].astype(np.complex128))
        for mus in self.muscles:
            dyn = dyn + np.outer(mus.g, mus.g)[None] * mus.z(s)[:, None, None]
        return dyn

    def _response_s(self, s: ComplexArray, delay: bool = True) -> ComplexArray:
        dyn = self.dynamic_stiffness(s)
        rel = np.linalg.solve(dyn, np.broadcast_to(self.b_input.astype(np.complex128),
                                                   (s.size,) + self.b_input.shape))
        body: ComplexArray = np.einsum('pn,fnm->pmf', self.s_q, rel) * (s * s)[None, None, :]
        if delay and self.delay_s > 0.0:
            body = body * np.exp(-s * self.delay_s)[None, None, :]
        return body + self.s_u[:, :, None]

    def frequency_response(self, f_hz: ArrayLike, form: str = 'thesis') -> ComplexArray:
        """
        Transmissibility (absolute sensor acceleration / platform acceleration).

        Parameters
        ----------
        f_hz : array_like
            Frequencies [Hz].
        form : {'thesis', 'realized'}
            'thesis': evaluated directly from M, C, K, the muscle law and the exact delay
            ``exp(-j w T_d)``. 'realized': the response of ``state_space()`` (stable
            realization, Pade delay). They agree for passive models without delay.

        Returns
        -------
        numpy.ndarray
            Complex (noutputs, ninputs, nf), dimensionless.
        """
        f = np.atleast_1d(np.asarray(f_hz, dtype=np.float64))
        if form == 'thesis':
            return self._response_s(np.asarray(2j * np.pi * f, dtype=np.complex128))
        if form == 'realized':
            return self.state_space().frequency_response(f)
        raise ModelError(f"form must be 'thesis' or 'realized', got {form!r}")

    # ------------------------------------------------------------------ time domain
    def _passive_state_space(self) -> StateSpace:
        n = self.ndof
        minv_k = np.linalg.solve(self.mass, self.stiffness)
        minv_c = np.linalg.solve(self.mass, self.damping)
        minv_b = np.linalg.solve(self.mass, self.b_input)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_c]])
        b = np.vstack([np.zeros((n, len(self.input_labels))), minv_b])
        c = self.s_q @ np.hstack([-minv_k, -minv_c])
        d = self.s_q @ minv_b
        return StateSpace(a, b, c, d)

    def _thesis_poles(self) -> ComplexArray:
        if not self.muscles:
            return self._passive_state_space().poles()
        a3 = np.zeros_like(self.mass)
        a2 = self.mass.copy()
        a1 = self.damping.copy()
        a0 = self.stiffness.copy()
        for mus in self.muscles:
            gg = np.outer(mus.g, mus.g)
            a3 -= mus.c_m * mus.p * gg
            a2 -= mus.k_a * mus.p * gg
            a1 += mus.c_m * gg
            a0 += mus.k_a * gg
        return polynomial_poles([a0, a1, a2, a3])

    def _realize(self, delay: bool) -> tuple[StateSpace, AllpassReport | None]:
        """Realization of the full response (cached per ``delay`` flag) and its report."""
        cache: dict[bool, tuple[StateSpace, AllpassReport | None]] = \
            self.__dict__.setdefault('_cache', {})
        if delay in cache:
            return cache[delay]
        use_delay = delay and self.delay_s > 0.0
        pade = pade_delay(self.delay_s, self.pade_order) if use_delay else None
        poles = self._thesis_poles()
        p, m = self.s_u.shape
        static = self.stiffness + sum((mus.k_a * np.outer(mus.g, mus.g) for mus in self.muscles),
                                      np.zeros_like(self.stiffness))
        statically_stable = bool(np.linalg.eigvalsh(0.5 * (static + static.T)).min() >= 0.0)
        if not self.muscles and (np.all(poles.real < 0) or not statically_stable):
            body = self._passive_state_space()
            rep = None
            if pade is not None:
                body = _series_pade(body, pade)
            sys = StateSpace(body.a, body.b, body.c, body.d + self.s_u)
        else:
            def total(s: ComplexArray) -> ComplexArray:
                h_body = self._response_s(s, delay=False) - self.s_u[:, :, None]
                if pade is not None:
                    h_body = h_body * _tf_values(pade, s)[None, None, :]
                return h_body + self.s_u[:, :, None]

            all_poles = poles if pade is None else np.concatenate([poles, pade.poles()])
            # mirror only frequency-domain artefacts; a negative static stiffness is a real
            # divergence and stays unstable
            sys, rep = allpass_realization(total, all_poles, PEAK_BAND_HZ,
                                           reflect=statically_stable)
            if not statically_stable:
                rep = None
        out = (StateSpace(sys.a, sys.b, sys.c, sys.d, 0.0, self.input_labels,
                          self.output_labels, self.name), rep)
        cache[delay] = out
        return out

    def state_space(self, delay: bool = True) -> StateSpace:
        """
        Realize the model in continuous state space.

        Inputs are platform accelerations, outputs absolute sensor accelerations [m/s^2].

        Passive models with stable M, C, K use states ``[r, r']``. Forms with right-half-plane
        poles (muscle jerk law, Table 9 damping as printed) are realized by mirroring those poles
        (``realization.allpass_realization``): every channel keeps |H(jw)|, the phase moves by
        the same all-pass phase; the deviation is in ``stability_report()``. A delay is a Pade
        approximation of order ``pade_order`` (default 4: phase error < 1e-7 rad at 20 Hz for
        T_d = 10 ms) on every body-response channel (the thesis puts exp(-s T_d) on the body
        response, Eq. 2.15).

        Parameters
        ----------
        delay : bool
            Include the Pade delay (when ``delay_s > 0``).
        """
        return self._realize(delay)[0]

    # ------------------------------------------------------------------ modes and checks
    def modes(self) -> list[Mode]:
        """
        Modes of the realized (undelayed) system, ascending in frequency.

        One entry per distinct complex-conjugate pole pair and per distinct real pole (damping
        ratio 1 for a stable real pole). Poles at the origin are skipped.
        """
        poles = np.sort_complex(self.state_space(delay=False).poles())
        out: list[Mode] = []
        kept: list[complex] = []
        for pole in poles:
            if pole.imag < 0:
                continue
            mag = abs(pole)
            if mag < 1e-9:
                continue
            # realizations with one pole copy per input repeat poles: keep distinct ones
            if any(abs(pole - q) <= 1e-7 * mag for q in kept):
                continue
            kept.append(complex(pole))
            out.append(Mode(mag / (2 * np.pi), float(-pole.real / mag),
                            abs(pole.imag) / (2 * np.pi)))
        return sorted(out, key=lambda md: md.frequency_hz)

    def natural_frequencies_hz(self) -> list[float]:
        """Frequencies [Hz] of the oscillatory modes (complex pole pairs), ascending."""
        return [md.frequency_hz for md in self.modes() if md.damped_frequency_hz > 0.0]

    def undamped_frequencies_hz(self) -> FloatArray:
        """
        Undamped natural frequencies of the passive skeleton, eig(K, M) [Hz].

        A negative eigenvalue (statically unstable direction) is returned as a negative
        frequency ``-sqrt(|lambda|)/2 pi``, the thesis_check convention.
        """
        import scipy.linalg

        lam: FloatArray = scipy.linalg.eigh(0.5 * (self.stiffness + self.stiffness.T), self.mass,
                                            eigvals_only=True)
        return np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi)

    def stability_report(self) -> dict[str, Any]:
        """
        Stability and passivity of the model as built and of its realization.

        Returns
        -------
        dict
            ``stable`` (realized system), ``thesis_form_stable`` (poles of the printed form),
            ``mass_positive_definite``, ``stiffness_min_eig`` and ``damping_min_eig`` (of the
            symmetric parts; negative = not PSD), ``printed_damping_min_eig`` when C was
            projected, ``realization`` (all-pass report or None) and ``notes``.
        """
        sys = self.state_space()
        poles_th = self._thesis_poles()
        _, rep = self._realize(True)
        out: dict[str, Any] = {
            'stable': sys.is_stable(),
            'max_pole_real': float(np.max(sys.poles().real)) if sys.nstates else 0.0,
            'thesis_form_stable': bool(np.all(poles_th.real < 0)),
            'thesis_form_rhp_poles': [complex(p) for p in poles_th if p.real >= 0],
            'mass_positive_definite': True,
            'stiffness_min_eig': float(np.linalg.eigvalsh(
                0.5 * (self.stiffness + self.stiffness.T)).min()),
            'damping_min_eig': float(np.linalg.eigvalsh(
                0.5 * (self.damping + self.damping.T)).min()),
            'realization': None,
            'notes': list(self.notes),
        }
        if self.printed_damping is not None:
            out['printed_damping_min_eig'] = float(np.linalg.eigvalsh(
                0.5 * (self.printed_damping + self.printed_damping.T)).min())
            f_band = np.geomspace(PEAK_BAND_HZ[0], PEAK_BAND_HZ[1], 400)
            printed = dataclasses.replace(self, damping=self.printed_damping,
                                          printed_damping=None)
            h_pr = np.abs(printed.frequency_response(f_band))
            h_me = np.abs(self.frequency_response(f_band))
            scale = np.maximum(h_pr.max(axis=2, keepdims=True), 1e-12)
            out['damping_projection'] = {
                'band_hz': list(PEAK_BAND_HZ),
                'max_magnitude_rel_deviation': float(np.max(np.abs(h_me - h_pr) / scale)),
                'printed_max_magnitude': float(h_pr.max()),
                'projected_max_magnitude': float(h_me.max()),
            }
        if rep is not None:
            out['realization'] = {
                'method': 'allpass_reflection',
                'reflected_poles': [complex(p) for p in rep.reflected_poles],
                'band_hz': list(rep.band_hz),
                'max_magnitude_error': rep.max_magnitude_error,
                'max_phase_deviation_rad': rep.max_phase_deviation_rad,
                'max_complex_rel_error': rep.max_complex_rel_error,
            }
        if self.delay_s > 0.0:
            out['delay'] = {'delay_s': self.delay_s, 'pade_order': self.pade_order}
        if out['stiffness_min_eig'] < 0.0:
            out['notes'].append('K is indefinite: statically unstable about this posture')
        return out

    def require_stable(self) -> None:
        """
        Raise unless the realized state-space system is asymptotically stable.

        Raises
        ------
        ModelError
            With the largest pole real part and the stiffness check in the message.
        """
        rep = self.stability_report()
        if not rep['stable']:
            raise ModelError(
                f'{self.name}: realized system is unstable (max Re(pole) = '
                f"{rep['max_pole_real']:.4g} 1/s, min eig(K) = {rep['stiffness_min_eig']:.4g})")


def psd_damping(printed: FloatArray) -> tuple[FloatArray, str]:
    """Nearest-PSD damping and a note describing the projection."""
    sym = 0.5 * (printed + printed.T)
    lam = np.linalg.eigvalsh(sym)
    proj = nearest_psd(sym)
    note = (f'damping projected to nearest PSD (eigenvalues {(np.round(lam, 4) + 0.0).tolist()} '
            f'-> {(np.round(np.linalg.eigvalsh(proj), 4) + 0.0).tolist()}, Frobenius change '
            f'{np.linalg.norm(proj - sym):.4g})')
    return proj, note


def _tf_values(sys: StateSpace, s: ComplexArray) -> ComplexArray:
    """SISO transfer function of ``sys`` at complex ``s``."""
    n = sys.nstates
    lhs = s[:, None, None] * np.eye(n)[None] - sys.a[None]
    x = np.linalg.solve(lhs, np.broadcast_to(sys.b.astype(np.complex128), (s.size, n, 1)))
    h: ComplexArray = (np.einsum('n,fn->f', sys.c[0], x[:, :, 0]) + sys.d[0, 0]).astype(
        np.complex128)
    return h


def _series_pade(body: StateSpace, pade: StateSpace) -> StateSpace:
    """Each output of ``body`` followed by its own copy of the SISO ``pade`` system."""
    p, m = body.d.shape
    npd, nb = pade.nstates, body.nstates
    a = np.zeros((nb + p * npd, nb + p * npd))
    b = np.zeros((nb + p * npd, m))
    c = np.zeros((p, nb + p * npd))
    d = np.zeros((p, m))
    a[:nb, :nb] = body.a
    b[:nb] = body.b
    for o in range(p):
        sl = slice(nb + o * npd, nb + (o + 1) * npd)
        a[sl, sl] = pade.a
        a[sl, :nb] = pade.b @ body.c[o:o + 1]
        b[sl] = pade.b @ body.d[o:o + 1]
        c[o, sl] = pade.c[0]
        c[o, :nb] = pade.d[0, 0] * body.c[o]
        d[o] = pade.d[0, 0] * body.d[o]
    return StateSpace(a, b, c, d)
