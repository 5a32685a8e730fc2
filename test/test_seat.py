# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Tests of wbv_ros.core.seat: SEAT closed forms, weighted transmissibility against a direct
computation (scipy Welch) and against the time-domain ratio, the timestamped location meter,
exposure scaling and alarms, and the comfort node's parameter validation.
"""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.signal

from wbv_ros.core import params as P
from wbv_ros.core.comfort import (
    alarm,
    comfort_history,
    comfort_metrics,
    ComfortMeter,
    exposure_values,
    location_values,
    LocationMeter,
    MeterSettings,
    metrics_dict,
    NUMERIC_KEYS,
    weighted_rms,
)
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.pipeline import PipelineConfig, TransmissibilityPipeline
from wbv_ros.core.seat import (
    InputSpectrum,
    seat_values,
    weighted_transmissibilities,
    weighted_transmissibility,
)
from wbv_ros.core.weighting import analog_response

FS = 400.0
G = np.array([0.0, 0.0, 9.81])


def _vib(seconds: float, seed: int, fs: float = FS, rms: float = 0.5) -> np.ndarray:
    return rms * np.random.default_rng(seed).standard_normal((int(seconds * fs), 3))


@pytest.fixture(scope='module')
def vib() -> np.ndarray:
    return _vib(20.0, 1)


# -- SEAT -----------------------------------------------------------------------------------------
def test_seat_body_twice_platform_is_two_per_axis(vib: np.ndarray) -> None:
    plat = comfort_metrics(vib + G, FS)
    body = comfort_metrics(2.0 * vib + G, FS)
    s = seat_values(body, plat)
    np.testing.assert_allclose(s.aw, 2.0, rtol=1e-12)
    np.testing.assert_allclose(s.vdv, 2.0, rtol=1e-12)
    assert s.weightings_match


@settings(max_examples=8, deadline=None)
@given(gains=st.tuples(*[st.floats(-3.0, 3.0).filter(lambda g: abs(g) > 0.05)] * 3))
def test_seat_per_axis_gain(gains: tuple[float, float, float]) -> None:
    v = _vib(4.0, 2)
    plat = comfort_metrics(v + G, FS)
    body = comfort_metrics(v * np.array(gains) + G, FS)
    s = seat_values(body, plat)
    np.testing.assert_allclose(s.aw, np.abs(gains), rtol=1e-9)
    np.testing.assert_allclose(s.vdv, np.abs(gains), rtol=1e-9)


def test_seat_zero_platform_axis_is_nan_and_weighting_mismatch_flagged(vib: np.ndarray
                                                                       ) -> None:
    v = vib.copy()
    v[:, 0] = 0.0
    plat = comfort_metrics(v + G, FS)
    body = comfort_metrics(vib + G, FS, posture='recumbent', location='head')
    s = seat_values(body, plat)
    assert math.isnan(s.aw[0]) and math.isnan(s.vdv[0])
    assert not s.weightings_match  # Wj on z under the head, Wk on the seat


# -- weighted transmissibility --------------------------------------------------------------------
def test_weighted_transmissibility_closed_forms() -> None:
    f = np.linspace(0.0, 100.0, 1001)
    g = np.ones_like(f)
    assert weighted_transmissibility(f, np.full(f.size, 2.5 + 0j), g, 'Wk') == \
        pytest.approx(2.5, rel=1e-12)
    # |H| = 1 below 10 Hz, 0 above: T_w**2 is the weighted input power fraction below 10 Hz.
    h = np.where(f < 10.0, 1.0, 0.0)
    w2 = np.abs(analog_response('Wk', f)) ** 2
    band = (f >= 0.5) & (f <= 80.0)
    want = math.sqrt(np.sum(w2[band & (f < 10.0)]) / np.sum(w2[band]))
    assert weighted_transmissibility(f, h, g, 'Wk') == pytest.approx(want, rel=1e-12)
    h[5] = np.nan  # a bin without an estimate is left out of both integrals
    assert math.isfinite(weighted_transmissibility(f, h, g, 'Wk'))
    assert math.isnan(weighted_transmissibility(f, h, np.zeros_like(f), 'Wk'))
    with pytest.raises(DataError):
        weighted_transmissibility(f, h[:-1], g, 'Wk')


def _resonator(fs: float, fn: float = 5.0, zeta: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Base-excitation 1-DOF transmissibility (1 + 2 j zeta r) / (1 - r^2 + 2 j zeta r)."""
    wn = 2.0 * math.pi * fn
    b, a = scipy.signal.bilinear([2.0 * zeta * wn, wn * wn], [1.0, 2.0 * zeta * wn, wn * wn],
                                 fs=fs)
    return b, a


def test_weighted_transmissibility_from_pipeline_equals_direct_welch() -> None:
    fs = 200.0
    n = int(60 * fs)
    x = np.random.default_rng(3).standard_normal((n, 3))
    b, a = _resonator(fs)
    y = scipy.signal.lfilter(b, a, x, axis=0)
    cfg = PipelineConfig(fs=fs, segments=('body',), input_axes=('z',), output_axes=('z',),
                         nperseg=512, noverlap=256)
    pipe = TransmissibilityPipeline(cfg)
    spec = InputSpectrum(pipe)
    t = np.round(np.arange(n) * 1e9 / fs).astype(np.int64) + 10 ** 18
    for k in range(0, n, 1000):  # interleaved blocks, as a live graph delivers them
        pipe.push('platform', t[k:k + 1000], x[k:k + 1000] + G)
        pipe.push('body', t[k:k + 1000], y[k:k + 1000] + G)
        spec.sync()
    got = weighted_transmissibilities(pipe.estimate(), spec.gxx(), {'z': 'Wk'})['body.z']
    # Direct: scipy Welch of the samples the grid holds (stamps on the grid: same samples).
    m = pipe.samples
    k0 = 0
    xs, ys = x[k0:k0 + m, 2], y[k0:k0 + m, 2]
    kw = dict(fs=fs, window='hann', nperseg=512, noverlap=256, detrend='constant')
    f, pxx = scipy.signal.welch(xs, **kw)
    _, pxy = scipy.signal.csd(xs, ys, **kw)
    w2 = np.abs(analog_response('Wk', f)) ** 2
    sel = (f >= 0.5) & (f <= 80.0)
    want = math.sqrt(np.sum(np.abs(pxy / pxx)[sel] ** 2 * w2[sel] * pxx[sel])
                     / np.sum(w2[sel] * pxx[sel]))
    assert got == pytest.approx(want, rel=1e-6)
    # Physically: the weighted r.m.s. ratio of output and input (fully coherent, linear).
    ratio = weighted_rms(y[:, 2], fs, 'Wk') / weighted_rms(x[:, 2], fs, 'Wk')
    assert got == pytest.approx(ratio, rel=0.03)
    assert abs(got - 1.0) > 0.02  # not trivially 1: the weighting shapes the ratio


# -- location meter -------------------------------------------------------------------------------
def _stamps(n: int, fs: float, start_ns: int = 5 * 10 ** 17) -> np.ndarray:
    return start_ns + np.round(np.arange(n) * 1e9 / fs).astype(np.int64)


def test_location_meter_measures_rate_and_equals_core_meter(vib: np.ndarray) -> None:
    acc = vib + G
    t = _stamps(acc.shape[0], FS)
    lm = LocationMeter('platform')
    for k in range(0, acc.shape[0], 37):
        lm.push(t[k:k + 37], acc[k:k + 37])
    assert lm.fs == FS
    want = ComfortMeter(FS)
    want.update(acc)
    got, m = lm.metrics(), want.metrics()
    assert got is not None
    np.testing.assert_allclose(got.a_w, m.a_w, rtol=1e-12)
    np.testing.assert_allclose(got.vdv, m.vdv, rtol=1e-12)
    np.testing.assert_allclose(got.mtvv, m.mtvv, rtol=1e-12)
    assert lm.counters.accepted == acc.shape[0] and lm.counters.gaps == 0
    assert lm.status().startswith('ok')


def test_location_meter_drops_bad_samples_and_counts_gaps() -> None:
    acc = _vib(3.0, 4, fs=200.0) + G
    t = _stamps(acc.shape[0], 200.0)
    lm = LocationMeter('head')
    lm.push(t[:100], acc[:100])
    bad = acc[100:110].copy()
    bad[3, 1] = np.nan
    lm.push(t[100:110], bad)
    lm.push(t[109:110], acc[109:110])  # the last stamp again
    lm.push(t[95:100], acc[95:100])  # stamps from the past
    lm.push(t[300:], acc[300:])  # a 1 s hole
    c = lm.counters
    assert c.non_finite == 1 and c.duplicates == 1 and c.out_of_order == 5 and c.gaps == 1
    assert c.accepted == 100 + 9 + (acc.shape[0] - 300)
    lm.reset()
    assert lm.counters.received == 0 and lm.metrics() is None


def test_location_meter_low_rate_refused_with_reason() -> None:
    acc = _vib(3.0, 5, fs=50.0) + G
    lm = LocationMeter('platform')
    lm.push(_stamps(acc.shape[0], 50.0), acc)
    assert lm.fs == 50.0 and lm.metrics() is None
    assert lm.refused is not None and 'Wk' in lm.refused and 'fs=50' in lm.refused
    assert lm.status().startswith('refused')
    d = metrics_dict(None, reason=lm.refused)
    assert d['aw'] == {'x': None, 'y': None, 'z': None} and d['label'] is None
    # Standing-posture horizontal Wd alone would run at 50 Hz, but the location needs Wk.
    lm2 = LocationMeter('platform', MeterSettings(fs_hz=100.0))
    lm2.push(_stamps(300, 100.0), _vib(3.0, 6, fs=100.0) + G)
    assert lm2.metrics() is not None and 'reduced bandwidth' in lm2.status()


def test_comfort_history_ends_at_meter_values(vib: np.ndarray) -> None:
    acc = vib + G
    h = comfort_history(acc, FS, step_s=0.1)
    m = comfort_metrics(acc, FS)
    np.testing.assert_allclose(h['vdv'][-1], m.vdv, rtol=1e-9)
    np.testing.assert_allclose(h['mtvv'], m.mtvv, rtol=1e-9)
    assert h['t_s'].size == 200 and np.all(np.max(h['running_rms'], axis=0) <= h['mtvv'])


# -- exposure and alarms --------------------------------------------------------------------------
def _sine_metrics(amp: float, seconds: float, fs: float = 200.0) -> object:
    t = np.arange(int(seconds * fs)) / fs
    acc = np.zeros((t.size, 3)) + G
    acc[:, 2] += amp * np.sin(2 * np.pi * 5.0 * t)
    return comfort_metrics(acc, fs)


def test_exposure_reference_scaling() -> None:
    m = _sine_metrics(0.5, 10.0)
    e8 = exposure_values(m)
    assert e8.a8 == pytest.approx(m.health.a8) and e8.a8_axis == 'z'
    e1 = exposure_values(m, 1.0)
    assert e1.a8 == pytest.approx(m.health.a8_basis * math.sqrt(10.0))
    assert e1.time_to_eav_s == pytest.approx((0.5 / m.health.a8_basis) ** 2)
    assert exposure_values(comfort_metrics(_vib(3, 7) + G, FS, posture='recumbent')) is None
    with pytest.raises(ConfigError):
        exposure_values(m, 0.0)


def test_alarm_levels() -> None:
    m = _sine_metrics(0.5, 10.0)  # a_w,z ~ 0.37, A(1 s) ~ 1.17 after 10 s
    assert alarm(m, exposure_values(m)) == (0, [])
    level, why = alarm(m, exposure_values(m, 4.0))  # A(4 s) ~ 0.58: action value
    assert level == 1 and 'action value' in why[0]
    level, why = alarm(m, exposure_values(m, 1.0))
    assert level == 2 and 'limit value' in why[0]
    assert alarm(m, None, comfort_warn_mps2=0.3)[0] == 1
    assert alarm(m, None, comfort_warn_mps2=0.3, comfort_error_mps2=0.35)[0] == 2
    big = _sine_metrics(60.0, 2.0)  # VDV beyond 21 m/s^1.75 within 2 s
    level, why = alarm(big, exposure_values(big))
    assert level == 2 and any('VDV' in w for w in why)


def test_location_values_keys(vib: np.ndarray) -> None:
    plat = comfort_metrics(vib + G, FS)
    body = comfort_metrics(2 * vib + G, FS)
    vals = location_values(body, exposure_values(body), seat_values(body, plat),
                           {'x': 1.0, 'y': 2.0, 'z': 3.0})
    assert set(NUMERIC_KEYS) <= set(vals)
    assert vals['seat_aw_z'] == pytest.approx(2.0)
    assert vals['weighted_transmissibility_y'] == 2.0
    assert vals['label'] == body.label and vals['a8_axis'] in 'xyz'


# -- node parameters ------------------------------------------------------------------------------
def test_comfort_config_defaults_and_refusals() -> None:
    base = P.defaults(P.COMFORT_PARAMS)
    cfg = P.comfort_config(base)
    assert cfg.segments == ('head', 'sternum', 'pelvis') and cfg.transmissibility is not None
    assert cfg.meter.fs_hz is None and cfg.exposure_reference_s == 28800.0
    bad = [({'posture': 'sideways'}, 'sideways'), ({'running.method': 'box'}, 'box'),
           ({'float_topics': ['aw_q']}, 'aw_q'), ({'segments': ['platform']}, 'platform'),
           ({'thresholds.comfort_warn_mps2': 2.0, 'thresholds.comfort_error_mps2': 1.0},
            'below'), ({'running.tau_s': 0.0}, 'running.tau_s'),
           ({'transmissibility.nperseg': 4}, 'transmissibility')]
    for change, word in bad:
        with pytest.raises(ConfigError, match=word):
            P.comfort_config(dict(base, **change))
    off = P.comfort_config(dict(base, **{'transmissibility.enabled': False, 'fs_hz': 500.0}))
    assert off.transmissibility is None and off.meter.fs_hz == 500.0
