# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""ISO 5982:2001 mean seat-to-head transmissibility: published values, deviation, domain."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import freqs

from wbv_ros.core import iso5982 as iso


def test_curve_matches_published_values_and_scipy() -> None:
    # ISO 5982:2001 mean curve: |H| peaks at about 1.47 at 4-5 Hz and is about 0.50 at 20 Hz;
    # near 1 at 0.5 Hz (the head follows the seat).
    mag = np.abs(iso.seat_to_head([0.5, 4.0, 5.0, 20.0]))
    assert mag[0] == pytest.approx(1.0, abs=0.01)
    assert mag[1] == pytest.approx(1.47, abs=0.01) and mag[2] == pytest.approx(1.47, abs=0.01)
    assert mag[3] == pytest.approx(0.50, abs=0.01)
    f = np.geomspace(0.5, 20.0, 400)
    peak = f[np.argmax(np.abs(iso.seat_to_head(f)))]
    assert 4.0 <= peak <= 5.0
    # Independent evaluation: the expanded polynomials through scipy.signal.freqs (s = j w
    # with w taken as f, as the standard writes it).
    num = iso.K * np.polymul(np.polymul([1, iso.A[0], iso.B[0]], [1, iso.A[1], iso.B[1]]),
                             [1, iso.A[2], iso.B[2]])
    den = np.polymul(np.polymul([1, iso.C[0], iso.D[0]], [1, iso.C[1], iso.D[1]]),
                     np.polymul([1, iso.C[2], iso.D[2]], [1, iso.C[3], iso.D[3]]))
    _, h = freqs(num, den, worN=f)
    np.testing.assert_allclose(iso.seat_to_head(f), h, rtol=1e-10)
    # Phase (peers.md): -17.3 deg at 4 Hz, -108.1 deg at 20 Hz.
    ph = np.degrees(np.angle(iso.seat_to_head([4.0, 20.0])))
    np.testing.assert_allclose(ph, [-17.3, -108.1], atol=0.1)


def test_deviation_of_the_curve_itself_and_of_a_scaled_copy() -> None:
    f = np.arange(0, 50.01, 0.25)
    h = iso.seat_to_head(f)
    d = iso.deviation(f, h, np.ones_like(f), level_rms=2.0, mass_kg=75.0)
    assert d.rms_log_deviation == pytest.approx(0.0, abs=2e-3)
    assert d.in_domain and d.warnings == []
    assert d.centres_hz[0] == 0.5 and d.centres_hz[-1] == 20.0 and len(d.centres_hz) == 17
    d = iso.deviation(f, 1.2 * h, np.ones_like(f), level_rms=2.0, mass_kg=75.0)
    assert d.rms_log_deviation == pytest.approx(math.log(1.2), rel=1e-2)
    assert d.mean_log_deviation == pytest.approx(math.log(1.2), rel=1e-2)
    assert d.max_deviation == pytest.approx(math.log(1.2), rel=2e-2)


def test_out_of_domain_warnings() -> None:
    f = np.arange(0, 50.01, 0.25)
    h = iso.seat_to_head(f)
    coh = np.where(f > 12.0, 0.1, 0.9)
    d = iso.deviation(f, h, coh, band_hz=(1.0, 20.0), level_rms=0.6, mass_kg=110.0,
                      posture='standing')
    assert not d.in_domain
    text = ' | '.join(d.warnings)
    assert 'outside 1-5 m/s²' in text and '110 kg outside 49-93 kg' in text
    assert 'coherence below' in text and 'compared over 1-20 Hz only' in text
    assert 'standing' in text
    assert max(d.centres_hz) <= 12.0 and min(d.centres_hz) >= 1.0
    unknown = iso.deviation(f, h, None)
    assert unknown.in_domain  # nothing known lies outside; the unknowns are said
    assert any('mass not given' in w for w in unknown.warnings)
    assert any('level unknown' in w for w in unknown.warnings)
    assert iso.applies('head.z', 'platform.z', 'seated')
    assert not iso.applies('head.x', 'platform.x', 'seated')
    assert not iso.applies('head.z', 'platform.z', 'standing')


def test_excitation_rms_of_band_limited_noise_ignores_gravity() -> None:
    from scipy.signal import butter, sosfiltfilt
    rng = np.random.default_rng(4)
    fs = 200.0
    x = sosfiltfilt(butter(4, [1.0, 15.0], 'bandpass', fs=fs, output='sos'),
                    rng.standard_normal(60 * 200))
    x *= 2.0 / np.std(x)
    assert iso.excitation_rms(x + 9.81, fs) == pytest.approx(2.0, rel=0.05)
