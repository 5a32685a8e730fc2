# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The streaming Predictor against scipy references: splits, gaps, rate changes, refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.testing import assert_allclose
import pytest
import scipy.signal

from wbv_ros.core.errors import ConfigError, DataError, ModelError
from wbv_ros.core.models import build_model, save_model_file
from wbv_ros.core.params import load_params_file
from wbv_ros.core.predict import (
    load_model,
    parse_overrides,
    PREDICTION_PARAMS,
    prediction_system,
    Predictor,
    predictor_from_params,
    PredictorConfig,
)
from wbv_ros.core.rig import chain_state_space, GRAVITY, RigConfig

REPO = Path(__file__).resolve().parents[1]
T0 = 1_700_000_000 * 10 ** 9
FS = 200.0


def _platform(n: int, seed: int = 0, jitter_ns: int = 0, fs: float = FS
              ) -> tuple[np.ndarray, np.ndarray]:
    """Band-limited random platform specific force (gravity on z) with jittered stamps."""
    rng = np.random.default_rng(seed)
    sos = scipy.signal.butter(4, [0.5, 20.0], btype='bandpass', fs=fs, output='sos')
    acc = scipy.signal.sosfilt(sos, rng.standard_normal((n, 3)), axis=0)
    acc[:, 2] += GRAVITY
    t = T0 + np.round(np.arange(n) * 1e9 / fs).astype(np.int64)
    if jitter_ns:
        t = t + rng.integers(-jitter_ns, jitter_ns + 1, n)
    return t, acc


def _stack(out: dict, labels: tuple[str, ...]) -> np.ndarray:
    cols = []
    for lab in labels:
        seg, _, ax = lab.partition('.')
        cols.append(out[seg].acc[:, 'xyz'.index(ax)])
    return np.stack(cols, axis=1)


def _rows_in_system_order(p: Predictor, rows: np.ndarray, labels: tuple[str, ...]
                          ) -> np.ndarray:
    """``push_sample``'s segment-major rows in the system's output order."""
    cols = []
    for lab in labels:
        seg, _, ax = lab.partition('.')
        cols.append(rows[:, 3 * p.segments.index(seg) + 'xyz'.index(ax)])
    return np.stack(cols, axis=1)


@pytest.fixture(scope='module')
def supine():
    return build_model('supine_planar_rigid').state_space()


@pytest.mark.parametrize('system', ['rig', 'supine'])
def test_any_block_split_equals_one_shot_and_dlsim(system, supine):
    ss = chain_state_space() if system == 'rig' else supine
    t, acc = _platform(3000, seed=1, jitter_ns=50_000)
    one = Predictor(ss).predict(t, acc)
    rng = np.random.default_rng(2)
    p = Predictor(ss)
    parts, i = [], 0
    while i < t.size:
        k = int(rng.choice([1, 1, 2, 7, 31, 200]))
        parts.append(p.push(t[i:i + k], acc[i:i + k]))
        i += k
    parts.append(p.flush())
    for seg in one:
        np.testing.assert_array_equal(np.concatenate([q[seg].t_ns for q in parts]),
                                      one[seg].t_ns)
        # The lifted recursion sums in another order for another split: equal to rounding.
        split = np.concatenate([q[seg].acc for q in parts])
        np.testing.assert_array_equal(np.isnan(split), np.isnan(one[seg].acc))
        assert_allclose(split, one[seg].acc, rtol=0,
                        atol=1e-10 * np.nanmax(np.abs(one[seg].acc)))
    assert one[ss.output_labels[0].partition('.')[0]].t_ns.size == t.size
    assert p.counters.resets == 1 and p.counters.gaps == 0


@pytest.mark.parametrize('method,interp', [('foh', True), ('zoh', False)])
def test_matches_scipy_lsim_and_dlsim_from_the_steady_state(method, interp, supine):
    t, acc = _platform(2000, seed=3)
    p = Predictor(supine, PredictorConfig(method=method))
    y = _stack(p.predict(t, acc), supine.output_labels)
    u = acc[:, 2:3]
    x0 = np.linalg.solve(supine.a, -supine.b @ u[0])
    _, ref, _ = scipy.signal.lsim((supine.a, supine.b, supine.c, supine.d), u[:, 0],
                                  (t - t[0]) * 1e-9, X0=x0, interp=interp)
    assert_allclose(y, ref, rtol=0, atol=1e-11 * np.abs(ref).max())
    # The discrete system the predictor runs, through scipy.signal.dlsim (xi = x - G u).
    sd = p.discrete
    assert sd is not None and sd.dt == pytest.approx(1 / FS)
    g = p._disc.g  # noqa: SLF001 (the foh feed-through, 0 for zoh)
    _, ref_d, _ = scipy.signal.dlsim((sd.a, sd.b, sd.c, sd.d, sd.dt), u, x0=x0 - g @ u[0])
    assert_allclose(y, ref_d, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_constant_input_gives_gravity_without_transient(supine):
    t = T0 + np.arange(400) * 5_000_000
    acc = np.tile([0.02, -0.01, GRAVITY + 0.03], (400, 1))
    out = Predictor(supine).predict(t, acc)
    for seg in ('head', 'sternum', 'pelvis'):
        assert_allclose(out[seg].acc[:, 2], GRAVITY + 0.03, rtol=1e-12)
        assert np.all(np.isnan(out[seg].acc[:, :2]))  # x, y: not in this model


def test_muscle_realization_outputs_plus_g():
    model = build_model('seated_headneck_1dof_muscle')
    p = Predictor(model)
    # The all-pass mirror (p - s)/(s + p) is +1 at DC: the body follows the platform at 0 Hz.
    assert_allclose(np.diag(p.static_gain), 1.0, atol=1e-9)
    t = T0 + np.arange(300) * 5_000_000
    out = p.predict(t, np.tile([0.1, 0.0, GRAVITY], (300, 1)))
    assert_allclose(out['head'].acc[:, [0, 2]], np.tile([0.1, GRAVITY], (300, 1)), atol=1e-9)
    # The fix is static only: the dynamic response is the realization's.
    t2, acc2 = _platform(1000, seed=4)
    base = Predictor(model).predict(t2, acc2)['head'].acc
    lin = Predictor(model).predict(t2, acc2 * 2.0)['head'].acc
    assert_allclose(lin[:, [0, 2]], 2 * base[:, [0, 2]], rtol=1e-9, atol=1e-9)


def test_gap_resets_the_state_and_counts(supine):
    t, acc = _platform(1200, seed=5)
    t = t.copy()
    t[600:] += 500_000_000  # 0.5 s without samples
    p = Predictor(supine)
    out = p.predict(t, acc)
    assert p.counters.gaps == 1 and p.counters.resets == 2
    fresh = Predictor(supine, PredictorConfig(rate_hz=p.rate_hz)).predict(t[600:], acc[600:])
    for seg in out:
        # A reset forgets everything: the second piece is a fresh start (to rounding).
        assert_allclose(out[seg].acc[600:], fresh[seg].acc, rtol=1e-12)
        np.testing.assert_array_equal(out[seg].t_ns, t)


def test_short_hole_is_bridged_on_the_stamps(supine):
    t, acc = _platform(800, seed=6)
    keep = np.ones(t.size, bool)
    keep[[300, 301, 500]] = False, False, False  # 2.0 and 1.5 periods: not gaps
    keep[301] = True
    p = Predictor(supine, PredictorConfig(rate_hz=FS))
    out = _stack(p.predict(t[keep], acc[keep]), supine.output_labels)
    assert p.counters.bridged == 2 and p.counters.gaps == 0
    # FOH over the hole = the continuous response to the linearly interpolated input.
    u = acc[:, 2].copy()
    for i in (300, 500):
        u[i] = 0.5 * (u[i - 1] + u[i + 1])
    x0 = np.linalg.solve(supine.a, -supine.b[:, 0] * u[0])
    _, ref, _ = scipy.signal.lsim((supine.a, supine.b, supine.c, supine.d), u,
                                  (t - t[0]) * 1e-9, X0=x0, interp=True)
    assert_allclose(out, ref[keep], atol=1e-10 * np.abs(ref).max())


def test_rate_change_rediscretizes_and_carries_the_state(supine):
    n1, n2 = 800, 2400
    fs2 = 400.0
    t400 = T0 + np.round(np.arange(2 * n1 + n2) * 1e9 / fs2).astype(np.int64)
    _, acc400 = _platform(t400.size, seed=7, fs=fs2)
    # 200 Hz for the first 4 s (every other 400 Hz sample), then 400 Hz.
    idx = np.concatenate([np.arange(0, 2 * n1, 2), np.arange(2 * n1, t400.size)])
    p = Predictor(supine, PredictorConfig(rate_window=16))
    out = _stack(p.predict(t400[idx], acc400[idx]), supine.output_labels)
    assert p.counters.rate_changes == 1 and p.counters.resets == 1
    assert p.rate_hz == pytest.approx(fs2, rel=1e-9)
    assert p.discrete.dt == pytest.approx(1 / fs2)
    # Reference: the continuous model at 400 Hz with the 200 Hz part linearly interpolated
    # (what first-order hold assumes).
    u = np.interp(t400, t400[idx], acc400[idx, 2])
    x0 = np.linalg.solve(supine.a, -supine.b[:, 0] * u[0])
    _, ref, _ = scipy.signal.lsim((supine.a, supine.b, supine.c, supine.d), u,
                                  (t400 - t400[0]) * 1e-9, X0=x0, interp=True)
    ref = ref[idx]
    scale = np.abs(ref - GRAVITY).max()
    # Before the change: the same response (the 5 kHz real pole of this model limits how well
    # expm agrees at 2.5 ms and 5 ms steps to ~1e-6).
    assert_allclose(out[:n1], ref[:n1], atol=1e-5 * scale)
    # The samples of the detecting group ran at the old rate: a small transient that decays.
    settled = n1 + 16 + int(1.5 * fs2)
    assert np.abs(out[settled:] - ref[settled:]).max() < 2e-3 * scale
    assert np.abs(out[n1:] - ref[n1:]).max() < 0.5 * scale
    assert np.abs(out[-400:] - ref[-400:]).max() < 1e-9 * scale


def test_rate_is_measured_then_held_samples_come_out(supine):
    t, acc = _platform(100, seed=8, jitter_ns=50_000)
    p = Predictor(supine, PredictorConfig(rate_window=32))
    first = p.push(t[:32], acc[:32])
    assert first['head'].t_ns.size == 0 and p.counters.held == 32
    second = p.push(t[32:33], acc[32:33])
    assert second['head'].t_ns.size == 33 and p.counters.held == 0
    assert p.rate_hz == pytest.approx(FS, rel=2e-3)
    short = Predictor(supine)
    assert short.push(t[:5], acc[:5])['head'].t_ns.size == 0
    assert short.flush()['head'].t_ns.size == 5


def test_bad_samples_are_dropped_and_counted(supine):
    t, acc = _platform(200, seed=9)
    t = t.copy()
    acc = acc.copy()
    acc[50, 1] = np.nan
    t[100] = t[99]          # duplicate
    t[150] = t[140]         # out of order
    p = Predictor(supine, PredictorConfig(rate_hz=FS))
    out = p.predict(t, acc)
    c = p.counters
    assert (c.non_finite, c.duplicates, c.out_of_order) == (1, 1, 1)
    assert out['head'].t_ns.size == 197 == c.predicted
    assert np.all(np.diff(out['head'].t_ns) > 0)
    with pytest.raises(DataError):
        p.push(t[:3], acc[:2])


def test_unstable_models_are_refused_with_the_reason():
    winter = build_model('seated_headneck_1dof_passive', overrides={'anthropometry': 'winter'})
    with pytest.raises(ModelError, match=r'unstable.*max Re\(pole\) = 2\.1'):
        Predictor(winter)
    vals = {p.name: p.default for p in PREDICTION_PARAMS}
    vals.update(model='seated_headneck_1dof_passive', set='anthropometry=winter')
    with pytest.raises(ConfigError, match='unstable'):
        predictor_from_params(vals)
    with pytest.raises(ModelError, match='continuous'):
        Predictor(chain_state_space().discretize(FS))


def test_predictor_from_params_and_model_specs(tmp_path):
    vals = {p.name: p.default for p in PREDICTION_PARAMS}
    p = predictor_from_params(vals)
    assert p.segments == ('head', 'sternum', 'pelvis') and p.axes['head'] == ('z',)
    vals.update(model='seated_headneck_3d_passive', posture='flexion', mass_kg=70.0)
    p = predictor_from_params(vals, rate_hz=250.0)
    assert p.segments == ('head',) and p.rate_hz == 250.0
    for bad, match in ((dict(model='nope'), 'unknown model'),
                       (dict(method='tustin'), 'method'),
                       (dict(set='k1'), 'name=value'),
                       (dict(model='rig', mass_kg=70.0), 'no subject'),
                       (dict(gap_factor=0.5), 'gap_factor')):
        with pytest.raises(ConfigError, match=match):
            predictor_from_params({**{q.name: q.default for q in PREDICTION_PARAMS}, **bad})
    assert parse_overrides('k1=55000, c1=1.5e2 anthropometry=winter flag=true') == \
        {'k1': 55000, 'c1': 150.0, 'anthropometry': 'winter', 'flag': True}
    # A model file, with an override of a file parameter.
    path = tmp_path / 'm.yaml'
    save_model_file(build_model('supine_planar_rigid'), path)
    m = load_model(str(path), mass_kg=70.0, overrides={'k1': 50000.0})
    assert m.subject['mass_kg'] == 70.0 and m.params['k1'].value == 50000.0
    assert prediction_system(str(path)).output_labels == ('head.z', 'sternum.z', 'pelvis.z')
    with pytest.raises(ModelError, match='does not exist'):
        load_model(str(tmp_path / 'missing.yaml'))


def test_chain_state_space_is_the_rig_truth():
    ss = chain_state_space()
    f = np.linspace(0.5, 20.0, 40)
    h = ss.frequency_response(f)
    for (out, inp), ref in RigConfig().transmissibility(f).items():
        assert_allclose(h[ss.output_labels.index(out), ss.input_labels.index(inp)], ref,
                        rtol=1e-10)


def test_shipped_parameter_file_is_valid():
    vals = load_params_file(REPO / 'config' / 'prediction.yaml', PREDICTION_PARAMS,
                            ('wbv_prediction',))
    assert vals == {p.name: p.default for p in PREDICTION_PARAMS}
    assert predictor_from_params(vals).model_name == 'supine_planar_rigid'


@pytest.mark.parametrize('block', [0, 1, 10, 19, 20, 21, 50, 1000, 2500])
def test_lifted_blocks_equal_dlsim_on_the_34_state_model(block):
    """
    Every block size, fast path and lifted chain included (0: ``push_sample``; 19-21
    around ``LIFT``; 2500: two chunk plans), against scipy's dlsim.
    """
    ss = build_model('supine_3d_litter').state_space()
    fs = 1000.0
    t, acc = _platform(3000, seed=7, fs=fs)
    p = Predictor(ss, PredictorConfig(rate_hz=fs))
    if block == 0:
        rows = [p.push_sample(ti, *ai) for ti, ai in zip(t.tolist(), acc.tolist())]
        assert all(ts == [ti] for (ts, _), ti in zip(rows, t.tolist()))
        y = _rows_in_system_order(p, np.concatenate([r for _, r in rows]), ss.output_labels)
    else:
        parts = [p.push(t[i:i + block], acc[i:i + block]) for i in range(0, t.size, block)]
        y = np.concatenate([_stack(q, ss.output_labels) for q in parts])
    sd = p.discrete
    u = acc[:, p.input_columns]
    x0 = np.linalg.solve(ss.a, -ss.b @ u[0]) - p._disc.g @ u[0]  # noqa: SLF001
    _, ref, _ = scipy.signal.dlsim((sd.a, sd.b, sd.c, sd.d, sd.dt), u, x0=x0)
    assert y.shape == ref.shape
    assert_allclose(y, ref, rtol=0, atol=1e-10 * np.ptp(ref))
    assert p.counters.predicted == t.size and p.counters.resets == 1


def test_clipped_platform_samples_are_dropped_like_every_consumer(supine):
    """ISO 8041-1 overload: a clipped input sample is not fed to the model (bridged)."""
    from wbv_ros.core.align import SATURATION_MPS2
    t, acc = _platform(2000, seed=9)
    bad = acc.copy()
    idx = [500, 900, 1500]
    bad[idx, 2] = SATURATION_MPS2  # an IMU at its full scale
    p = Predictor(supine)
    out = p.predict(t, bad)
    assert p.counters.saturated == 3 and p.counters.bridged == 3
    clean = Predictor(supine).predict(t, acc)
    keep = np.setdiff1d(np.arange(t.size), idx)
    for seg in out:
        np.testing.assert_array_equal(out[seg].t_ns, t[keep])
        z, ref = out[seg].acc[:, 2], clean[seg].acc[keep, 2]
        # the bridged input differs from the true one at 3 samples only: a small transient
        assert np.max(np.abs(z - ref)) < 0.05 * np.ptp(ref)
    off = Predictor(supine, PredictorConfig(saturation_mps2=0.0))
    off.predict(t, bad)
    assert off.counters.saturated == 0
    with pytest.raises(ConfigError, match='saturation_mps2'):
        PredictorConfig(saturation_mps2=-1.0)


def test_fast_paths_equal_the_general_path_through_an_irregular_stream(supine):
    """
    Single-sample and short-block pushes (the cheap paths) through jitter that moves the
    rate medians, a NaN and a clipped sample, a bridged hole, a gap and a rate change: the
    same outputs and counters as one call (which takes the general per-sample path).
    """
    ss = supine  # axes it does not predict: NaN columns through every path
    fs = 1000.0
    t, acc = _platform(2500, seed=11, fs=fs, jitter_ns=20_000)
    t[1500:] += np.arange(t.size - 1500) * 100_000   # 10 % slower from sample 1500 on
    t[2200:] += 40_000_000                           # a 40 ms gap
    t = np.delete(t, 700)                             # a bridged hole
    acc = np.delete(acc, 700, axis=0)
    acc[900, 1] = np.nan
    acc[1200, 2] = 1e4                                # clipped
    one = Predictor(ss, PredictorConfig(rate_hz=fs))
    ref = one.predict(t, acc)
    p = Predictor(ss, PredictorConfig(rate_hz=fs))
    rng = np.random.default_rng(5)
    parts, i = [], 0
    while i < t.size:
        k = int(rng.choice([1, 1, 1, 2, 5, 33, 64, 65, 130]))
        parts.append(p.push(t[i:i + k], acc[i:i + k]))
        i += k
    parts.append(p.flush())
    for seg in ref:
        np.testing.assert_array_equal(np.concatenate([q[seg].t_ns for q in parts]),
                                      ref[seg].t_ns)
        assert_allclose(np.concatenate([q[seg].acc for q in parts]), ref[seg].acc, rtol=0,
                        atol=1e-10 * np.nanmax(np.abs(ref[seg].acc)))
    c, r = p.counters.as_dict(), one.counters.as_dict()
    assert c == r
    assert c['rate_changes'] >= 1 and c['gaps'] == 1 and c['bridged'] >= 3
    assert c['non_finite'] == 1 and c['saturated'] == 1


def _hostile(n: int = 2600, fs: float = 1000.0) -> tuple[np.ndarray, np.ndarray]:
    """
    A jittered stream with every screen's case: a bridged hole, a NaN, a duplicate and an
    older stamp, a clipped sample, a 10 % rate change and a 40 ms gap (state reset).
    """
    t, acc = _platform(n, seed=11, fs=fs, jitter_ns=20_000)
    t[1500:] += np.arange(t.size - 1500) * 100_000   # 10 % slower from sample 1500 on
    t[2200:] += 40_000_000                           # a 40 ms gap
    t = np.delete(t, 700)                             # a bridged hole
    acc = np.delete(acc, 700, axis=0)
    acc[900, 1] = np.nan
    acc[1200, 2] = 1e4                                # clipped
    t = np.insert(t, 1000, t[999])                    # a duplicate stamp
    acc = np.insert(acc, 1000, acc[999] + 0.5, axis=0)
    t = np.insert(t, 1101, t[1098])                   # an older stamp
    acc = np.insert(acc, 1101, acc[1098], axis=0)
    return t, acc


def _dc_shifted(ss):
    """The system with its outputs scaled by 1.1: a static gain != 1 (the DC fix path)."""
    from wbv_ros.core.models import StateSpace
    return StateSpace(ss.a, ss.b, 1.1 * ss.c, 1.1 * ss.d, 0.0, ss.input_labels,
                      ss.output_labels, 'dc_shifted')


@pytest.mark.parametrize('model,rate_hz', [
    ('supine_planar_rigid', 1000.0),   # one input (z), NaN columns
    ('supine_planar_rigid', 0.0),      # rate measured: held samples, then released
    ('supine_3d_litter', 1000.0),      # 34 states, three inputs in order
    ('dc_shifted', 1000.0),            # static gain fixed on every path
])
@pytest.mark.parametrize('mixed', [True, False])
def test_push_sample_and_blocks_equal_one_call_through_a_hostile_stream(model, rate_hz, mixed):
    """
    ``push_sample`` (the lean live path) alone, or interleaved with blocks of every kind,
    through a stream with every screen's case: the stamps, outputs (1e-10 of their range)
    and counters of one ``predict`` call on the whole record (the general per-sample path).
    """
    if model == 'dc_shifted':
        ss = _dc_shifted(build_model('supine_planar_rigid').state_space())
    else:
        ss = build_model(model).state_space()
    cfg = PredictorConfig(rate_hz=rate_hz)
    t, acc = _hostile()
    one = Predictor(ss, cfg)
    ref = one.predict(t, acc)
    if model == 'dc_shifted':
        assert one.status()['static_gain_fixed']
    p = Predictor(ss, cfg)
    rng = np.random.default_rng(3)
    stamps, rows, i = [], [], 0
    while i < t.size:
        k = int(rng.choice([0, 0, 0, 0, 1, 2, 5, 20, 50, 64, 130])) if mixed else 0
        if k == 0:  # a run of samples through push_sample, as plain Python numbers
            for _ in range(int(rng.integers(1, 80))):
                if i == t.size:
                    break
                ts, r = p.push_sample(int(t[i]), *acc[i].tolist())
                assert r.shape == (len(ts), 3 * len(p.segments))
                stamps.extend(ts)
                rows.append(r)
                i += 1
            continue
        out = p.push(t[i:i + k], acc[i:i + k])
        stamps.extend(out[p.segments[0]].t_ns.tolist())
        rows.append(np.concatenate([out[seg].acc for seg in p.segments], axis=1))
        i += k
    out = p.flush()
    stamps.extend(out[p.segments[0]].t_ns.tolist())
    rows.append(np.concatenate([out[seg].acc for seg in p.segments], axis=1))
    y = np.concatenate(rows)
    np.testing.assert_array_equal(stamps, ref[p.segments[0]].t_ns)
    want = np.concatenate([ref[seg].acc for seg in p.segments], axis=1)
    np.testing.assert_array_equal(np.isnan(y), np.isnan(want))
    assert_allclose(y, want, rtol=0, atol=1e-10 * np.nanmax(np.abs(want)))
    c, r = p.counters.as_dict(), one.counters.as_dict()
    assert c == r
    assert c['duplicates'] == 1 and c['out_of_order'] == 1 and c['non_finite'] == 1
    assert c['saturated'] == 1 and c['gaps'] == 1 and c['resets'] == 2
    assert c['rate_changes'] >= 1 and c['bridged'] >= 2


def test_push_sample_returns_what_push_returns():
    """The row layout, a dropped sample (no row), the held samples released at once."""
    ss = build_model('supine_planar_rigid').state_space()
    t, acc = _platform(80, seed=4, fs=1000.0)
    p, q = Predictor(ss, PredictorConfig(rate_window=8)), Predictor(ss, PredictorConfig(
        rate_window=8))
    for i in range(8):  # the rate is measured over 8 intervals: 8 samples held
        ts, r = p.push_sample(int(t[i]), *acc[i].tolist())
        assert ts == [] and r.shape == (0, 9)
        q.push(t[i:i + 1], acc[i:i + 1])
    ts, r = p.push_sample(int(t[8]), *acc[8].tolist())
    ref = q.push(t[8:9], acc[8:9])
    assert ts == t[:9].tolist() and p.counters.held == 0
    for j, seg in enumerate(p.segments):  # segment-major columns, NaN where q has NaN
        np.testing.assert_array_equal(r[:, 3 * j:3 * j + 3], ref[seg].acc)
    ts, r = p.push_sample(int(t[9]), float('nan'), 0.0, 9.81)
    assert ts == [] and r.shape == (0, 9) and p.counters.non_finite == 1
    ts, r = p.push_sample(int(t[10]), *acc[10].tolist())
    assert ts == [int(t[10])] and r.shape == (1, 9)
    assert p.counters.bridged == 1  # the NaN left a hole, bridged on the stamps


def test_the_predictor_keeps_no_view_of_the_callers_arrays():
    """Held samples, the last input of a bridged hole, the stamps: all survive reuse of the
    caller's buffers (a node fills one array per batch)."""
    ss = build_model('seated_headneck_2dof_passive').state_space()  # x, z inputs: a strided
    t, acc = _hostile()
    ref = Predictor(ss).predict(t, acc)  # rate measured: held samples first
    p = Predictor(ss)
    tb, vb = np.empty(7, dtype=np.int64), np.empty((7, 3))
    stamps, rows = [], []
    for i in range(0, t.size, 7):
        k = min(7, t.size - i)
        tb[:k], vb[:k] = t[i:i + k], acc[i:i + k]
        out = p.push(tb[:k], vb[:k])
        tb[:], vb[:] = -1, 1e3  # the caller reuses its buffers
        stamps.append(out['head'].t_ns.copy())
        rows.append(out['head'].acc.copy())
    out = p.flush()
    stamps.append(out['head'].t_ns)
    rows.append(out['head'].acc)
    np.testing.assert_array_equal(np.concatenate(stamps), ref['head'].t_ns)
    assert_allclose(np.concatenate(rows), ref['head'].acc, rtol=0,
                    atol=1e-10 * np.nanmax(np.abs(ref['head'].acc)))
