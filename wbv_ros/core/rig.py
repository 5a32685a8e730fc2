# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
A simulated vibration rig: platform and body IMU streams from a known linear system.

The body is a seated chain per axis (platform → pelvis → sternum → head; masses, springs and
dampers), so its transmissibility is known in closed form, or any continuous catalog model
(``RigConfig.model``: a ``StateSpace`` with inputs ``platform.<axis>`` and outputs
``<segment>.<axis>``, e.g. ``build_model('supine_planar_rigid').state_space()``). Body axes
the model does not describe move with the platform (transmissibility 1). The platform moves with
band-limited random acceleration (0.5–20 Hz by default) in x, y and z. Each IMU samples the
truth at its own rate and clock (offset, drift, jitter), adds white noise, a constant bias and
gravity on z (REP-145 specific force), and stamps each sample with its sampling instant.

Everything runs in chunks with carried state, so a live node and an offline recording make
the same streams for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray
import scipy.linalg
import scipy.signal

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.imu import ImuSeries
from wbv_ros.core.models.statespace import BlockSimulator, StateSpace

__all__ = ['AXES', 'CHAIN', 'chain_state_space', 'ChainAxis', 'cont2discrete_bilinear',
           'DEFAULT_CHAIN', 'GRAVITY', 'ImuSpec', 'model_segments', 'record', 'RigConfig',
           'SimulatedRig']

GRAVITY = 9.80665
AXES = ('x', 'y', 'z')
CHAIN = ('pelvis', 'sternum', 'head')


@dataclass(frozen=True)
class ChainAxis:
    """
    A three-mass chain along one axis.

    Parameters
    ----------
    m : tuple of float
        Masses of pelvis, sternum and head [kg].
    k : tuple of float
        Stiffness platform–pelvis, pelvis–sternum, sternum–head [N/m].
    c : tuple of float
        Damping of the same links [N s/m].
    """

    m: tuple[float, float, float]
    k: tuple[float, float, float]
    c: tuple[float, float, float]

    def matrices(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Mass, damping and stiffness matrices in platform-relative coordinates."""
        m = np.diag(self.m)

        def link(v: Sequence[float]) -> NDArray[np.float64]:
            a = np.zeros((3, 3))
            for i, val in enumerate(v):
                a[i, i] += val
                if i > 0:
                    a[i - 1, i - 1] += val
                    a[i - 1, i] -= val
                    a[i, i - 1] -= val
            return a
        return m, link(self.c), link(self.k)

    def state_space(self) -> tuple[NDArray[np.float64], ...]:
        """
        Continuous (A, B, C, D): input platform acceleration, outputs absolute accelerations.

        With ``z = x - x0`` relative displacements, ``M z'' + C z' + K z = -M 1 a0`` and the
        absolute acceleration is ``z'' + a0 = -M⁻¹ (C z' + K z)``.
        """
        m, c, k = self.matrices()
        mk = np.linalg.solve(m, k)
        mc = np.linalg.solve(m, c)
        a = np.block([[np.zeros((3, 3)), np.eye(3)], [-mk, -mc]])
        b = np.concatenate([np.zeros((3, 1)), -np.ones((3, 1))])
        cc = np.concatenate([-mk, -mc], axis=1)
        return a, b, cc, np.zeros((3, 1))

    def transmissibility(self, f_hz: NDArray[np.float64]) -> NDArray[np.complex128]:
        """
        Closed-form absolute-acceleration transmissibility of pelvis, sternum, head.

        Solves ``(K + jωC − ω²M) X = (k1 + jω c1) e1 X0`` for every frequency.

        Returns
        -------
        ndarray, complex (3, nf)
        """
        m, c, k = self.matrices()
        out = np.empty((3, np.size(f_hz)), dtype=np.complex128)
        for n, f in enumerate(np.atleast_1d(f_hz)):
            w = 2 * math.pi * f
            rhs = np.zeros(3, dtype=np.complex128)
            rhs[0] = self.k[0] + 1j * w * self.c[0]
            out[:, n] = np.linalg.solve(k + 1j * w * c - w * w * m, rhs)
        return out


DEFAULT_CHAIN = {
    # z: seated vertical, first mode near 5 Hz (the classic whole-body resonance).
    'z': ChainAxis(m=(30.0, 22.0, 5.0), k=(55e3, 40e3, 25e3), c=(1000.0, 600.0, 100.0)),
    'x': ChainAxis(m=(30.0, 22.0, 5.0), k=(25e3, 12e3, 4e3), c=(700.0, 400.0, 50.0)),
    'y': ChainAxis(m=(30.0, 22.0, 5.0), k=(30e3, 9e3, 3e3), c=(800.0, 350.0, 40.0)),
}


def chain_state_space(chain: Mapping[str, ChainAxis] | None = None) -> StateSpace:
    """
    Build the rig's chain as one continuous ``StateSpace`` (the prediction node's model 'rig').

    Parameters
    ----------
    chain : mapping, optional
        Axis → :class:`ChainAxis` (default :data:`DEFAULT_CHAIN`).

    Returns
    -------
    StateSpace
        18 states (6 per axis, block diagonal); inputs ``platform.x, platform.y, platform.z``
        [m/s²]; outputs ``head.x … pelvis.z`` (absolute accelerations [m/s²]); name 'rig'.
    """
    chain = dict(DEFAULT_CHAIN if chain is None else chain)
    n = 6 * len(AXES)
    a = np.zeros((n, n))
    b = np.zeros((n, 3))
    segs = CHAIN[::-1]
    c = np.zeros((3 * len(segs), n))
    for ai, ax in enumerate(AXES):
        aa, bb, cc, _ = chain[ax].state_space()
        sl = slice(6 * ai, 6 * ai + 6)
        a[sl, sl] = aa
        b[sl, ai] = bb[:, 0]
        for si, seg in enumerate(segs):
            c[3 * si + ai, sl] = cc[CHAIN.index(seg)]
    outputs = tuple(f'{seg}.{ax}' for seg in segs for ax in AXES)
    return StateSpace(a, b, c, np.zeros((c.shape[0], 3)), 0.0,
                      tuple(f'platform.{ax}' for ax in AXES), outputs, 'rig')


def model_segments(model: StateSpace) -> tuple[str, ...]:
    """Body segments of a model's outputs (``head.z`` → ``head``), in output order."""
    return tuple(dict.fromkeys(lab.partition('.')[0] for lab in model.output_labels))


@dataclass(frozen=True)
class ImuSpec:
    """
    One simulated IMU.

    Parameters
    ----------
    rate_hz : float
        Nominal sample rate [Hz].
    noise_mps2 : float
        White noise r.m.s. per axis [m/s²].
    bias_mps2 : tuple of float
        Constant bias per axis [m/s²].
    clock_offset_s : float
        Offset of the first sample [s].
    drift_ppm : float
        Clock rate error [ppm].
    jitter_s : float
        r.m.s. jitter of the sampling instants [s].
    """

    rate_hz: float
    noise_mps2: float = 0.01
    bias_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    clock_offset_s: float = 0.0
    drift_ppm: float = 0.0
    jitter_s: float = 5e-5


@dataclass(frozen=True)
class RigConfig:
    """
    The simulated rig.

    Parameters
    ----------
    segments : tuple of str
        Body IMUs (subset of pelvis, sternum, head).
    band_hz : tuple of float
        Excitation band [Hz].
    rms_mps2 : tuple of float
        Platform acceleration r.m.s. in x, y, z [m/s²].
    platform, body : ImuSpec
        IMU of the platform and (per segment, in order) of the body.
    internal_rate_hz : float
        Rate of the continuous-time truth [Hz].
    seed : int
        Random seed.
    chain : dict
        Axis → :class:`ChainAxis` of the default body.
    model : StateSpace, optional
        A continuous catalog model used as the body instead of the chain (inputs
        ``platform.<axis>``, outputs ``<segment>.<axis>``); must be stable. Segments must be
        among its outputs' segments.
    """

    segments: tuple[str, ...] = ('head', 'sternum', 'pelvis')
    band_hz: tuple[float, float] = (0.5, 20.0)
    rms_mps2: tuple[float, float, float] = (0.5, 0.5, 1.0)
    platform: ImuSpec = ImuSpec(rate_hz=200.0, bias_mps2=(0.02, -0.01, 0.03))
    body: tuple[ImuSpec, ...] = (
        ImuSpec(rate_hz=250.0, clock_offset_s=0.0013, drift_ppm=40.0, bias_mps2=(0.05, 0, 0)),
        ImuSpec(rate_hz=200.0, clock_offset_s=0.0021, drift_ppm=-25.0),
        ImuSpec(rate_hz=400.0, clock_offset_s=0.0007, drift_ppm=10.0),
    )
    internal_rate_hz: float = 4000.0
    seed: int = 0
    chain: dict[str, ChainAxis] = field(default_factory=lambda: dict(DEFAULT_CHAIN))
    model: StateSpace | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        """Normalize the segments to a tuple and check the values (ConfigError, one line)."""
        object.__setattr__(self, 'segments', tuple(self.segments))
        allowed = CHAIN if self.model is None else model_segments(self.model)
        if any(s not in allowed for s in self.segments) or not self.segments:
            raise ConfigError(f'segments={list(self.segments)!r} must be from {allowed}')
        if self.model is not None:
            _check_model(self.model)
        if len(self.body) < len(self.segments):
            raise ConfigError(f'{len(self.segments)} segments need as many body ImuSpec, '
                              f'got {len(self.body)}')
        lo, hi = self.band_hz
        if not 0 < lo < hi < self.internal_rate_hz / 4:
            raise ConfigError(f'band_hz={self.band_hz!r} must satisfy 0 < lo < hi')
        for spec in (self.platform, *self.body):
            if not spec.rate_hz > 2 * hi:
                raise ConfigError(f'IMU rate {spec.rate_hz} Hz must exceed twice the band '
                                  f'edge {hi} Hz')

    def transmissibility(self, f_hz: NDArray[np.float64]
                         ) -> dict[tuple[str, str], NDArray[np.complex128]]:
        """
        Analytic transmissibility ``{('head.z', 'platform.z'): H(f), ...}``.

        Chain: axes are decoupled, cross-axis pairs are zero and not listed. Model: every
        output against every input of the model, plus 1 for a body axis the model does not
        describe against the same platform axis.
        """
        out = {}
        if self.model is not None:
            h = self.model.frequency_response(f_hz)
            labels = self.model.output_labels
            for seg in self.segments:
                for a in AXES:
                    lab = f'{seg}.{a}'
                    if lab not in labels:
                        out[(lab, f'platform.{a}')] = np.ones(np.size(f_hz), np.complex128)
                        continue
                    for j, inp in enumerate(self.model.input_labels):
                        out[(lab, inp)] = h[labels.index(lab), j]
            return out
        for a in AXES:
            h = self.chain[a].transmissibility(f_hz)
            for seg in self.segments:
                out[(f'{seg}.{a}', f'platform.{a}')] = h[CHAIN.index(seg)]
        return out


class SimulatedRig:
    """
    Generate the rig's IMU streams chunk by chunk.

    Parameters
    ----------
    config : RigConfig
        Rig settings.
    start_ns : int
        Absolute time of the rig's t = 0 [ns].
    """

    def __init__(self, config: RigConfig | None = None, start_ns: int = 0) -> None:
        self.config = config or RigConfig()
        cfg = self.config
        self._rng = np.random.default_rng(cfg.seed)
        fi = cfg.internal_rate_hz
        self._sos = scipy.signal.butter(6, cfg.band_hz, btype='bandpass', fs=fi, output='sos')
        # Unit-variance scaling of the band-pass output, from its noise bandwidth.
        _, h = scipy.signal.sosfreqz(self._sos, worN=1 << 16, fs=fi)
        self._gain = 1.0 / math.sqrt(np.mean(np.abs(h) ** 2))
        self._zi = np.zeros((self._sos.shape[0], 3, 2))
        # Body truth: bilinear discretization at the internal rate, run in modal form (one
        # complex first-order recursion per mode): exact to rounding, where a transfer-function
        # or SOS route loses the low-frequency response of poles this close to z = 1.
        if cfg.model is None:
            self._body = {a: _ModalSim(*cont2discrete_bilinear(cfg.chain[a].state_space(), fi))
                          for a in AXES}
        else:
            # A catalog model (MIMO, up to tens of states): bilinear at the internal rate, run
            # in lifted blocks with carried state (numerically a state-space recursion).
            self._model_sim = _LiftedSim(cfg.model.discretize(fi, 'bilinear'))
            self._model_in = [AXES.index(lab.partition('.')[2])
                              for lab in cfg.model.input_labels]
        self.start_ns = int(start_ns)
        self._n_internal = 0
        # the last internal sample (time s, values) for interpolation
        self._prev: tuple[float, NDArray[np.float64]] | None = None
        specs = [cfg.platform] + list(cfg.body[:len(cfg.segments)])
        self._names = ('platform',) + cfg.segments
        self._specs = dict(zip(self._names, specs))
        self._next_i = {n: 0 for n in self._names}
        self._jitter_rng = {n: np.random.default_rng([cfg.seed, i + 1])
                            for i, n in enumerate(self._names)}
        self._noise_rng = {n: np.random.default_rng([cfg.seed, i + 101])
                           for i, n in enumerate(self._names)}

    @property
    def names(self) -> tuple[str, ...]:
        """Stream names: 'platform' then the segments."""
        return self._names

    @property
    def time_s(self) -> float:
        """Rig time reached [s]."""
        return self._n_internal / self.config.internal_rate_hz

    def _truth(self, n: int) -> NDArray[np.float64]:
        """Next n internal samples: columns platform x,y,z then each segment x,y,z."""
        cfg = self.config
        # (n, 3) then transpose: the random sequence must not depend on the chunk length.
        w = self._rng.standard_normal((n, 3)).T
        u, self._zi = scipy.signal.sosfilt(self._sos, w, axis=-1, zi=self._zi)
        u = u * (self._gain * np.asarray(cfg.rms_mps2)[:, None])
        out = np.empty((n, 3 * (1 + len(cfg.segments))))
        out[:, :3] = u.T
        if cfg.model is not None:
            y = self._model_sim.run(u[self._model_in].T)
            labels = cfg.model.output_labels
            for si, seg in enumerate(cfg.segments):
                for ai, a in enumerate(AXES):
                    lab = f'{seg}.{a}'
                    out[:, 3 * (1 + si) + ai] = y[:, labels.index(lab)] if lab in labels \
                        else u[ai]
            return out
        for ai, a in enumerate(AXES):
            y = self._body[a].run(u[ai])
            for si, seg in enumerate(cfg.segments):
                out[:, 3 * (1 + si) + ai] = y[:, CHAIN.index(seg)]
        return out

    def step(self, duration_s: float) -> dict[str, ImuSeries]:
        """
        Advance the rig and return the IMU samples taken in that time.

        Parameters
        ----------
        duration_s : float
            Time to advance [s].

        Returns
        -------
        dict
            ``{stream name: ImuSeries}``.
        """
        cfg = self.config
        fi = cfg.internal_rate_hz
        n = max(1, int(round(duration_s * fi)))
        truth = self._truth(n)
        t_int = (self._n_internal + np.arange(n)) / fi
        if self._prev is not None:
            t_int = np.concatenate([[self._prev[0]], t_int])
            truth = np.concatenate([self._prev[1][None, :], truth])
        self._n_internal += n
        t_end = t_int[-1]
        self._prev = (t_int[-1], truth[-1].copy())
        chunks = {}
        for si, name in enumerate(self._names):
            spec = self._specs[name]
            period = (1.0 + spec.drift_ppm * 1e-6) / spec.rate_hz
            i0 = self._next_i[name]
            i1 = int(math.floor((t_end - spec.clock_offset_s - 3 * spec.jitter_s) / period)) + 1
            i1 = max(i0, i1)
            idx = np.arange(i0, i1)
            self._next_i[name] = i1
            # Jitter clipped at 3σ: a sample never moves past the chunk it belongs to.
            jit = np.clip(self._jitter_rng[name].standard_normal(idx.size), -3.0, 3.0)
            ts = spec.clock_offset_s + idx * period + spec.jitter_s * jit
            ts = np.clip(ts, t_int[0], t_end)
            cols = truth[:, 3 * si:3 * si + 3]
            acc = np.stack([np.interp(ts, t_int, cols[:, a]) for a in range(3)], axis=1)
            acc += np.asarray(spec.bias_mps2) \
                + spec.noise_mps2 * self._noise_rng[name].standard_normal(acc.shape)
            acc[:, 2] += GRAVITY
            t_ns = self.start_ns + np.round(ts * 1e9).astype(np.int64)
            chunks[name] = ImuSeries(t_ns, acc)
        return chunks


def cont2discrete_bilinear(abcd: tuple[NDArray[np.float64], ...], fs: float
                           ) -> tuple[NDArray[np.float64], ...]:
    """Bilinear (Tustin) discretization of a continuous (A, B, C, D) at ``fs`` [Hz]."""
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete(abcd, 1.0 / fs, method='bilinear')
    return ad, bd, cd, dd


class _ModalSim:
    """A discrete single-input system run as decoupled complex modes with carried state."""

    def __init__(self, a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64],
                 d: NDArray[np.float64]) -> None:
        lam, v = scipy.linalg.eig(a)
        self._lam = lam
        self._beta = np.linalg.solve(v, b[:, 0].astype(complex))
        self._cv = c @ v
        self._d = d[:, 0]
        self._x = np.zeros(lam.size, dtype=complex)

    def run(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Compute outputs (n, q) for inputs u (n,), continuing from the carried state."""
        modes = np.empty((self._lam.size, u.size), dtype=complex)
        for i, (lam, beta) in enumerate(zip(self._lam, self._beta)):
            # y_k = x_{k+1} = λ x_k + β u_k, started from zi = λ x_0.
            nxt, _ = scipy.signal.lfilter([beta], [1.0, -lam], u.astype(complex),
                                          zi=np.array([lam * self._x[i]]))
            modes[i, 0] = self._x[i]
            modes[i, 1:] = nxt[:-1]
            self._x[i] = nxt[-1]
        y: NDArray[np.float64] = np.real(self._cv @ modes).T + u[:, None] * self._d[None, :]
        return y


def _check_model(model: StateSpace) -> None:
    if model.isdiscrete:
        raise ConfigError('the rig model must be continuous (dt = 0)')
    for lab in model.input_labels:
        head, _, axis = lab.partition('.')
        if head != 'platform' or axis not in AXES:
            raise ConfigError(f'rig model input {lab!r} must be platform.<axis>')
    for lab in model.output_labels:
        if lab.partition('.')[2] not in AXES:
            raise ConfigError(f'rig model output {lab!r} must be <segment>.<axis>')
    if not model.is_stable():
        raise ConfigError(f'rig model {model.name or ""} is unstable (max Re(pole) = '
                          f'{float(np.max(model.poles().real)):.4g} 1/s): refusing to simulate it')


class _LiftedSim:
    """
    A discrete MIMO system over chunks with carried state, in lifted blocks.

    With L = ``block``: ``x_{b+1} = A^L x_b + R u_b`` over block boundaries and one GEMM
    ``Y_b = O x_b + T u_b`` for the outputs (as ``statespace.simulate``); the tail of a chunk
    that does not fill a block runs sample by sample.
    """

    def __init__(self, sys_d: StateSpace, block: int = 40) -> None:
        self.sys = sys_d
        n, m, p = sys_d.nstates, sys_d.ninputs, sys_d.noutputs
        big_l = block
        a, b, c, d = sys_d.a, sys_d.b, sys_d.c, sys_d.d
        powers = [np.eye(n)]
        for _ in range(big_l):
            powers.append(powers[-1] @ a)
        self._obs = np.vstack([c @ powers[i] for i in range(big_l)])
        markov = [d] + [c @ powers[i] @ b for i in range(big_l - 1)]
        toep = np.zeros((big_l * p, big_l * m))
        for i in range(big_l):
            for j in range(i + 1):
                toep[i * p:(i + 1) * p, j * m:(j + 1) * m] = markov[i - j]
        self._toep = toep
        self._reach = np.hstack([powers[big_l - 1 - j] @ b for j in range(big_l)])
        self._a_l = powers[big_l]
        self._l = big_l
        self.x = np.zeros(n)

    def run(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Compute outputs (n, p) for inputs (n, m), continuing from the carried state."""
        big_l, (m, p) = self._l, (self.sys.ninputs, self.sys.noutputs)
        nblk = u.shape[0] // big_l
        y = np.empty((u.shape[0], p))
        x = self.x
        if nblk:
            ub = u[:nblk * big_l].reshape(nblk, big_l * m)
            rub = ub @ self._reach.T
            xb = np.empty((nblk, x.size))
            for i in range(nblk):
                xb[i] = x
                x = self._a_l @ x + rub[i]
            y[:nblk * big_l] = (xb @ self._obs.T + ub @ self._toep.T).reshape(-1, p)
        if nblk * big_l < u.shape[0]:
            sim = BlockSimulator(self.sys, x0=x)
            y[nblk * big_l:] = sim.step(u[nblk * big_l:])
            x = sim.x
        self.x = x
        return y


def record(config: RigConfig | None = None, duration_s: float = 60.0, start_ns: int = 0,
           chunk_s: float = 1.0) -> dict[str, ImuSeries]:
    """Run the rig for ``duration_s`` and return every stream in one chunk each."""
    rig = SimulatedRig(config, start_ns=start_ns)
    parts: dict[str, list[ImuSeries]] = {n: [] for n in rig.names}
    steps = int(math.ceil(duration_s / chunk_s))
    for _ in range(steps):
        for name, ch in rig.step(chunk_s).items():
            parts[name].append(ch)
    return {n: ImuSeries(np.concatenate([c.t_ns for c in p]),
                         np.concatenate([c.acc for c in p])) for n, p in parts.items()}
