# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
ISO 5982:2001 mean seated seat-to-head transmissibility and a measurement's distance from it.

The curve is the idealized mean, vertical; the distance is that of a measured head.z /
platform.z transmissibility.

The mean curve is the rational function of the standard's Annex (secondary source, see
/work/shared/research/peers.md)::

    H(s) = K * prod_1..3 (s^2 + A_i s + B_i) / prod_1..4 (s^2 + C_i s + D_i),   s = j f

with ``f`` in Hz (not rad/s). It holds for adults of 49-93 kg body mass, sitting erect without
a backrest, 0.5-20 Hz, vertical vibration of 1-5 m/s^2 r.m.s.; outside that domain the
comparison is still made but carries a warning.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Sequence

import numpy as np

__all__ = [
    'A', 'annotate_channels', 'applies', 'B', 'BAND_HZ', 'C', 'CENTRES_HZ', 'D', 'Deviation',
    'deviation', 'excitation_rms', 'K', 'LEVEL_RMS', 'MASS_KG', 'MIN_COHERENCE', 'recording_level',
    'seat_to_head'
]

K = 275.0
A = (13.16, 4.24, 3.62)
B = (149.65, 38.0, 9.83)
C = (28.21, 10.69, 3.67, 3.78)
D = (324.0, 121.0, 30.25, 12.96)

BAND_HZ = (0.5, 20.0)
"""Frequency range of the idealized curve [Hz]."""
MASS_KG = (49.0, 93.0)
"""Body masses of the subjects the standard covers [kg]."""
LEVEL_RMS = (1.0, 5.0)
"""Vertical excitation magnitudes the curve holds for, unweighted r.m.s. [m/s^2]."""
CENTRES_HZ = (0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5,
              16.0, 20.0)
"""Preferred one-third-octave centres of 0.5-20 Hz at which the deviation is evaluated [Hz]."""
MIN_COHERENCE = 0.5
"""Centres where the measured coherence is below this are left out of the deviation."""


def seat_to_head(f_hz: np.ndarray | Sequence[float] | float) -> np.ndarray:
    """
    Evaluate the ISO 5982:2001 idealized mean seat-to-head transmissibility (complex).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz] (the rational function takes ``s = j f`` with f in Hz).

    Returns
    -------
    ndarray of complex
        H(j f), dimensionless (head / seat acceleration), same shape as ``f_hz``.
    """
    s = 1j * np.asarray(f_hz, dtype=float)
    num = K * np.ones_like(s)
    for a, b in zip(A, B):
        num = num * (s ** 2 + a * s + b)
    den = np.ones_like(s)
    for c, d in zip(C, D):
        den = den * (s ** 2 + c * s + d)
    return num / den


@dataclass
class Deviation:
    """
    A measured seat-to-head transmissibility against the ISO 5982 mean curve.

    Attributes
    ----------
    rms_log_deviation : float or None
        r.m.s. over the evaluated centres of ``ln(|H_measured| / |H_iso|)`` (dimensionless;
        0.1 is about 10 %). None when no centre could be evaluated.
    max_deviation : float or None
        Largest ``|ln(|H_measured| / |H_iso|)|`` over those centres.
    max_deviation_hz : float or None
        The centre where it occurs [Hz].
    mean_log_deviation : float or None
        Mean of ``ln(|H_measured| / |H_iso|)``: > 0 the measurement lies above the curve.
    centres_hz : list of float
        One-third-octave centres used (inside 0.5-20 Hz and the measured band, coherence at
        least :data:`MIN_COHERENCE`).
    in_domain : bool
        Every condition that is known (band, excitation level, mass when given, posture)
        lies inside the standard's domain.
    warnings : list of str
        One line per condition outside the domain (and for conditions that are unknown).
    level_rms_mps2 : float or None
        Excitation magnitude used for the check (platform z, unweighted r.m.s. 0.5-20 Hz).
    mass_kg : float or None
        Subject mass when given.
    """

    rms_log_deviation: float | None
    max_deviation: float | None
    max_deviation_hz: float | None
    mean_log_deviation: float | None
    centres_hz: list[float]
    in_domain: bool
    warnings: list[str] = field(default_factory=list)
    level_rms_mps2: float | None = None
    mass_kg: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """Return the JSON form (``channels[].iso5982`` of ``wbv_ros.analysis/1``)."""
        return {'reference': 'ISO 5982:2001 idealized mean seated seat-to-head (vertical)',
                'rms_log_deviation': self.rms_log_deviation,
                'max_deviation': self.max_deviation,
                'max_deviation_hz': self.max_deviation_hz,
                'mean_log_deviation': self.mean_log_deviation,
                'centres_hz': list(self.centres_hz), 'in_domain': self.in_domain,
                'warnings': list(self.warnings), 'level_rms_mps2': self.level_rms_mps2,
                'mass_kg': self.mass_kg,
                'domain': {'mass_kg': list(MASS_KG), 'band_hz': list(BAND_HZ),
                           'level_rms_mps2': list(LEVEL_RMS),
                           'posture': 'seated erect, no backrest'}}


def applies(output: str, inp: str, posture: str) -> bool:
    """Tell whether the curve describes this channel: seated, ``head.z`` over ``platform.z``."""
    return posture == 'seated' and output == 'head.z' and inp == 'platform.z'


def excitation_rms(acc_z: np.ndarray, fs: float, band_hz: Sequence[float] = BAND_HZ) -> float:
    """
    Unweighted r.m.s. of the vertical seat acceleration inside ``band_hz`` [m/s^2].

    Gravity and drift lie below the band, so the Welch spectrum is integrated over the band
    only (the standard states its magnitudes for the 0.5-20 Hz excitation).

    Parameters
    ----------
    acc_z : ndarray
        Vertical platform acceleration [m/s^2], gravity included.
    fs : float
        Sample rate [Hz].
    band_hz : (float, float)
        Integration band [Hz].
    """
    from scipy.signal import welch
    x = np.asarray(acc_z, dtype=float)
    nper = int(min(x.size, max(256, 2 ** math.ceil(math.log2(4.0 * fs / band_hz[0])))))
    f, pxx = welch(x, fs=fs, nperseg=nper, detrend='constant')
    sel = (f >= band_hz[0]) & (f <= band_hz[1])
    return float(math.sqrt(np.sum(pxx[sel]) * (f[1] - f[0]))) if np.any(sel) else 0.0


def deviation(f_hz: np.ndarray, h: np.ndarray, coherence: np.ndarray | None = None,
              band_hz: Sequence[float] = BAND_HZ, level_rms: float | None = None,
              mass_kg: float | None = None, posture: str = 'seated') -> Deviation:
    """
    Compare a measured head.z / platform.z transmissibility with the ISO 5982 mean.

    |H| is interpolated (linear in log frequency) at the one-third-octave centres of 0.5-20
    Hz that lie inside ``band_hz`` and the measured grid; centres with interpolated
    coherence below :data:`MIN_COHERENCE` are left out. Equal weight per centre makes the
    measure independent of the Welch resolution.

    Parameters
    ----------
    f_hz : ndarray
        Frequency grid of the measurement [Hz].
    h : ndarray
        Measured transmissibility on ``f_hz`` (complex or magnitude).
    coherence : ndarray, optional
        Ordinary coherence on ``f_hz``.
    band_hz : (float, float)
        Analysis band [Hz].
    level_rms : float, optional
        Excitation magnitude (:func:`excitation_rms`) [m/s^2].
    mass_kg : float, optional
        Subject body mass [kg]; unknown when None.
    posture : str
        ISO 2631-1 posture the recording was analysed for.

    Returns
    -------
    Deviation
    """
    f = np.asarray(f_hz, dtype=float)
    mag = np.abs(np.asarray(h))
    ok = (f > 0) & np.isfinite(mag) & (mag > 0)
    f, mag = f[ok], mag[ok]
    coh = None if coherence is None else np.asarray(coherence, dtype=float)[ok]
    warnings: list[str] = []
    used, logdev = _centre_deviations(f, mag, coh, band_hz, warnings)
    in_domain = _domain_check(level_rms, mass_kg, posture, bool(used), warnings)
    d = np.abs(np.array(logdev)) if logdev else None
    return Deviation(
        rms_log_deviation=None if d is None else float(np.sqrt(np.mean(d ** 2))),
        max_deviation=None if d is None else float(np.max(d)),
        max_deviation_hz=None if d is None else used[int(np.argmax(d))],
        mean_log_deviation=None if d is None else float(np.mean(logdev)),
        centres_hz=used, in_domain=in_domain, warnings=warnings,
        level_rms_mps2=None if level_rms is None else float(level_rms),
        mass_kg=None if mass_kg is None else float(mass_kg))


def _centre_deviations(f: np.ndarray, mag: np.ndarray, coh: np.ndarray | None,
                       band_hz: Sequence[float],
                       warnings: list[str]) -> tuple[list[float], list[float]]:
    """Log deviations from the curve at the compared centres (appends to ``warnings``)."""
    lo = max(BAND_HZ[0], float(band_hz[0]), float(f.min()) if f.size else math.inf)
    hi = min(BAND_HZ[1], float(band_hz[1]), float(f.max()) if f.size else -math.inf)
    centres = np.array([c for c in CENTRES_HZ if lo * 0.999 <= c <= hi * 1.001])
    if lo > BAND_HZ[0] * 1.001 or hi < BAND_HZ[1] * 0.999:
        warnings.append(f'compared over {lo:.3g}-{hi:.3g} Hz only: the curve spans '
                        f'{BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz')
    used: list[float] = []
    logdev: list[float] = []
    if centres.size and f.size >= 2:
        lm = np.interp(np.log(centres), np.log(f), np.log(mag))
        keep = np.ones(centres.size, bool)
        if coh is not None:
            keep = np.interp(np.log(centres), np.log(f), coh) >= MIN_COHERENCE
            if not np.all(keep):
                warnings.append(f'{int(np.sum(~keep))} centre(s) left out: coherence below '
                                f'{MIN_COHERENCE:g}')
        ref = np.log(np.abs(seat_to_head(centres)))
        logdev = list((lm - ref)[keep])
        used = [float(c) for c in centres[keep]]
    return used, logdev


def _domain_check(level_rms: float | None, mass_kg: float | None, posture: str,
                  compared: bool, warnings: list[str]) -> bool:
    """Whether the comparison lies in the curve's domain (appends to ``warnings``)."""
    in_domain = True
    if level_rms is None:
        warnings.append('excitation level unknown')
    elif not LEVEL_RMS[0] <= level_rms <= LEVEL_RMS[1]:
        in_domain = False
        warnings.append(f'excitation {level_rms:.3g} m/s² r.m.s. outside '
                        f'{LEVEL_RMS[0]:g}-{LEVEL_RMS[1]:g} m/s² (the curve is for that range)')
    if mass_kg is None:
        warnings.append(f'subject mass not given (the curve is for {MASS_KG[0]:g}-'
                        f'{MASS_KG[1]:g} kg; analyze --mass)')
    elif not MASS_KG[0] <= mass_kg <= MASS_KG[1]:
        in_domain = False
        warnings.append(f'subject mass {mass_kg:g} kg outside {MASS_KG[0]:g}-{MASS_KG[1]:g} kg')
    if posture != 'seated':
        in_domain = False
        warnings.append(f'posture {posture}: the curve is for seated subjects')
    if not compared:
        in_domain = False
        warnings.append('no one-third-octave centre of 0.5-20 Hz could be compared')
    return in_domain


def recording_level(records: Sequence[tuple[np.ndarray, np.ndarray]]) -> float | None:
    """
    Excitation magnitude of one or several recordings (energy mean over their durations).

    Parameters
    ----------
    records : sequence of (t_ns, acc_z)
        Stamps [ns] and vertical platform acceleration [m/s^2] of each recording.

    Returns
    -------
    float or None
        Unweighted 0.5-20 Hz r.m.s. [m/s^2]; None when no recording is long enough.
    """
    energy, total = 0.0, 0.0
    for t_ns, acc_z in records:
        t = np.asarray(t_ns)
        if t.size < 16:
            continue
        dt = np.diff(np.sort(t))
        dt = dt[dt > 0]
        if not dt.size:
            continue
        fs = 1e9 / float(np.median(dt))
        dur = t.size / fs
        energy += excitation_rms(acc_z, fs) ** 2 * dur
        total += dur
    return math.sqrt(energy / total) if total > 0 else None


def annotate_channels(channels: Sequence[dict[str, Any]], posture: str,
                      level_rms: float | None, mass_kg: float | None = None,
                      band_hz: Sequence[float] = BAND_HZ) -> int:
    """
    Add ``iso5982`` (:meth:`Deviation.as_dict`) to the seated head.z / platform.z channels.

    ``channels`` is a ``wbv_ros.analysis/1`` channel list (``frequency_hz``, ``h1_magnitude``,
    ``coherence``); returns how many channels were annotated.
    """
    n = 0
    for ch in channels:
        if not applies(ch['output'], ch['input'], posture):
            continue
        mag = np.array([np.nan if v is None else v for v in ch['h1_magnitude']], float)
        coh = np.array([0.0 if v is None else v for v in ch['coherence']], float)
        ch['iso5982'] = deviation(np.asarray(ch['frequency_hz'], float), mag, coh, band_hz,
                                  level_rms, mass_kg, posture).as_dict()
        n += 1
    return n
