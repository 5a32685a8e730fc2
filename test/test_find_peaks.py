# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""find_peaks refines a peak with three points, as its docstring says (issue 12's drift list)."""

from __future__ import annotations

import numpy as np
import pytest

from wbv_ros.core.spectral import find_peaks


def _sdof(f: np.ndarray, fn: float, zeta: float) -> np.ndarray:
    """|T| of a base-excited single-degree-of-freedom oscillator (closed form)."""
    r = f / fn
    return np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r ** 2) ** 2 + (2 * zeta * r) ** 2))


def _sdof_peak_hz(fn: float, zeta: float) -> float:
    """Frequency of the maximum of :func:`_sdof`: fn sqrt(sqrt(1 + 8 zeta^2) - 1) / (2 zeta)."""
    return fn * np.sqrt(np.sqrt(1 + 8 * zeta ** 2) - 1) / (2 * zeta)


def _vertex(f: np.ndarray, mag: np.ndarray, k: int, half: int) -> float:
    ff = f[k - half:k + half + 1] - f[k]
    a, b, _ = np.polyfit(ff, mag[k - half:k + half + 1], 2)
    return float(f[k] - b / (2 * a))


@pytest.mark.parametrize('fn, zeta, df, offset', [
    (4.5, 0.3, 0.125, 0.0), (4.5, 0.3, 0.125, 0.05), (5.0, 0.15, 0.25, 0.1),
    (3.0, 0.4, 0.0625, 0.02)])
def test_peak_is_the_three_point_vertex_and_closer_than_five_points(fn, zeta, df, offset):
    f = np.arange(0.0, 30.0, df) + offset
    mag = _sdof(f, fn, zeta)
    peak = find_peaks(f, mag)[0]
    k = int(np.argmax(mag))
    # Three-point parabolic interpolation on a uniform grid, in closed form.
    m0, mm, mp = mag[k], mag[k - 1], mag[k + 1]
    three = f[k] + 0.5 * df * (mm - mp) / (mm - 2 * m0 + mp)
    assert peak.frequency_hz == pytest.approx(three, abs=1e-9 * df)
    assert peak.frequency_hz == pytest.approx(_vertex(f, mag, k, 1), abs=1e-9 * df)
    truth = _sdof_peak_hz(fn, zeta)
    err3 = abs(peak.frequency_hz - truth)
    err5 = abs(_vertex(f, mag, k, 2) - truth)
    assert err3 < 0.05 * df  # a twentieth of a bin from the closed-form peak
    assert err3 < err5       # and closer than the five-point fit the docstring used to claim
    assert peak.magnitude == pytest.approx(float(np.max(_sdof(np.linspace(truth - df, truth + df,
                                                                          2001), fn, zeta))),
                                           rel=2e-3)
