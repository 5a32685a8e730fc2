# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Streaming Welch accumulator and transmissibility against scipy and closed forms."""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
from numpy.testing import assert_allclose
import pytest
import scipy.signal
import scipy.stats

from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.spectral import (
    Averaging,
    CrossSpectralAccumulator,
    find_peaks,
    geometric_mean,
    transmissibility,
    WelchConfig,
)


def _record(n: int, p: int = 3, q: int = 4, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, p)) + np.array([0.1, -9.8, 3.0])[:p]
    y = np.empty((n, q))
    for j in range(q):
        b, a = scipy.signal.butter(2, 0.05 + 0.1 * j)
        y[:, j] = scipy.signal.lfilter(b, a, x[:, j % p]) + 0.3 * x[:, (j + 1) % p] \
            + 0.05 * rng.standard_normal(n) + 1.0 + 0.001 * np.arange(n) * (j == 0)
    return x, y


def _scipy_matrix(x: np.ndarray, y: np.ndarray, cfg: WelchConfig) -> np.ndarray:
    """(nf, p, p+q) reference from ONE broadcast scipy.signal.csd call."""
    z = np.concatenate([x, y], axis=1)
    _, g = scipy.signal.csd(x.T[:, None, :], z.T[None, :, :], axis=-1, **cfg.scipy_kwargs())
    return g.transpose(2, 0, 1)


def _push_split(acc: CrossSpectralAccumulator, x: np.ndarray, y: np.ndarray,
                sizes: list[int]) -> None:
    i = 0
    k = 0
    while i < x.shape[0]:
        n = sizes[k % len(sizes)]
        acc.push(x[i:i + n], y[i:i + n])
        i += n
        k += 1


@settings(max_examples=40, deadline=None)
@given(sizes=st.lists(st.integers(1, 900), min_size=1, max_size=12),
       window=st.sampled_from(['hann', 'hamming', 'blackman', ('tukey', 0.25), 'boxcar']),
       detrend=st.sampled_from(['constant', 'linear', 'none']),
       nperseg=st.sampled_from([64, 100, 257]),
       overlap=st.sampled_from([0.0, 0.5, 0.75]),
       scaling=st.sampled_from(['density', 'spectrum']))
def test_cumulative_equals_scipy_csd_for_any_split(sizes, window, detrend, nperseg, overlap,
                                                   scaling):
    x, y = _record(3000)
    cfg = WelchConfig(fs=250.0, nperseg=nperseg, noverlap=int(overlap * nperseg),
                      window=window, detrend=detrend, scaling=scaling)
    acc = CrossSpectralAccumulator(cfg, 3, 4)
    _push_split(acc, x, y, sizes)
    cs = acc.estimate()
    ref = _scipy_matrix(x, y, cfg)
    scale = np.abs(ref).max()
    assert_allclose(cs.gxx, ref[:, :, :3], rtol=1e-10, atol=1e-13 * scale)
    assert_allclose(cs.gxy, ref[:, :, 3:], rtol=1e-10, atol=1e-13 * scale)
    _, pyy = scipy.signal.welch(y.T, axis=-1, **{k: v for k, v in cfg.scipy_kwargs().items()})
    assert_allclose(cs.gyy, pyy.T, rtol=1e-10, atol=1e-13 * pyy.max())
    nseg = (x.shape[0] - cfg.nperseg) // cfg.step + 1
    assert cs.n_segments == nseg and cs.n_averages == nseg


def test_elementwise_relative_accuracy_where_spectra_are_large():
    """rtol 1e-10 on every element within 60 dB of the peak (no atol help)."""
    x, y = _record(20000, seed=3)
    cfg = WelchConfig(fs=200.0, nperseg=512, noverlap=256)
    acc = CrossSpectralAccumulator(cfg, 3, 4)
    _push_split(acc, x, y, [1, 7, 513, 2048, 3])
    cs = acc.estimate()
    ref = _scipy_matrix(x, y, cfg)
    got = np.concatenate([cs.gxx, cs.gxy], axis=2)
    big = np.abs(ref) > 1e-3 * np.abs(ref).max()
    assert big.sum() > 1000
    assert np.max(np.abs(got[big] / ref[big] - 1)) < 1e-10


def test_sliding_average_is_mean_of_last_segments():
    x, y = _record(6000, p=2, q=2)
    cfg = WelchConfig(fs=100.0, nperseg=128, noverlap=64, averaging='sliding', n_sliding=5)
    acc = CrossSpectralAccumulator(cfg, 2, 2)
    _push_split(acc, x, y, [333, 1, 50])
    cs = acc.estimate()
    n = cs.n_segments
    assert n > 50 and cs.n_averages == 5
    # Closed form: the cumulative estimate of exactly the samples of the last 5 segments.
    start = (n - 5) * cfg.step
    end = start + cfg.nperseg + 4 * cfg.step
    ref = _scipy_matrix(x[start:end], y[start:end], cfg)
    assert_allclose(cs.gxy, ref[:, :, 2:], rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    assert_allclose(cs.gxx, ref[:, :, :2], rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_exponential_forgetting_closed_form():
    x, y = _record(4000, p=1, q=1)
    tau = 3.0
    cfg = WelchConfig(fs=100.0, nperseg=64, noverlap=32, averaging=Averaging.EXPONENTIAL,
                      tau_segments=tau)
    acc = CrossSpectralAccumulator(cfg, 1, 1)
    _push_split(acc, x, y, [17, 400])
    cs = acc.estimate()
    n = cs.n_segments
    a = math.exp(-1.0 / tau)
    w = a ** np.arange(n - 1, -1, -1)  # oldest segment has the smallest weight
    per_seg = np.stack([_scipy_matrix(x[k * 32:k * 32 + 64], y[k * 32:k * 32 + 64], cfg)
                        for k in range(n)])
    ref = np.tensordot(w, per_seg, axes=1) / w.sum()
    assert_allclose(cs.gxy[:, 0, 0], ref[:, 0, 1], rtol=1e-9, atol=1e-14)
    assert cs.n_averages == pytest.approx(w.sum() ** 2 / (w ** 2).sum(), rel=1e-12)


def test_reset_and_discard_partial():
    x, y = _record(2000)
    cfg = WelchConfig(fs=100.0, nperseg=200, noverlap=100)
    acc = CrossSpectralAccumulator(cfg, 3, 4)
    acc.push(x, y)
    assert acc.n_segments == 19
    acc.reset()
    with pytest.raises(DataError, match='no complete segment'):
        acc.estimate()
    acc.push(x[:150], y[:150])
    assert acc.discard_partial() == 150
    acc.push(x[150:], y[150:])
    ref = _scipy_matrix(x[150:], y[150:], cfg)
    assert_allclose(acc.estimate().gxy, ref[:, :, 3:], rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize('bad', [dict(nperseg=4), dict(noverlap=256), dict(noverlap=-1),
                                 dict(window='nonsense'), dict(detrend='quadratic'),
                                 dict(fs=0.0), dict(averaging='median'),
                                 dict(n_sliding=0), dict(tau_segments=-1.0)])
def test_invalid_config_names_the_field(bad):
    kw = dict(fs=100.0, nperseg=256, noverlap=128)
    kw.update(bad)
    field = next(iter(bad))
    with pytest.raises(ConfigError, match=field):
        WelchConfig(**kw)


def test_push_shape_errors():
    acc = CrossSpectralAccumulator(WelchConfig(fs=10.0, nperseg=16, noverlap=8), 2, 1)
    with pytest.raises(DataError, match='push expects'):
        acc.push(np.zeros((10, 3)), np.zeros((10, 1)))


def _mimo_system(n: int, seed: int = 1):
    """Two uncorrelated inputs, two outputs through known FIR filters (exact FRFs)."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, 2))
    b = {(0, 0): [0.5, 0.3, 0.2], (0, 1): [0.0, -0.4, 0.1], (1, 0): [0.2, 0.2],
         (1, 1): [1.0, -0.5, 0.25, 0.1]}
    y = np.zeros((n, 2))
    for (j, i), bb in b.items():
        y[:, j] += scipy.signal.lfilter(bb, [1.0], x[:, i])
    return x, y, b


def test_multi_input_h1_recovers_known_frfs():
    x, y, b = _mimo_system(200000)
    y_noisy = y + 0.2 * np.random.default_rng(5).standard_normal(y.shape)
    cfg = WelchConfig(fs=1.0, nperseg=64, noverlap=32)
    acc = CrossSpectralAccumulator(cfg, 2, 2)
    acc.push(x, y_noisy)
    tr = transmissibility(acc.estimate(), ['u0', 'u1'], ['y0', 'y1'])
    w = 2 * np.pi * tr.f[1:]  # the constant detrend empties the DC bin
    for (j, i), bb in b.items():
        _, h = scipy.signal.freqz(bb, [1.0], worN=w)
        assert np.max(np.abs(tr.h1[1:, j, i] - h)) < 0.03, (j, i)
    # Output noise does not bias H1 but lowers coherence; multiple coherence ≥ each ordinary.
    assert np.all(tr.multiple_coherence <= 1 + 1e-12)
    assert np.all(tr.multiple_coherence + 1e-9 >= tr.coherence.max(axis=2))
    assert tr.channel_labels()[1] == ('y0', 'u1')


def test_single_input_h1_h2_coherence_identities():
    x, y = _record(30000, p=1, q=2, seed=9)
    cfg = WelchConfig(fs=200.0, nperseg=256, noverlap=128)
    acc = CrossSpectralAccumulator(cfg, 1, 2)
    acc.push(x, y)
    cs = acc.estimate()
    tr = transmissibility(cs)
    assert_allclose(tr.h1[:, :, 0], cs.gxy[:, 0, :] / cs.gxx[:, 0, :1], rtol=1e-12)
    # γ² = H1 / H2 for one input; multiple coherence equals ordinary coherence.
    assert_allclose(tr.coherence[1:, :, 0], np.real(tr.h1[1:, :, 0] / tr.h2[1:, :, 0]),
                    rtol=1e-9)
    assert_allclose(tr.multiple_coherence[1:], tr.coherence[1:, :, 0], rtol=1e-9)
    # Against scipy.signal.coherence.
    skip = ('average', 'return_onesided', 'scaling')
    kw = {k: v for k, v in cfg.scipy_kwargs().items() if k not in skip}
    _, c = scipy.signal.coherence(x[:, 0], y[:, 1], **kw)
    assert_allclose(tr.coherence[:, 1, 0], c, rtol=1e-9, atol=1e-12)


def test_confidence_band_covers_truth_at_its_level():
    """Coverage of the Bendat & Piersol band over many bins and records is near 95 %."""
    b = [0.5, 0.3, 0.2]
    covered = []
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        x = rng.standard_normal(64 * 40)
        y = scipy.signal.lfilter(b, [1.0], x) + 0.4 * rng.standard_normal(x.size)
        acc = CrossSpectralAccumulator(WelchConfig(fs=1.0, nperseg=64, noverlap=0,
                                                   window='boxcar'), 1, 1)
        acc.push(x, y)
        tr = transmissibility(acc.estimate())
        lo, hi = tr.magnitude_band(0.95)
        _, h = scipy.signal.freqz(b, [1.0], worN=2 * np.pi * tr.f)
        inside = (np.abs(h) >= lo[:, 0, 0]) & (np.abs(h) <= hi[:, 0, 0])
        covered.append(inside[1:-1])
    rate = np.mean(np.concatenate(covered))
    assert 0.90 <= rate <= 0.985, rate


def test_geometric_mean_eq_2_3():
    rng = np.random.default_rng(2)
    mags = rng.uniform(0.5, 3.0, (4, 2, 50))
    phases = np.cumsum(rng.uniform(-0.3, 0.0, (4, 2, 50)), axis=-1)  # crosses -π: unwrap
    h = mags * np.exp(1j * phases)
    g = geometric_mean(h)
    assert_allclose(np.abs(g), np.prod(mags, axis=0) ** 0.25, rtol=1e-12)
    assert_allclose(np.unwrap(np.angle(g), axis=-1), phases.mean(axis=0), atol=1e-12)
    with pytest.raises(DataError):
        geometric_mean(np.empty((0, 3)))


def test_find_peaks_on_closed_form_resonance():
    fn, zeta = 4.2, 0.15
    f = np.linspace(0.0, 30.0, 301)
    r = f / fn
    h = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))
    peaks = find_peaks(f, h, (0.5, 20.0))
    # Peak of base-excitation transmissibility: r² = (sqrt(1 + 8ζ²) − 1) / (4ζ²).
    rp = math.sqrt((math.sqrt(1 + 8 * zeta ** 2) - 1) / (4 * zeta ** 2))
    fine = np.linspace(0.5, 20, 200001)
    rf = fine / fn
    hmax = np.max(np.sqrt((1 + (2 * zeta * rf) ** 2) / ((1 - rf ** 2) ** 2
                                                        + (2 * zeta * rf) ** 2)))
    assert len(peaks) == 1
    assert peaks[0].frequency_hz == pytest.approx(rp * fn, rel=5e-3)
    assert peaks[0].magnitude == pytest.approx(hmax, rel=5e-3)
