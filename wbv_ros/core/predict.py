# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Streaming model prediction: platform IMU samples in, predicted body accelerations out.

:class:`Predictor` runs a continuous biodynamic model (``StateSpace`` with inputs
``platform.<axis>`` and outputs ``<segment>.<axis>``) on the platform IMU stream, discretised
at the stream's measured rate, with the state carried across calls: splitting a stream into
blocks of any size gives the same outputs to rounding (every decision below depends on the
samples only, never on how they were split). One predicted sample per accepted platform
sample, with the platform sample's stamp.

Numerics
--------
The default discretisation is first-order hold ('foh', ``scipy.signal.cont2discrete``): exact
when the input is linear between samples, which is how a sampled band-limited acceleration
behaves, and free of the half-sample delay of zero-order hold ('zoh', also available). Both
keep the continuous state up to a known input feed-through (``x = xi + G u``, G = 0 for zoh),
so the state survives a change of sample time.

The recursion runs lifted: a block is a chain of steps of up to ``LIFT`` samples, each one
product ``[x, u_1..u_s] @ W_s = [y_1..y_s, x']`` of the start state and the step's inputs with
a precomputed matrix (observability, Markov/Toeplitz, reach and ``A^s`` blocks), laid out in one
buffer so that each product writes the next one's state in place (``_Disc.plan``, cached per
block length) -- BLAS instead of one small product per sample (bench/bench_predict.py). Regular
blocks (no holes, no rate decision) skip the per-sample bookkeeping too, and
:meth:`Predictor.push_sample` takes a live sample as plain numbers: Python-scalar screens and
one product when the sample is regular, the general path otherwise. Every path gives dlsim's
outputs to rounding (1e-10 of the output range, tests) for any split of the stream.

Gravity and start-up
--------------------
The platform IMU measures specific force, gravity included (+g on z). The state starts (and
restarts after a gap) at the steady state of that piece's first sample ``u0``
(``x = -A^-1 B u0``), so there is no start-up transient. The predicted output then carries
gravity like a real body IMU does, because a transmissibility is the identity at 0 Hz
(the body moves with the platform). Where a realization's static gain differs from that
identity (a guard: every catalog realization has H(0) = 1 since the muscle fix), the
difference ``(S - H(0)) u0`` is added to the piece's outputs, so gravity still comes out as +g.

Stream handling (each with a counter in :class:`PredictorCounters`)
--------------------------------------------------------------------
=======================  ===================================================================
input                    reaction
=======================  ===================================================================
first samples            **held** until ``rate_window`` intervals measure the rate (unless
                         ``rate_hz`` is given), then predicted at once
duplicate / older stamp  **drop** (``duplicates``, ``out_of_order``)
NaN / inf value          **drop** (``non_finite``); the hole is handled as below
clipped (any axis at or  **drop** (``saturated``), as every other consumer's sample screen
beyond saturation_mps2)  does (``wbv_ros.core.align.SATURATION_MPS2``); the hole as below
hole < gap_factor        **bridge** (``bridged``): the model steps over the missing samples
periods                  with the input interpolated (foh) or held (zoh), so model time stays
                         on the stamps
interval >= gap_factor   **gap** (``gaps``): reset the state at the steady state of the next
periods                  sample (``resets``)
rate change              **re-discretise** (``rate_changes``) when the median interval of a
                         group of ``rate_window`` intervals differs from the nominal by more
                         than ``rate_tolerance``; the continuous state is carried over
=======================  ===================================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.signal

from wbv_ros.core.align import SATURATION_MPS2
from wbv_ros.core.counters import Counters
from wbv_ros.core.errors import ConfigError, DataError, ModelError
from wbv_ros.core.models import BiodynamicModel, build_model, list_models, StateSpace
from wbv_ros.core.params import MOUNTING_PARAMS, Param

__all__ = ['AXES', 'FloatArray', 'is_model_file', 'LIFT', 'load_model', 'METHODS',
           'parse_overrides', 'PredictedBlock', 'PREDICTION_PARAMS', 'prediction_system',
           'Predictor', 'predictor_from_params', 'PredictorConfig', 'PredictorCounters',
           'RIG_MODEL']

FloatArray = NDArray[np.float64]
AXES = ('x', 'y', 'z')
METHODS = ('foh', 'zoh')
RIG_MODEL = 'rig'
"""Model name of the simulated rig's seated chain (``wbv_ros.core.rig``)."""


# ---------------------------------------------------------------------------- model look-up
def parse_overrides(items: str | Iterable[str] | None) -> dict[str, Any]:
    """
    Parse ``name=value`` overrides (``--set`` on the command line, ``set`` on the nodes).

    Parameters
    ----------
    items : str or iterable of str
        ``['k1=5.5e4', 'anthropometry=winter']``, or one string with the items separated by
        commas or white space.

    Returns
    -------
    dict
        Values converted to int, float or bool where they read as one, else str.

    Raises
    ------
    ConfigError
        An item is not ``name=value``.
    """
    if items is None:
        return {}
    if isinstance(items, str):
        items = items.replace(',', ' ').split()
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = str(item).partition('=')
        key, text = key.strip(), text.strip()
        if not sep or not key or not text:
            raise ConfigError(f'override {item!r} must look like name=value (e.g. k1=55000)')
        out[key] = _convert(text)
    return out


def _convert(text: str) -> Any:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text.lower() in ('true', 'false'):
        return text.lower() == 'true'
    return text


def is_model_file(spec: str) -> bool:
    """Tell whether ``spec`` names a model file rather than a catalog structure."""
    return spec.endswith(('.yaml', '.yml')) or os.sep in spec or Path(spec).is_file()


def load_model(spec: str, mass_kg: float | None = None, height_m: float | None = None,
               posture: str | None = None, overrides: Mapping[str, Any] | None = None
               ) -> BiodynamicModel:
    """
    Build a model from a catalog name or a model file, for one subject.

    Parameters
    ----------
    spec : str
        Catalog name (``list_models()``) or path of a model file (``wbv_ros.model/1``).
    mass_kg, height_m : float, optional
        Subject body mass [kg] and stature [m]; None keeps the model's (catalog default or
        file).
    posture : str, optional
        Seated posture; None keeps the model's.
    overrides : mapping, optional
        Parameter values and options by name (``{'k1': 5.5e4, 'anthropometry': 'winter'}``);
        for a file they replace the file's values.

    Raises
    ------
    ModelError
        Unknown name, unreadable or invalid file, unknown parameter, non-physical value.
    """
    overrides = dict(overrides or {})
    if not spec:
        raise ModelError('no model named (give a catalog name or a model file)')
    if spec in list_models():
        return build_model(spec, mass_kg, height_m, posture or None, overrides or None)
    if not is_model_file(spec):
        raise ModelError(f'unknown model {spec!r}: not a catalog name ({", ".join(list_models())})'
                         f' and not a model file')
    from wbv_ros.core.models import load_model_file, model_from_dict
    if not Path(spec).is_file():
        raise ModelError(f'model file {spec} does not exist')
    if mass_kg is None and height_m is None and not posture and not overrides:
        return load_model_file(spec)
    from wbv_ros.core.files import read_yaml
    try:
        doc = read_yaml(spec)
    except ConfigError as err:
        raise ModelError(str(err)) from None
    if not isinstance(doc, dict):
        raise ModelError(f'{spec}: top level must be a mapping')
    subject = dict(doc.get('subject') or {})
    for key, val in (('mass_kg', mass_kg), ('height_m', height_m), ('posture', posture)):
        if val:
            subject[key] = val
    doc['subject'] = subject
    params = dict(doc.get('parameters') or {})
    options = dict(doc.get('options') or {})
    for key, val in overrides.items():
        if key in params and isinstance(params[key], dict):
            params[key] = dict(params[key], value=val, source='override')
        else:
            options[key] = val
    doc['parameters'], doc['options'] = params, options
    try:
        return model_from_dict(doc)
    except ModelError as err:
        raise ModelError(f'{spec}: {err}') from err


def prediction_system(spec: str, mass_kg: float | None = None, height_m: float | None = None,
                      posture: str | None = None,
                      overrides: Mapping[str, Any] | None = None) -> StateSpace:
    """
    Build the continuous system a :class:`Predictor` runs for a model name.

    ``'rig'`` is the simulated rig's default chain (:func:`wbv_ros.core.rig.chain_state_space`,
    no subject options); anything else goes through :func:`load_model`.

    Raises
    ------
    ModelError
        As :func:`load_model`; subject options given for ``'rig'``.
    """
    if spec == RIG_MODEL:
        if mass_kg or height_m or posture or overrides:
            raise ModelError("model 'rig' (the simulated rig's chain) takes no subject or "
                             'parameter options')
        from wbv_ros.core.rig import chain_state_space
        return chain_state_space()
    return load_model(spec, mass_kg, height_m, posture, overrides).state_space()


# ---------------------------------------------------------------------------- predictor
@dataclass(frozen=True)
class PredictorConfig:
    """
    Settings of a :class:`Predictor`.

    Parameters
    ----------
    method : {'foh', 'zoh'}
        Discretisation (first- or zero-order hold of the input between samples).
    rate_window : int
        Intervals per rate estimate (median of each consecutive group).
    rate_tolerance : float
        Relative change of the median interval that re-discretises the model.
    gap_factor : float
        An interval of at least ``gap_factor`` nominal periods is a gap (state reset);
        shorter holes are bridged.
    rate_hz : float
        Known input rate [Hz] to start with (no hold at start-up); 0 measures it.
    saturation_mps2 : float
        A sample with any axis at or beyond this magnitude is clipped and dropped [m/s²];
        0 disables the check (the same level as the aligner and the comfort meters).
    """

    method: str = 'foh'
    rate_window: int = 32
    rate_tolerance: float = 0.05
    gap_factor: float = 2.5
    rate_hz: float = 0.0
    saturation_mps2: float = SATURATION_MPS2

    def __post_init__(self) -> None:
        """Check the values (ConfigError, one line)."""
        if self.method not in METHODS:
            raise ConfigError(f'method={self.method!r} must be one of {METHODS}')
        if isinstance(self.rate_window, bool) or not isinstance(self.rate_window, int) \
                or self.rate_window < 2:
            raise ConfigError(f'rate_window={self.rate_window!r} must be an integer >= 2')
        for name, lo in (('rate_tolerance', 0.0), ('gap_factor', 1.0), ('rate_hz', -1e-300)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float)) \
                    or not math.isfinite(val) or not val > lo:
                raise ConfigError(f'{name}={val!r} must be a number > {max(lo, 0.0):g}')
        sat = self.saturation_mps2
        if isinstance(sat, bool) or not isinstance(sat, (int, float)) \
                or not math.isfinite(sat) or sat < 0:
            raise ConfigError(f'saturation_mps2={sat!r} must be a number >= 0')


@dataclass
class PredictorCounters(Counters):
    """What happened to the platform samples (reactions of the module docstring)."""

    received: int = 0
    predicted: int = 0
    held: int = 0
    duplicates: int = 0
    out_of_order: int = 0
    non_finite: int = 0
    saturated: int = 0
    bridged: int = 0
    gaps: int = 0
    resets: int = 0
    rate_changes: int = 0
    rate_hz: float = math.nan


class PredictedBlock(NamedTuple):
    """
    Predicted samples of one body segment.

    Attributes
    ----------
    t_ns : ndarray of int64, shape (n,)
        Stamps of the platform samples they were predicted from [ns].
    acc : ndarray, shape (n, 3)
        Predicted specific force x, y, z [m/s^2]; NaN on axes the model does not predict.
    """

    t_ns: NDArray[np.int64]
    acc: FloatArray


LIFT = 20
"""Longest lifted step of the recursion [samples] (the chain of :meth:`_Disc.plan`)."""

_CHUNK = 1000
"""Samples per chain plan: longer blocks go in pieces of this length (bounded buffers)."""


class _Plan(NamedTuple):
    """
    The chain of lifted steps over ``k`` samples, in one flat buffer (``_Disc.plan``).

    Layout ``[x0 | U0 | Y0 | x1 | U1 | Y1 | ... | x_S]``: step i reads ``[x_i, U_i]`` and
    writes ``[Y_i, x_{i+1}]`` right after it, which is the start of step i+1's operand -- no
    copy between steps, one ``np.dot(..., out=)`` each. The inputs go in with one ``put``,
    the outputs come out with one ``take``.
    """

    buf: FloatArray
    uidx: NDArray[np.intp]
    yidx: NDArray[np.intp]
    steps: tuple[tuple[Callable[..., FloatArray], FloatArray, FloatArray], ...]
    xend: slice


@dataclass(frozen=True)
class _Disc:
    """
    One discretisation: xi[k+1] = ad xi[k] + bd u[k]; y = c xi + dd u; x = xi + g u.

    Row-vector form (``x @ at``) with the lifted matrices over ``LIFT`` samples: ``obs``
    (n, L·p) maps the start state to the block's outputs, ``toe`` (L·m, L·p) the block's
    inputs to its outputs (block upper triangular: input j reaches outputs k >= j), ``reach``
    (L·m, n) the inputs to the end state and ``phi`` = at^L. The leading r samples of a block
    use the leading rows/columns of ``obs`` and ``toe`` and the trailing rows of ``reach``.
    The lifted output columns are segment-major, three axes each (``Predictor._out_cols``;
    axes a model does not predict are zero columns, set to NaN afterwards), so a segment's
    block is a plain slice; ``ct``/``ddt`` keep the system's output order (``discrete``).
    """

    dt_ns: float
    at: FloatArray
    bt: FloatArray
    ct: FloatArray
    ddt: FloatArray
    g: FloatArray
    obs: FloatArray
    toe: FloatArray
    reach: FloatArray
    phi: FloatArray
    powers: tuple[FloatArray, ...]
    steps: dict[int, FloatArray] = field(default_factory=dict)
    plans: dict[int, _Plan] = field(default_factory=dict)

    def step(self, r: int) -> FloatArray:
        """
        Return the matrix of ``r`` <= ``LIFT`` samples: ``[x, u_1..u_r] @ W = [y_1..y_r, x']``.

        Built on first use (a stream uses a few sizes).
        """
        w = self.steps.get(r)
        if w is None:
            n, m, q = self.at.shape[0], self.bt.shape[0], self.obs.shape[1] // LIFT
            w = np.empty((n + r * m, r * q + n))
            w[:n, :r * q] = self.obs[:, :r * q]
            w[:n, r * q:] = self.powers[r]
            w[n:, :r * q] = self.toe[:r * m, :r * q]
            w[n:, r * q:] = self.reach[(LIFT - r) * m:]
            self.steps[r] = w
        return w

    def step_state_first(self) -> FloatArray:
        """``step(1)`` with the columns swapped: ``[x, u] @ W = [x', y]``."""
        w = self.steps.get(0)
        if w is None:
            w1 = self.step(1)
            q = w1.shape[1] - self.at.shape[0]
            w = np.ascontiguousarray(np.concatenate([w1[:, q:], w1[:, :q]], axis=1))
            self.steps[0] = w
        return w

    def plan(self, k: int) -> _Plan:
        """
        Return the chain of lifted steps over ``k`` <= ``_CHUNK`` samples (cached per length).

        ``k // LIFT`` steps of ``LIFT`` samples, then one of the remainder: a step of ``s``
        samples is one product of (n + s·m) × (s·q + n), so long steps pay less per-call
        overhead, and steps of at most ``LIFT`` keep the matrices in cache and the lifted
        Toeplitz part (s² m q) small (bench/bench_predict.py chose ``LIFT``).
        """
        plan = self.plans.get(k)
        if plan is not None:
            return plan
        n, m, q = self.at.shape[0], self.bt.shape[0], self.obs.shape[1] // LIFT
        nfull, r = divmod(k, LIFT)
        sizes = [LIFT] * nfull + ([r] if r else [])
        # Offsets of the steps' operands; LIFT-sample steps are evenly spaced.
        starts = np.arange(len(sizes)) * (n + LIFT * (m + q))
        buf = np.zeros(int(starts[-1]) + n + sizes[-1] * (m + q) + n)
        uidx = ((starts + n)[:, None] + np.arange(LIFT * m)).ravel()[:k * m]
        yidx = ((starts + n + np.array(sizes) * m)[:, None] + np.arange(LIFT * q))
        yidx = np.concatenate([yidx[:nfull].ravel(), yidx[nfull:, :r * q].ravel()])
        full, last = self.step(LIFT), self.step(sizes[-1])
        steps = []
        for i, a in enumerate(starts.tolist()):
            s, w = (LIFT, full) if i < nfull else (r, last)
            y0 = a + n + s * m
            # The operand's bound ``dot`` (a third cheaper per call than np.dot(a, w, out)).
            steps.append((buf[a:y0].dot, w, buf[y0:y0 + s * q + n]))
        end = int(starts[-1]) + n + sizes[-1] * (m + q)
        plan = _Plan(buf, uidx, yidx.reshape(k, q), tuple(steps), slice(end, end + n))
        if len(self.plans) >= 16:  # an irregular replay: many lengths, rebuilt cheaply
            self.plans.clear()
        self.plans[k] = plan
        return plan

    def run(self, x: FloatArray, uu: FloatArray) -> tuple[FloatArray, FloatArray]:
        """
        Run ``uu`` (k, m) from state ``x``: the outputs (k, q) and the end state.

        Blocks longer than ``_CHUNK`` go chunk by chunk (the same plan each time).
        """
        k = uu.shape[0]
        if k > _CHUNK:
            y = np.empty((k, self.obs.shape[1] // LIFT))
            for i in range(0, k, _CHUNK):
                y[i:i + _CHUNK], x = self.run(x, uu[i:i + _CHUNK])
            return y, x
        if k == 0:
            return np.empty((0, self.obs.shape[1] // LIFT)), x
        buf, uidx, yidx, steps, xend = self.plans.get(k) or self.plan(k)
        buf[:x.size] = x
        buf.put(uidx, uu)
        for dot, w, o in steps:
            dot(w, o)
        # The end state stays a view into the buffer: the next run copies it in first.
        return buf.take(yidx), buf[xend]


def _lift(at: FloatArray, bt: FloatArray, ct: FloatArray, ddt: FloatArray, lift: int
          ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, tuple[FloatArray, ...]]:
    """Lifted matrices of :class:`_Disc` (``obs``, ``toe``, ``reach``, ``phi``, powers)."""
    n, m, p = at.shape[0], bt.shape[0], ct.shape[1]
    powers = [np.eye(n)]
    for _ in range(lift):
        powers.append(powers[-1] @ at)
    obs = np.concatenate([pw @ ct for pw in powers[:lift]], axis=1) if n else \
        np.zeros((0, lift * p))
    # Markov parameters: h[0] = D, h[k] = B A^(k-1) C (row form).
    h = [ddt] + [bt @ powers[k - 1] @ ct if n else np.zeros((m, p)) for k in range(1, lift)]
    toe = np.zeros((lift * m, lift * p))
    for j in range(lift):
        for k in range(j, lift):
            toe[j * m:(j + 1) * m, k * p:(k + 1) * p] = h[k - j]
    reach = np.concatenate([bt @ powers[lift - 1 - j] for j in range(lift)], axis=0) if n \
        else np.zeros((lift * m, 0))
    return obs, toe, reach, powers[lift], tuple(powers)


class Predictor:
    """
    Predicted body accelerations from the platform IMU stream, block by block.

    Parameters
    ----------
    system : StateSpace or BiodynamicModel
        Continuous model: inputs ``platform.<axis>``, outputs ``<segment>.<axis>``
        (absolute accelerations [m/s^2]). A ``BiodynamicModel`` is realized with
        ``state_space()``.
    config : PredictorConfig, optional
        Settings.

    Raises
    ------
    ModelError
        The system is discrete, unstable (the message gives the largest pole real part), or
        its channels are not named ``platform.<axis>`` / ``<segment>.<axis>``.
    """

    def __init__(self, system: StateSpace | BiodynamicModel,
                 config: PredictorConfig | None = None) -> None:
        if isinstance(system, BiodynamicModel):
            system = system.state_space()
        if system.isdiscrete:
            raise ModelError('the predictor needs the continuous model (dt = 0)')
        name = system.name or 'model'
        if not system.is_stable():
            worst = float(np.max(system.poles().real)) if system.nstates else 0.0
            raise ModelError(
                f'{name}: refusing an unstable system (max Re(pole) = {worst:.4g} 1/s): its '
                f'prediction would diverge; use the catalog defaults of this model (drop the '
                f'overrides that destabilise it, e.g. anthropometry=winter on the seated '
                f'1-DOF), or a model identified by `wbv-ros identify`, which is stable by '
                f'construction (`wbv-ros model {name}` reports the poles)')
        self.system = system
        self.config = config or PredictorConfig()
        self.input_columns = [_axis_index(lab, 'platform', 'input') for lab in
                              system.input_labels]
        segments: dict[str, list[tuple[int, int]]] = {}
        for o, lab in enumerate(system.output_labels):
            seg, _, axis = lab.partition('.')
            if not seg or axis not in AXES:
                raise ModelError(f'output {lab!r} must be <segment>.<axis>, axis in x, y, z')
            segments.setdefault(seg, []).append((o, AXES.index(axis)))
        self._out_map = segments
        self._out_idx = {}
        for seg, cols in segments.items():
            idx = np.full(3, system.noutputs, dtype=np.intp)
            for o, a in cols:
                idx[a] = o
            self._out_idx[seg] = idx
        self.segments = tuple(segments)
        self.axes = {s: tuple(AXES[a] for _, a in v) for s, v in segments.items()}
        n = system.nstates
        self._xss = (np.linalg.solve(system.a, -system.b) if n
                     else np.zeros((0, system.ninputs)))
        h0 = system.d + (system.c @ self._xss if n else 0.0)
        target = np.zeros_like(h0)
        for o, lab in enumerate(system.output_labels):
            axis = lab.partition('.')[2]
            if f'platform.{axis}' in system.input_labels:
                target[o, system.input_labels.index(f'platform.{axis}')] = 1.0
        fix = target - h0
        self.static_gain = h0
        # Lifted outputs in segment-major x, y, z columns (missing axes: the zero column p).
        out_cols = np.concatenate([self._out_idx[seg] for seg in self.segments])
        self._out_cols = out_cols
        self._q = int(out_cols.size)
        miss = np.flatnonzero(out_cols == system.noutputs)
        self._nan_cols = miss if miss.size else None
        self._seg_slices = tuple((seg, slice(3 * i, 3 * i + 3))
                                 for i, seg in enumerate(self.segments))
        self._dc_fix = None if np.max(np.abs(fix)) < 1e-9 else self._seg_layout(fix.T)
        self._cols_identity = self.input_columns == [0, 1, 2]
        # The input columns as a slice where they are evenly spaced (every catalog model: a
        # strided view instead of a fancy-indexed copy), else the index list.
        ic = self.input_columns
        step = ic[1] - ic[0] if len(ic) > 1 else 1
        self._in_cols: slice | list[int] = (
            slice(ic[0], ic[-1] + 1, step)
            if step > 0 and ic == list(range(ic[0], ic[-1] + 1, step)) else list(ic))
        # The single-sample path: operand positions of the inputs, and the row added to the
        # product's output (NaN on the missing axes, +0.0 elsewhere: exact) -- one ufunc call
        # that also makes the returned copy.
        self._in_pos = tuple((n + j, col) for j, col in enumerate(self.input_columns))
        self._nan_row: FloatArray | None = None
        if self._nan_cols is not None:
            self._nan_row = np.zeros((1, self._q))
            self._nan_row[0, self._nan_cols] = np.nan
        sat = self.config.saturation_mps2
        self._limit = sat if sat > 0 else math.inf  # abs(v) < inf also screens NaN and inf
        # Two buffers [x, u | y] the single-sample path alternates between: the state stays
        # where the last product wrote it (no copy), the next input goes after it. Views
        # per buffer: (operand [x, u], product [x', y], x, y as one row, the operand's dot).
        m, q = system.ninputs, self._q
        bufs = (np.zeros(n + max(q, m)), np.zeros(n + max(q, m)))
        self._pp = tuple((z[:n + m], z[:n + q], z[:n], z[n:n + q].reshape(1, q), z[:n + m].dot)
                         for z in bufs)
        self._n = n
        # The intervals of a block [ns], integer and as float (exact below 2^53 ns).
        self._dbuf, self._ibuf = np.empty(64), np.empty(64, dtype=np.int64)
        self._rtol = float(self.config.rate_tolerance)
        self._rate_window = self.config.rate_window
        # Fast paths take intervals within [0.5, 1.5) periods: one step, never a gap.
        self._fast = self.config.gap_factor > 1.5
        self._cache: dict[float, _Disc] = {}
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream: state, rate estimate, held samples and counters."""
        cfg = self.config
        self.counters = PredictorCounters()
        self._nominal: float | None = 1e9 / cfg.rate_hz if cfg.rate_hz > 0 else None
        self._disc: _Disc | None = (self._discretize(self._nominal)
                                    if self._nominal is not None else None)
        if self._nominal is not None:
            self.counters.rate_hz = 1e9 / self._nominal
        self._last_t: int | None = None
        self._last_u: FloatArray | None = None
        self._group: list[int] = []
        self._group_steady = True  # every interval in _group within the rate tolerance
        self._held_t: list[int] = []
        self._held_u: list[FloatArray] = []
        self._x = np.zeros(self.system.nstates)
        self._ref = np.zeros(self.system.ninputs)
        self._shift: FloatArray | None = None
        self._dyn_t: int | None = None  # last sample run through the model
        self._dyn_u: FloatArray | None = np.zeros(self.system.ninputs)
        self._dyn_vals: tuple[float, ...] = ()
        self._update_lean()

    @property
    def rate_hz(self) -> float:
        """Rate the model is discretised at [Hz] (NaN before it is measured)."""
        return math.nan if self._nominal is None else 1e9 / self._nominal

    @property
    def discrete(self) -> StateSpace | None:
        """The discretised system in use (None before the rate is known)."""
        d = self._disc
        if d is None:
            return None
        s = self.system
        return StateSpace(d.at.T, d.bt.T, d.ct.T, d.ddt.T, d.dt_ns * 1e-9, s.input_labels,
                          s.output_labels, s.name)

    @property
    def model_name(self) -> str:
        """Name of the system."""
        return self.system.name or 'model'

    def _discretize(self, dt_ns: float) -> _Disc:
        key = float(dt_ns)
        if key in self._cache:
            return self._cache[key]
        s = self.system
        dt = key * 1e-9
        n, m = s.nstates, s.ninputs
        if n:
            ad, bd, cd, dd, _ = scipy.signal.cont2discrete((s.a, s.b, s.c, s.d), dt,
                                                           method=self.config.method)
            if self.config.method == 'foh':
                # scipy's foh state is xi = x - G u with dd = d + c G: recover G from dd.
                g = _foh_feedthrough(s.a, s.b, dt)
            else:
                g = np.zeros((n, m))
        else:
            ad, bd, cd, dd, g = s.a, s.b, s.c, s.d, np.zeros((0, m))
        at, bt, ct, ddt = (np.ascontiguousarray(np.asarray(x, dtype=np.float64).T)
                           for x in (ad, bd, cd, dd))
        disc = _Disc(key, at, bt, ct, ddt, g,
                     *_lift(at, bt, self._seg_layout(ct), self._seg_layout(ddt), LIFT))
        # The matrices every stream uses, built with the discretisation (not on the first
        # samples): the full lifted step and the single-sample path's steps[0].
        disc.step(LIFT)
        disc.step_state_first()
        if len(self._cache) > 16:
            self._cache.clear()
        self._cache[key] = disc
        return disc

    def _seg_layout(self, rows: FloatArray) -> FloatArray:
        """Output columns (row form, p of them) in the lifted segment-major layout."""
        ext = np.concatenate([rows, np.zeros((rows.shape[0], 1))], axis=1)
        return np.ascontiguousarray(ext[:, self._out_cols])

    # -- streaming ---------------------------------------------------------------------------
    def push(self, t_ns: ArrayLike, acc: ArrayLike) -> dict[str, PredictedBlock]:
        """
        Add platform samples; return the predictions they complete.

        Parameters
        ----------
        t_ns : array_like of int, shape (n,)
            ``header.stamp`` of each platform sample [ns].
        acc : array_like, shape (n, 3)
            Platform specific force x, y, z [m/s^2] (gravity included).

        Returns
        -------
        dict
            Segment → :class:`PredictedBlock` (empty blocks while the rate is being measured).
        """
        t = np.asarray(t_ns, dtype=np.int64)
        if t.ndim != 1:
            t = t.reshape(-1)
        v = np.asarray(acc, dtype=np.float64)
        if v.ndim != 2 or v.shape[1] != 3:
            v = v.reshape(-1, 3)
        if t.shape[0] != v.shape[0]:
            raise DataError(f'platform: {t.shape[0]} stamps but {v.shape[0]} samples')
        k = t.shape[0]
        if k == 1:
            t0 = int(t[0])
            ts, y = self.push_sample(t0, *v[0].tolist())
            tt = t.copy() if ts == [t0] else np.array(ts, dtype=np.int64)
        elif k and self._last_t == self._dyn_t and self._disc is not None \
                and not self._held_t and self._fast:
            tt, y = self._push_block(t, v) or self._push_rows(t, v, False)
        else:
            tt, y = self._push_rows(t, v)
        new = tuple.__new__  # PredictedBlock(...) without its Python-level __new__
        return {seg: new(PredictedBlock, (tt, y[:, sl])) for seg, sl in self._seg_slices}

    def push_sample(self, t_ns: int, x: float, y: float, z: float
                    ) -> tuple[list[int], FloatArray]:
        """
        Add one platform sample given as plain numbers: the lean live entry point.

        The same predictions and counters as ``push([t_ns], [[x, y, z]])``: a regular sample
        (rate known, one nominal period after the last one, finite and unclipped, no rate
        group that changes the rate) takes one product with Python-scalar checks; anything
        else goes through the general path of :meth:`push`.

        Parameters
        ----------
        t_ns : int
            ``header.stamp`` of the platform sample [ns].
        x, y, z : float
            Platform specific force [m/s^2] (gravity included).

        Returns
        -------
        t_ns : list of int
            Stamps of the predicted samples (``[t_ns]`` for a regular sample; none while the
            rate is measured or for a dropped sample; the held ones when the rate is known).
        acc : ndarray, shape (len(t_ns), 3 * len(segments))
            Predicted specific force [m/s^2], segment-major: segment ``i`` of
            :attr:`segments` in columns ``3i, 3i+1, 3i+2`` (x, y, z; NaN on axes the model
            does not predict). A new array each call.
        """
        # The cheap path (the rules of _regular_block with Python scalars; a numpy call
        # costs about a microsecond, a fifth of the budget): rate known, nothing held, no
        # pending state shift, the last accepted sample run through the model (these four
        # in one flag, _lean, kept by every path that changes them), the sample
        # finite (NaN fails every comparison) and unclipped, one nominal period after the
        # last, no completed rate group that changes the rate. Then one product between two
        # ping-pong buffers: the state stays where the product wrote it.
        lim = self._limit
        last = self._last_t
        nom = self._nominal
        if self._lean and last is not None and nom is not None \
                and -lim < x < lim and -lim < y < lim and -lim < z < lim \
                and 0.5 * nom <= t_ns - last < 1.5 * nom:
            d = t_ns - last
            tol = self._rtol
            steady = self._group_steady and abs(d - nom) <= tol * nom
            group = self._group
            group.append(d)
            ok = True
            if len(group) >= self._rate_window:
                if not steady:
                    srt = sorted(group)
                    w = len(srt)
                    med = (srt[(w - 1) // 2] + srt[w // 2]) / 2  # as np.median
                    ok = abs(med / nom - 1.0) <= tol
                if ok:
                    group.clear()
                    self._group_steady = True
                else:
                    group.pop()  # a rate change: the general path decides
            else:
                self._group_steady = steady
            if ok:  # one model step (inline: a call costs a few % of the budget)
                (zin, _, zx, _, zdot), (_, out, ox, oy, _) = bi, bo = self._pp
                if self._x is not zx:
                    zx[:] = self._x
                if self._cols_identity:
                    n = self._n
                    zin[n] = x
                    zin[n + 1] = y
                    zin[n + 2] = z
                else:
                    xyz = (x, y, z)
                    for pos, col in self._in_pos:
                        zin[pos] = xyz[col]
                zdot(self._disc.steps[0], out)  # type: ignore[union-attr]
                nan_row = self._nan_row
                row = oy.copy() if nan_row is None else oy + nan_row
                self._x = ox
                self._pp = (bo, bi)
                if self._dc_fix is not None:
                    row += self._ref @ self._dc_fix
                self._dyn_u = None  # built from _dyn_vals when a hole needs it
                self._dyn_vals = (x, y, z)
                self._last_t = self._dyn_t = t_ns
                cnt = self.counters
                cnt.received += 1
                cnt.predicted += 1
                return [t_ns], row
        t, rows = self._push_rows(np.array([t_ns], dtype=np.int64),
                                  np.array([[x, y, z]], dtype=np.float64))
        return t.tolist(), rows

    def _push_rows(self, t: NDArray[np.int64], v: FloatArray, fast: bool = True
                   ) -> tuple[NDArray[np.int64], FloatArray]:
        """
        :meth:`push` on checked arrays: stamps and segment-major rows (``_rows``).

        ``fast=False``: the caller tried :meth:`_push_block` already.
        """
        out = self._general(t, v, fast)
        self._update_lean()
        return out

    def _update_lean(self) -> None:
        """Tell whether the next regular sample may take ``push_sample``'s cheap path."""
        last = self._last_t
        self._lean = last is not None and last == self._dyn_t and self._disc is not None \
            and self._fast and self._shift is None and not self._held_t

    def _general(self, t: NDArray[np.int64], v: FloatArray, fast: bool
                 ) -> tuple[NDArray[np.int64], FloatArray]:
        """Run the body of :meth:`_push_rows` (every path that changes the stream state)."""
        if fast and self._last_t == self._dyn_t and t.shape[0] > 1 and self._disc is not None \
                and not self._held_t and self._fast:
            done = self._push_block(t, v)
            if done is not None:
                return done
        if self._dyn_t is None and self._disc is not None and t.size > 1:
            # The start (state at steady state) goes sample by sample; the rest of a long
            # block may then take the regular path.
            ta, ya = self._push_rows(t[:1], v[:1])
            tb, yb = self._push_rows(t[1:], v[1:])
            return np.concatenate([ta, tb]), np.concatenate([ya, yb])
        c = self.counters
        c.received += t.size
        ok = np.all(np.isfinite(v), axis=1)
        c.non_finite += int(np.count_nonzero(~ok))
        sat = self.config.saturation_mps2
        if sat > 0:
            clipped = ok & np.any(np.abs(v) >= sat, axis=1)
            if clipped.any():
                c.saturated += int(np.count_nonzero(clipped))
                ok &= ~clipped
        u_all = v[:, self.input_columns]  # a copy: held and bridged rows outlive the call
        out_t: list[int] = []
        out_y: list[FloatArray] = []
        if self._regular_block(t, u_all, ok, out_t, out_y):
            return self._rows(out_t, out_y)
        run: _Run | None = None
        last_t = self._last_t
        for i in np.flatnonzero(ok).tolist():
            ti = int(t[i])
            if last_t is not None and ti <= last_t:
                if ti == last_t:
                    c.duplicates += 1
                else:
                    c.out_of_order += 1
                continue
            ui = u_all[i]
            switch = False
            if last_t is not None:
                switch = self._rate_step(ti - last_t)
            last_t = ti
            if self._disc is None:
                self._held_t.append(ti)
                self._held_u.append(ui)
                if self._nominal is not None:  # the rate is now known: release the held
                    run = self._release(run, out_t, out_y)
                continue
            run = self._advance(run, ti, ui, out_t, out_y)
            if switch:
                run = self._switch(run, out_t, out_y)
        self._last_t = last_t
        if run is not None:
            self._finish(run, out_t, out_y)
        c.held = len(self._held_t)
        return self._rows(out_t, out_y)

    def _push_block(self, t: NDArray[np.int64], v: FloatArray
                    ) -> tuple[NDArray[np.int64], FloatArray] | None:
        """
        Predict a block with steady intervals: the cheap path of :meth:`push` (None: general).

        Every sample finite and unclipped, every interval within the rate tolerance of the
        nominal one (so no group median can change the rate and only the group remainder is
        carried), then :meth:`_lifted`.
        """
        # Cheap sufficient checks first (one product each, a numpy reduction costs more),
        # the exact ones only when they fail: sum(v²) < lim² bounds every |v| (and fails on
        # NaN/inf); sum((d - nom)²) <= (tol·nom)² bounds every interval d.
        lim = self._limit
        vr = v.ravel()
        if not vr.dot(vr) < lim * lim and not np.abs(v).max() < lim:
            return None
        nom = self._nominal
        disc = self._disc
        assert nom is not None and disc is not None
        if not self._group_steady:
            return None
        tol = min(self._rtol, 0.49) * nom  # within 0.5 periods: one step, never a hole
        last = self._dyn_t
        start = last is None  # the stream's first samples (or the first after reset)
        t0, tn = t[::t.shape[0] - 1].tolist()
        d0 = 0
        if last is not None:
            d0 = t0 - last
            if not abs(d0 - nom) <= tol:
                return None
        k = t.shape[0]
        nd = k - 1
        if self._dbuf.shape[0] < nd:
            self._dbuf = np.empty(max(nd, 2 * self._dbuf.shape[0]))
            self._ibuf = np.empty(self._dbuf.shape[0], dtype=np.int64)
        dd = self._dbuf[:nd]
        di = self._ibuf[:nd]
        np.subtract(t[1:], t[:-1], out=di)  # the exact integer intervals,
        dd[:] = di                          # then as float (faster than a casting subtract)
        # sum((d - nom)²) from sum(d²) and sum(d) = tn - t0: rounding is ~1e-16 of nd·nom²,
        # far inside the 2 % margin (the terms cancel only when every d is near nom).
        dev = float(dd.dot(dd)) - nom * (2.0 * (tn - t0) - nd * nom)
        if not dev <= 0.98 * tol * tol and not np.abs(dd - nom).max() <= tol:
            return None
        group = self._group
        keep = (len(group) + nd + (not start)) % self._rate_window
        if keep == 0:
            tail: list[int] = []
        elif keep <= nd:
            tail = di[nd - keep:].tolist()
        else:
            tail = group[len(group) - (keep - k):] + [d0] + di.tolist()
        self._group = tail
        self._group_steady = True
        u = v if self._cols_identity else v[:, self._in_cols]
        c = self.counters
        if start:  # the state at the steady state of the first sample, as in _advance
            u0 = u[0]
            self._ref = u0.copy()
            self._x = self._xss @ u0 - disc.g @ u0
            self._shift = None
            c.resets += 1
        y = self._lifted(disc, u)
        if self._nan_row is not None:
            np.add(y, self._nan_row, out=y)  # NaN on the missing axes (+0.0 elsewhere: exact)
        c.received += k
        c.predicted += k
        c.held = 0
        self._last_t = self._dyn_t = tn
        self._dyn_u = u[-1].copy()
        self._lean = True  # rate known, nothing held, no pending shift, all run
        return t.copy(), y

    def _regular_block(self, t: NDArray[np.int64], u_all: FloatArray, ok: NDArray[np.bool_],
                       out_t: list[int], out_y: list[FloatArray]) -> bool:
        """
        Predict a block at once when the per-sample rules have nothing to do; else False.

        Regular means: rate known and nothing held, stamps increasing from the last sample,
        every interval one nominal period (no hole to bridge, no gap), and no completed
        rate group that changes the rate. Non-finite samples are dropped first, as in the
        per-sample path, so the result is what that path would give.
        """
        if self._disc is None or self._held_t or self._dyn_t is None or \
                self._last_t != self._dyn_t or self._nominal is None:
            return False
        if self.config.gap_factor <= 1.5:
            return False
        if t.size <= 4:  # a live message or a few: Python scalars beat numpy reductions
            if not all(ok.tolist()):
                t, u_all = t[ok], u_all[ok]
            ts = t.tolist()
            if not ts:
                return True
            prev, d = self._dyn_t, []
            for ti in ts:
                d.append(ti - prev)
                prev = ti
            # round(q) == 1 for every interval: no duplicate, no hole, no gap.
            lo, hi = 0.5 * self._nominal, 1.5 * self._nominal
            if not all(lo <= di < hi for di in d):
                return False
            tol = self.config.rate_tolerance * self._nominal
            steady = all(abs(di - self._nominal) <= tol for di in d)
            group = self._group + d
        else:
            if not ok.all():
                t, u_all = t[ok], u_all[ok]
            if t.size == 0:
                return True
            dd = np.empty(t.size, dtype=np.int64)
            dd[0] = t[0] - self._dyn_t
            np.subtract(t[1:], t[:-1], out=dd[1:])
            dev = np.abs(dd / self._nominal - 1.0)
            if not dev.max() < 0.5:
                return False
            steady = bool(dev.max() <= self.config.rate_tolerance)
            group = self._group + dd.tolist()
            ts = None
        w = self.config.rate_window
        full = len(group) // w * w
        # Every interval within the rate tolerance (and the carried ones were): no group
        # median can leave it, so the medians need not be taken.
        steady = steady and self._group_steady
        if full and not steady:
            med = np.median(np.asarray(group[:full], dtype=np.int64).reshape(-1, w), axis=1)
            if np.any(np.abs(med / self._nominal - 1.0) > self.config.rate_tolerance):
                return False
        self._group = group[full:]
        self._group_steady = steady or not self._group
        out_y.append(self._lifted(self._disc, u_all))
        out_t.extend(t.tolist() if ts is None else ts)
        self.counters.predicted += t.size
        ti = out_t[-1]
        self._last_t = self._dyn_t = ti
        self._dyn_u = u_all[-1].copy()
        self.counters.held = 0
        return True

    def flush(self) -> dict[str, PredictedBlock]:
        """
        Predict samples still held for the rate estimate (end of a short record).

        The rate is taken from the intervals seen so far; needs at least two held samples.
        """
        if self._disc is not None or len(self._held_t) < 2:
            return self._assemble([], [])
        held = np.asarray(self._held_t, dtype=np.int64)
        self._set_nominal(held[1:] - held[:-1])  # np.diff, typed as int64
        out_t: list[int] = []
        out_y: list[FloatArray] = []
        run = self._release(None, out_t, out_y)
        if run is not None:
            self._finish(run, out_t, out_y)
        self.counters.held = 0
        self._update_lean()
        return self._assemble(out_t, out_y)

    def _rate_step(self, d: int) -> bool:
        """Count one interval; True when it completes a group that changes the rate."""
        self._group.append(d)
        if abs(d / self._nominal - 1.0) > self.config.rate_tolerance if self._nominal else True:
            self._group_steady = False
        if len(self._group) < self.config.rate_window:
            return False
        group = np.asarray(self._group, dtype=np.int64)
        self._group = []
        self._group_steady = True
        if self._nominal is None:
            self._set_nominal(group)
            return False
        med = float(np.median(group))
        if abs(med / self._nominal - 1.0) <= self.config.rate_tolerance:
            return False
        self._set_nominal(group)
        self.counters.rate_changes += 1
        return True

    def _set_nominal(self, intervals: NDArray[np.int64]) -> None:
        med = float(np.median(intervals))
        near = intervals[np.abs(intervals / med - 1.0) <= max(self.config.rate_tolerance, 0.25)]
        # The mean of the regular intervals: jitter averages out (the median would not).
        self._nominal = float(np.mean(near)) if near.size else med
        self.counters.rate_hz = 1e9 / self._nominal

    def _release(self, run: _Run | None, out_t: list[int], out_y: list[FloatArray]
                 ) -> _Run | None:
        assert self._nominal is not None
        self._disc = self._discretize(self._nominal)
        held_t, held_u = self._held_t, self._held_u
        self._held_t, self._held_u = [], []
        for ti, ui in zip(held_t, held_u):
            run = self._advance(run, ti, ui, out_t, out_y)
        return run

    def _advance(self, run: _Run | None, ti: int, ui: FloatArray, out_t: list[int],
                 out_y: list[FloatArray]) -> _Run:
        """Add one sample to the current run (starting a new piece on a gap)."""
        disc = self._disc
        assert disc is not None and self._nominal is not None
        c = self.counters
        last = self._dyn_t
        reset = last is None
        if last is not None:
            d = ti - last
            reset = d >= self.config.gap_factor * self._nominal
            if reset:
                c.gaps += 1
        if reset:
            if run is not None:
                self._finish(run, out_t, out_y)
            self._ref = ui.copy()
            self._x = self._xss @ ui - disc.g @ ui
            self._shift = None
            c.resets += 1
            run = _Run(disc)
        else:
            if run is None:
                run = _Run(disc)
            q = int(round(d / self._nominal))
            if q > 1:  # a short hole: step over the missing samples
                c.bridged += 1
                prev = self._last_input()
                for j in range(1, q):
                    w = j / q if self.config.method == 'foh' else 0.0
                    run.u.append(prev + (ui - prev) * w)
                    run.real.append(False)
        run.u.append(ui)
        run.real.append(True)
        run.t.append(ti)
        self._dyn_t = ti
        self._dyn_u = ui
        return run

    def _last_input(self) -> FloatArray:
        """Input of the last sample run through the model (the start of a bridged hole)."""
        if self._dyn_u is None:
            self._dyn_u = np.array([self._dyn_vals[i] for i in self.input_columns])
        return self._dyn_u

    def _switch(self, run: _Run, out_t: list[int], out_y: list[FloatArray]) -> _Run | None:
        """Re-discretise at the new nominal rate, carrying the continuous state."""
        assert self._nominal is not None
        self._finish(run, out_t, out_y)
        old = self._disc
        assert old is not None
        self._disc = self._discretize(self._nominal)
        # x = xi + G u: the next sample's input converts the carried xi (pending shift).
        self._shift = old.g - self._disc.g
        return None

    def _finish(self, run: _Run, out_t: list[int], out_y: list[FloatArray]) -> None:
        """Run the model over a run's inputs; collect the real samples' outputs."""
        if not run.u:
            return
        uu = np.asarray(run.u, dtype=np.float64)
        y = self._lifted(run.disc, uu)
        out_y.append(y if len(run.t) == len(run.real) else y[np.asarray(run.real, dtype=bool)])
        out_t.extend(run.t)
        self.counters.predicted += len(run.t)
        run.u.clear()
        run.real.clear()
        run.t.clear()

    def _lifted(self, disc: _Disc, uu: FloatArray) -> FloatArray:
        """
        Run the model over inputs ``uu`` (k, m) from the carried state; return the outputs.

        One chain of lifted steps (:meth:`_Disc.run`): a product per ``LIFT`` samples, the
        state handed from step to step inside one buffer.
        """
        x = self._x
        if self._shift is not None:
            x = x + self._shift @ uu[0]
            self._shift = None
        y, self._x = disc.run(x, uu)
        if self._dc_fix is not None:
            y += self._ref @ self._dc_fix
        return y

    def _rows(self, out_t: list[int], out_y: list[FloatArray]
              ) -> tuple[NDArray[np.int64], FloatArray]:
        """Stamps and segment-major rows of the collected outputs (NaN on missing axes)."""
        t = np.array(out_t, dtype=np.int64)
        if len(out_y) == 1:
            y = out_y[0]
        elif out_y:
            y = np.concatenate(out_y)
        else:
            y = np.empty((t.size, self._q))
        if self._nan_cols is not None and y.size:
            y[:, self._nan_cols] = np.nan  # the axes the model does not predict
        return t, y

    def _blocks(self, t: NDArray[np.int64], y: FloatArray) -> dict[str, PredictedBlock]:
        new = tuple.__new__  # PredictedBlock(...) without its Python-level __new__
        return {seg: new(PredictedBlock, (t, y[:, sl])) for seg, sl in self._seg_slices}

    def _assemble(self, out_t: list[int], out_y: list[FloatArray]) -> dict[str, PredictedBlock]:
        return self._blocks(*self._rows(out_t, out_y))

    def predict(self, t_ns: ArrayLike, acc: ArrayLike) -> dict[str, PredictedBlock]:
        """
        Predict a whole record at once: :meth:`reset`, :meth:`push`, :meth:`flush`.

        Returns
        -------
        dict
            Segment → :class:`PredictedBlock` for every accepted sample.
        """
        self.reset()
        a = self.push(t_ns, acc)
        b = self.flush()
        return {s: PredictedBlock(np.concatenate([a[s].t_ns, b[s].t_ns]),
                                  np.concatenate([a[s].acc, b[s].acc])) for s in a}

    def status(self) -> dict[str, Any]:
        """Model and stream status for diagnostics (plain values)."""
        s = self.system
        poles = s.poles()
        out: dict[str, Any] = {
            'model': self.model_name, 'stable': True, 'n_states': s.nstates,
            'inputs': ','.join(s.input_labels), 'outputs': ','.join(s.output_labels),
            'method': self.config.method,
            'max_pole_real': float(np.max(poles.real)) if poles.size else 0.0,
            'static_gain_fixed': self._dc_fix is not None,
        }
        out.update(self.counters.as_dict())
        return out


class _Run:
    """Consecutive model steps with one discretisation: inputs, real-sample flags, stamps."""

    __slots__ = ('disc', 'u', 'real', 't')

    def __init__(self, disc: _Disc) -> None:
        self.disc = disc
        self.u: list[FloatArray] = []
        self.real: list[bool] = []
        self.t: list[int] = []


def _axis_index(label: str, prefix: str, what: str) -> int:
    head, _, axis = label.partition('.')
    if head != prefix or axis not in AXES:
        raise ModelError(f'{what} {label!r} must be {prefix}.<axis> with axis in x, y, z')
    return AXES.index(axis)


def _foh_feedthrough(a: FloatArray, b: FloatArray, dt: float) -> FloatArray:
    """Return the G of scipy's first-order-hold state ``xi = x - G u`` (its ``ms13`` block)."""
    import scipy.linalg
    n, m = b.shape
    em = np.zeros((n + 2 * m, n + 2 * m))
    em[:n, :n] = a * dt
    em[:n, n:n + m] = b * dt
    em[n:n + m, n + m:] = np.eye(m)
    ms = scipy.linalg.expm(em)
    g: FloatArray = ms[:n, n + m:]
    return g


# ---------------------------------------------------------------------------- node parameters
PREDICTION_PARAMS: tuple[Param, ...] = (
    Param('model', 'supine_planar_rigid',
          "Catalog name, 'rig' (the simulated rig's chain) or a model file path"),
    Param('mass_kg', 0.0, 'Subject body mass [kg] (0 = the model default)', 0.0, 500.0),
    Param('height_m', 0.0, 'Subject stature [m] (0 = the model default)', 0.0, 3.0),
    Param('posture', '', "Seated posture: neutral, flexion, lateral_flexion, rotation "
          "('' = the model default)"),
    Param('set', '', 'Parameter/option overrides, name=value separated by commas'),
    Param('method', 'foh', 'Discretisation: foh (first-order hold) or zoh'),
    Param('rate_window', 32, 'Intervals per rate estimate', 2, 100000),
    Param('rate_tolerance', 0.05, 'Relative rate change that re-discretises the model',
          1e-4, 10.0),
    Param('gap_factor', 2.5, 'Interval/period ratio that is a gap (state reset)', 1.01,
          1000.0),
    Param('saturation_mps2', SATURATION_MPS2, 'Clipping level of the platform input (0 = '
          'off) [m/s^2]: clipped samples are dropped, as by every consumer', 0.0, 1e5),
    Param('platform_topic', 'platform/imu', 'Platform IMU topic', read_only=True),
    Param('predicted_topic', 'predicted/{segment}/imu',
          'Predicted IMU topic pattern', read_only=True),
    Param('batch', 1000, 'Most platform messages per prediction step: a full batch is '
          'predicted at once (1 = each as it arrives; the predictions are the same)', 1, 10000),
    Param('latency_s', 0.005, 'Longest a platform sample waits to be predicted [s]: what has '
          'arrived is predicted in one step at this period (0 = each message at once; '
          'larger is cheaper, the predictions are the same)', 0.0, 1.0),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics reports [s]; also predicts '
          'what a partial batch holds', 0.05, 3600.0),
    *MOUNTING_PARAMS,
    # The dashboard's measured-vs-predicted trace (nodes/prediction.py, README).
    Param('trace_rate_hz', 50.0, 'Rate of the decimated trace (block means) [Hz]; 0 = off',
          0.0, 1000.0),
    Param('trace_period_s', 0.2, 'Publishing period of the trace [s]', 0.02, 10.0),
    Param('trace_topic', 'predicted/trace', 'Trace topic (only fed while subscribed)',
          read_only=True),
    Param('body_topic', 'body/{segment}/imu', 'Measured body IMU topic pattern (the trace)',
          read_only=True),
    Param('trace_segments', '', "Measured segments in the trace, comma separated ('' = every "
          'predicted one; each costs a 1 kHz subscription; the dashboard sets the one shown)'),
)


def predictor_from_params(vals: Mapping[str, Any], rate_hz: float = 0.0) -> Predictor:
    """
    Build and validate a predictor from prediction-node parameter values.

    Parameters
    ----------
    vals : mapping
        Values of :data:`PREDICTION_PARAMS`.
    rate_hz : float
        Known input rate [Hz] (a running node passes the measured one on a model swap).

    Raises
    ------
    ConfigError
        Naming the parameter or the model and the reason (unknown model, bad subject value,
        unstable system).
    """
    from wbv_ros.core.params import check_ranges
    check_ranges(PREDICTION_PARAMS, vals)
    try:
        cfg = PredictorConfig(method=str(vals['method']), rate_window=int(vals['rate_window']),
                              rate_tolerance=float(vals['rate_tolerance']),
                              gap_factor=float(vals['gap_factor']),
                              saturation_mps2=float(vals['saturation_mps2']),
                              rate_hz=float(rate_hz) if rate_hz and math.isfinite(rate_hz)
                              else 0.0)
        system = prediction_system(str(vals['model']), float(vals['mass_kg']) or None,
                                   float(vals['height_m']) or None,
                                   str(vals['posture']) or None,
                                   parse_overrides(str(vals['set'])))
        return Predictor(system, cfg)
    except ModelError as err:
        raise ConfigError(f"model {vals['model']!r}: {err}") from err
