# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The simulated rig: its streams, and H1 through the whole pipeline against the analytic FRF."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.pipeline import analytic_peaks, PipelineConfig, TransmissibilityPipeline
from wbv_ros.core.rig import DEFAULT_CHAIN, GRAVITY, record, RigConfig, SimulatedRig
from wbv_ros.offline.analyze import feed
from wbv_ros.offline.bag import ImuSeries


@pytest.fixture(scope='module')
def long_run():
    cfg = RigConfig(seed=11)
    rec = record(cfg, 300.0, start_ns=1_700_000_000 * 10 ** 9)
    pl = TransmissibilityPipeline(PipelineConfig())
    feed(pl, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
    return cfg, rec, pl


def test_streams_have_their_rates_gravity_and_excitation(long_run):
    cfg, rec, _ = long_run
    for name, spec in zip(('platform',) + cfg.segments, (cfg.platform,) + cfg.body):
        ch = rec[name]
        rate = 1e9 / np.median(np.diff(ch.t_ns))
        assert rate == pytest.approx(spec.rate_hz, rel=1e-3)
        assert np.all(np.diff(ch.t_ns) > 0)
        assert ch.acc[:, 2].mean() == pytest.approx(GRAVITY + spec.bias_mps2[2], abs=0.02)
    plat = rec['platform']
    assert np.std(plat.acc, axis=0) == pytest.approx(cfg.rms_mps2, rel=0.05)
    f, p = scipy.signal.welch(plat.acc[:, 2], fs=cfg.platform.rate_hz, window='hann',
                              nperseg=1024, noverlap=512, detrend='constant')
    inband = p[(f > 1) & (f < 19)].mean()
    assert p[(f > 30) & (f < 90)].mean() < 1e-3 * inband  # band-limited to 0.5–20 Hz


def test_h1_matches_the_analytic_frf_where_coherent(long_run):
    cfg, _, pl = long_run
    tr = pl.estimate()
    truth = cfg.transmissibility(tr.f)
    checked = 0
    for (out, inp), h in truth.items():
        j, i = tr.output_labels.index(out), tr.input_labels.index(inp)
        sel = (tr.coherence[:, j, i] > 0.95) & (tr.f >= 0.5) & (tr.f <= 20)
        err = np.abs(tr.h1[sel, j, i] / h[sel] - 1)
        assert sel.sum() >= 10, out
        # Random error of |H1| at γ² = 0.95 with ~116 averages is ≈ 1.5 %; peaks add leakage.
        assert np.median(err) < 0.02, out
        assert err.max() < 0.06, out
        ph = np.abs(np.angle(tr.h1[sel, j, i] / h[sel]))
        assert ph.max() < 0.06, out
        checked += sel.sum()
    assert checked > 500


def test_peaks_within_ten_percent_of_analytic(long_run):
    cfg, _, pl = long_run
    f_fine = np.linspace(0.3, 25, 5000)
    truth = cfg.transmissibility(f_fine)
    for s in pl.summaries():
        if (s.output, s.input) not in truth:
            continue
        ref = analytic_peaks(f_fine, truth[(s.output, s.input)])[0]
        assert s.peak_frequency_hz == pytest.approx(ref.frequency_hz, rel=0.10)
        assert s.peak_magnitude == pytest.approx(ref.magnitude, rel=0.10)


def test_chunked_rig_equals_one_shot():
    a = record(RigConfig(seed=4), 6.0, chunk_s=1.0)
    rig = SimulatedRig(RigConfig(seed=4))
    parts = [rig.step(d) for d in (0.5, 2.0, 0.25, 3.25)]
    for name in a:
        t = np.concatenate([p[name].t_ns for p in parts])
        assert np.array_equal(t, a[name].t_ns)
        acc = np.concatenate([p[name].acc for p in parts])
        np.testing.assert_allclose(acc, a[name].acc, rtol=0, atol=1e-12)


def test_chain_closed_form_static_limit_and_modes():
    for axis in DEFAULT_CHAIN.values():
        h0 = axis.transmissibility(np.array([1e-6]))
        np.testing.assert_allclose(np.abs(h0[:, 0]), 1.0, atol=1e-9)
        a, _, _, _ = axis.state_space()
        assert np.all(np.linalg.eigvals(a).real < 0)


def test_rig_config_validation():
    with pytest.raises(ConfigError, match='segments'):
        RigConfig(segments=('knee',))
    with pytest.raises(ConfigError, match='twice the band'):
        RigConfig(band_hz=(0.5, 120.0))


def test_vectorized_summary_equals_find_peaks_and_band_mean(long_run):
    from wbv_ros.core.pipeline import summarize
    from wbv_ros.core.spectral import band_mean, find_peaks
    _, _, pl = long_run
    tr = pl.estimate()
    for s in summarize(tr, (0.5, 20.0), all_peaks=False):
        j, i = tr.output_labels.index(s.output), tr.input_labels.index(s.input)
        ref = find_peaks(tr.f, np.abs(tr.h1[:, j, i]), (0.5, 20.0))
        assert s.peak_frequency_hz == pytest.approx(ref[0].frequency_hz, rel=1e-12)
        assert s.peak_magnitude == pytest.approx(ref[0].magnitude, rel=1e-12)
        assert s.mean_coherence == pytest.approx(
            band_mean(tr.f, tr.coherence[:, j, i], (0.5, 20.0)), rel=1e-12)
        assert s.peaks == ()
