# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Stream alignment: interpolation accuracy, split independence, every bad-input reaction."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_array_equal
import pytest

from wbv_ros.core.align import AlignConfig, AlignedBlock, Event, StreamAligner
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline

T0 = 1_700_000_000 * 10 ** 9  # an epoch stamp: float64 seconds would lose the nanoseconds


def _sine_stream(rate: float, duration: float, f: float = 3.0, offset: float = 0.0,
                 jitter: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = int(duration * rate)
    ts = offset + np.arange(n) / rate + jitter * rng.standard_normal(n)
    ts.sort()
    acc = np.stack([np.sin(2 * np.pi * f * ts), np.cos(2 * np.pi * f * ts),
                    9.81 + 0.5 * np.sin(2 * np.pi * 2 * f * ts)], axis=1)
    return T0 + np.round(ts * 1e9).astype(np.int64), acc


def _collect(aligner: StreamAligner) -> tuple[list[AlignedBlock], list[Event]]:
    blocks, events = [], []
    for item in aligner.pull():
        (events if isinstance(item, Event) else blocks).append(item)
    return blocks, events


def _grid(blocks: list[AlignedBlock]) -> tuple[np.ndarray, np.ndarray]:
    k = np.concatenate([b.k0 + np.arange(b.values.shape[0]) for b in blocks])
    v = np.concatenate([b.values for b in blocks])
    return k, v


def test_cubic_interpolation_of_jittered_streams_is_accurate():
    cfg = AlignConfig(fs=200.0)
    al = StreamAligner(cfg, ['a', 'b'])
    ta, va = _sine_stream(250.0, 10.0, jitter=5e-5, seed=1)
    tb, vb = _sine_stream(400.0, 10.0, offset=0.0013, jitter=5e-5, seed=2)
    al.push('a', ta, va)
    al.push('b', tb, vb)
    blocks, events = _collect(al)
    k, v = _grid(blocks)
    t = (np.round(k * 1e9 / 200.0).astype(np.int64) - T0) * 1e-9
    truth = np.stack([np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 3 * t),
                      9.81 + 0.5 * np.sin(2 * np.pi * 6 * t)], axis=1)
    assert np.max(np.abs(v[:, :3] - truth)) < 2e-4
    assert np.max(np.abs(v[:, 3:] - truth)) < 5e-5
    assert np.all(np.diff(k) == 1)
    assert not [e for e in events if e.kind == 'restart']


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_output_does_not_depend_on_splits_or_interleaving(seed):
    ta, va = _sine_stream(250.0, 6.0, jitter=1e-4, seed=1)
    tb, vb = _sine_stream(400.0, 6.0, offset=0.002, jitter=1e-4, seed=2)
    ref = StreamAligner(AlignConfig(fs=200.0), ['a', 'b'])
    ref.push('a', ta, va)
    ref.push('b', tb, vb)
    k_ref, v_ref = _grid(_collect(ref)[0])
    rng = np.random.default_rng(seed)
    al = StreamAligner(AlignConfig(fs=200.0), ['a', 'b'])
    blocks = []
    ia = ib = 0
    while ia < ta.size or ib < tb.size:
        if rng.random() < 0.5 and ia < ta.size:
            n = int(rng.integers(1, 40))
            al.push('a', ta[ia:ia + n], va[ia:ia + n])
            ia += n
        elif ib < tb.size:
            n = int(rng.integers(1, 60))
            al.push('b', tb[ib:ib + n], vb[ib:ib + n])
            ib += n
        blocks += _collect(al)[0]
    k, v = _grid(blocks)
    assert_array_equal(k, k_ref)
    assert_array_equal(v, v_ref)


def _pipeline(**kw: object) -> TransmissibilityPipeline:
    cfg = PipelineConfig(fs=100.0, segments=('head',), nperseg=64, noverlap=32, **kw)
    return TransmissibilityPipeline(cfg)


def _pair(duration: float = 20.0) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Broadband platform noise and a head that lags and scales it (both at 100 Hz)."""
    rng = np.random.default_rng(3)
    n = int(duration * 100)
    t = T0 + np.arange(n) * 10_000_000
    plat = rng.standard_normal((n, 3)) + [0.0, 0.0, 9.81]
    head = 1.5 * np.roll(plat, 2, axis=0) + 0.1 * rng.standard_normal((n, 3))
    return {'platform': (t, plat), 'head': (t + 3_000_000, head)}


def _feed(pl: TransmissibilityPipeline, streams: dict) -> None:
    for name, (t, a) in streams.items():
        pl.push(name, t, a)


def _counters(pl: TransmissibilityPipeline, name: str) -> dict:
    return pl.health()['streams'][name]


def test_duplicate_stamps_are_dropped_and_counted():
    s = _pair()
    t, a = s['head']
    idx = np.arange(100, 200, 10)
    t2 = np.insert(t, idx + 1, t[idx])  # the later copy is the one dropped
    a2 = np.insert(a, idx + 1, a[idx] + 5.0, axis=0)
    ref, pl = _pipeline(), _pipeline()
    _feed(ref, s)
    _feed(pl, {'platform': s['platform'], 'head': (t2, a2)})
    c = _counters(pl, 'head')
    assert c['duplicates'] == idx.size and c['accepted'] == t.size
    assert_array_equal(pl.cross_spectra().gxy, ref.cross_spectra().gxy)


def test_out_of_order_stamps_are_dropped_and_counted():
    s = _pair()
    t, a = s['platform']
    t2, a2 = t.copy(), a.copy()
    t2[500], t2[501] = t[501], t[500]  # swapped pair: the older one arrives late
    pl = _pipeline()
    _feed(pl, {'platform': (t2, a2), 'head': s['head']})
    c = _counters(pl, 'platform')
    assert c['out_of_order'] == 1 and c['accepted'] == t.size - 1
    assert c['breaks'] == 0  # a one-sample hole is bridged


def test_non_finite_samples_are_dropped_and_the_hole_bridged():
    s = _pair()
    t, a = s['head']
    a2 = a.copy()
    a2[300, 1] = np.nan
    a2[301, 2] = np.inf
    pl, ref = _pipeline(), _pipeline()
    _feed(pl, {'platform': s['platform'], 'head': (t, a2)})
    _feed(ref, s)
    c = _counters(pl, 'head')
    assert c['non_finite'] == 2 and c['bridged_gaps'] == 1 and c['breaks'] == 0
    assert pl.health()['aligned_samples'] == ref.health()['aligned_samples']
    assert np.all(np.isfinite(pl.estimate().h1[1:]))


def test_saturated_samples_are_dropped():
    s = _pair()
    t, a = s['platform']
    a2 = a.copy()
    a2[400:403, 2] = 156.9  # clipped at the sensor range
    pl = _pipeline(saturation_mps2=156.9)
    _feed(pl, {'platform': (t, a2), 'head': s['head']})
    c = _counters(pl, 'platform')
    assert c['saturated'] == 3 and c['accepted'] == t.size - 3 and c['bridged_gaps'] == 1


def test_long_gap_breaks_the_stream_and_discards_the_partial_segment():
    s = _pair(30.0)
    t, a = s['head']
    keep = (t < T0 + int(10.3e9)) | (t > T0 + int(11.3e9))  # one second missing
    pl = _pipeline(max_bridge_s=0.05)
    _feed(pl, {'platform': s['platform'], 'head': (t[keep], a[keep])})
    c = _counters(pl, 'head')
    h = pl.health()
    assert c['breaks'] == 1
    assert h['discarded_samples'] > 0
    # No grid sample inside the gap, and segments only from continuous data.
    ref = _pipeline()
    _feed(ref, s)
    assert h['aligned_samples'] <= ref.health()['aligned_samples'] - 100
    assert pl.n_segments < ref.n_segments


def test_rate_change_restarts_the_averages():
    t1, a1 = _sine_stream(100.0, 10.0, seed=5)
    n2 = 1000
    t2 = t1[-1] + np.round((np.arange(1, n2 + 1) / 50.0) * 1e9).astype(np.int64)  # 100 → 50 Hz
    a2 = np.stack([np.sin(np.arange(n2)), np.cos(np.arange(n2)), np.full(n2, 9.8)], axis=1)
    t_head, a_head = _sine_stream(100.0, 31.0, offset=0.002, seed=6)
    pl = _pipeline(max_bridge_s=0.05)
    pl.push('platform', np.concatenate([t1, t2]), np.concatenate([a1, a2]))
    pl.push('head', t_head, a_head)
    c = _counters(pl, 'platform')
    assert c['rate_changes'] == 1
    assert pl.health()['restarts'] == 1
    assert c['rate_hz'] == pytest.approx(50.0, rel=1e-3)
    # Averages restarted: fewer segments than the whole record holds.
    assert pl.n_segments < (pl.samples - 64) // 32 + 1


def test_silent_stream_bounds_the_buffer_of_the_others():
    t, a = _sine_stream(100.0, 50.0, seed=7)
    pl = _pipeline(max_lag_s=5.0)
    pl.push('head', t[:10], a[:10])  # then the head IMU goes silent
    for i in range(0, t.size, 100):
        pl.push('platform', t[i:i + 100], a[i:i + 100])
    c = _counters(pl, 'platform')
    assert c['overflow'] > 3000


def test_unknown_stream_and_shape_errors():
    al = StreamAligner(AlignConfig(fs=100.0), ['a'])
    with pytest.raises(DataError, match="unknown stream 'b'"):
        al.push('b', [1], [[0, 0, 0]])
    with pytest.raises(DataError, match='stamps but'):
        al.push('a', [1, 2], [[0, 0, 0]])
    with pytest.raises(ConfigError, match='max_bridge_s'):
        AlignConfig(fs=100.0, max_bridge_s=0.0)
    with pytest.raises(ConfigError, match='gap_factor'):
        AlignConfig(fs=100.0, gap_factor=1.0)


def test_epoch_stamps_give_scipy_csd_of_the_same_arrays():
    """2023-era stamps on the grid: the pipeline's spectra equal scipy.signal.csd (1e-12)."""
    import scipy.signal

    from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
    fs, n = 200.0, 8192
    t = 1_700_000_000_125_000_000 + np.arange(n, dtype=np.int64) * 5_000_000  # on the grid
    rng = np.random.default_rng(11)
    u = rng.standard_normal((n, 3))
    y = u @ rng.standard_normal((3, 3)) + 0.1 * rng.standard_normal((n, 3))
    cfg = PipelineConfig(fs=fs, segments=('head',), nperseg=512, noverlap=256)
    pipe = TransmissibilityPipeline(cfg)
    for i in range(0, n, 1000):  # interleaved, as live (one stream alone is bounded)
        pipe.push('platform', t[i:i + 1000], u[i:i + 1000])
        pipe.push('head', t[i:i + 1000], y[i:i + 1000])
    cs = pipe.cross_spectra()
    m = pipe.samples  # the aligned samples the estimate used: the first m of each array
    assert m >= n - 4
    kw = dict(fs=fs, window='hann', nperseg=512, noverlap=256, detrend='constant',
              return_onesided=True, scaling='density')
    _, gxy = scipy.signal.csd(u[:m, :, None], y[:m, None, :], axis=0, **kw)
    _, gxx = scipy.signal.csd(u[:m, :, None], u[:m, None, :], axis=0, **kw)
    tol = 1e-12 * np.abs(gxx).max()
    np.testing.assert_allclose(cs.gxy, gxy, rtol=0, atol=tol)
    np.testing.assert_allclose(cs.gxx, gxx, rtol=0, atol=tol)


def _shifted(streams: dict, shift_ns: int, start: int = 0) -> dict:
    return {n: (t[start:] + shift_ns, a[start:]) for n, (t, a) in streams.items()}


@pytest.mark.parametrize('jump_s', [10.0, 1e4, 1e6, 1e8])
def test_forward_stamp_jump_of_any_size_is_a_break_with_bounded_memory(jump_s):
    import tracemalloc
    clean = _pair(20.0)
    ref = _pipeline()
    _feed(ref, clean)
    pl = _pipeline()
    _feed(pl, clean)
    tracemalloc.start()
    _feed(pl, _shifted(clean, int(jump_s * 1e9) + 20 * 10 ** 9))
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 20e6  # bytes: bounded by the data (2000 samples), not by the jump
    for name in ('platform', 'head'):
        assert _counters(pl, name)['breaks'] == 1
    # The clean part's averages are kept and the part after the jump adds to them.
    assert pl.n_averages >= 2 * ref.n_averages - 2
    np.testing.assert_allclose(np.abs(pl.estimate().h1), np.abs(ref.estimate().h1), rtol=0.2)


@pytest.mark.parametrize('back_s', [10.0, 55.0, 1e6])
def test_stamps_jumping_back_are_dropped_then_a_break_not_a_splice(back_s):
    clean = _pair(20.0)
    ref = _pipeline()
    _feed(ref, clean)
    seg_clean = ref.n_segments
    pl = _pipeline()
    _feed(pl, clean)
    restarted = _pair(80.0)  # a rig restarted back in time: its stamps pass the old ones
    _feed(pl, _shifted(restarted, 20 * 10 ** 9 - int(back_s * 1e9)))
    for name in ('platform', 'head'):
        c = _counters(pl, name)
        assert c['jumps_back'] == 1
        assert c['out_of_order'] > 0
        if back_s < 60:  # the restarted stream passes the old stamps: rejoined by a break
            assert c['breaks'] == 1
    assert pl.n_segments >= seg_clean  # the clean part's averages are kept
    if back_s > 60:  # never passes the old stamps: the estimate is the clean part's
        np.testing.assert_array_equal(pl.estimate().h1, ref.estimate().h1)


def _wandering(duration: float, rate: float, wander: float, jitter: float, seed: int
               ) -> np.ndarray:
    """Stamps whose rate is rate·(1 + u), u uniform in ±wander, new every second."""
    rng = np.random.default_rng(seed)
    out, t = [], 0.0
    while t < duration:
        r = rate * (1 + rng.uniform(-wander, wander))
        n = int(r)
        out.append(t + np.arange(n) / r)
        t += n / r
    ts = np.concatenate(out)
    ts = ts + jitter / rate * rng.uniform(-1, 1, ts.size)
    ts.sort()
    return T0 + np.round(ts * 1e9).astype(np.int64)


def test_rate_jitter_and_wander_do_not_restart_but_a_sustained_change_does():
    rng = np.random.default_rng(4)
    tp = _wandering(90.0, 100.0, 0.3, 0.3, seed=1)
    th = _wandering(90.0, 100.0, 0.3, 0.3, seed=2)
    pl = _pipeline()
    up, uh = rng.standard_normal((tp.size, 3)), rng.standard_normal((th.size, 3))
    for s in range(91):  # interleaved second by second, as live
        lo, hi = T0 + s * 10 ** 9, T0 + (s + 1) * 10 ** 9
        ip, ih = (tp >= lo) & (tp < hi), (th >= lo) & (th < hi)
        pl.push('platform', tp[ip], up[ip])
        pl.push('head', th[ih], uh[ih])
    for name in ('platform', 'head'):
        c = _counters(pl, name)
        assert c['rate_changes'] == 0 and c['breaks'] == 0 and c['overflow'] == 0, c
        assert c['rate_hz'] == pytest.approx(100.0, rel=0.1)
    assert pl.health()['restarts'] == 0 and pl.n_averages > 250  # (90 s · 100 Hz - 64) / 32
    # A sustained 100 → 70 Hz change (beyond the 20 % tolerance) is still a rate change.
    t2 = tp[-1] + np.round(np.arange(1, 2001) / 70.0 * 1e9).astype(np.int64)
    pl.push('platform', t2, rng.standard_normal((t2.size, 3)))
    c = _counters(pl, 'platform')
    assert c['missing'] == 0  # a slower rate is no loss
    assert c['rate_changes'] == 1 and c['rate_hz'] == pytest.approx(70.0, rel=1e-3)


def test_fewer_averages_than_inputs_say_so_instead_of_nan():
    from wbv_ros.core.pipeline import underdetermined_note
    s = _pair(1.0)  # 100 samples: (100 - 64) / 32 + 1 = 2 averages for 3 inputs
    pl = _pipeline()
    assert pl.estimate_note() == '' and not pl.underdetermined  # nothing yet: no note
    _feed(pl, s)
    assert pl.n_averages == 2 and pl.underdetermined
    assert pl.health()['underdetermined'] is True
    assert pl.estimate_note() == underdetermined_note(2, 3)
    assert 'undetermined: 2 average(s) for 3 inputs' in pl.estimate_note()
    _feed(pl, _shifted(s, 10 ** 9))
    assert pl.n_averages >= 3 and not pl.underdetermined and pl.estimate_note() == ''
