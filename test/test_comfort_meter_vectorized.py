# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Tests of the one meter, :class:`wbv_ros.core.comfort.ComfortMeter`, vectorized across the axes.

Oracle: :class:`RefMeter`, a frozen copy of the previous per-axis ``ComfortMeter`` (one
``scipy.signal.sosfilt`` per axis, running r.m.s. by cumulative sums over the tail plus the
block, ``lfilter`` for the exponential one) - the meter whose results the analyze JSON of
main holds. The vectorized meter must agree with it to 1e-12 relative for any split of the
record into blocks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from wbv_ros.core import comfort as c
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.weighting import WeightingFilter

RTOL = 1e-12


class RefMeter:
    """The previous ComfortMeter's arithmetic (sums only; metrics via the module)."""

    def __init__(self, fs: float, p: c.LocationPreset, running: str = 'linear',
                 tau: float = 1.0, motion_sickness: bool = True,
                 dc_window_s: float | None = 1.0) -> None:
        self.fs, self.p, self.running, self.tau = fs, p, running, tau
        self.filters = [WeightingFilter(w, fs, 1, initial='zero') for w in p.weightings]
        self.wf = WeightingFilter('Wf', fs, 1, initial='zero') if motion_sickness else None
        self.window = max(1, int(round(tau * fs)))
        self.alpha = -math.expm1(-1.0 / (tau * fs))
        self.tail = np.zeros((self.window, 3))
        self.state = np.zeros((1, 3))
        self.n_dc = 0 if dc_window_s is None else max(1, int(round(dc_window_s * fs)))
        self.pending: list[np.ndarray] = []
        self.primed = self.n_dc == 0
        if self.primed:
            self.prime(np.zeros(3))
        self.n = 0
        self.sum2, self.sum4, self.peak = np.zeros(3), np.zeros(3), np.zeros(3)
        self.mtvv, self.current, self.sum2_f = np.zeros(3), np.zeros(3), 0.0

    def prime(self, level: np.ndarray) -> None:
        for i, f in enumerate(self.filters):
            f.prime(level[i:i + 1])
        if self.wf is not None:
            self.wf.prime(level[2:3])

    def update(self, arr: np.ndarray) -> None:
        if not self.primed:
            self.pending.append(arr)
            if sum(b.shape[0] for b in self.pending) < self.n_dc:
                return
            data = np.concatenate(self.pending)
            self.pending = []
            self.prime(np.mean(data[:self.n_dc], axis=0))
            self.primed = True
            arr = data
        y = np.column_stack([f.process(arr[:, i]) for i, f in enumerate(self.filters)])
        self.n += y.shape[0]
        y2 = y * y
        self.sum2 += np.sum(y2, axis=0)
        self.sum4 += np.sum(y2 * y2, axis=0)
        self.peak = np.maximum(self.peak, np.max(np.abs(y), axis=0))
        if self.running == 'exponential':
            ms, self.state = scipy.signal.lfilter([self.alpha], [1.0, self.alpha - 1.0], y2,
                                                  axis=0, zi=self.state)
        else:
            ext = np.concatenate([self.tail, y2], axis=0)
            cs = np.cumsum(ext, axis=0)
            ms = (cs[self.window:] - cs[:-self.window]) / self.window
            self.tail = ext[-self.window:]
        run = np.sqrt(np.maximum(ms, 0.0))
        self.mtvv = np.maximum(self.mtvv, np.max(run, axis=0))
        self.current = run[-1]
        if self.wf is not None:
            self.sum2_f += float(np.sum(self.wf.process(arr[:, 2]) ** 2))

    def values(self) -> dict[str, np.ndarray]:
        return {'a_w': np.sqrt(self.sum2 / self.n), 'vdv': (self.sum4 / self.fs) ** 0.25,
                'peak': self.peak, 'mtvv': self.mtvv, 'running_rms': self.current,
                'msdv': np.array([math.sqrt(self.sum2_f / self.fs) if self.wf else math.nan])}


def _values(m: c.ComfortMetrics) -> dict[str, np.ndarray]:
    return {'a_w': np.array(m.a_w), 'vdv': np.array(m.vdv), 'peak': np.array(m.peak),
            'mtvv': np.array(m.mtvv), 'running_rms': np.array(m.running_rms),
            'msdv': np.array([m.msdv if m.msdv is not None else math.nan])}


def _check(got: dict[str, np.ndarray], want: dict[str, np.ndarray]) -> None:
    for k, v in want.items():
        np.testing.assert_allclose(got[k], v, rtol=RTOL, atol=0.0, equal_nan=True,
                                   err_msg=k)


def _splits(rng: np.random.Generator, n: int, small: bool) -> list[int]:
    edges, k = [0], 0
    while k < n:
        k = min(n, k + int(rng.integers(1, 400 if small else 3000)))
        edges.append(k)
    return edges


def _record(rng: np.random.Generator, n: int, locations: int) -> np.ndarray:
    acc = 0.7 * rng.standard_normal((n, 3 * locations))
    acc += np.tile([0.1, -0.2, 9.81], locations)
    burst = slice(n // 3, n // 3 + 200)  # a shock, so MTVV and the peak are not trivial
    acc[burst] += 5.0 * rng.standard_normal((200, 3 * locations))
    return acc


PRESETS = [c.preset('seated'), c.preset('seated', 'backrest'), c.preset('standing'),
           c.preset('recumbent', 'head'), c.custom_preset(('Wb', 'We', 'Wm'))]


@pytest.mark.parametrize(('running', 'tau', 'dc'), [
    ('linear', 1.0, 1.0), ('exponential', 0.125, 0.0), ('linear', 0.125, None),
    ('exponential', 1.0, 1.0)])
def test_meter_equals_reference_for_any_split(running: str, tau: float,
                                              dc: float | None) -> None:
    fs = 400.0
    rng = np.random.default_rng(int(tau * 8) + (dc is None) + 2 * (running == 'linear'))
    n = 101 * 400 + 17  # longer than MSDV_MIN_DURATION_S
    acc = _record(rng, n, 1)
    for p, small in ((PRESETS[0], True), (PRESETS[1], False), (PRESETS[2], False),
                     (PRESETS[4], True)):
        # The reference's running r.m.s. sums run over the window plus its block, so it is
        # fed the same blocks (in one block its own rounding would reach 1e-12).
        ref = RefMeter(fs, p, running, tau, dc_window_s=dc)
        meter = c.ComfortMeter(fs, custom=p, running=running, tau=tau,  # type: ignore[arg-type]
                               dc_window_s=dc)
        edges = _splits(rng, n, small)
        for a, b in zip(edges[:-1], edges[1:]):
            meter.update(acc[a:b])
            ref.update(acc[a:b])
            if b == edges[len(edges) // 2]:
                meter.metrics()  # must not change the results
        m = meter.metrics()
        _check(_values(m), ref.values())
        assert m.duration_s == n / fs


@pytest.mark.parametrize('p', PRESETS, ids=lambda p: '/'.join(p.weightings))
def test_meter_equals_batch_sosfilt_of_each_axis(p: c.LocationPreset) -> None:
    """Independent truth: one batch scipy.signal.sosfilt per axis and numpy formulas."""
    fs, n = 400.0, 41_000
    acc = _record(np.random.default_rng(7), n, 1)
    meter = c.ComfortMeter(fs, custom=p)
    meter.update(acc)
    got = meter.metrics()
    level = acc[:400].mean(axis=0)
    y = np.empty_like(acc)
    for i, w in enumerate(p.weightings):
        sos = WeightingFilter(w, fs).sos
        y[:, i] = scipy.signal.sosfilt(sos, acc[:, i], zi=scipy.signal.sosfilt_zi(sos)
                                       * level[i])[0]
    window = 400
    cs = np.cumsum(np.concatenate([np.zeros((window, 3)), y * y]), axis=0)
    run = np.sqrt((cs[window:] - cs[:-window]) / window)
    np.testing.assert_allclose(got.a_w, np.sqrt(np.mean(y * y, axis=0)), rtol=1e-12)
    np.testing.assert_allclose(got.vdv, (np.sum(y ** 4, axis=0) / fs) ** 0.25, rtol=1e-12)
    np.testing.assert_allclose(got.peak, np.max(np.abs(y), axis=0), rtol=1e-15)
    np.testing.assert_allclose(got.mtvv, np.max(run, axis=0), rtol=1e-10)
    np.testing.assert_allclose(got.running_rms, run[-1], rtol=1e-10)
    assert got.msdv is not None
    sos_f = WeightingFilter('Wf', fs).sos
    yf = scipy.signal.sosfilt(sos_f, acc[:, 2], zi=scipy.signal.sosfilt_zi(sos_f) * level[2])[0]
    assert got.msdv == pytest.approx(math.sqrt(np.sum(yf ** 2) / fs), rel=1e-12)
    single = c.ComfortMeter(fs, custom=p)
    assert single.bandwidth == tuple(WeightingFilter(w, fs).bandwidth for w in p.weightings)


def test_long_record_and_whole_chunks() -> None:
    """Records over the filtering chunk, and a long window (tau 8 s)."""
    fs, n = 1000.0, 140_000
    rng = np.random.default_rng(3)
    acc = _record(rng, n, 1)
    meter = c.ComfortMeter(fs, tau=8.0)
    meter.update(acc[:70_001])
    meter.update(acc[70_001:])
    ref = RefMeter(fs, c.preset('seated'), 'linear', 8.0)
    ref.update(acc)
    got = _values(meter.metrics())
    want = ref.values()
    # the reference's cumulative sums run over 65536 samples, the meter's re-anchor: 1e-11
    np.testing.assert_allclose(got.pop('mtvv'), want.pop('mtvv'), rtol=1e-11)
    np.testing.assert_allclose(got.pop('running_rms'), want.pop('running_rms'), rtol=1e-11)
    _check(got, want)


def test_time_base_follows_set_rate() -> None:
    """Durations and doses use the tracked rate; the filters keep their design rate."""
    fs, n = 400.0, 40_000
    acc = _record(np.random.default_rng(4), n, 1)
    a, b = c.ComfortMeter(fs), c.ComfortMeter(fs)
    a.update(acc)
    b.update(acc)
    b.set_rate(fs * 1.1)
    ma, mb = a.metrics(), b.metrics()
    assert b.design_fs == fs and mb.fs == fs * 1.1
    assert mb.duration_s == pytest.approx(n / (fs * 1.1), rel=1e-15)
    np.testing.assert_allclose(mb.a_w, ma.a_w, rtol=1e-15)  # a mean over samples
    np.testing.assert_allclose(mb.vdv, np.array(ma.vdv) / 1.1 ** 0.25, rtol=1e-14)
    with pytest.raises(ConfigError):
        b.set_rate(0.0)
    b.reset()
    assert b.fs == fs


def test_running_rms_equals_reference_everywhere() -> None:
    fs = 200.0
    rng = np.random.default_rng(5)
    y = rng.standard_normal((5000, 2)) * np.linspace(0.2, 3.0, 5000)[:, None]
    for method in ('linear', 'exponential'):
        rr = c.RunningRms(fs, 0.5, method, 2)  # type: ignore[arg-type]
        got = np.concatenate([rr.process(y[a:b]) for a, b in
                              ((0, 1), (1, 40), (40, 4000), (4000, 5000))])
        ref = RefMeter(fs, c.preset('seated'), method, 0.5)
        window, alpha = ref.window, ref.alpha
        q = y * y
        if method == 'linear':
            cs = np.cumsum(np.concatenate([np.zeros((window, 2)), q]), axis=0)
            want = np.sqrt((cs[window:] - cs[:-window]) / window)
        else:
            want = np.sqrt(scipy.signal.lfilter([alpha], [1.0, alpha - 1.0], q, axis=0))
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-15)


def test_no_private_scipy_kernel() -> None:
    """The meter uses only public SciPy (the private _sosfilt kernel moved between releases)."""
    from pathlib import Path
    src = Path(c.__file__).parent
    for f in src.glob('*.py'):
        assert '_sosfilt' not in f.read_text().replace('scipy.signal.sosfilt', ''), f.name


def test_meter_shapes_pending_and_reset() -> None:
    fs = 500.0
    meter = c.ComfortMeter(fs, motion_sickness=False)
    acc = _record(np.random.default_rng(2), 1500, 1)
    with pytest.raises(DataError, match=r'\(n, 3\)'):
        meter.update(acc[:, :2])
    bad = acc[:10].copy()
    bad[3, 1] = math.nan
    with pytest.raises(DataError, match='non-finite'):
        meter.update(bad)
    meter.update(acc[:100])  # still in the DC window
    assert meter.duration_s == pytest.approx(0.2)
    early = meter.metrics()  # primes a copy only
    assert early.duration_s == pytest.approx(0.2) and early.msdv is None
    assert meter.duration_s == pytest.approx(0.2)
    meter.update(acc[100:])
    whole = c.ComfortMeter(fs, motion_sickness=False)
    whole.update(acc)
    _check(_values(meter.metrics()), _values(whole.metrics()))
    meter.reset()
    assert meter.duration_s == 0.0
    meter.update(acc)
    _check(_values(meter.metrics()), _values(whole.metrics()))
    assert len(meter.bandwidth) == 3
    with pytest.raises(ConfigError, match='Wk'):
        c.ComfortMeter(50.0)


def test_public_names_from_the_package() -> None:
    """``from wbv_ros.core.comfort import X`` keeps working for every public name."""
    import wbv_ros.core.comfort as pkg
    old_comfort = ('ComfortMeter', 'ComfortMetrics', 'RunningRms', 'LocationPreset', 'PRESETS',
                   'preset', 'custom_preset', 'comfort_label', 'comfort_labels', 'vector_sum',
                   'daily_exposure', 'combined_daily_exposure', 'time_to_a8', 'time_to_vdv',
                   'vdv_for_exposure', 'health_exposure', 'HealthExposure', 'ExposureLimits',
                   'AdditionalMethodFlags', 'metrics_from_values', 'split_exposure',
                   'combine_metrics', 'additional_methods_reasons', 'comfort_metrics',
                   'weighted_rms', 'vdv', 'running_rms', 'mtvv', 'msdv',
                   'ThirdOctaveSpectrum', 'third_octave_spectrum', 'T0_S', 'EAV_A8', 'ELV_A8',
                   'EAV_VDV', 'ELV_VDV', 'COMFORT_BANDS', 'DEFAULT_LOCATION')
    from_seat = ('LocationMeter', 'MeterSettings', 'MeterCounters', 'comfort_history',
                 'metrics_dict', 'location_values', 'exposure_values', 'ExposureValues', 'alarm',
                 'ComfortConfig', 'NUMERIC_KEYS')
    for name in old_comfort + from_seat:
        assert name in pkg.__all__ and hasattr(pkg, name), name
    assert all(hasattr(pkg, n) for n in pkg.__all__)
    assert not hasattr(pkg, 'ComfortBank')
    import wbv_ros.core.seat as seat
    assert not hasattr(seat, 'LocationMeter')  # seat.py keeps SEAT only
