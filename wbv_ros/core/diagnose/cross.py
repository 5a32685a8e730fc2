# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Evidence in the channels a model predicts as zero (``cross`` aspect of the diagnosis).

A planar supine model has no fore-aft response to the vertical platform motion; a seated
sagittal model none in the lateral axis. Recorded anyway, such a cross channel (output axis
differs from the input axis, model transmissibility zero) is tested against its **null
distribution**: with ``H = 0`` the multi-input H1 of a bin, standardised by its own noise
``E|dH|^2 = |H|^2 (1 - g_mul) / (g_ord dof)``, is ``2 |z|^2 = 2 g_ord dof / (1 - g_mul)``
~ ``2 F(2, 2 dof)`` (mean ``2 dof / (dof - 1)``, variance ``4 dof^3 / ((dof - 1)^2 (dof -
2))``); the band sum, its variance inflated by the Welch bin correlation kappa, gives a z
score, Bonferroni over the cross channels. A significant cross channel is then explained by
the physics that can put signal there, each a one-parameter fit of a real constant ``a``:

- **sensor tilt** (``sensor_offset``): ``H_cross = sin(tilt) H(o.in_axis / in)`` - the same
  sensor's direct channel of the input axis;
- **sensor lever arm above the segment point** (``sensor_offset``): ``H_cross = -r
  s^2 Theta(s)`` with the re-fitted model's pitch response of the segment (rotation leaks into
  the fore-aft axis);
- **inclined support** (``cross_axis_coupling``): ``H_cross = sin(alpha) H(o.out_axis /
  platform.out_axis)`` - the body's own response along the output axis driven by the
  component of the input along the inclined body axis (the same alpha on every body sensor);
- none fits: a coupling with its own dynamics (asymmetric contact, ``cross_axis_coupling``).

The fit accepts an explanation when its reduced chi-square stays within ``1 + 3 sqrt(2
kappa / dof)`` (the measured reference channels' own noise is part of the weight), or within
5 times that while every other explanation is 10 times worse (a model-based reference carries
the re-fitted model's own error).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
import scipy.stats

from wbv_ros.core.diagnose.candidates import Candidate, Evidence
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models.model import BiodynamicModel

__all__ = ['cross_evidence', 'CrossChannel', 'explain', 'FloatArray', 'multi_input_rel_var',
           'null_test', 'PITCH_DOF', 'predicted_zero']

FloatArray = NDArray[np.float64]

#: body sensor -> the model's pitch coordinate of its segment
PITCH_DOF = {'head': ('head.pitch',), 'sternum': ('torso.pitch',),
             'pelvis': ('pelvis.pitch',)}


@dataclass
class CrossChannel:
    """One channel the model predicts as zero, with its null test."""

    output: str
    input: str
    source: str
    z: float                  # null-test z score of the band sum
    p_value: float
    n_bins: int
    peak: float               # largest |H| in the band
    peak_hz: float


def multi_input_rel_var(h: np.ndarray, gxx: np.ndarray, gyy: np.ndarray,
                        multiple_coherence: np.ndarray, n_averages: float,
                        overlap_factor: float) -> np.ndarray:
    """
    Compute the relative variance ``E|dH/H|^2`` of a multi-input H1.

    Bendat & Piersol, multiple-input systems: ``Var(H_ij) = G_nn,i [Gxx^-1]_jj / (n_eff - p)``
    with the residual output spectrum ``G_nn,i = (1 - g_mul,i) G_yy,i``. Unlike the
    single-pair coherence formula it stays right for a channel whose true H is zero (a cross
    channel) and for correlated inputs (a vehicle floor).

    Parameters
    ----------
    h : (nf, q, p) complex
        H1, output x input.
    gxx : (nf, p, p) complex
        Input cross-spectral matrix.
    gyy : (nf, q)
        Output auto spectra.
    multiple_coherence : (nf, q)
    n_averages, overlap_factor : float

    Returns
    -------
    (nf, q, p) numpy.ndarray
        inf where H or the spectra vanish.
    """
    p = gxx.shape[1]
    dof = max(n_averages / overlap_factor - p, 0.5)
    with np.errstate(divide='ignore', invalid='ignore'):
        inv = np.linalg.pinv(gxx)
        diag = np.real(np.einsum('kjj->kj', inv))                       # (nf, p)
        gnn = (1.0 - np.clip(np.nan_to_num(multiple_coherence), 0.0, 1.0 - 1e-9)) * np.real(gyy)
        var = gnn[:, :, None] * diag[:, None, :] / dof
        out = var / np.abs(h) ** 2
    return np.where(np.isfinite(out) & (out > 0), out, np.inf)


def _axis(label: str) -> str:
    return label.split('.')[-1]


def _seg(label: str) -> str:
    return label.split('.')[0]


def predicted_zero(model: BiodynamicModel, data: FrfData, band: tuple[float, float]
                   ) -> list[tuple[str, str]]:
    """
    List the cross channels of ``data`` the model predicts as zero.

    Their output axis differs from the input axis, and the model has no such pair or its |H|
    vanishes in the band. Direct channels of
    an axis the model lacks (a planar model's fore-aft x/x) are out of its scope, not evidence.
    """
    grid = np.geomspace(max(band[0], 1e-3), band[1], 60)
    hmod = np.abs(model.frequency_response(grid))
    out = []
    for o in data.output_labels:
        for i in data.input_labels:
            if _axis(o) == _axis(i):
                continue
            if o in model.output_labels and i in model.input_labels and np.max(
                    hmod[model.output_labels.index(o), model.input_labels.index(i)]) > 1e-8:
                continue
            out.append((o, i))
    return out


def null_test(data: FrfData, out: str, inp: str, band: tuple[float, float],
              kappa: float) -> CrossChannel | None:
    """Compute the z score and p-value of a cross channel against ``H = 0`` (module doc)."""
    q, p = data.output_labels.index(out), data.input_labels.index(inp)
    rows = (data.f >= band[0]) & (data.f <= band[1]) & (data.f > 0)
    var = data.relative_variance()[:, q, p]
    ok = rows & np.isfinite(var) & (var > 0)
    n_bins = int(ok.sum())
    if n_bins < 8:
        return None
    dof = max(data.n_averages / data.overlap_factor - len(data.input_labels), 3.0)
    t = float(np.sum(2.0 / var[ok]))
    mean = n_bins * 2.0 * dof / (dof - 1.0)
    sd = math.sqrt(kappa * n_bins * 4.0 * dof ** 3 / ((dof - 1.0) ** 2 * (dof - 2.0)))
    z = (t - mean) / sd
    h = np.abs(data.h[rows, q, p])
    k = int(np.nanargmax(np.where(ok[rows], h, -1.0)))
    return CrossChannel(out, inp, data.source, z, float(scipy.stats.norm.sf(z)), n_bins,
                        float(h[k]), float(data.f[rows][k]))


def _ratio_fit(hx: np.ndarray, sx2: np.ndarray, ref: np.ndarray, sr2: np.ndarray
               ) -> tuple[float, float, float]:
    """Real ``a`` of ``hx = a ref`` (weighted; iterated for the reference noise)."""
    a = 0.0
    for _ in range(3):
        w = 1.0 / (sx2 + a * a * sr2)
        a = float(np.sum(w * np.real(hx * np.conj(ref))) / np.sum(w * np.abs(ref) ** 2))
    w = 1.0 / (sx2 + a * a * sr2)
    chi = float(np.sum(w * np.abs(hx - a * ref) ** 2))
    se = math.sqrt(1.0 / float(np.sum(w * np.abs(ref) ** 2)))
    return a, chi, se


def explain(data: FrfData, ch: CrossChannel, band: tuple[float, float], kappa: float,
            base: BiodynamicModel | None, min_coherence: float) -> Candidate:
    """Explain a significant cross channel physically (module doc): a diagnosis candidate."""
    q, p = data.output_labels.index(ch.output), data.input_labels.index(ch.input)
    rows = (data.f >= band[0]) & (data.f <= band[1]) & (data.f > 0)
    ok = rows & np.isfinite(data.relative_variance()[:, q, p])
    dof = max(2 * int(ok.sum()) - 1, 1)
    limit = 1.0 + 3.0 * math.sqrt(2.0 * kappa / dof)
    fits = _explanations(data, ch, ok, dof, base, min_coherence)
    ev = Evidence(variant=f'cross@{ch.output}/{ch.input}', output=ch.output, input=ch.input,
                  aspect='cross', null_z=ch.z, p_value=ch.p_value, n_bins=ch.n_bins,
                  limit=limit, fits=fits)
    # an explanation fits within the noise, or (the re-fitted model's own error on the
    # reference) within 5 x the limit while every other one is 10 x worse
    ranked = sorted(fits, key=lambda x: x['chi2_red'])
    good = [x for x in ranked if x['chi2_red'] <= limit]
    if not good and ranked and ranked[0]['chi2_red'] <= 5.0 * limit and (
            len(ranked) == 1 or ranked[1]['chi2_red'] >= 10.0 * ranked[0]['chi2_red']):
        good = ranked[:1]
    if good and abs(good[0]['a']) < 2.0 * good[0]['se']:
        # the fitted constant is not off zero: the channel carries no named physics
        ev.explained_by = 'none (constant within 2 se of zero)'
        return Candidate('none', False, {}, ev)
    if good:
        best = good[0]
        ev.explained_by = best['kind']
        return Candidate(best['effect'], True, _constant_params(ch, best), ev)
    ev.explained_by = 'own dynamics'
    return Candidate('cross_axis_coupling', True, {
        'peak_magnitude': {'value': ch.peak, 'se': None, 'unit': '1',
                           'description': 'largest |H_cross|'},
        'peak_hz': {'value': ch.peak_hz, 'se': None, 'unit': 'Hz', 'description': 'at'}}, ev)


def _explanations(data: FrfData, ch: CrossChannel, ok: NDArray[np.bool_], dof: int,
                  base: BiodynamicModel | None, min_coherence: float
                  ) -> list[dict[str, Any]]:
    """Fits of the cross channel as a real constant times a reference: tilt, incline, lever."""
    q, p = data.output_labels.index(ch.output), data.input_labels.index(ch.input)
    var_all = data.relative_variance()
    hx = data.h[ok, q, p]
    sx2 = np.abs(hx) ** 2 * var_all[ok, q, p] / 2.0
    f = data.f[ok]
    fits: list[dict[str, Any]] = []

    def measured(o: str, i: str) -> tuple[np.ndarray, np.ndarray] | None:
        if o not in data.output_labels or i not in data.input_labels:
            return None
        qq, pp = data.output_labels.index(o), data.input_labels.index(i)
        hr = data.h[ok, qq, pp]
        vr = var_all[ok, qq, pp]
        if not np.all(np.isfinite(hr)):
            return None
        coh = np.nan_to_num(data.coherence[ok, qq, pp])
        if np.mean(coh >= min_coherence) < 0.5:
            return None
        return hr, np.where(np.isfinite(vr), np.abs(hr) ** 2 * vr / 2.0, 1e12)

    seg = _seg(ch.output)
    tilt_ref = measured(f'{seg}.{_axis(ch.input)}', ch.input)
    if tilt_ref is not None:
        a, chi, se = _ratio_fit(hx, sx2, *tilt_ref)
        if abs(a) < 1.0:
            fits.append({'kind': 'tilt', 'effect': 'sensor_offset', 'a': a, 'se': se,
                         'chi2_red': chi / dof,
                         'reference': f'{seg}.{_axis(ch.input)}/{ch.input}'})
    inc_in = f'platform.{_axis(ch.output)}'
    inc_ref = measured(ch.output, inc_in)
    if inc_ref is not None:
        a, chi, se = _ratio_fit(hx, sx2, *inc_ref)
        if abs(a) < 1.0:
            fits.append({'kind': 'incline', 'effect': 'cross_axis_coupling', 'a': a, 'se': se,
                         'chi2_red': chi / dof, 'reference': f'{ch.output}/{inc_in}'})
    if base is not None and _axis(ch.output) == 'x' and ch.input in base.input_labels:
        dofs = [d for d in PITCH_DOF.get(seg, (f'{seg}.pitch',)) if d in base.dof_labels]
        if dofs:
            s = cast('NDArray[np.complex128]', 2j * np.pi * f)
            dyn = base.dynamic_stiffness(s)
            x = np.linalg.solve(dyn, np.broadcast_to(base.b_input.astype(complex),
                                                     (s.size,) + base.b_input.shape))
            pitch = x[:, base.dof_labels.index(dofs[0]), base.input_labels.index(ch.input)]
            ref = -(s * s) * pitch * (np.exp(-s * base.delay_s) if base.delay_s > 0 else 1.0)
            a, chi, se = _ratio_fit(hx, sx2, ref, np.zeros(ref.size))
            fits.append({'kind': 'lever_arm', 'effect': 'sensor_offset', 'a': a, 'se': se,
                         'chi2_red': chi / dof, 'reference': f'model {dofs[0]} acceleration'})
    return fits


def _constant_params(ch: CrossChannel, best: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Name an explanation's constant: lever arm [m], sensor tilt or incline [deg]."""
    if best['kind'] == 'lever_arm':
        return {'lever_arm_m': {
            'value': best['a'], 'se': best['se'], 'unit': 'm',
            'description': f'{_seg(ch.output)} sensor above its segment point (along z)'}}
    deg = math.degrees(math.asin(best['a']))
    se = math.degrees(best['se'] / math.sqrt(max(1.0 - best['a'] ** 2, 1e-6)))
    name = 'tilt_deg' if best['kind'] == 'tilt' else 'incline_deg'
    what = (f'tilt of the {ch.output} sensor towards {best["reference"].split("/")[0]}'
            if best['kind'] == 'tilt' else
            'inclination of the support (body axis) from the horizontal')
    return {name: {'value': deg, 'se': se, 'unit': 'deg', 'description': what}}


def cross_evidence(model: BiodynamicModel, data: Sequence[FrfData], band: tuple[float, float],
                   alpha: float, kappa: float, base: BiodynamicModel | None,
                   min_coherence: float,
                   halves: Sequence[tuple[FrfData, FrfData]] | None = None
                   ) -> tuple[list[dict[str, Any]], list[Candidate], list[str]]:
    """
    (mismatches with aspect ``cross``, explanation candidates, notes) over every recording.

    With ``halves`` (two disjoint halves of each record) a cross channel must also replicate:
    each half alone beyond the one-sided level ``sqrt(alpha / m)`` (both together: alpha /
    m for independent halves), so a burst in a non-stationary input (a vehicle ride) that
    the normal approximation of the null sum under-rates is not evidence.
    """
    tests = []
    for k, d in enumerate(data):
        for o, i in predicted_zero(model, d, band):
            ch = null_test(d, o, i, band, kappa)
            if ch is not None:
                tests.append((k, d, ch))
    m = max(len(tests), 1)
    zcrit = float(scipy.stats.norm.isf(alpha / m))
    zhalf = float(scipy.stats.norm.isf(math.sqrt(alpha / m)))
    mm: list[dict[str, Any]] = []
    cands: list[Candidate] = []
    notes = []
    if tests:
        notes.append(f'{len(tests)} channel(s) the model predicts as zero tested against '
                     f'their null distribution (z > {zcrit:.2f}: significant)')
    for k, d, ch in tests:
        if ch.z <= zcrit:
            continue
        if halves is not None and k < len(halves):
            zs = [getattr(null_test(h, ch.output, ch.input, band, kappa), 'z', -math.inf)
                  for h in halves[k]]
            if min(zs) <= zhalf:
                notes.append(f'{ch.output}/{ch.input}: z = {ch.z:.1f} but not in both halves '
                             f'(z {zs[0]:.1f}, {zs[1]:.1f} <= {zhalf:.2f}): not evidence')
                continue
        mm.append({'output': ch.output, 'input': ch.input,
                   'band_hz': [float(band[0]), float(band[1])], 'aspect': 'cross',
                   'score': ch.z, 'threshold': zcrit, 'recording': ch.source,
                   'peak_magnitude': ch.peak, 'peak_hz': ch.peak_hz,
                   'note': 'coherent response in a channel the model predicts as zero'})
        cands.append(explain(d, ch, band, kappa, base, min_coherence))
    return mm, cands, notes
