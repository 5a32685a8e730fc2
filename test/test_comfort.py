# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Tests of wbv_ros.core.comfort against ISO 8041-1 / ISO 2631-1 reference values.

Oracles: ISO 8041-1 Table 8 saw-tooth bursts and Tables 10/11 running-r.m.s. decay, ISO 8041-2
Table 9 (Wf), closed forms and Directive 2002/44/EC values, all as listed in
/work/shared/research/iso2631.md §1.5 and §2 (ISO 8041-2 Table 8/9 cells via its source S2).
Real data: the Bratislava tram/bus floor recordings, facts from realdata/SOURCES.md.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from wbv_ros.core import comfort as c
from wbv_ros.core.errors import ConfigError, DataError

W0 = 100.0  # rad/s, ISO 8041-1 whole-body test frequency

# ISO 8041-1 Table 8: (r.m.s., VDV, MTVV linear, MTVV exponential), tau = 1 s, 1 m/s^2 saw-tooth
# bursts of N cycles at 100 rad/s from 1 s, every 10 s, 60 s record; None = continuous.
TABLE8 = {
    ('band', 1): (0.0433, 0.498, 0.137, 0.135),
    ('band', 16): (0.173, 0.996, 0.547, 0.437),
    ('band', None): (0.546, 1.77, 0.547, 0.549),
    ('Wk', 1): (0.0299, 0.323, 0.0944, 0.0922),
    ('Wk', 2): (0.0411, 0.38, 0.13, 0.125),
    ('Wk', 4): (0.0577, 0.455, 0.182, 0.171),
    ('Wk', 8): (0.0814, 0.543, 0.257, 0.228),
    ('Wk', 16): (0.115, 0.648, 0.363, 0.289),
    ('Wk', None): (0.362, 1.15, 0.364, 0.363),
    ('Wd', 1): (0.00669, 0.0779, 0.0212, 0.0197),
    ('Wd', 16): (0.0197, 0.115, 0.0611, 0.0481),
    ('Wd', None): (0.059, 0.197, 0.0611, 0.0594),
    ('Wb', 1): (0.0314, 0.342, 0.0991, 0.0968),
    ('Wb', 16): (0.123, 0.685, 0.387, 0.309),
    ('Wb', None): (0.387, 1.22, 0.388, 0.388),
    ('Wc', 1): (0.0222, 0.244, 0.0703, 0.0684),
    ('Wc', 16): (0.077, 0.445, 0.243, 0.192),
    ('Wc', None): (0.24, 0.788, 0.243, 0.242),
    ('We', 1): (0.00342, 0.0409, 0.0108, 0.00992),
    ('We', 16): (0.0102, 0.0592, 0.0311, 0.0244),
    ('We', None): (0.0295, 0.0987, 0.0311, 0.0297),
    ('Wj', 1): (0.0435, 0.517, 0.138, 0.135),
    ('Wj', 16): (0.175, 1.02, 0.554, 0.443),
    ('Wj', None): (0.554, 1.81, 0.555, 0.557),
    ('Wm', 1): (0.0149, 0.165, 0.0472, 0.0456),
    ('Wm', 16): (0.0507, 0.294, 0.16, 0.126),
    ('Wm', None): (0.158, 0.52, 0.16, 0.159),
}
TABLE8_TOL = (0.10, 0.12, 0.10, 0.10)  # ISO 8041-1 burst tolerances
# ISO 8041-1 Tables 10 and 11: time [s] for the running r.m.s. to fall to 10 %, +- tolerance.
DECAY_LINEAR = ((0.125, 0.124, 0.005), (1.0, 0.99, 0.05), (8.0, 7.92, 0.2))
DECAY_EXPONENTIAL = ((0.125, 0.58, 0.03), (1.0, 4.61, 0.25), (8.0, 36.8, 2.0))
DECAY_RATE_DB_S = ((0.125, 31.0, 40.0), (1.0, 3.8, 4.9), (8.0, 0.48, 0.62))

REALDATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'realdata'
TRANSIT = REALDATA / 'bratislava_transit_500hz'
# SOURCES.md: z r.m.s. 0.5-80 Hz and dominant z frequency range [Hz].
TRANSIT_FACTS = {
    'L3_Pionierska_RacianskeMyto.csv': (0.31, (1.6, 2.9)),
    'L35_1915_Borska_Zaluhy.csv': (0.28, (0.7, 1.3)),
    'L35_1915_Most_Kutiky_neutral.csv': (0.15, (32.5, 32.5)),
}


def sawtooth(t: np.ndarray, w0: float, fs: float) -> np.ndarray:
    """Saw-tooth 0 -> +1, jump to -1, -> 0 (iso2631.md §1.5), band-limited below fs / 2."""
    k = np.arange(1, int((fs / 2.0) / (w0 / (2.0 * math.pi))) + 1)
    k = k[k * w0 / (2.0 * math.pi) < fs / 2.0]
    signs = np.where(k % 2 == 1, 1.0, -1.0) / k
    return (2.0 / math.pi) * (np.sin(np.outer(t, k * w0)) @ signs)


@functools.lru_cache(maxsize=None)
def bursts(fs: float, n_cycles: int | None, w0: float = W0, start: float = 1.0,
           repeat: float = 10.0, duration: float = 60.0) -> np.ndarray:
    t = np.arange(int(round(duration * fs))) / fs
    if n_cycles is None:
        return sawtooth(t, w0, fs)
    x = np.zeros_like(t)
    length = n_cycles * 2.0 * math.pi / w0
    for t0 in np.arange(start, duration, repeat):
        sel = (t >= t0) & (t < t0 + length)
        x[sel] = sawtooth(t[sel] - t0, w0, fs)
    return x


def burst_values(name: str, x: np.ndarray, fs: float) -> tuple[float, ...]:
    kw = {'dc': 'zero'}
    return (float(c.weighted_rms(x, fs, name, **kw)), float(c.vdv(x, fs, name, **kw)),
            float(c.mtvv(x, fs, name, method='linear', **kw)),
            float(c.mtvv(x, fs, name, method='exponential', **kw)))


@pytest.mark.parametrize(('name', 'n_cycles'), sorted(TABLE8, key=str))
def test_iso8041_burst_table(name: str, n_cycles: int | None) -> None:
    fs = 1000.0
    got = burst_values(name, bursts(fs, n_cycles), fs)
    for value, ref, tol in zip(got, TABLE8[(name, n_cycles)], TABLE8_TOL):
        assert abs(value / ref - 1.0) <= tol, (got, TABLE8[(name, n_cycles)])
        assert abs(value / ref - 1.0) <= 0.03, (got, TABLE8[(name, n_cycles)])  # design goal


@pytest.mark.parametrize('fs', [250.0, 400.0, 500.0])
@pytest.mark.parametrize('n_cycles', [1, 16, None])
def test_iso8041_bursts_at_imu_rates(fs: float, n_cycles: int | None) -> None:
    got = burst_values('Wk', bursts(fs, n_cycles), fs)
    for value, ref, tol in zip(got, TABLE8[('Wk', n_cycles)], TABLE8_TOL):
        assert abs(value / ref - 1.0) <= tol, got


def test_meter_reproduces_bursts() -> None:
    fs = 500.0
    x = bursts(fs, 4)
    block = np.column_stack([x, x, x])
    custom = c.custom_preset(('Wk', 'Wd', 'band'))
    for method, col in (('linear', 2), ('exponential', 3)):
        meter = c.ComfortMeter(fs, custom=custom, running=method, dc_window_s=None,
                               motion_sickness=False)
        for part in np.array_split(block, 7):
            meter.update(part)
        m = meter.metrics()
        ref = TABLE8[('Wk', 4)]
        assert m.a_w[0] == pytest.approx(ref[0], rel=0.1)
        assert m.vdv[0] == pytest.approx(ref[1], rel=0.12)
        assert m.mtvv[0] == pytest.approx(ref[col], rel=0.1)
        assert m.duration_s == pytest.approx(60.0)


def test_wf_low_frequency_bursts() -> None:
    # ISO 8041-2 Table 9: 2.5 rad/s saw-tooth, bursts from 40 s every 400 s, 2400 s record:
    # Wf one cycle r.m.s. 0.0197, MSDV 0.9651; continuous 0.176, 8.622.
    fs = 20.0
    for n_cycles, (rms_ref, msdv_ref) in ((1, (0.0197, 0.9651)), (None, (0.176, 8.622))):
        x = bursts(fs, n_cycles, 2.5, 40.0, 400.0, 2400.0)
        assert c.weighted_rms(x, fs, 'Wf', dc='zero') == pytest.approx(rms_ref, rel=0.1)
        assert c.msdv(x, fs, dc='zero') == pytest.approx(msdv_ref, rel=0.1)


def _switched_off_sine(fs: float, on_s: float, off_s: float) -> tuple[np.ndarray, int]:
    n_on = int(round(round(on_s * W0 / (2.0 * math.pi)) * 2.0 * math.pi / W0 * fs))
    t = np.arange(n_on + int(off_s * fs)) / fs
    x = math.sqrt(2.0) * np.sin(W0 * t)
    x[n_on:] = 0.0
    return x, n_on


@pytest.mark.parametrize(('method', 'table'),
                         [('linear', DECAY_LINEAR), ('exponential', DECAY_EXPONENTIAL)])
def test_running_rms_decay_times(method: str, table: tuple[tuple[float, ...], ...]) -> None:
    fs = 1000.0  # the 0.125 s case allows +-5 ms: the time step must be well below that
    for tau, expected, tol in table:
        x, n_on = _switched_off_sine(fs, max(10.0, 6.0 * tau), 8.0 * tau)
        # Band-limiting alone: Wk would add its own ring-down (3.35 Hz poles) to the decay.
        run = c.running_rms(x, fs, 'band', tau=tau, method=method, dc='zero')
        initial = run[n_on - 1]
        assert initial == pytest.approx(1.0, rel=0.01)  # steady reading, 1 m/s^2 r.m.s.
        fall = int(np.nonzero(run[n_on:] <= 0.1 * initial)[0][0]) / fs
        assert abs(fall - expected) <= tol, (tau, fall)


def test_exponential_decay_rate() -> None:
    fs = 1000.0
    for tau, low, high in DECAY_RATE_DB_S:
        x, n_on = _switched_off_sine(fs, 6.0 * tau + 5.0, 5.0 * tau)
        level = 20.0 * np.log10(c.running_rms(x, fs, 'band', tau=tau, method='exponential',
                                              dc='zero')[n_on - 1:] + 1e-300)
        drop = level[0] - level
        t1, t2 = (int(np.nonzero(drop >= d)[0][0]) / fs for d in (5.0, 15.0))
        assert low <= 10.0 / (t2 - t1) <= high


def test_sine_vdv_closed_form() -> None:
    fs, f0, amp = 500.0, 5.0, 0.8
    t = np.arange(int(30 * fs)) / fs
    x = amp * np.sin(2.0 * math.pi * f0 * t)
    a_w = c.weighted_rms(x, fs, None)
    ratio = c.vdv(x, fs, None) / (a_w * 30.0 ** 0.25)
    assert ratio == pytest.approx((3.0 / 8.0) ** 0.25 * math.sqrt(2.0), rel=1e-9)
    assert ratio == pytest.approx(1.107, abs=5e-4)  # iso2631.md: 1.107
    # Through Wk: a_w = |Wk(5 Hz)| amp / sqrt(2) = 1.039 * amp / sqrt(2) (nominal table, 1039).
    assert c.weighted_rms(x, fs, 'Wk') == pytest.approx(1.039 * amp / math.sqrt(2.0), rel=0.01)
    m = c.comfort_metrics(np.column_stack([x, x, x + 9.81]), fs)
    assert not m.flags.any
    assert m.vdv_ratio[2] == pytest.approx(1.107, rel=0.01)
    assert m.mtvv_ratio[2] == pytest.approx(1.0, rel=0.01)
    # A sine has crest factor sqrt(2); the switch-on transient of Wk may add a little.
    assert math.sqrt(2.0) * 0.99 <= m.crest_factor[2] < 1.6


def test_gaussian_vdv_ratio() -> None:
    rng = np.random.default_rng(7)
    x = rng.normal(size=400_000)
    ratio = c.vdv(x, 1000.0, None) / (c.weighted_rms(x, 1000.0, None) * 400.0 ** 0.25)
    assert ratio == pytest.approx(3.0 ** 0.25, rel=0.01)  # 1.316


def test_daily_exposure_cases() -> None:
    assert c.daily_exposure(0.5, 8 * 3600.0) == pytest.approx(0.5)
    assert c.daily_exposure(1.0, 2 * 3600.0) == pytest.approx(0.5)
    assert c.time_to_a8(0.8, c.EAV_A8) == pytest.approx(3.125 * 3600.0)
    assert c.time_to_a8(0.0, c.EAV_A8) == math.inf
    assert c.combined_daily_exposure([0.3, 0.4]) == pytest.approx(0.5)
    assert (c.EAV_A8, c.ELV_A8, c.EAV_VDV, c.ELV_VDV) == (0.5, 1.15, 9.1, 21.0)
    # The VDV values are the eVDV images of the A(8) values (1.4 a T^1/4).
    assert 1.4 * c.EAV_A8 * 28800.0 ** 0.25 == pytest.approx(c.EAV_VDV, rel=0.01)
    assert 1.4 * c.ELV_A8 * 28800.0 ** 0.25 == pytest.approx(c.ELV_VDV, rel=0.01)
    assert c.vdv_for_exposure(2.0, 1800.0, 28800.0) == pytest.approx(4.0)
    assert c.time_to_vdv(4.55, 1800.0, 9.1) == pytest.approx(16 * 1800.0)


def test_meter_health_uses_worst_k_weighted_axis() -> None:
    fs = 400.0
    t = np.arange(int(60 * fs)) / fs
    acc = np.column_stack([0.9 * np.sin(2 * math.pi * 1.0 * t), 0.1 * np.sin(2 * math.pi * t),
                           9.81 + 0.5 * np.sin(2 * math.pi * 6.3 * t)])
    m = c.comfort_metrics(acc, fs, posture='seated', exposure_duration_s=8 * 3600.0)
    assert m.health is not None
    # Wd(1 Hz) = 1.011, Wk(6.3 Hz) = 1.054: 1.4 * 1.011 * 0.9/sqrt(2) = 0.901 > 0.373.
    assert m.health.a8_axis == 0
    assert m.health.a8 == pytest.approx(1.4 * 1.011 * 0.9 / math.sqrt(2.0), rel=0.02)
    assert m.health.eav_exceeded and not m.health.elv_exceeded
    assert m.health.time_to_eav_s == pytest.approx(8 * 3600.0 * (0.5 / m.health.a8) ** 2)
    assert m.health.vdv_exposure == pytest.approx(
        1.4 * m.vdv[0] * (8 * 3600.0 / 60.0) ** 0.25, rel=1e-9)
    assert m.vector_sum == pytest.approx(math.sqrt(sum(v * v for v in m.a_w)), rel=1e-12)
    assert c.comfort_metrics(acc, fs, posture='seated', location='backrest').health is None


def test_presets_and_vector_sum() -> None:
    assert c.preset('seated').k_health == (1.4, 1.4, 1.0)
    assert c.preset('seated', 'backrest').weightings == ('Wc', 'Wd', 'Wd')
    assert c.preset('seated', 'backrest').k_comfort == (0.8, 0.5, 0.4)
    assert c.preset('seated', 'feet').k_comfort == (0.25, 0.25, 0.4)
    assert c.preset('standing').weightings == ('Wd', 'Wd', 'Wk')
    assert c.preset('supine', 'head').weightings[2] == 'Wj'
    assert c.preset('recumbent').weightings[2] == 'Wk'
    assert c.vector_sum([0.3, 0.4, 1.2], [1.4, 1.4, 1.0]) == pytest.approx(
        math.sqrt(0.42 ** 2 + 0.56 ** 2 + 1.2 ** 2))
    with pytest.raises(ConfigError):
        c.preset('seated', 'roof')
    with pytest.raises(ConfigError):
        c.custom_preset(('Wk', 'Wk'))
    with pytest.raises(ConfigError):
        c.ComfortMeter(500.0, custom=c.custom_preset(('Wk', 'Wk', 'Wq')))


def test_comfort_label_bands() -> None:
    cases = ((0.1, 'not uncomfortable'), (0.315, 'a little uncomfortable'),
             (0.49, 'a little uncomfortable'), (0.5, 'fairly uncomfortable'),
             (0.9, 'uncomfortable'), (1.3, 'very uncomfortable'),
             (2.0, 'extremely uncomfortable'), (5.0, 'extremely uncomfortable'))
    for a, label in cases:
        assert c.comfort_label(a) == label
    for a in np.linspace(0.0, 4.0, 401):
        labels = c.comfort_labels(float(a))
        assert c.comfort_label(float(a)) in labels
        assert 1 <= len(labels) <= 2  # Annex C bands overlap pairwise
    assert c.comfort_labels(0.6) == ('a little uncomfortable', 'fairly uncomfortable')


def test_shocks_raise_the_iso_flags() -> None:
    fs = 500.0
    rng = np.random.default_rng(3)
    z = 0.1 * rng.normal(size=int(120 * fs))
    z[int(30 * fs)] += 40.0  # one hard shock
    acc = np.column_stack([0.05 * rng.normal(size=z.size), 0.05 * rng.normal(size=z.size),
                           z + 9.81])
    m = c.comfort_metrics(acc, fs)
    assert m.flags.crest_factor[2] and m.flags.mtvv_ratio[2] and m.flags.vdv_ratio[2]
    assert m.flags.any
    assert m.crest_factor[2] > 9.0 and m.mtvv_ratio[2] > 1.5 and m.vdv_ratio[2] > 1.75


@settings(max_examples=20, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=4000), max_size=10),
       running=st.sampled_from(['linear', 'exponential']),
       posture=st.sampled_from(['seated', 'standing', 'recumbent']))
def test_meter_streaming_equals_one_shot(cuts: list[int], running: str, posture: str) -> None:
    fs = 200.0
    rng = np.random.default_rng(11)
    acc = rng.normal(size=(4000, 3)) * [0.3, 0.2, 0.5] + [0.1, -0.2, 9.81]
    kw = {'posture': posture, 'running': running, 'tau': 0.125}
    whole = c.comfort_metrics(acc, fs, **kw)
    meter = c.ComfortMeter(fs, **kw)
    bounds = [0] + sorted(cuts) + [4000]
    for a, b in zip(bounds[:-1], bounds[1:]):
        meter.update(acc[a:b])
    _assert_metrics_close(meter.metrics(), whole)


def _assert_metrics_close(got: c.ComfortMetrics, ref: c.ComfortMetrics) -> None:
    for field in dataclasses.fields(ref):
        a, b = getattr(got, field.name), getattr(ref, field.name)
        if isinstance(b, tuple) and b and isinstance(b[0], float):
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-15, err_msg=field.name)
        elif isinstance(b, float):
            assert a == pytest.approx(b, rel=1e-9, abs=1e-15), field.name
        elif field.name != 'health':
            assert a == b, field.name
    if ref.health is not None:
        np.testing.assert_allclose(dataclasses.astuple(got.health),
                                   dataclasses.astuple(ref.health), rtol=1e-9)


def test_metrics_before_dc_window_does_not_change_state() -> None:
    fs = 500.0
    rng = np.random.default_rng(5)
    acc = rng.normal(size=(2000, 3)) * 0.2 + [0.0, 0.0, 9.81]
    meter = c.ComfortMeter(fs)
    meter.update(acc[:100])  # less than the 1 s DC window
    early = meter.metrics()
    assert early.duration_s == pytest.approx(0.2)
    assert meter.metrics() == early
    meter.update(acc[100:])
    _assert_metrics_close(meter.metrics(), c.comfort_metrics(acc, fs))
    meter.reset()
    meter.update(acc)
    _assert_metrics_close(meter.metrics(), c.comfort_metrics(acc, fs))


def test_gravity_is_removed() -> None:
    fs = 500.0
    t = np.arange(int(20 * fs)) / fs
    vib = 0.4 * np.sin(2 * math.pi * 4.0 * t)
    with_g = c.weighted_rms(vib + 9.81, fs, 'Wk')
    without = c.weighted_rms(vib, fs, 'Wk', dc='zero')
    assert with_g == pytest.approx(without, rel=0.01)
    assert with_g == pytest.approx(0.967 * 0.4 / math.sqrt(2.0), rel=0.01)  # Wk(4 Hz) = 0.967


def test_low_rates_refused_or_flagged() -> None:
    with pytest.raises(ConfigError, match='Wk'):
        c.ComfortMeter(50.0, posture='seated')
    with pytest.raises(ConfigError, match='Wj'):
        c.ComfortMeter(100.0, posture='recumbent', location='head')
    m = c.ComfortMeter(100.0, posture='standing')
    m.update(np.random.default_rng(0).normal(size=(1000, 3)))
    assert m.metrics().reduced_bandwidth and m.metrics().bandwidth_hz == pytest.approx(50.0)
    full = c.ComfortMeter(500.0)
    full.update(np.zeros((10, 3)))
    assert not full.metrics().reduced_bandwidth


def test_bad_blocks() -> None:
    meter = c.ComfortMeter(500.0)
    with pytest.raises(DataError):
        meter.update(np.zeros((10, 2)))
    with pytest.raises(DataError):
        meter.update(np.full((10, 3), np.inf))
    with pytest.raises(ConfigError):
        c.ComfortMeter(500.0, running='median')  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        c.RunningRms(500.0, tau=0.0)


def test_motion_sickness_dose() -> None:
    fs = 50.0
    t = np.arange(int(200 * fs)) / fs
    z = 0.5 * np.sin(2 * math.pi * 10 ** -0.8 * t)  # 0.1585 Hz, Wf = 1.004 (Annex B)
    expected = 1.004 * 0.5 / math.sqrt(2.0) * math.sqrt(200.0)
    assert c.msdv(z, fs, dc='zero') == pytest.approx(expected, rel=0.03)
    fs = 100.0  # Wk (standing preset) is refused at 50 Hz
    t = np.arange(int(200 * fs)) / fs
    z = 0.5 * np.sin(2 * math.pi * 10 ** -0.8 * t)
    acc = np.column_stack([0 * z, 0 * z, z + 9.81])
    m = c.comfort_metrics(acc, fs, posture='standing')
    assert m.msdv == pytest.approx(expected, rel=0.03)
    assert m.vomiting_percent == pytest.approx(m.msdv / 3.0)
    assert c.comfort_metrics(acc[: int(50 * fs)], fs, posture='standing').msdv is None


def test_third_octave_spectrum() -> None:
    fs = 500.0
    t = np.arange(int(40 * fs)) / fs
    x = 0.7 * np.sin(2 * math.pi * 6.25 * t) + 9.81
    spec = c.third_octave_spectrum(x, fs)
    assert spec.nominal_hz[0] == 0.5 and spec.nominal_hz[-1] == 80.0
    i = int(np.argmax(spec.rms))
    assert spec.nominal_hz[i] == 6.3
    assert spec.rms[i] == pytest.approx(0.7 / math.sqrt(2.0), rel=1e-9)
    assert np.nansum(np.delete(spec.rms, i) ** 2) < 1e-20
    weighted = c.third_octave_spectrum(x, fs, weighting='Wk')
    assert weighted.rms[i] == pytest.approx(1.054 * 0.7 / math.sqrt(2.0), rel=1e-3)
    # Parseval: bands 0.5-80 Hz of broadband noise add up to the 0.45-89 Hz power.
    rng = np.random.default_rng(2)
    noise = rng.normal(size=(20000, 2))
    spec2 = c.third_octave_spectrum(noise, fs)
    power = np.abs(np.fft.rfft(noise - noise.mean(axis=0), axis=0)) ** 2 * 2.0 / 20000 ** 2
    f = np.fft.rfftfreq(20000, 1.0 / fs)
    sel = (f >= 10 ** -0.35) & (f < 10 ** 1.95)
    np.testing.assert_allclose(spec2.total(), np.sqrt(power[sel].sum(axis=0)), rtol=1e-9)


def _load(name: str) -> np.ndarray:
    if not TRANSIT.is_dir():
        pytest.skip(f'real data not present: {TRANSIT}')
    return np.loadtxt(TRANSIT / name, skiprows=1)


@pytest.fixture(scope='module')
def transit() -> dict[str, tuple[np.ndarray, c.ComfortMetrics]]:
    out = {}
    for name in TRANSIT_FACTS:
        acc = _load(name)
        out[name] = (acc, c.comfort_metrics(acc, 500.0, posture='standing'))
    return out


def test_transit_magnitudes_match_sources(transit: dict) -> None:
    for name, (z_rms, (f_lo, f_hi)) in TRANSIT_FACTS.items():
        acc, m = transit[name]
        spec = c.third_octave_spectrum(acc[:, 2], 500.0)
        assert float(spec.total()) == pytest.approx(z_rms, rel=0.1), name
        assert 0.15 * 0.9 <= float(c.weighted_rms(acc[:, 2], 500.0, 'band')) <= 0.31 * 1.1
        # The strongest one-third-octave band holds the dominant frequency of SOURCES.md.
        i = int(np.nanargmax(spec.rms))
        edges = spec.centre_hz[i] * 10.0 ** -0.05, spec.centre_hz[i] * 10.0 ** 0.05
        assert edges[0] <= f_hi and f_lo <= edges[1], (name, spec.nominal_hz[i])
        # Wk <= 1.054 and Wd <= 1.011 everywhere: weighting cannot raise the band r.m.s. much.
        band = np.asarray(c.weighted_rms(acc, 500.0, 'band'))
        assert np.all(np.asarray(m.a_w) <= band * np.array([1.03, 1.03, 1.07]))


def test_transit_idle_quieter_than_driving(transit: dict) -> None:
    idle = transit['L35_1915_Most_Kutiky_neutral.csv'][1]
    bus = transit['L35_1915_Borska_Zaluhy.csv'][1]
    tram = transit['L3_Pionierska_RacianskeMyto.csv'][1]
    assert idle.a_w[2] < bus.a_w[2] and idle.a_w[2] < tram.a_w[2]
    assert idle.vector_sum < bus.vector_sum
    assert not idle.flags.any  # a standing, idling engine has no shocks
    assert max(idle.mtvv_ratio) < max(bus.mtvv_ratio)
    assert idle.msdv is None and bus.msdv is not None and tram.msdv is not None


def test_transit_metrics_are_consistent(transit: dict) -> None:
    for name, (acc, m) in transit.items():
        assert m.duration_s == pytest.approx(acc.shape[0] / 500.0)
        assert m.label == c.comfort_label(m.vector_sum) and m.label in m.labels
        low, high = next((lo, hi) for lo, hi, lab in c.COMFORT_BANDS if lab == m.label)
        assert low <= m.vector_sum < high
        for axis in range(3):
            # Power-mean inequality: VDV >= a_w T^1/4; the maximum window holds >= the mean.
            assert m.vdv[axis] >= m.a_w[axis] * m.duration_s ** 0.25
            assert m.mtvv[axis] >= 0.98 * m.a_w[axis]
            assert m.peak[axis] >= m.a_w[axis]
        assert m.health is not None and m.health.time_to_eav_s > 8 * 3600.0
        assert not m.reduced_bandwidth
