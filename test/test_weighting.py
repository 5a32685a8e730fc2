# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Tests of wbv_ros.core.weighting against ISO 8041-1 / ISO 2631-1 reference data.

Oracles (transcribed here, not computed by the code under test): ISO 8041-1:2017 Annex B
design-goal factors at 10**(n/10) Hz and ISO 2631-1 style factors at nominal band labels
(/work/shared/research/iso2631.md §1.3), the Table 1 reference-frequency factors (§1.3c), the
Table 4/5 tolerances (§1.4), and Annex B phases as transcribed in jmrplens/phonometry
``tests/reference_data/vibration.py`` @2bcd6ea6 (source S2 of iso2631.md).
"""

from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
import scipy.signal

from wbv_ros.core import weighting as w
from wbv_ros.core.errors import ConfigError, DataError

RATES = (50.0, 100.0, 200.0, 250.0, 400.0, 500.0, 1000.0, 2000.0)
NAMES = ('Wk', 'Wd', 'Wc', 'We', 'Wj', 'Wf', 'Wb', 'Wm', 'band')

# ISO 8041-1:2017 Annex B design-goal factors at f = 10**(n/10) Hz (iso2631.md §1.3a).
ANNEX_B_N = (-3, 0, 3, 6, 8, 9, 12, 15, 18, 19)
ANNEX_B = {
    'Wk': (0.4188, 0.4825, 0.5308, 0.9648, 1.054, 1.037, 0.7743, 0.4031, 0.1857, 0.1339),
    'Wd': (0.854, 1.011, 0.8913, 0.5143, 0.3226, 0.255, 0.1266, 0.06299, 0.02946, 0.0213),
    'Wc': (0.8442, 0.991, 1.012, 1.024, 0.9739, 0.8941, 0.5166, 0.2549, 0.1182, 0.08538),
    'We': (0.8635, 0.8798, 0.5127, 0.2543, 0.1594, 0.1263, 0.06314, 0.03147, 0.01473, 0.01065),
    'Wj': (0.4176, 0.4844, 0.4819, 0.6251, 0.947, 1.016, 1.019, 1.0, 0.9304, 0.8465),
    'Wb': (0.3347, 0.3853, 0.4168, 0.885, 1.054, 1.026, 0.8144, 0.4906, 0.2389, 0.1734),
    'Wm': (0.3684, 0.8329, 0.9319, 0.8184, 0.6692, 0.5819, 0.3375, 0.176, 0.08336, 0.06036),
}
ANNEX_B_WF = ((-10, 0.6951), (-9, 0.9), (-8, 1.004), (-7, 0.9928), (-6, 0.8501), (-5, 0.6149),
              (-4, 0.3884), (-3, 0.2225), (-2, 0.1157))

# Factor x 1000 at the nominal band labels (iso2631.md §1.3b), printed precision.
NOMINAL_HZ = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 5.0, 6.3, 8.0, 10.0, 16.0, 31.5, 63.0, 80.0, 100.0)
NOMINAL = {
    'Wk': ('31.2', '182', '418', '482', '531', '967', '1039', '1054', '1036', '988', '769',
           '405', '186', '132', '88.7'),
    'Wd': ('62.4', '365', '853', '1011', '890', '512', '409', '323', '253', '202', '125',
           '63.2', '29.5', '21.1', '14.1'),
    'Wc': ('62.4', '364', '843', '991', '1012', '1024', '1013', '974', '891', '776', '512',
           '256', '118', '84.4', '56.7'),
    'We': ('62.5', '368', '862', '880', '512', '253', '202', '160', '125', '100', '62.5',
           '31.6', '14.8', '10.5', '7.07'),
    'Wj': ('31', '181', '417', '484', '482', '628', '793', '946', '1017', '1030', '1018',
           '1001', '931', '843', '708'),
    'Wf': ('695', '854', '224', '23.5', '1.55', '0.097'),
}
# Wk values transcribed from ISO 2631-1 Table 3 by third parties (iso2631.md §1.3b).
ISO2631_TABLE3_WK = ((0.5, '418'), (1.0, '482'), (4.0, '967'), (8.0, '1036'), (31.5, '405'),
                     (63.0, '186'), (80.0, '132'))

# ISO 8041-1 Annex B phases [deg] (S2 transcription), one continuous branch.
ANNEX_B_PHASE = {
    'Wk': ((-10, '159.8'), (0, '40.06'), (4, '37.98'), (8, '-6.841'), (12, '-61.84'),
           (16, '-109.9'), (20, '-174.8'), (24, '-234.2')),
    'Wd': ((-10, '157.6'), (0, '13.09'), (4, '-43.71'), (8, '-78.34'), (12, '-96.59'),
           (20, '-179.0'), (24, '-235.8')),
    'Wf': ((-10, '68.36'), (-8, '-5.596'), (-5, '-125.5'), (-2, '-226.8')),
}

# ISO 8041-1 Table 1 factors at 100 rad/s (Wc, Wd [V]; others [C] in iso2631.md §1.3c).
REFERENCE_FACTORS = {'Wc': 0.5145, 'Wd': 0.1261, 'Wk': 0.7718, 'Wb': 0.8126, 'We': 0.0629,
                     'Wj': 1.0185, 'Wm': 0.3362}

# ISO 8041-1 Tables 4 and 5 (iso2631.md §1.4).
WBV_FT = (10 ** -0.6, 10 ** -0.2, 10 ** 1.8, 10 ** 2.2)
FT = {'Wf': (10 ** -1.3, 10 ** -0.9, 10 ** -0.4, 1.0), 'Wm': (10 ** -0.3, 10 ** 0.1, 63.1, 158.5)}


def iso_tolerance(name: str, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Allowed ratio range realised/design-goal, written out from Table 5."""
    ft1, ft2, ft3, ft4 = FT.get(name, WBV_FT)
    lo = np.where((f <= ft1) | (f >= ft4), 0.0, 0.79)
    hi = np.full(f.shape, 1.26)
    core = (f >= ft2) & (f <= ft3)
    lo[core], hi[core] = 0.89, 1.12
    return lo, hi


def half_unit(text: str) -> float:
    """Half a unit of the last printed digit."""
    decimals = len(text.split('.')[1]) if '.' in text else 0
    return 0.5 * 10.0 ** -decimals


@pytest.mark.parametrize('name', sorted(ANNEX_B))
def test_analog_factors_match_annex_b_to_four_figures(name: str) -> None:
    f = 10.0 ** (np.array(ANNEX_B_N) / 10.0)
    got = np.abs(w.analog_response(name, f))
    assert [float(f'{v:.4g}') for v in got] == list(ANNEX_B[name])


def test_analog_wf_matches_annex_b() -> None:
    f = [10.0 ** (n / 10.0) for n, _ in ANNEX_B_WF]
    got = np.abs(w.analog_response('Wf', f))
    assert [float(f'{v:.4g}') for v in got] == [v for _, v in ANNEX_B_WF]


@pytest.mark.parametrize('name', sorted(NOMINAL))
def test_analog_factors_at_nominal_labels(name: str) -> None:
    for f, text in zip(NOMINAL_HZ, NOMINAL[name]):
        got = 1000.0 * abs(complex(w.analog_response(name, f)))
        assert abs(got - float(text)) <= half_unit(text) + 1e-9, (f, got, text)


def test_iso2631_table3_wk_transcription() -> None:
    for f, text in ISO2631_TABLE3_WK:
        got = 1000.0 * abs(complex(w.analog_response('Wk', f)))
        assert abs(got - float(text)) <= half_unit(text) + 1e-9, (f, got, text)


@pytest.mark.parametrize('name', sorted(ANNEX_B_PHASE))
def test_analog_phase_matches_annex_b(name: str) -> None:
    for n, text in ANNEX_B_PHASE[name]:
        got = math.degrees(np.angle(w.analog_response(name, 10.0 ** (n / 10.0))))
        diff = (got - float(text) + 180.0) % 360.0 - 180.0
        assert abs(diff) <= half_unit(text) + 1e-9, (n, got, text)


def test_band_limiting_alone() -> None:
    # Butterworth 2nd order at 0.4 and 100 Hz: |H| = 1/sqrt(2) at both corners, x 1/sqrt(2).
    h = np.abs(w.analog_response('band', [0.4, 100.0, 6.3]))
    expected_corner = (1.0 / math.sqrt(2.0)) / math.sqrt(1.0 + (0.4 / 100.0) ** 4)
    np.testing.assert_allclose(h[:2], expected_corner, rtol=1e-6)
    assert h[2] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize('name', sorted(REFERENCE_FACTORS))
def test_reference_frequency_factor(name: str) -> None:
    got = abs(complex(w.analog_response(name, w.REFERENCE_FREQUENCY_HZ)))
    assert got == pytest.approx(REFERENCE_FACTORS[name], abs=0.5e-4)


@pytest.mark.parametrize('name', NAMES)
def test_zpk_equals_response(name: str) -> None:
    z, p, k = w.analog_zpk(name)
    f = np.geomspace(0.05, 300.0, 50)
    _, h = scipy.signal.freqs_zpk(z, p, k, worN=2.0 * np.pi * f)
    np.testing.assert_allclose(h, w.analog_response(name, f), rtol=1e-9)


def test_tolerance_limits_match_table5() -> None:
    for name in NAMES:
        f = np.geomspace(0.01, 500.0, 997)
        lo, hi = w.tolerance_limits(name, f)
        ref_lo, ref_hi = iso_tolerance(name, f)
        np.testing.assert_allclose(lo, ref_lo, atol=1e-12)
        np.testing.assert_allclose(hi, ref_hi, atol=1e-12)


def _filters() -> list[tuple[str, float]]:
    return [(name, fs) for name in NAMES for fs in RATES]


@pytest.mark.parametrize(('name', 'fs'), _filters())
def test_digital_within_iso_tolerance_up_to_reported_bandwidth(name: str, fs: float) -> None:
    try:
        filt = w.WeightingFilter(name, fs)
    except ConfigError:
        assert w.check_bandwidth(name, fs).top_band_edge_hz < w.core_band_hz(name)[1]
        return
    bw = filt.bandwidth
    assert bw.tolerance_limit_hz <= fs / 2.0
    f = np.geomspace(FT.get(name, WBV_FT)[0] / 4.0, bw.tolerance_limit_hz, 2500)
    _, h = scipy.signal.freqz_sos(filt.sos, worN=f, whole=False, fs=fs)
    ratio = np.abs(h) / np.abs(w.analog_response(name, f))
    lo, hi = iso_tolerance(name, f)
    assert np.all((ratio >= lo) & (ratio <= hi))
    # The bandwidth claims follow from the rate alone: Nyquist vs ft4 (158.5 Hz, 1 Hz for Wf).
    ft4 = FT.get(name, WBV_FT)[3]
    assert bw.full_range == (fs / 2.0 >= ft4)
    assert bw.reduced == (not bw.full_range)
    # The top band is the highest one-third-octave band wholly below the limit.
    assert bw.top_band_edge_hz <= bw.tolerance_limit_hz < bw.top_band_edge_hz * 10.0 ** 0.1
    assert bw.top_band_hz == pytest.approx(bw.top_band_edge_hz / 10.0 ** 0.05, rel=0.03)


@pytest.mark.parametrize('fs', [200.0, 250.0, 400.0, 500.0, 1000.0, 2000.0])
@pytest.mark.parametrize('name', ['Wk', 'Wd', 'Wc', 'We', 'Wb', 'Wm', 'Wj'])
def test_digital_accuracy_within_three_percent_in_core_region(name: str, fs: float) -> None:
    # ISO 8041-1 weighting consistency is 3 %; hold the +-1 dB region to it below 0.4 fs.
    f = np.geomspace(0.631, min(63.1, 0.4 * fs), 400)
    ratio = np.abs(w.digital_response(w.design_sos(name, fs), f, fs)) / np.abs(
        w.analog_response(name, f))
    assert np.max(np.abs(ratio - 1.0)) < 0.03


@pytest.mark.parametrize('fs', [100.0, 200.0, 250.0, 400.0, 1000.0])
@pytest.mark.parametrize('name', ['Wk', 'Wd', 'Wc'])
def test_reference_sine_15915_hz(name: str, fs: float) -> None:
    t = np.arange(int(40 * fs)) / fs
    x = math.sqrt(2.0) * np.sin(100.0 * t)  # 1 m/s^2 r.m.s. at 100 rad/s
    y = w.weight(x, fs, name, initial='zero')[int(10 * fs):]
    a_w = float(np.sqrt(np.mean(y * y)))
    expected = REFERENCE_FACTORS[name]
    assert 0.89 * expected <= a_w <= 1.12 * expected  # ISO 8041-1 Table 5
    assert a_w == pytest.approx(expected, rel=0.01)


def test_wk_refused_at_50_hz_with_reason() -> None:
    with pytest.raises(ConfigError) as err:
        w.WeightingFilter('Wk', 50.0, 3)
    msg = str(err.value)
    assert 'Wk' in msg and '50' in msg and 'fs >=' in msg
    assert isinstance(err.value, ValueError)


def test_refusal_rule_boundary_is_minimum_fs() -> None:
    for name in ('Wk', 'Wj', 'Wb', 'Wd'):
        fs_min = w.minimum_fs(name)
        w.WeightingFilter(name, fs_min * 1.01)
        with pytest.raises(ConfigError):
            w.WeightingFilter(name, fs_min * 0.99)
    # Wk: the -6 dB point lies between 19.95 Hz (0.6373) and 25.12 Hz (0.5103) of Annex B.
    assert 19.95 < w.core_band_hz('Wk')[1] < 25.12
    assert w.core_band_hz('Wj')[1] == 80.0


def test_supported_rates() -> None:
    assert w.WeightingFilter('Wk', 100.0).bandwidth.reduced
    assert w.WeightingFilter('Wk', 100.0).bandwidth.top_band_hz == 40.0
    assert w.WeightingFilter('Wd', 50.0).bandwidth.top_band_hz == 20.0
    for fs in (400.0, 500.0, 1000.0, 2000.0):
        assert w.WeightingFilter('Wk', fs).bandwidth.full_range
    with pytest.raises(ConfigError):
        w.WeightingFilter('Wk', 200.0, require_full_range=True)
    assert 'REDUCED' in w.check_bandwidth('Wk', 200.0).describe()


@settings(max_examples=25, deadline=None)
@given(cuts=st.lists(st.integers(min_value=0, max_value=3000), max_size=8),
       name=st.sampled_from(['Wk', 'Wd', 'Wf', 'band']),
       initial=st.sampled_from(['first', 'zero']))
def test_streaming_equals_one_shot(cuts: list[int], name: str, initial: str) -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(3000, 2)) + np.array([0.3, 9.81])
    whole = w.WeightingFilter(name, 400.0, 2, initial=initial).process(x)
    filt = w.WeightingFilter(name, 400.0, 2, initial=initial)
    parts = [filt.process(x[a:b]) for a, b in zip([0] + sorted(cuts), sorted(cuts) + [3000])]
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0.0, atol=1e-13)
    filt.reset()
    np.testing.assert_allclose(filt.process(x), whole, rtol=0.0, atol=1e-13)


def test_gravity_produces_no_transient_when_primed() -> None:
    fs = 500.0
    x = np.full(5000, 9.81)
    assert np.max(np.abs(w.weight(x, fs, 'Wk', initial='first'))) < 1e-9
    at_rest = w.weight(x, fs, 'Wk', initial='zero')
    assert np.max(np.abs(at_rest[:500])) > 1.0  # the step rings through the high-pass
    assert np.max(np.abs(at_rest[-500:])) < 0.01 * np.max(np.abs(at_rest))  # and DC dies out
    filt = w.WeightingFilter('Wd', fs, 2, initial=[0.1, 9.81])
    assert np.max(np.abs(filt.process(np.tile([0.1, 9.81], (100, 1))))) < 1e-9


def test_bad_arguments() -> None:
    with pytest.raises(ConfigError):
        w.WeightingFilter('Wz', 500.0)
    with pytest.raises(ConfigError):
        w.WeightingFilter('Wk', 0.0)
    with pytest.raises(ConfigError):
        w.WeightingFilter('Wk', 500.0, 0)
    filt = w.WeightingFilter('Wk', 500.0, 3)
    with pytest.raises(DataError):
        filt.process(np.zeros((10, 2)))
    with pytest.raises(DataError):
        filt.process(np.full((10, 3), np.nan))
    assert filt.process(np.zeros((0, 3))).shape == (0, 3)


def test_third_octave_bands_nominal_labels() -> None:
    _, nominal, centre = w.third_octave_bands(0.5, 80.0)
    assert list(nominal) == [0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0,
                             10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]
    np.testing.assert_allclose(centre, nominal, rtol=0.03)
