# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The comfort meter tracks its stream's rate from the stamps, and screens like the aligner.

Truths: the stamp time a stream covers (the duration must match it to 0.1 %, issue 13), the
closed form of a steady stream (``n / fs`` exactly, no revision), and for the screen the
one-shot metrics of the same record with the bad sample deleted.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbv_ros.core.comfort import comfort_metrics, LocationMeter, MeterSettings, RATE_INTERVALS
from wbv_ros.core.pipeline import PipelineConfig
from wbv_ros.offline.analyze import analyze_streams, recording_comfort
from wbv_ros.offline.bag import ImuSeries

F0 = 200.0
T0_NS = 1_700_000_000 * 10 ** 9  # 2023-era stamps


def _acc(rng: np.random.Generator, n: int) -> np.ndarray:
    return 0.4 * rng.standard_normal((n, 3)) + np.array([0.0, 0.0, 9.81])


def _wandering_stamps(rng: np.random.Generator, seconds: int) -> np.ndarray:
    """A rate that wanders +-30 % from second to second around F0 (issue 13's probe)."""
    factors = np.concatenate([[0.8], rng.uniform(0.7, 1.3, seconds - 1)])  # starts slow
    dts = [np.full(int(F0 * f), 1e9 / (F0 * f)) for f in factors]
    return T0_NS + np.round(np.cumsum(np.concatenate(dts))).astype(np.int64)


def _duration_truth(t: np.ndarray) -> float:
    """Stamp time covered, plus one mean interval for the last sample [s]."""
    return float(t[-1] - t[0]) / 1e9 * t.size / (t.size - 1)


@pytest.mark.parametrize('push', [37, 100_000])
def test_wandering_rate_duration_to_a_tenth_of_a_percent(push: int) -> None:
    rng = np.random.default_rng(1)
    t = _wandering_stamps(rng, 90)
    acc = _acc(rng, t.size)
    meter = LocationMeter('platform')
    for k in range(0, t.size, push):
        meter.push(t[k:k + push], acc[k:k + push])
    m = meter.metrics()
    assert m is not None
    truth = _duration_truth(t)
    assert m.duration_s == pytest.approx(truth, rel=1e-3)
    assert meter.counters.gaps == 0 and meter.counters.rate_changes >= 1
    # the first intervals alone (the old estimate) miss the duration by far more
    first = 1e9 / float(np.median(np.diff(t[:RATE_INTERVALS + 1])))
    assert abs(t.size / first - truth) > 0.02 * truth
    assert m.fs == pytest.approx((t.size - 1) * 1e9 / float(t[-1] - t[0]), rel=1e-4)


def test_per_sample_jitter_and_a_sustained_rate_change() -> None:
    rng = np.random.default_rng(2)
    jitter = 1e9 / F0 * rng.uniform(0.7, 1.3, 20_000)  # +-30 % per sample
    slower = np.full(10_000, 1e9 / (0.8 * F0))  # then 80 % of the rate for 62 s
    t = T0_NS + np.round(np.cumsum(np.concatenate([jitter, slower]))).astype(np.int64)
    meter = LocationMeter('head')
    for k in range(0, t.size, 500):
        meter.push(t[k:k + 500], _acc(rng, min(500, t.size - k)))
    m = meter.metrics()
    assert m is not None
    assert m.duration_s == pytest.approx(_duration_truth(t), rel=1e-3)
    assert meter.counters.rate_changes >= 1
    counters = meter.counters.as_dict()
    assert counters['rate_changes'] == meter.counters.rate_changes  # on /diagnostics


def test_steady_stream_keeps_its_first_rate_exactly() -> None:
    rng = np.random.default_rng(3)
    n = 30_000
    t = T0_NS + np.round(np.arange(n) * (1e9 / F0)).astype(np.int64)
    acc = _acc(rng, n)
    meter = LocationMeter('platform')
    for k in range(0, n, 640):
        meter.push(t[k:k + 640], acc[k:k + 640])
    m = meter.metrics()
    assert m is not None and meter.counters.rate_changes == 0
    assert m.fs == F0 and m.duration_s == n / F0
    one_shot = comfort_metrics(acc, F0)  # the same numbers as the one-shot meter
    np.testing.assert_allclose(m.a_w, one_shot.a_w, rtol=1e-12)
    np.testing.assert_allclose(m.vdv, one_shot.vdv, rtol=1e-12)


def test_configured_rate_keeps_the_filters_but_tracks_the_time_base() -> None:
    rng = np.random.default_rng(4)
    n = 20_000
    t = T0_NS + np.round(np.arange(n) * (1e9 / (1.01 * F0))).astype(np.int64)  # 1 % fast
    meter = LocationMeter('platform', MeterSettings(fs_hz=F0))
    meter.push(t, _acc(rng, n))
    m = meter.metrics()
    assert m is not None and meter.meter is not None
    assert meter.meter.design_fs == F0
    assert m.fs == pytest.approx(1.01 * F0, rel=1e-6)
    assert m.duration_s == pytest.approx(_duration_truth(t), rel=1e-4)


def test_one_sample_of_1e9_is_screened_for_h1_and_the_meter_alike() -> None:
    """Issue 13: the aligner drops it (saturated 1) - so must the meter, with its count."""
    rng = np.random.default_rng(5)
    n = 12_000
    t = T0_NS + np.round(np.arange(n) * (1e9 / F0)).astype(np.int64)
    plat = _acc(rng, n)
    head = 0.8 * plat + 0.05 * rng.standard_normal((n, 3))
    bad = plat.copy()
    bad[6000, 2] = 1e9
    streams = {'platform': ImuSeries(t, bad, 'x'), 'head': ImuSeries(t, head, 'x')}
    cfg = PipelineConfig(fs=F0, nperseg=512, noverlap=256, segments=('head',), band_hz=(0.5, 80.0))
    r = analyze_streams('probe', streams, cfg)
    assert r.pipeline is not None
    assert r.pipeline.health()['streams']['platform']['saturated'] == 1
    plat_meter = r.meters['platform']
    assert plat_meter.counters.saturated == 1 and plat_meter.counters.accepted == n - 1
    block = recording_comfort(r)['platform']
    assert block['screened']['saturated'] == 1 and block['overload']['z'] is True
    # the metrics are those of the record without that sample (not a_w z ~ 1e7)
    want = comfort_metrics(np.delete(bad, 6000, axis=0), F0)
    got = plat_meter.metrics()
    assert got is not None
    np.testing.assert_allclose(got.a_w, want.a_w, rtol=1e-12)
    assert got.a_w[2] < 1.0 and got.health is not None and got.health.a8 < 0.5


def test_tracked_rate_does_not_depend_on_how_samples_were_pushed() -> None:
    """Live (small pushes) and offline (one push) give one time base: it is a function of
    the samples so far, so the live-vs-offline equality holds for wandering streams too."""
    rng = np.random.default_rng(6)
    t = _wandering_stamps(rng, 40)
    acc = _acc(rng, t.size)
    whole, live = LocationMeter('platform'), LocationMeter('platform')
    # the design rate is the median of the first push's intervals (once it holds more than
    # RATE_INTERVALS): the same first push for both, then one push against 300
    first = RATE_INTERVALS + 36
    whole.push(t[:first], acc[:first])
    whole.push(t[first:], acc[first:])
    edges = np.unique(np.concatenate([[0, first], rng.integers(first, t.size, 300), [t.size]]))
    for a, b in zip(edges[:-1], edges[1:]):
        live.push(t[a:b], acc[a:b])
        live.metrics()
    mw, ml = whole.metrics(), live.metrics()
    assert mw is not None and ml is not None
    assert ml.fs == mw.fs and ml.duration_s == mw.duration_s
    np.testing.assert_allclose(ml.a_w, mw.a_w, rtol=1e-12)
    np.testing.assert_allclose(ml.vdv, mw.vdv, rtol=1e-12)
    np.testing.assert_allclose(ml.mtvv, mw.mtvv, rtol=1e-12)
