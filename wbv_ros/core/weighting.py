# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
ISO 2631-1 / ISO 8041-1 frequency weightings: analog definition and streaming digital filters.

Analog definition
-----------------
ISO 8041-1:2017 Formulae (1)-(5) with the Table 3 parameters (ISO 2631-1:1997 Annex A): with
``p = j 2 pi f`` the weighting is ``H = Hh * Hl * Ht * Hs`` (high-pass and low-pass band
limits, acceleration-velocity transition, upward step). A corner at infinity removes its
factor. :func:`analog_response` evaluates this exactly; the Annex B design-goal factors are
reproduced to their printed rounding (see the tests).

Names: ``'Wb'``, ``'Wc'``, ``'Wd'``, ``'We'``, ``'Wf'``, ``'Wj'``, ``'Wk'``, ``'Wm'`` and
``'band'`` (the 0.4-100 Hz band-limiting filter alone, ISO 8041-1 Formulae (1) and (2)).

Digital design (why not the bilinear transform)
-----------------------------------------------
The bilinear transform maps s = infinity to z = -1, so every section whose analog numerator has
a lower degree than its denominator (the 100 Hz band-limit low-pass, the transition stage)
gets zeros at the Nyquist frequency. At IMU rates this costs -37 % at 31.6 Hz for Wk at
100 Hz and -22 % at 80 Hz at 400 Hz (iso2631.md §1.6); pre-warping only fixes one frequency.
:func:`design_sos` therefore uses a *magnitude-fitted matched-z* design:

1. every analog pole and finite zero is mapped exactly, ``z = exp(s / fs)`` (matched z).
   The 0.4 Hz high-pass keeps its double zero at z = 1 (exact DC rejection) and the
   low-frequency poles keep their damping, which a least-squares IIR fit would not
   guarantee;
2. the zeros at infinity (one per unit of relative degree, three for Wk) are replaced by a
   polynomial ``E(z^-1)`` whose squared magnitude (a cosine polynomial, linear in its
   coefficients) is fitted in least squares, on the relative error, to
   ``|H_analog|**2 / |matched part|**2`` over ``f1 <= f <= fs/2`` on a logarithmic grid;
   ``E`` is the minimum-phase spectral factor of that fit. Its zeros go into the sections
   that lacked them.

Measured (tests): within 1 % of the analog magnitude in 0.63-63 Hz at fs >= 250 Hz and within
the ISO 8041-1 Table 5 tolerance up to the Nyquist frequency at every rate from 50 Hz to
2 kHz. The price is phase: the fitted zeros add a nearly constant group delay of about one
sample, which changes no r.m.s., VDV, MTVV or peak value.

Bandwidth and the low-rate rule
-------------------------------
A digital filter cannot weight content above ``fs/2``, while ISO 8041-1 Table 5 keeps a
-21 % lower tolerance up to ``ft4`` (158.5 Hz for the whole-body weightings). Every filter
carries a :class:`Bandwidth` report:

* ``tolerance_limit_hz``: the highest frequency (<= Nyquist) up to which the digital
  magnitude stays inside the Table 5 tolerance, checked on a dense grid from ``ft1 / 4``;
* ``top_band_hz`` / ``top_band_edge_hz``: the highest one-third-octave band (nominal centre
  and upper edge ``10**((n + 0.5) / 10)``) lying wholly below that limit;
* ``full_range``: the tolerance holds up to ``ft4`` (needs fs > 2 ft4, e.g. 317 Hz for Wk);
  otherwise the bandwidth is *reduced* and the report says where it ends.

**Refusal rule.** Each weighting has a *core band* ``[f_lo, f_hi]``: where its factor is at
least half its peak (-6 dB), with ``f_hi`` capped at the top of the ISO 2631-1 evaluation
range (80 Hz; 0.5 Hz for Wf, motion sickness). A filter is refused with
:class:`~wbv_ros.core.errors.ConfigError` when ``top_band_edge_hz < f_hi``, i.e. when not
even the one-third-octave band holding the upper end of the core band is reproduced. With
this rule Wk (f_hi = 24.3 Hz) is refused at 50 Hz (top band 20 Hz, edge 22.4 Hz) and
accepted, reduced, at 100 Hz; Wj and 'band' (f_hi = 80 Hz) need fs >= 179 Hz; Wd
(f_hi = 4.0 Hz) runs, reduced, at 50 Hz.

DC and gravity
--------------
Every weighting has zero gain at DC (the 0.4 Hz, or 0.08 Hz for Wf, second-order high-pass),
so gravity and sensor offsets are removed by the weighting itself. To keep the gravity step
at switch-on from ringing through that high-pass, :class:`WeightingFilter` can start in the
steady state of a constant input (``initial=``): its output then starts at zero.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.optimize
import scipy.signal

from wbv_ros.core.errors import ConfigError, DataError

__all__ = ['analog_response', 'analog_sections', 'analog_zpk', 'band_edges', 'Bandwidth',
           'check_bandwidth', 'ComplexArray', 'core_band_hz', 'design_sos', 'digital_response',
           'FloatArray', 'INF', 'minimum_fs', 'Q_BAND', 'REFERENCE_FREQUENCY_HZ',
           'REFERENCE_FREQUENCY_WF_HZ', 'third_octave_bands', 'tolerance_limits', 'weight',
           'weighting_parameters', 'WeightingFilter', 'WeightingParameters', 'WEIGHTINGS']

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

INF = math.inf
Q_BAND = 1.0 / math.sqrt(2.0)
"""Q1 = Q2 of the band-limiting high-pass and low-pass (ISO 8041-1 Table 3)."""

REFERENCE_FREQUENCY_HZ = 100.0 / (2.0 * math.pi)
"""ISO 8041-1 reference frequency of the whole-body weightings, 100 rad/s = 15.915 Hz."""
REFERENCE_FREQUENCY_WF_HZ = 2.5 / (2.0 * math.pi)
"""ISO 8041 low-frequency test frequency used for Wf, 2.5 rad/s = 0.3979 Hz."""

_WBV_TRANSITIONS = (10.0 ** -0.6, 10.0 ** -0.2, 10.0 ** 1.8, 10.0 ** 2.2)


@dataclass(frozen=True)
class WeightingParameters:
    """
    One row of ISO 8041-1:2017 Table 3 plus its Table 4 tolerance transitions.

    Parameters
    ----------
    name : str
        Weighting name ('Wk', ...).
    f1, f2 : float
        High-pass and low-pass band-limit corners [Hz] (Q = 1/sqrt(2)).
    f3, f4 : float
        Acceleration-velocity transition corners [Hz]; ``inf`` removes the factor.
    q4 : float
        Q of the transition pole pair [-].
    f5, f6 : float
        Upward-step corners [Hz]; ``inf`` removes the factor.
    q5, q6 : float
        Q of the upward-step zero and pole pairs [-].
    k : float
        Gain of the transition stage [-] (only Wb differs from 1).
    transitions_hz : tuple of 4 float
        ISO 8041-1 Table 4 tolerance transition frequencies ft1..ft4 [Hz].
    band_top_hz : float
        Top of the ISO 2631 evaluation range the core band is capped at [Hz].
    use : str
        Where ISO 2631 applies it.
    """

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    k: float
    transitions_hz: tuple[float, float, float, float]
    band_top_hz: float
    use: str


_WM_CORNER = 1.0 / (0.028 * 2.0 * math.pi)

WEIGHTINGS: dict[str, WeightingParameters] = {
    p.name: p
    for p in (
        WeightingParameters('Wk', 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0,
                            _WBV_TRANSITIONS, 80.0,
                            'ISO 2631-1 vertical (z) seat, standing, recumbent pelvis; feet'),
        WeightingParameters('Wd', 0.4, 100.0, 2.0, 2.0, 0.63, INF, 0.0, INF, 0.0, 1.0,
                            _WBV_TRANSITIONS, 80.0,
                            'ISO 2631-1 horizontal (x, y) seat/standing/recumbent; back y, z'),
        WeightingParameters('Wc', 0.4, 100.0, 8.0, 8.0, 0.63, INF, 0.0, INF, 0.0, 1.0,
                            _WBV_TRANSITIONS, 80.0, 'ISO 2631-1 seat-back x'),
        WeightingParameters('We', 0.4, 100.0, 1.0, 1.0, 0.63, INF, 0.0, INF, 0.0, 1.0,
                            _WBV_TRANSITIONS, 80.0, 'ISO 2631-1 rotational vibration, seat'),
        WeightingParameters('Wj', 0.4, 100.0, INF, INF, 0.0, 3.75, 0.91, 5.32, 0.91, 1.0,
                            _WBV_TRANSITIONS, 80.0, 'ISO 2631-1 recumbent, vertical under head'),
        WeightingParameters('Wf', 0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0,
                            (10.0 ** -1.3, 10.0 ** -0.9, 10.0 ** -0.4, 1.0), 0.5,
                            'ISO 2631-1 motion sickness, vertical, 0.1-0.5 Hz'),
        WeightingParameters('Wb', 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95, 1.024,
                            _WBV_TRANSITIONS, 80.0, 'ISO 2631-4 rail vehicles, vertical'),
        WeightingParameters('Wm', 10.0 ** -0.1, 100.0, _WM_CORNER, _WM_CORNER, 0.50, INF, 0.0,
                            INF, 0.0, 1.0, (10.0 ** -0.3, 10.0 ** 0.1, 10.0 ** 1.8, 10.0 ** 2.2),
                            80.0, 'ISO 2631-2:2003 buildings, any direction'),
        WeightingParameters('band', 0.4, 100.0, INF, INF, 0.0, INF, 0.0, INF, 0.0, 1.0,
                            _WBV_TRANSITIONS, 80.0,
                            'ISO 8041-1 band-limiting alone (unweighted 0.4-100 Hz)'),
    )
}
"""ISO 8041-1 Table 3 parameters by weighting name."""

# ISO 8041-1 Table 5 magnitude tolerance (upper, lower) per Table 4 region:
# f <= ft1, ft1 < f < ft2, ft2 <= f <= ft3, ft3 < f < ft4, f >= ft4.
_TOLERANCES = ((0.26, 1.00), (0.26, 0.21), (0.12, 0.11), (0.26, 0.21), (0.26, 1.00))

_NOMINAL_R10 = (1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0)

_FIT_POINTS = 512
_CHECK_POINTS = 3000


def weighting_parameters(name: str) -> WeightingParameters:
    """
    Look up the ISO 8041-1 Table 3 row of a weighting.

    Parameters
    ----------
    name : str
        One of :data:`WEIGHTINGS`.

    Returns
    -------
    WeightingParameters

    Raises
    ------
    ConfigError
        Unknown name.
    """
    try:
        return WEIGHTINGS[name]
    except KeyError:
        raise ConfigError(f'unknown weighting {name!r}; known: {sorted(WEIGHTINGS)}') from None


def analog_sections(name: str) -> list[tuple[FloatArray, FloatArray]]:
    """
    Split the analog weighting into second-order factors.

    Parameters
    ----------
    name : str
        Weighting name.

    Returns
    -------
    list of (num, den)
        Polynomials in s (rad/s), highest power first, for the high-pass, low-pass,
        transition (if present) and upward step (if present), in that order. Their product
        is ISO 8041-1 Formula (5).
    """
    p = weighting_parameters(name)
    w1, w2 = 2.0 * math.pi * p.f1, 2.0 * math.pi * p.f2
    sections = [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / Q_BAND, w1 * w1])),
        (np.array([w2 * w2]), np.array([1.0, w2 / Q_BAND, w2 * w2])),
    ]
    if math.isfinite(p.f4):
        w4 = 2.0 * math.pi * p.f4
        den = np.array([1.0, w4 / p.q4, w4 * w4])
        if math.isfinite(p.f3):
            w3 = 2.0 * math.pi * p.f3
            sections.append((p.k * w4 * w4 / w3 * np.array([1.0, w3]), den))
        else:
            sections.append((np.array([p.k * w4 * w4]), den))
    if math.isfinite(p.f5):
        w5, w6 = 2.0 * math.pi * p.f5, 2.0 * math.pi * p.f6
        sections.append((np.array([1.0, w5 / p.q5, w5 * w5]),
                         np.array([1.0, w6 / p.q6, w6 * w6])))
    return sections


def analog_response(name: str, f: ArrayLike) -> ComplexArray:
    """
    Evaluate the exact analog weighting of ISO 8041-1 Formula (5).

    Parameters
    ----------
    name : str
        Weighting name.
    f : array_like
        Frequencies [Hz], any shape.

    Returns
    -------
    ndarray of complex
        ``H(j 2 pi f)`` [-], same shape as ``f``; ``abs`` is the weighting factor,
        ``angle`` the phase (principal branch).
    """
    s = 2j * np.pi * np.asarray(f, dtype=np.float64)
    h = np.ones(s.shape, dtype=np.complex128)
    for num, den in analog_sections(name):
        h = h * np.polyval(num, s) / np.polyval(den, s)
    return h


def analog_zpk(name: str) -> tuple[ComplexArray, ComplexArray, float]:
    """
    Zeros, poles and gain of the analog weighting, as ``scipy.signal`` expects.

    Parameters
    ----------
    name : str
        Weighting name.

    Returns
    -------
    z, p : ndarray of complex
        Zeros and poles [rad/s].
    k : float
        Gain (ratio of the leading coefficients).
    """
    zeros: list[complex] = []
    poles: list[complex] = []
    gain = 1.0
    for num, den in analog_sections(name):
        zeros.extend(np.roots(num).tolist())
        poles.extend(np.roots(den).tolist())
        gain *= float(num[0] / den[0])
    return np.array(zeros, dtype=np.complex128), np.array(poles, dtype=np.complex128), gain


def tolerance_limits(name: str, f: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """
    ISO 8041-1 Table 5 limits on the ratio of the realised to the design-goal factor.

    Parameters
    ----------
    name : str
        Weighting name (selects the Table 4 transitions).
    f : array_like
        Frequencies [Hz].

    Returns
    -------
    lower, upper : ndarray
        Allowed ratio range [-], e.g. 0.89 and 1.12 between ft2 and ft3.
    """
    ft1, ft2, ft3, ft4 = weighting_parameters(name).transitions_hz
    f = np.asarray(f, dtype=np.float64)
    region = np.select([f <= ft1, f < ft2, f <= ft3, f < ft4], [0, 1, 2, 3], default=4)
    tol = np.array(_TOLERANCES)
    return 1.0 - tol[region, 1], 1.0 + tol[region, 0]


def third_octave_bands(f_lo: float,
                       f_hi: float) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
    """
    One-third-octave bands (base 10, IEC 61260) whose exact centre lies in a range.

    Parameters
    ----------
    f_lo, f_hi : float
        Range of band centres [Hz], inclusive up to rounding.

    Returns
    -------
    n : ndarray of int
        Band numbers; the exact centre is ``10**(n / 10)`` Hz and the edges are
        ``10**((n -+ 0.5) / 10)`` Hz.
    nominal : ndarray of float
        Nominal (labelled) centres [Hz]: 0.5, 0.63, 0.8, 1, 1.25, ... 31.5, 40, ...
    centre : ndarray of float
        Exact centres [Hz].
    """
    n_lo = math.ceil(10.0 * math.log10(f_lo) - 1e-6)
    n_hi = math.floor(10.0 * math.log10(f_hi) + 1e-6)
    n = np.arange(n_lo, n_hi + 1, dtype=np.int64)
    nominal = np.array([_NOMINAL_R10[int(k) % 10] * 10.0 ** (int(k) // 10) for k in n])
    return n, nominal, 10.0 ** (n / 10.0)


def band_edges(n: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """
    Edges of one-third-octave bands.

    Parameters
    ----------
    n : array_like of int
        Band numbers (exact centre ``10**(n / 10)`` Hz).

    Returns
    -------
    lower, upper : ndarray
        ``10**((n - 0.5) / 10)`` and ``10**((n + 0.5) / 10)`` [Hz].
    """
    n = np.asarray(n, dtype=np.float64)
    return 10.0 ** ((n - 0.5) / 10.0), 10.0 ** ((n + 0.5) / 10.0)


@functools.lru_cache(maxsize=None)
def core_band_hz(name: str) -> tuple[float, float]:
    """
    Core band of a weighting: where its factor is at least half its peak (-6 dB).

    The upper end is capped at the top of the ISO 2631 evaluation range
    (:attr:`WeightingParameters.band_top_hz`: 80 Hz, 0.5 Hz for Wf). This band drives the
    low-rate refusal rule (module docstring).

    Parameters
    ----------
    name : str
        Weighting name.

    Returns
    -------
    (f_lo, f_hi) : tuple of float
        Band limits [Hz].
    """
    p = weighting_parameters(name)
    grid = np.geomspace(p.f1 / 100.0, p.f2 * 100.0, 20001)
    mag = np.abs(analog_response(name, grid))
    i_peak = int(np.argmax(mag))
    half = 0.5 * mag[i_peak]

    def excess(log_f: float) -> float:
        return float(np.abs(analog_response(name, 10.0 ** log_f))) - float(half)

    below = np.nonzero(mag[:i_peak] < half)[0]
    above = np.nonzero(mag[i_peak:] < half)[0] + i_peak
    log_g = np.log10(grid)
    f_lo = 10.0 ** scipy.optimize.brentq(excess, log_g[below[-1]], log_g[below[-1] + 1])
    f_hi = 10.0 ** scipy.optimize.brentq(excess, log_g[above[0] - 1], log_g[above[0]])
    return float(f_lo), float(min(f_hi, p.band_top_hz))


def _check_fs(fs: float) -> float:
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0.0):
        raise ConfigError(f'sample rate must be positive and finite, got {fs=}')
    return fs


def _spectral_factor(c: FloatArray) -> FloatArray:
    """Minimum-phase ``e`` with ``|E(e^jw)|^2 = c0 + 2 sum ck cos(k w)``."""
    m = c.size - 1
    roots = np.roots(np.concatenate([c[::-1], c[1:]]))
    inside = roots[np.argsort(np.abs(roots))][:m]
    e = np.real(np.poly(inside))
    power_dc = float(c[0] + 2.0 * np.sum(c[1:]))
    if not power_dc > 0.0:
        raise ConfigError('weighting design failed: fitted zero polynomial has no DC gain')
    return e * math.sqrt(power_dc) / abs(float(np.sum(e)))


def _distribute(e: FloatArray, orders: list[int]) -> list[FloatArray]:
    """Split the zeros of ``e`` into real polynomials of the given degrees (pairs kept)."""
    roots = np.roots(e) if e.size > 1 else np.zeros(0, dtype=np.complex128)
    pairs = [r for r in roots if r.imag > 1e-12 * max(1.0, abs(r))]
    reals = [float(r.real) for r in roots if abs(r.imag) <= 1e-12 * max(1.0, abs(r))]
    out = []
    for order in orders:
        chosen: list[complex] = []
        while len(chosen) < order:
            if order - len(chosen) >= 2 and pairs:
                r = pairs.pop()
                chosen += [r, np.conj(r)]
            elif reals:
                chosen.append(reals.pop())
            else:
                raise ConfigError('weighting design failed: cannot place complex zeros')
        out.append(np.real(np.poly(chosen)) if chosen else np.ones(1))
    out[0] = out[0] * e[0]
    return out


def design_sos(name: str, fs: float) -> FloatArray:
    """
    Design the digital weighting filter (magnitude-fitted matched z, see module docstring).

    Parameters
    ----------
    name : str
        Weighting name.
    fs : float
        Sample rate [Hz].

    Returns
    -------
    sos : ndarray, shape (n_sections, 6)
        Second-order sections for ``scipy.signal.sosfilt``.

    Raises
    ------
    ConfigError
        Unknown weighting or invalid ``fs``.
    """
    fs = _check_fs(fs)
    sections = analog_sections(name)
    digital = []
    orders = []
    for num, den in sections:
        zeros = np.roots(num) if num.size > 1 else np.zeros(0, dtype=np.complex128)
        b = np.real(np.poly(np.exp(zeros / fs)))
        a = np.real(np.poly(np.exp(np.roots(den) / fs)))
        digital.append((np.atleast_1d(b), a))
        orders.append(den.size - num.size)
    m = sum(orders)
    f = np.geomspace(weighting_parameters(name).f1, fs / 2.0, _FIT_POINTS)
    matched = np.ones(f.size, dtype=np.complex128)
    for b, a in digital:
        matched *= scipy.signal.freqz(b, a, worN=f, whole=False, plot=None, fs=fs,
                                      include_nyquist=False)[1]
    target = np.abs(analog_response(name, f)) ** 2 / np.abs(matched) ** 2
    w = 2.0 * np.pi * f / fs
    basis = np.stack([np.ones_like(w)] + [2.0 * np.cos(k * w) for k in range(1, m + 1)], axis=1)
    c = np.linalg.lstsq(basis / target[:, None], np.ones_like(w), rcond=None)[0]
    extras = _distribute(_spectral_factor(c), orders)
    sos = np.zeros((len(digital), 6))
    for i, ((b, a), extra) in enumerate(zip(digital, extras)):
        bb = np.polymul(b, extra)
        sos[i, :bb.size] = bb
        sos[i, 3:] = a
    return sos


def digital_response(sos: FloatArray, f: ArrayLike, fs: float) -> ComplexArray:
    """
    Frequency response of second-order sections.

    Parameters
    ----------
    sos : ndarray, shape (n_sections, 6)
        Filter.
    f : array_like
        Frequencies [Hz], 1-D.
    fs : float
        Sample rate [Hz].

    Returns
    -------
    ndarray of complex
        Response at ``f`` [-].
    """
    f = np.atleast_1d(np.asarray(f, dtype=np.float64))
    h = scipy.signal.freqz_sos(sos, worN=f, whole=False, fs=fs)[1]
    return np.asarray(h, dtype=np.complex128)


@dataclass(frozen=True)
class Bandwidth:
    """
    How far up in frequency a digital weighting meets ISO 8041-1 (module docstring).

    Attributes
    ----------
    weighting : str
        Weighting name.
    fs : float
        Sample rate [Hz].
    nyquist_hz : float
        ``fs / 2`` [Hz].
    tolerance_limit_hz : float
        Highest frequency up to which the magnitude stays inside ISO 8041-1 Table 5 [Hz]
        (never above Nyquist).
    top_band_hz : float
        Nominal centre of the highest one-third-octave band wholly below the limit [Hz].
    top_band_edge_hz : float
        Upper edge of that band [Hz].
    core_band_hz : tuple of float
        Core band of the weighting [Hz] (:func:`core_band_hz`).
    full_range : bool
        The tolerance holds up to ft4, the top of the ISO 8041-1 tolerance range.
    max_deviation : float
        Largest ``|H_digital / H_analog| - 1`` between ft2 and ``min(ft3, limit)`` [-].
    """

    weighting: str
    fs: float
    nyquist_hz: float
    tolerance_limit_hz: float
    top_band_hz: float
    top_band_edge_hz: float
    core_band_hz: tuple[float, float]
    full_range: bool
    max_deviation: float

    @property
    def reduced(self) -> bool:
        """True when the tolerance does not hold up to ft4."""
        return not self.full_range

    @property
    def usable(self) -> bool:
        """True when the core band is reproduced (the refusal rule passes)."""
        return self.top_band_edge_hz >= self.core_band_hz[1] * (1.0 - 1e-9)

    def describe(self) -> str:
        """One line for logs and diagnostics."""
        state = 'full range' if self.full_range else 'REDUCED bandwidth'
        return (f'{self.weighting} at {self.fs:g} Hz: {state}, within ISO 8041-1 tolerance up '
                f'to {self.tolerance_limit_hz:.3g} Hz (top 1/3-octave band {self.top_band_hz:g}'
                f' Hz), max deviation {100.0 * self.max_deviation:.2f} % in the +-1 dB region')


def check_bandwidth(name: str, fs: float, sos: FloatArray | None = None) -> Bandwidth:
    """
    Measure where a digital weighting leaves the ISO 8041-1 tolerance.

    Parameters
    ----------
    name : str
        Weighting name.
    fs : float
        Sample rate [Hz].
    sos : ndarray, optional
        Filter to check; default :func:`design_sos` ``(name, fs)``.

    Returns
    -------
    Bandwidth
    """
    fs = _check_fs(fs)
    if sos is None:
        sos = design_sos(name, fs)
    ft1, ft2, ft3, ft4 = weighting_parameters(name).transitions_hz
    nyquist = fs / 2.0
    f = np.geomspace(ft1 / 4.0, nyquist, _CHECK_POINTS)
    ratio = np.abs(digital_response(sos, f, fs)) / np.abs(analog_response(name, f))
    lower, upper = tolerance_limits(name, f)
    bad = np.nonzero((ratio < lower) | (ratio > upper))[0]
    limit = nyquist if bad.size == 0 else float(f[max(bad[0] - 1, 0)])
    n_all, nominal, _ = third_octave_bands(ft1, max(limit, ft1))
    upper_edges = band_edges(n_all)[1]
    inside = upper_edges <= limit * (1.0 + 1e-12)
    top = int(np.nonzero(inside)[0][-1]) if inside.any() else 0
    region = (f >= ft2) & (f <= min(ft3, limit))
    max_dev = float(np.max(np.abs(ratio[region] - 1.0))) if region.any() else math.nan
    return Bandwidth(
        weighting=name, fs=fs, nyquist_hz=nyquist, tolerance_limit_hz=limit,
        top_band_hz=float(nominal[top]) if inside.any() else 0.0,
        top_band_edge_hz=float(upper_edges[top]) if inside.any() else 0.0,
        core_band_hz=core_band_hz(name), full_range=limit >= ft4, max_deviation=max_dev)


def minimum_fs(name: str) -> float:
    """
    Lowest sample rate the refusal rule accepts for a weighting.

    Parameters
    ----------
    name : str
        Weighting name.

    Returns
    -------
    float
        Twice the upper edge of the one-third-octave band holding the core band's top [Hz]
        (assuming the design is in tolerance up to Nyquist, as measured for 50 Hz - 2 kHz).
    """
    f_hi = core_band_hz(name)[1]
    n = math.ceil(10.0 * math.log10(f_hi) - 0.5 - 1e-9)
    return 2.0 * float(band_edges(n)[1])


@functools.lru_cache(maxsize=64)
def _filter_design(name: str, fs: float) -> tuple[FloatArray, Bandwidth, FloatArray | None]:
    """
    Design, bandwidth check and unit steady state of a :class:`WeightingFilter` (cached).

    They depend on the weighting and the rate only, and cost ~5 ms (a fit and two dense
    frequency responses): a comfort meter builds three filters, ``analyze`` one meter per
    location. The arrays are read-only (shared); no steady state when the rate is refused.
    """
    sos = design_sos(name, fs)
    bw = check_bandwidth(name, fs, sos)
    zi = scipy.signal.sosfilt_zi(sos) if bw.usable else None
    for a in (sos, zi):
        if a is not None:
            a.setflags(write=False)
    return sos, bw, zi


class WeightingFilter:
    """
    Streaming ISO 2631-1 weighting of one or more channels.

    Parameters
    ----------
    name : str
        Weighting name (:data:`WEIGHTINGS`).
    fs : float
        Sample rate [Hz].
    n_channels : int
        Number of channels filtered in parallel (columns of the input).
    initial : {'first', 'zero'} or array_like
        Start state. 'first' (default): the steady state of a constant input equal to the
        first sample, so a gravity offset produces no switch-on transient; 'zero': at
        rest; an array of ``n_channels`` values: the steady state of that constant input
        (e.g. a mean gravity vector) [m/s²].
    require_full_range : bool
        Also refuse rates at which the bandwidth is reduced.

    Raises
    ------
    ConfigError
        Unknown weighting, invalid arguments, or ``fs`` too low for the weighting's core band
        (message gives the reason and the minimum rate).

    Notes
    -----
    ``process`` carries the ``sosfilt`` state across calls, so filtering a record in blocks
    of any sizes gives exactly the one-shot result.
    """

    def __init__(self, name: str, fs: float, n_channels: int = 1, *,
                 initial: Literal['first', 'zero'] | ArrayLike = 'first',
                 require_full_range: bool = False) -> None:
        self.name = weighting_parameters(name).name
        self.fs = _check_fs(fs)
        if int(n_channels) != n_channels or n_channels < 1:
            raise ConfigError(f'n_channels must be a positive integer, got {n_channels=}')
        self.n_channels = int(n_channels)
        sos, self.bandwidth, zi_unit = _filter_design(name, self.fs)
        self.sos = sos.copy()
        bw = self.bandwidth
        if not bw.usable:
            raise ConfigError(
                f'{name} cannot be realised at fs={self.fs:g} Hz: the highest one-third-octave '
                f'band within ISO 8041-1 tolerance ends at {bw.top_band_edge_hz:.3g} Hz '
                f'(Nyquist {bw.nyquist_hz:g} Hz), below the top of its core band '
                f'{bw.core_band_hz[1]:.3g} Hz (-6 dB point); use fs >= {minimum_fs(name):.3g} Hz')
        if require_full_range and bw.reduced:
            raise ConfigError(f'{bw.describe()}; full range needs fs > '
                              f'{2.0 * weighting_parameters(name).transitions_hz[3]:.3g} Hz')
        assert zi_unit is not None
        self._zi_unit = zi_unit
        self._initial: str | FloatArray
        if isinstance(initial, str):
            if initial not in ('first', 'zero'):
                raise ConfigError(f"initial must be 'first', 'zero' or values, got {initial!r}")
            self._initial = initial
        else:
            values = np.asarray(initial, dtype=np.float64).reshape(-1)
            if values.size != self.n_channels or not np.all(np.isfinite(values)):
                raise ConfigError(f'initial needs {self.n_channels} finite values')
            self._initial = values
        self._zi: FloatArray | None = None

    def reset(self) -> None:
        """Forget the filter state (the next sample starts a new record)."""
        self._zi = None

    def prime(self, level: ArrayLike) -> None:
        """
        Start from the steady state of a constant input (e.g. the mean gravity vector).

        Parameters
        ----------
        level : array_like, shape (n_channels,)
            Constant input the filter is assumed to have seen forever [m/s²]; the output
            starts at zero because every weighting rejects DC.
        """
        values = np.asarray(level, dtype=np.float64).reshape(-1)
        if values.size != self.n_channels or not np.all(np.isfinite(values)):
            raise DataError(f'prime needs {self.n_channels} finite values')
        self._zi = self._zi_unit[:, :, None] * values[None, None, :]

    def process(self, x: ArrayLike) -> FloatArray:
        """
        Weight the next block.

        Parameters
        ----------
        x : array_like, shape (n,) or (n, n_channels)
            Acceleration [m/s²] (or angular acceleration for We [rad/s²]); 1-D only when
            ``n_channels == 1``.

        Returns
        -------
        ndarray
            Weighted signal, same shape as ``x`` [same unit].

        Raises
        ------
        DataError
            Wrong shape or non-finite samples (which would poison the state).
        """
        arr = np.asarray(x, dtype=np.float64)
        flat = arr.ndim == 1
        if flat and self.n_channels == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] != self.n_channels:
            raise DataError(f'expected shape (n, {self.n_channels}), got {np.shape(x)}')
        if arr.shape[0] == 0:
            return np.zeros(np.shape(x))
        if not np.all(np.isfinite(arr)):
            raise DataError('non-finite samples in the block')
        if self._zi is None:
            if isinstance(self._initial, np.ndarray):
                self.prime(self._initial)
            else:
                self.prime(arr[0] if self._initial == 'first' else np.zeros(self.n_channels))
        assert self._zi is not None
        out, self._zi = scipy.signal.sosfilt(self.sos, arr, axis=0, zi=self._zi)
        y = np.asarray(out, dtype=np.float64)
        return y[:, 0] if flat else y


def weight(x: ArrayLike, fs: float, name: str, *,
           initial: Literal['first', 'zero'] | ArrayLike = 'first') -> FloatArray:
    """
    Weight a whole record at once (same result as :class:`WeightingFilter` in blocks).

    Parameters
    ----------
    x : array_like, shape (n,) or (n, c)
        Acceleration [m/s²].
    fs : float
        Sample rate [Hz].
    name : str
        Weighting name.
    initial : {'first', 'zero'} or array_like
        Start state (:class:`WeightingFilter`).

    Returns
    -------
    ndarray
        Weighted signal, shape of ``x`` [m/s²].
    """
    arr = np.asarray(x, dtype=np.float64)
    channels = 1 if arr.ndim == 1 else int(arr.shape[1])
    return WeightingFilter(name, fs, channels, initial=initial).process(arr)
