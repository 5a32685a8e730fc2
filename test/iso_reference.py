# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
An independent ISO 2631-1 reference meter for tests: not the package's weighting code.

The weightings are built from the formulas and parameters of research/iso2631.md §1.1-1.2
(ISO 8041-1 Formulae (1)-(5), Table 3) the way the HVM200 manual's MATLAB listing realises
them: ``butter(2)`` band limits and ``bilinear`` of the a-v transition and upward step; the
record is filtered with scipy's ``sosfilt`` after removing the mean of the first second (the
meter's gravity start). a_w, VDV, peak / crest factor and A(8) then follow ISO 2631-1 Eqs.
(1), (5) and Directive 2002/44/EC directly.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

# f1, f2, f3, f4, Q4, f5, Q5, f6, Q6 (ISO 8041-1 Table 3; inf = stage absent)
PARAMS = {
    'Wk': (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    'Wd': (0.4, 100.0, 2.0, 2.0, 0.63, math.inf, None, math.inf, None),
}
SEATED = ('Wd', 'Wd', 'Wk')
K_HEALTH = (1.4, 1.4, 1.0)


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """Second-order sections of one weighting at rate ``fs`` (HVM200 realisation)."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = PARAMS[name]
    sos = [scipy.signal.butter(2, f1, 'highpass', fs=fs, output='sos'),
           scipy.signal.butter(2, f2, 'lowpass', fs=fs, output='sos')]
    w3, w4 = 2 * math.pi * f3, 2 * math.pi * f4
    b, a = scipy.signal.bilinear([1 / w3, 1.0], [1 / w4 ** 2, 1 / (q4 * w4), 1.0], fs)
    sos.append(scipy.signal.tf2sos(b, a))
    if math.isfinite(f5):
        w5, w6 = 2 * math.pi * f5, 2 * math.pi * f6
        b, a = scipy.signal.bilinear(np.array([1 / w5 ** 2, 1 / (q5 * w5), 1.0]) * w5 ** 2
                                     / w6 ** 2, [1 / w6 ** 2, 1 / (q6 * w6), 1.0], fs)
        sos.append(scipy.signal.tf2sos(b, a))
    return np.vstack(sos)


def weighted(acc: np.ndarray, fs: float, weightings: tuple[str, str, str] = SEATED
             ) -> np.ndarray:
    """Weighted (n, 3) acceleration [m/s²]."""
    a = np.asarray(acc, dtype=float)
    a = a - np.mean(a[:int(round(fs))], axis=0)
    return np.column_stack([scipy.signal.sosfilt(weighting_sos(w, fs), a[:, i])
                            for i, w in enumerate(weightings)])


def metrics(acc: np.ndarray, fs: float, exposure_s: float | None = None,
            weightings: tuple[str, str, str] = SEATED) -> dict[str, np.ndarray | float]:
    """a_w, VDV, MTVV, crest factor per axis; A(8), VDV exposure (worst k-weighted axis)."""
    y = weighted(acc, fs, weightings)
    t = y.shape[0] / fs
    aw = np.sqrt(np.mean(y ** 2, axis=0))
    vdv = (np.sum(y ** 4, axis=0) / fs) ** 0.25
    k = np.array(K_HEALTH)
    e = t if exposure_s is None else exposure_s
    # linear running r.m.s. over 1 s (ISO 2631-1 Eq. 2), samples before the start as zero
    w = int(round(fs))
    c = np.cumsum(np.vstack([np.zeros((w, 3)), y ** 2]), axis=0)
    mtvv = np.sqrt(np.max(c[w:] - c[:-w], axis=0) / w)
    return {'aw': aw, 'vdv': vdv, 'crest': np.max(np.abs(y), axis=0) / aw, 'duration_s': t,
            'mtvv': mtvv,
            'a8': float(np.max(k * aw)) * math.sqrt(e / 28800.0),
            'vdv_exposure': float(np.max(k * vdv)) * (e / t) ** 0.25,
            'flags': {'crest factor': np.max(np.abs(y), axis=0) / aw, 'MTVV/a_w': mtvv / aw,
                      'VDV/(a_w T^1/4)': vdv / (aw * t ** 0.25)}}


LIMITS = {'crest factor': 9.0, 'MTVV/a_w': 1.5, 'VDV/(a_w T^1/4)': 1.75}


def clear_flags(ref: dict) -> tuple[set[str], set[str]]:
    """
    The additional-methods criteria (``'<criterion> <axis>'``) that clearly hold / clearly do
    not hold (more than 3 % away from the ISO 2631-1 limit) in the reference.
    """
    on, off = set(), set()
    for name, values in ref['flags'].items():
        for axis, v in zip('xyz', values):
            if v > 1.03 * LIMITS[name]:
                on.add(f'{name} {axis}')
            elif v < 0.97 * LIMITS[name]:
                off.add(f'{name} {axis}')
    return on, off
