# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Log-binned spectra for plotting tools against closed forms and the full-resolution estimate.

The truths: the base-excitation transmissibility of a damped one-degree-of-freedom system
(closed form, peak at ``r = sqrt(sqrt(1 + 8 ζ²) − 1) / (2 ζ)``) and the pipeline's own
full-resolution estimate of the simulated rig.
"""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from wbv_ros.core.errors import ConfigError
from wbv_ros.core.params import defaults, pipeline_config, TRANSMISSIBILITY_PARAMS
from wbv_ros.core.pipeline import PipelineConfig, summarize, TransmissibilityPipeline
from wbv_ros.core.plotbins import (
    bin_labels,
    bin_spectrum,
    log_groups,
    plot_settings,
    PLOTJUGGLER_DEFAULT_MAX_ARRAY,
)
from wbv_ros.core.rig import record, RigConfig
from wbv_ros.core.spectral import Transmissibility
from wbv_ros.offline.analyze import feed
from wbv_ros.offline.bag import ImuSeries


def sdof(f: np.ndarray, fn: float, zeta: float) -> np.ndarray:
    """Base-excitation transmissibility (1 + j2ζr) / (1 − r² + j2ζr)."""
    r = f / fn
    return (1 + 2j * zeta * r) / (1 - r ** 2 + 2j * zeta * r)


def sdof_peak(fn: float, zeta: float) -> tuple[float, float]:
    """Closed-form peak frequency [Hz] and peak |T| of :func:`sdof`."""
    r = math.sqrt(math.sqrt(1 + 8 * zeta ** 2) - 1) / (2 * zeta)
    return fn * r, float(abs(sdof(np.array([fn * r]), fn, zeta)[0]))


def as_tr(f: np.ndarray, h: np.ndarray, coh: np.ndarray | None = None) -> Transmissibility:
    h1 = h.reshape(-1, 1, 1).astype(complex)
    c = np.ones(h1.shape) if coh is None else coh.reshape(-1, 1, 1)
    return Transmissibility(f=f, h1=h1, h2=h1, coherence=c, multiple_coherence=c[:, :, 0],
                            n_averages=10.0, input_labels=('platform.z',),
                            output_labels=('head.z',))


@pytest.mark.parametrize('fn, zeta', [(4.5, 0.3), (5.0, 0.1), (8.0, 0.05), (12.0, 0.1),
                                      (25.0, 0.05)])
def test_binned_peak_keeps_the_closed_form_resonance(fn, zeta):
    # 0.01 Hz resolution: each of the 100 log bins over 0.5–30 Hz merges 17–100 bins.
    f = np.arange(0, 50.0001, 0.01)
    b = bin_spectrum(as_tr(f, sdof(f, fn, zeta)), (0.5, 30.0), 100)
    fp, tp = sdof_peak(fn, zeta)
    k = int(np.argmax(b.magnitude[:, 0, 0]))
    width = b.f_hi[k] - b.f_lo[k] + 0.01
    # The bin holding the peak or its neighbour: within one bin width of the true peak.
    assert abs(b.f[k] - fp) <= width, (b.f[k], fp, width)
    # A mean over a bin of width w lowers a peak of half-power half-width ζ fn by at most
    # w² / (6 (ζ fn)²) (|T| ≈ T_max (1 − u²/2) near the top, the peak at a bin edge).
    drop = 1 - b.magnitude[k, 0, 0] / tp
    assert 0 <= drop <= width ** 2 / (6 * (zeta * fn) ** 2), drop


def test_bin_means_equal_an_independent_edge_by_edge_average():
    f = np.arange(0, 40.0001, 0.05)
    rng = np.random.default_rng(1)
    h = sdof(f, 6.0, 0.2) * (1 + 0.05 * rng.standard_normal(f.size))
    coh = rng.uniform(0.2, 1.0, f.size)
    band, n = (0.5, 30.0), 40
    b = bin_spectrum(as_tr(f, h, coh), band, n)
    edges = band[0] * (band[1] / band[0]) ** (np.arange(n + 1) / n)
    want = []
    for j in range(n):
        inside = (f >= edges[j]) & ((f < edges[j + 1]) if j < n - 1 else (f <= edges[j + 1]))
        if inside.any():
            want.append((f[inside].mean(), np.abs(h[inside]).mean(),
                         np.degrees(np.angle(h[inside].mean())), coh[inside].mean(),
                         inside.sum()))
    got = np.column_stack([b.f, b.magnitude[:, 0, 0], b.phase_deg[:, 0, 0],
                           b.coherence[:, 0, 0], b.count])
    np.testing.assert_allclose(got, np.array(want), rtol=1e-12, atol=1e-12)


def test_non_finite_bins_are_left_out_of_the_means():
    f = np.arange(0, 10.0001, 0.1)
    h = sdof(f, 3.0, 0.2)
    h[40] = np.nan  # a bin where Gxx was singular
    b = bin_spectrum(as_tr(f, h), (0.5, 9.0), 5)
    k = int(np.flatnonzero((b.f_lo <= 4.0) & (b.f_hi >= 4.0))[0])
    sel = (f >= b.f_lo[k] - 1e-9) & (f <= b.f_hi[k] + 1e-9) & np.isfinite(h)
    assert b.magnitude[k, 0, 0] == pytest.approx(np.abs(h[sel]).mean(), rel=1e-12)
    assert np.isfinite(b.magnitude).all()


@settings(max_examples=60, deadline=None)
@given(df=st.floats(0.005, 2.0), n=st.integers(2, 500), lo=st.floats(0.05, 5.0),
       ratio=st.floats(1.5, 200.0))
def test_every_band_bin_is_used_once_and_frequencies_increase(df, n, lo, ratio):
    f = np.arange(0, lo * ratio + 3 * df, df)
    band = (lo, lo * ratio)
    b = bin_spectrum(as_tr(f, np.ones(f.size)), band, n)
    in_band = int(np.count_nonzero((f >= band[0]) & (f <= band[1])))
    assert int(b.count.sum()) == in_band
    assert b.f.size <= n
    assert np.all(b.count >= 1)
    assert np.all(np.diff(b.f) > 0)
    assert np.all((b.f_lo <= b.f) & (b.f <= b.f_hi))
    if b.f.size:
        assert band[0] <= b.f_lo[0] and b.f_hi[-1] <= band[1]
    # Log spacing: no bin reaches beyond the edges it was assigned.
    g = log_groups(f, band, n)
    assert g.min() >= -1 and g.max() <= n - 1


@pytest.fixture(scope='module')
def rig_estimate():
    rec = record(RigConfig(seed=3), 90.0, start_ns=10 ** 18)
    p = TransmissibilityPipeline(PipelineConfig())
    feed(p, {n: ImuSeries(c.t_ns, c.acc) for n, c in rec.items()})
    return p.estimate()


def test_default_bins_keep_the_peaks_of_the_rig_estimate(rig_estimate):
    """Every diagonal channel: binned peak = full-resolution peak (summary) within tolerance."""
    tr = rig_estimate
    s = plot_settings(defaults(TRANSMISSIBILITY_PARAMS))
    b = bin_spectrum(tr, s.band_hz, s.bins)
    assert 0 < b.f.size <= PLOTJUGGLER_DEFAULT_MAX_ARRAY
    df = tr.f[1] - tr.f[0]
    summaries = summarize(tr, (0.5, 20.0))
    p = len(tr.input_labels)
    checked = 0
    for c, s_ in enumerate(summaries):
        if s_.output.split('.')[1] != s_.input.split('.')[1]:
            continue  # cross-axis channels are noise at these levels
        qi, pi = divmod(c, p)
        mag = np.where(b.f <= 20.0, b.magnitude[:, qi, pi], -np.inf)
        k = int(np.argmax(mag))
        # The summary's peak is parabola-refined between bins: one Welch bin plus the bin.
        assert abs(b.f[k] - s_.peak_frequency_hz) <= b.f_hi[k] - b.f_lo[k] + df, s_
        assert mag[k] == pytest.approx(s_.peak_magnitude, rel=0.02), s_
        checked += 1
    assert checked == 9


def test_labels_are_unique_and_sort_in_frequency_order():
    f = np.array([0.59, 0.78, 5.078, 9.96, 10.01, 29.39])
    names = bin_labels(f)
    assert names == ['00.59Hz', '00.78Hz', '05.08Hz', '09.96Hz', '10.01Hz', '29.39Hz']
    assert sorted(names) == names
    close = np.array([1.0, 1.001, 1.002])
    names = bin_labels(close)
    assert len(set(names)) == 3 and names == sorted(names)
    np.testing.assert_allclose([float(n[:-2]) for n in names], close, atol=5e-4)


def _vals(**changes):
    v = defaults(TRANSMISSIBILITY_PARAMS)
    v.update({k.replace('__', '.'): x for k, x in changes.items()})
    return v


@pytest.mark.parametrize('changes, word', [
    ({'plot__bins': 1}, 'plot.bins'), ({'plot__bins': 501}, 'plot.bins'),
    ({'plot__bins': 2.5}, 'plot.bins'), ({'plot__band_hz': [0.0, 30.0]}, 'plot.band_hz'),
    ({'plot__band_hz': [30.0, 5.0]}, 'plot.band_hz'), ({'plot__band_hz': [1.0]}, 'plot.band_hz'),
    ({'plot__band_hz': ['a', 2.0]}, 'plot.band_hz'), ({'plot__band_hz': 'x'}, 'plot.band_hz'),
])
def test_invalid_plot_parameters_are_refused_by_the_node_validator(changes, word):
    with pytest.raises(ConfigError, match=word.replace('.', r'\.')):
        pipeline_config(_vals(**changes))


def test_defaults_validate_and_the_band_is_clipped_not_refused_at_a_low_rate():
    s = plot_settings(_vals())
    assert (s.enabled, s.bins, s.band_hz) == (True, 100, (0.5, 30.0))
    # fs 40 Hz: Nyquist 20 Hz is below the 30 Hz default; still valid (clipped when binned).
    assert pipeline_config(_vals(fs_hz=40.0, band_hz=[0.5, 15.0])) is not None
