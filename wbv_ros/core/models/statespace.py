# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Small linear state-space toolkit (no python-control dependency).

``StateSpace`` holds ``x' = A x + B u, y = C x + D u`` (``dt == 0``, continuous) or
``x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]`` (``dt > 0``, discrete, sample time in s).
``BlockSimulator`` runs a discrete system over blocks of any size and carries the state, so a
live node can push whatever arrived; ``simulate`` is the vectorised offline peer (lifted
block form: one GEMM per record after a short loop over block boundaries).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import factorial

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.signal

from wbv_ros.core.errors import DataError, ModelError

__all__ = ['BlockSimulator', 'ComplexArray', 'FloatArray', 'pade_delay', 'simulate', 'StateSpace']

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_DISCRETIZE_METHODS = ('zoh', 'bilinear')


def _as_matrix(value: ArrayLike, name: str) -> FloatArray:
    arr = np.array(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ModelError(f'{name} must be a 2-D matrix, got ndim={arr.ndim}')
    if not np.all(np.isfinite(arr)):
        raise ModelError(f'{name} has non-finite entries')
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class StateSpace:
    """
    Linear time-invariant system in state-space form.

    Parameters
    ----------
    a, b, c, d : array_like
        System matrices, shapes (n, n), (n, m), (p, n), (p, m). ``n`` may be 0 (static gain).
    dt : float
        0 for a continuous-time system, otherwise the sample time [s].
    input_labels, output_labels : tuple of str
        Channel names, e.g. ``('platform.z',)`` and ``('head.z', 'sternum.z')``.
    name : str
        Free label.

    Raises
    ------
    ModelError
        Inconsistent dimensions, non-finite entries, negative ``dt`` or label count mismatch.
    """

    a: FloatArray
    b: FloatArray
    c: FloatArray
    d: FloatArray
    dt: float = 0.0
    input_labels: tuple[str, ...] = field(default=())
    output_labels: tuple[str, ...] = field(default=())
    name: str = ''

    def __post_init__(self) -> None:
        """Check the matrix shapes, ``dt`` and labels; store read-only matrices."""
        a = _as_matrix(self.a, 'a') if np.size(self.a) else np.zeros((0, 0))
        d = _as_matrix(self.d, 'd')
        p, m = d.shape
        n = a.shape[0]
        b = _as_matrix(self.b, 'b') if n else np.zeros((0, m))
        c = _as_matrix(self.c, 'c') if n else np.zeros((p, 0))
        for arr in (a, b, c):
            arr.setflags(write=False)
        if a.shape != (n, n):
            raise ModelError(f'a must be square, got shape {a.shape}')
        if b.shape != (n, m):
            raise ModelError(f'b must have shape {(n, m)}, got {b.shape}')
        if c.shape != (p, n):
            raise ModelError(f'c must have shape {(p, n)}, got {c.shape}')
        dt = float(self.dt)
        if not np.isfinite(dt) or dt < 0.0:
            raise ModelError(f'dt must be 0 (continuous) or a positive sample time, got {dt=}')
        inputs = tuple(self.input_labels) or tuple(f'u{i}' for i in range(m))
        outputs = tuple(self.output_labels) or tuple(f'y{i}' for i in range(p))
        if len(inputs) != m:
            raise ModelError(f'{len(inputs)} input_labels for {m} inputs')
        if len(outputs) != p:
            raise ModelError(f'{len(outputs)} output_labels for {p} outputs')
        object.__setattr__(self, 'a', a)
        object.__setattr__(self, 'b', b)
        object.__setattr__(self, 'c', c)
        object.__setattr__(self, 'd', d)
        object.__setattr__(self, 'dt', dt)
        object.__setattr__(self, 'input_labels', inputs)
        object.__setattr__(self, 'output_labels', outputs)

    @property
    def nstates(self) -> int:
        """Number of states."""
        return int(self.a.shape[0])

    @property
    def ninputs(self) -> int:
        """Number of inputs."""
        return int(self.d.shape[1])

    @property
    def noutputs(self) -> int:
        """Number of outputs."""
        return int(self.d.shape[0])

    @property
    def isdiscrete(self) -> bool:
        """True for a discrete-time system (``dt > 0``)."""
        return self.dt > 0.0

    def frequency_response(self, f_hz: ArrayLike) -> ComplexArray:
        """
        Evaluate the transfer matrix on the imaginary axis (or the unit circle).

        Parameters
        ----------
        f_hz : array_like
            Frequencies [Hz]; for a discrete system they must lie in [0, fs/2].

        Returns
        -------
        numpy.ndarray
            Complex array of shape (noutputs, ninputs, nf):
            ``C (s I - A)^-1 B + D`` with ``s = j 2 pi f`` (continuous) or
            ``s = exp(j 2 pi f dt)`` (discrete). Solved with ``numpy.linalg.solve``.
        """
        f = np.atleast_1d(np.asarray(f_hz, dtype=np.float64))
        if f.ndim != 1:
            raise DataError(f'f_hz must be 1-D, got ndim={f.ndim}')
        if self.isdiscrete:
            s = np.exp(2j * np.pi * f * self.dt)
        else:
            s = 2j * np.pi * f
        n = self.nstates
        out = np.empty((self.noutputs, self.ninputs, f.size), dtype=np.complex128)
        out[:] = self.d[:, :, None]
        if n == 0:
            return out
        eye = np.eye(n)
        lhs = s[:, None, None] * eye[None, :, :] - self.a[None, :, :]
        rhs = np.broadcast_to(self.b.astype(np.complex128), (f.size, n, self.ninputs))
        x = np.linalg.solve(lhs, rhs)  # (nf, n, m)
        out += np.einsum('pn,fnm->pmf', self.c, x)
        return out

    def poles(self) -> ComplexArray:
        """Eigenvalues of A (continuous: rad/s; discrete: z-plane)."""
        if self.nstates == 0:
            return np.zeros(0, dtype=np.complex128)
        return np.linalg.eigvals(self.a).astype(np.complex128)

    def is_stable(self, margin: float = 0.0) -> bool:
        """
        Asymptotic stability.

        Parameters
        ----------
        margin : float
            Continuous: every pole must satisfy Re(p) < -margin [1/s]. Discrete: |p| < 1 - margin.
        """
        p = self.poles()
        if p.size == 0:
            return True
        if self.isdiscrete:
            return bool(np.all(np.abs(p) < 1.0 - margin))
        return bool(np.all(p.real < -margin))

    def discretize(self, fs: float, method: str = 'zoh') -> StateSpace:
        """
        Discretise a continuous system.

        Parameters
        ----------
        fs : float
            Sampling rate [Hz].
        method : {'zoh', 'bilinear'}
            ``scipy.signal.cont2discrete`` method. 'zoh' is exact for inputs held constant over
            a sample; 'bilinear' (Tustin) maps s = 2 fs (z-1)/(z+1) (frequency warping
            f_d = fs/pi * arctan(pi f / fs)).

        Returns
        -------
        StateSpace
            Discrete system with ``dt = 1/fs``.
        """
        if self.isdiscrete:
            raise ModelError('system is already discrete')
        if not np.isfinite(fs) or fs <= 0.0:
            raise ModelError(f'fs must be positive, got {fs=}')
        if method not in _DISCRETIZE_METHODS:
            raise ModelError(f'method must be one of {_DISCRETIZE_METHODS}, got {method!r}')
        dt = 1.0 / float(fs)
        if self.nstates == 0:
            return StateSpace(self.a, self.b, self.c, self.d, dt, self.input_labels,
                              self.output_labels, self.name)
        ad, bd, cd, dd, _ = scipy.signal.cont2discrete(
            (self.a, self.b, self.c, self.d), dt, method=method)
        return StateSpace(ad, bd, cd, dd, dt, self.input_labels, self.output_labels, self.name)

    def select(self, outputs: tuple[str, ...] | None = None,
               inputs: tuple[str, ...] | None = None) -> StateSpace:
        """
        Subsystem with the named outputs and inputs (order as given).

        Raises
        ------
        ModelError
            A label is not a channel of this system.
        """
        outs = tuple(outputs) if outputs is not None else self.output_labels
        ins = tuple(inputs) if inputs is not None else self.input_labels
        for lab in outs:
            if lab not in self.output_labels:
                raise ModelError(f'unknown output {lab!r}; have {self.output_labels}')
        for lab in ins:
            if lab not in self.input_labels:
                raise ModelError(f'unknown input {lab!r}; have {self.input_labels}')
        io = [self.output_labels.index(o) for o in outs]
        ii = [self.input_labels.index(i) for i in ins]
        return StateSpace(self.a, self.b[:, ii], self.c[io, :], self.d[np.ix_(io, ii)],
                          self.dt, ins, outs, self.name)


def pade_delay(delay_s: float, order: int) -> StateSpace:
    """
    Single-input single-output Pade approximation of ``exp(-s T)``.

    Parameters
    ----------
    delay_s : float
        Delay T [s], >= 0.
    order : int
        Numerator and denominator degree n (1..10). The [n/n] approximant has unit magnitude
        on the imaginary axis and phase error ~ (w T)^(2n+1) (n!)^2 / ((2n)! (2n+1)!) for small
        ``w T``.

    Returns
    -------
    StateSpace
        Continuous system (n states; a pure gain of 1 when ``delay_s == 0``).
    """
    if not np.isfinite(delay_s) or delay_s < 0.0:
        raise ModelError(f'delay_s must be >= 0, got {delay_s=}')
    if not 1 <= int(order) <= 10:
        raise ModelError(f'pade order must be in 1..10, got {order=}')
    if delay_s == 0.0:
        return StateSpace(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1)))
    n = int(order)
    coef = [factorial(2 * n - k) * factorial(n) / (factorial(2 * n) * factorial(k)
            * factorial(n - k)) * delay_s ** k for k in range(n + 1)]
    den = np.array(coef[::-1])
    num = np.array([(-1) ** k * coef[k] for k in range(n + 1)][::-1])
    a, b, c, d = scipy.signal.tf2ss(num / den[0], den / den[0])
    return StateSpace(a, b, c, d)


class BlockSimulator:
    """
    Run a discrete system over consecutive blocks, carrying the state exactly.

    Splitting a record into blocks of any size gives the same output as one call on the
    whole record (the per-sample recursion is identical; only the output GEMM is batched).

    Parameters
    ----------
    sys_d : StateSpace
        Discrete system (``dt > 0``).
    x0 : array_like, optional
        Initial state (default zeros).
    """

    def __init__(self, sys_d: StateSpace, x0: ArrayLike | None = None) -> None:
        if not sys_d.isdiscrete:
            raise ModelError('BlockSimulator needs a discrete system; call discretize(fs)')
        self.sys = sys_d
        self._at = np.ascontiguousarray(sys_d.a.T)
        self._bt = np.ascontiguousarray(sys_d.b.T)
        self._ct = np.ascontiguousarray(sys_d.c.T)
        self._dt = np.ascontiguousarray(sys_d.d.T)
        self._x0 = np.zeros(sys_d.nstates) if x0 is None else np.array(x0, dtype=np.float64)
        if self._x0.shape != (sys_d.nstates,):
            raise ModelError(f'x0 must have shape ({sys_d.nstates},), got {self._x0.shape}')
        self.x = self._x0.copy()

    def reset(self, x0: ArrayLike | None = None) -> None:
        """Restore the initial state (or set a new one)."""
        if x0 is not None:
            self._x0 = np.array(x0, dtype=np.float64).reshape(self.sys.nstates)
        self.x = self._x0.copy()

    def step(self, u: ArrayLike) -> FloatArray:
        """
        Advance by one block.

        Parameters
        ----------
        u : array_like
            Inputs, shape (nsamples, ninputs) (a 1-D array is accepted for one input).

        Returns
        -------
        numpy.ndarray
            Outputs, shape (nsamples, noutputs).
        """
        uu = _as_input(u, self.sys.ninputs)
        xs = np.empty((uu.shape[0], self.sys.nstates))
        # einsum (no BLAS) computes every row with the same summation order whatever the
        # block length, so any split of a record gives bit-identical outputs
        bu = np.einsum('km,mn->kn', uu, self._bt, optimize=False)
        x = self.x
        at = self._at
        for k in range(uu.shape[0]):
            xs[k] = x
            x = np.einsum('m,mn->n', x, at, optimize=False) + bu[k]
        self.x = x
        y: FloatArray = (np.einsum('kn,np->kp', xs, self._ct, optimize=False)
                         + np.einsum('km,mp->kp', uu, self._dt, optimize=False))
        return y


def _as_input(u: ArrayLike, ninputs: int) -> FloatArray:
    uu = np.asarray(u, dtype=np.float64)
    if uu.ndim == 1 and ninputs == 1:
        uu = uu[:, None]
    if uu.ndim != 2 or uu.shape[1] != ninputs:
        raise DataError(f'u must have shape (n, {ninputs}), got {uu.shape}')
    return uu


def simulate(sys_d: StateSpace, u: ArrayLike, x0: ArrayLike | None = None,
             block: int = 50) -> FloatArray:
    """
    Offline simulation of a discrete system (lifted block form).

    With L = ``block``: ``x_{b+1} = A^L x_b + R u_b`` is iterated over block boundaries and all
    outputs follow from one GEMM ``Y_b = O x_b + T u_b`` (O observability stack, T block
    Toeplitz of Markov parameters). Agrees with the per-sample recursion to rounding
    (~1e-12 relative for stable systems); see research/perf_baselines.md section 5.

    Parameters
    ----------
    sys_d : StateSpace
        Discrete system.
    u : array_like
        Inputs, shape (nsamples, ninputs).
    x0 : array_like, optional
        Initial state.
    block : int
        Lift length L (samples).

    Returns
    -------
    numpy.ndarray
        Outputs, shape (nsamples, noutputs).
    """
    if not sys_d.isdiscrete:
        raise ModelError('simulate needs a discrete system; call discretize(fs)')
    uu = _as_input(u, sys_d.ninputs)
    n, m, p = sys_d.nstates, sys_d.ninputs, sys_d.noutputs
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=np.float64).reshape(n)
    big_l = max(1, int(block))
    nblk = uu.shape[0] // big_l
    y = np.empty((uu.shape[0], p))
    if nblk > 0 and n > 0:
        a, b, c, d = sys_d.a, sys_d.b, sys_d.c, sys_d.d
        powers = [np.eye(n)]
        for _ in range(big_l):
            powers.append(powers[-1] @ a)
        obs = np.vstack([c @ powers[i] for i in range(big_l)])            # (L p, n)
        markov = [d] + [c @ powers[i] @ b for i in range(big_l - 1)]      # h_0 .. h_{L-1}
        toep = np.zeros((big_l * p, big_l * m))
        for i in range(big_l):
            for j in range(i + 1):
                toep[i * p:(i + 1) * p, j * m:(j + 1) * m] = markov[i - j]
        reach = np.hstack([powers[big_l - 1 - j] @ b for j in range(big_l)])  # (n, L m)
        a_l = powers[big_l]
        ub = uu[:nblk * big_l].reshape(nblk, big_l * m)
        rub = ub @ reach.T
        xb = np.empty((nblk, n))
        for i in range(nblk):
            xb[i] = x
            x = a_l @ x + rub[i]
        y[:nblk * big_l] = (xb @ obs.T + ub @ toep.T).reshape(nblk * big_l, p)
        start = nblk * big_l
    else:
        start = 0
    if start < uu.shape[0]:
        sim = BlockSimulator(sys_d, x0=x)
        y[start:] = sim.step(uu[start:])
    return y
