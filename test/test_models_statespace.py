# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""StateSpace, discretisation, BlockSimulator and simulate against scipy references."""

from __future__ import annotations

from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pytest
import scipy.signal

from wbv_ros.core.errors import ModelError
from wbv_ros.core.models import BlockSimulator, build_model, pade_delay, simulate, StateSpace


def _random_stable(rng: np.random.Generator, n: int = 6, m: int = 2, p: int = 3) -> StateSpace:
    """Damped modes 0.5-40 Hz in a random basis, random B, C, D."""
    blocks = []
    for f, z in zip(rng.uniform(0.5, 40.0, n // 2), rng.uniform(0.05, 0.4, n // 2)):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]))
    a = np.zeros((n, n))
    for i, blk in enumerate(blocks):
        a[2 * i:2 * i + 2, 2 * i:2 * i + 2] = blk
    t = rng.normal(size=(n, n))
    a = t @ a @ np.linalg.inv(t)
    return StateSpace(a, rng.normal(size=(n, m)), rng.normal(size=(p, n)),
                      rng.normal(size=(p, m)))


@pytest.fixture(scope='module')
def sys_c() -> StateSpace:
    return _random_stable(np.random.default_rng(0))


def test_dimension_validation() -> None:
    with pytest.raises(ModelError, match='b must have shape'):
        StateSpace(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ModelError, match='c must have shape'):
        StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 3)), np.zeros((1, 1)))
    with pytest.raises(ModelError, match='square'):
        StateSpace(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ModelError, match='input_labels'):
        StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)),
                   input_labels=('a', 'b'))
    with pytest.raises(ModelError, match='dt'):
        StateSpace(np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)), dt=-1.0)
    with pytest.raises(ModelError, match='non-finite'):
        StateSpace([[np.nan]], [[1.0]], [[1.0]], [[0.0]])


def test_frequency_response_matches_scipy_freqresp(sys_c: StateSpace) -> None:
    f = np.geomspace(0.1, 100.0, 57)
    h = sys_c.frequency_response(f)
    assert h.shape == (3, 2, 57)
    for j in range(sys_c.ninputs):
        num, den = scipy.signal.ss2tf(sys_c.a, sys_c.b, sys_c.c, sys_c.d, input=j)
        for o in range(sys_c.noutputs):
            _, ref = scipy.signal.freqs(num[o], den, worN=2 * np.pi * f)
            assert_allclose(h[o, j], ref, rtol=1e-7, atol=1e-9)


def test_poles_and_stability(sys_c: StateSpace) -> None:
    assert sys_c.is_stable()
    unstable = StateSpace([[0.5]], [[1.0]], [[1.0]], [[0.0]])
    assert not unstable.is_stable()
    assert_allclose(unstable.poles(), [0.5])


def test_bilinear_is_exact_warped_continuous_response(sys_c: StateSpace) -> None:
    fs = 500.0
    sys_d = sys_c.discretize(fs, method='bilinear')
    f = np.linspace(0.5, 200.0, 40)
    warped = fs / np.pi * np.tan(np.pi * f / fs)   # s = 2 fs (z-1)/(z+1) on the unit circle
    assert_allclose(sys_d.frequency_response(f), sys_c.frequency_response(warped),
                    rtol=1e-8, atol=1e-10)


def test_zoh_matches_lsim_with_held_input(sys_c: StateSpace) -> None:
    """ZOH discretisation is exact for a piecewise-constant input (scipy lsim, interp=False)."""
    fs = 400.0
    rng = np.random.default_rng(1)
    u = rng.normal(size=(800, 2))
    t = np.arange(800) / fs
    _, y_ref, _ = scipy.signal.lsim((sys_c.a, sys_c.b, sys_c.c, sys_c.d), u, t, interp=False)
    y = simulate(sys_c.discretize(fs, 'zoh'), u)
    assert_allclose(y, y_ref, rtol=1e-7, atol=1e-7 * np.abs(y_ref).max())


def test_zoh_frequency_response_close_in_band() -> None:
    """
    ZOH of a model with acceleration outputs: in-band magnitude within 1 %.

    Below fs/20 the ZOH response equals H(jw) up to a half-sample delay and sinc droop
    (|sinc(f/fs)| > 0.996 there), so 1 % magnitude and 0.2 rad phase after removing the
    half-sample delay are justified bounds; they are checked on the supine litter model.
    """
    model = build_model('supine_planar_litter')
    sys_c = model.state_space()
    fs = 1000.0
    sys_d = sys_c.discretize(fs, 'zoh')
    f = np.geomspace(0.5, fs / 20, 80)
    hc = sys_c.frequency_response(f)
    hd = sys_d.frequency_response(f) * np.exp(1j * np.pi * f / fs)
    assert np.max(np.abs(np.abs(hd) - np.abs(hc)) / np.abs(hc)) < 0.01
    assert np.max(np.abs(np.angle(hd / hc))) < 0.2


def test_simulate_matches_dlsim(sys_c: StateSpace) -> None:
    sys_d = sys_c.discretize(200.0)
    rng = np.random.default_rng(2)
    u = rng.normal(size=(1037, 2))
    _, y_ref, _ = scipy.signal.dlsim((sys_d.a, sys_d.b, sys_d.c, sys_d.d, sys_d.dt), u)
    y = simulate(sys_d, u)
    assert_allclose(y, y_ref, rtol=1e-10, atol=1e-10 * np.abs(y_ref).max())
    sim = BlockSimulator(sys_d)
    assert_allclose(sim.step(u), y_ref, rtol=1e-10, atol=1e-10 * np.abs(y_ref).max())


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(min_value=0, max_value=120), min_size=1, max_size=12))
def test_block_split_exactness(sizes: list[int]) -> None:
    sys_d = _random_stable(np.random.default_rng(3)).discretize(250.0)
    rng = np.random.default_rng(4)
    total = sum(sizes)
    u = rng.normal(size=(total, 2))
    ref = BlockSimulator(sys_d).step(u)
    sim = BlockSimulator(sys_d)
    parts = []
    start = 0
    for n in sizes:
        parts.append(sim.step(u[start:start + n]))
        start += n
    out = np.vstack(parts) if parts else np.zeros((0, 3))
    scale = max(1.0, np.abs(ref).max()) if total else 1.0
    assert out.shape == ref.shape
    assert np.all(np.abs(out - ref) <= 1e-12 * scale)


def test_block_simulator_reset() -> None:
    sys_d = _random_stable(np.random.default_rng(5)).discretize(100.0)
    u = np.random.default_rng(6).normal(size=(50, 2))
    sim = BlockSimulator(sys_d)
    first = sim.step(u)
    sim.reset()
    assert_allclose(sim.step(u), first, rtol=0, atol=0)
    with pytest.raises(ModelError):
        BlockSimulator(_random_stable(np.random.default_rng(5)))


def test_pade_delay_allpass_and_phase() -> None:
    td = 0.01
    for order in (2, 4, 6):
        sys = pade_delay(td, order)
        f = np.linspace(0.5, 20.0, 50)
        h = sys.frequency_response(f)[0, 0]
        assert_allclose(np.abs(h), 1.0, atol=1e-9)
        assert sys.is_stable()
    # order 4: phase error ~ 1e-8 rad at w T = 1.26 (20 Hz, 10 ms)
    h = pade_delay(td, 4).frequency_response([20.0])[0, 0, 0]
    assert abs(np.angle(h * np.exp(2j * np.pi * 20.0 * td))) < 1e-6
