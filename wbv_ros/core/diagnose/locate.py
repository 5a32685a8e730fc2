# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Locate where a fitted model fails: the mismatch map, the level trend, the live monitor.

Windowed sums of the standardised residual over 1...31 neighbouring bins, scaled by the exact
variance of the sum under the Hann bin correlation (4/9 to the next bin, 1/36 to the one
after), are tested against a Bonferroni threshold over every window, position, aspect,
channel and record: contiguous significant windows form a mismatch band. Across runs at
different vibration magnitudes each run is re-fitted alone and the log of every parameter is
regressed on the log magnitude ('level' aspect). :class:`LiveMonitor` runs the same scan on a
live estimate against the running model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray
import scipy.stats

from wbv_ros.core.diagnose.candidates import Structure
from wbv_ros.core.diagnose.objective import (
    ALPHA,
    coupled_pairs,
    Fit,
    fit_structure,
    model_response,
    prepare,
    Record,
    record_residual,
)
from wbv_ros.core.errors import ConfigError, FitError
from wbv_ros.core.files import json_safe
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models.model import BiodynamicModel

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

__all__ = ['level_trend', 'LiveCheck', 'LiveMonitor', 'scan', 'signature_bands']


_WINDOWS = (1, 3, 7, 15, 31)


def _window_var(w: int, rho: Sequence[float]) -> float:
    tot = float(w)
    for lag, r in enumerate(rho, start=1):
        if lag >= w:
            break
        tot += 2.0 * (w - lag) * r
    return tot


def scan(fit: Fit, recs: Sequence[Record], alpha: float = ALPHA,
         stats: dict[str, float] | None = None) -> list[dict[str, Any]]:
    """
    Significant contiguous bands of the standardised residual of a fit.

    ``stats`` (optional, filled in): ``max_z``, the largest windowed score of the scan (after
    the equivalence margin), ``threshold`` (the Bonferroni critical value) and ``n_tests``:
    the margin of the decision.
    """
    tests = []
    n_tests = 0
    for ri, (rec, z) in enumerate(zip(recs, fit.residuals)):
        for ci, (out, inp) in enumerate(rec.pairs):
            for ai, aspect in enumerate(('magnitude', 'phase')):
                zz = z[:, ci, ai]
                ok = np.isfinite(zz)
                idx = np.flatnonzero(ok)
                if idx.size < 3:
                    continue
                for w in _WINDOWS:
                    if w > idx.size:
                        break
                    n_tests += max(1, idx.size // w) if w > 1 else idx.size
                tests.append((ri, ci, out, inp, aspect, idx, zz[idx]))
    if not tests:
        return []
    zcrit = float(scipy.stats.norm.isf(alpha / (2.0 * max(n_tests, 1))))
    if stats is not None:
        stats.update({'max_z': 0.0, 'threshold': zcrit, 'n_tests': float(n_tests)})
    found = []
    for ri, ci, out, inp, aspect, idx, zz in tests:
        rec = recs[ri]
        sig = np.zeros(zz.size, bool)
        score = np.zeros(zz.size)
        ai = 0 if aspect == 'magnitude' else 1
        mz = (rec.margin[idx, ci, ai] / rec.sigma[idx, ci]) if rec.margin is not None \
            else np.zeros(zz.size)
        for w in _WINDOWS:
            if w > zz.size:
                break
            vw = math.sqrt(_window_var(w, rec.rho))
            c = np.convolve(zz, np.ones(w), mode='valid') / vw
            # a bias up to the margin is not a mismatch (equivalence margin)
            cm = np.convolve(mz, np.ones(w), mode='valid') / vw
            c = np.sign(c) * np.maximum(np.abs(c) - cm, 0.0)
            c = _t_to_normal(c, rec.nu, w * w / _window_var(w, rec.rho))
            if stats is not None and c.size:
                stats['max_z'] = max(stats['max_z'], float(np.max(np.abs(c))))
            hit = np.flatnonzero(np.abs(c) > zcrit)
            for h in hit:
                sig[h:h + w] = True
                score[h:h + w] = np.maximum(score[h:h + w], np.abs(c[h]))
        if not np.any(sig):
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], sig.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            sel = idx[a:b]
            lr = np.log(rec.hm[sel, ci] / _model_response_cached(fit, rec, ri)[sel, ci])
            part = lr.real if aspect == 'magnitude' else lr.imag
            # core of the band: around the largest smoothed deviation (in noise units)
            zs = np.convolve(zz[a:b], np.ones(3) / 3.0, mode='same') if b - a >= 3 \
                else zz[a:b]
            k = int(np.argmax(np.abs(zs)))
            lo_k = k
            while lo_k > 0 and abs(zs[lo_k - 1]) >= 0.5 * abs(zs[k]):
                lo_k -= 1
            hi_k = k
            while hi_k < zs.size - 1 and abs(zs[hi_k + 1]) >= 0.5 * abs(zs[k]):
                hi_k += 1
            core = part[lo_k:hi_k + 1]
            found.append({'output': out, 'input': inp,
                          'band_hz': [float(rec.f[sel[lo_k]]), float(rec.f[sel[hi_k]])],
                          'aspect': aspect, 'score': float(score[a:b].max()),
                          'recording': rec.data.source,
                          'extent_hz': [float(rec.f[sel[0]]), float(rec.f[sel[-1]])],
                          'mean_log_ratio' if aspect == 'magnitude' else 'mean_phase_rad':
                          float(np.mean(core)), 'threshold': zcrit})
    return found


def _t_to_normal(c: FloatArray, nu: float, w_eff: float) -> FloatArray:
    """
    Map a (window sum of) unit-variance t residual(s) to a normal score.

    A sum of ``w_eff`` independent t_nu terms is close to a t law with ``4 + (nu - 4) w_eff``
    dof (same excess kurtosis); its tail probability mapped to the normal.
    """
    if not math.isfinite(nu):
        return c
    nu_w = 4.0 + (nu - 4.0) * max(w_eff, 1.0)
    t = c * math.sqrt(nu_w / (nu_w - 2.0))
    p = scipy.stats.t.sf(np.abs(t), nu_w)
    return cast(FloatArray, np.sign(c) * scipy.stats.norm.isf(np.maximum(p, 1e-300)))


def _model_response_cached(fit: Fit, rec: Record, ri: int) -> ComplexArray:
    key = ('_h', ri)
    cache = fit.__dict__.setdefault('_hcache', {})
    if key not in cache:
        h = model_response(fit.structure.build(fit.values, rec.level), rec)
        fac = fit.structure.factor(fit.values, rec)
        cache[key] = h if fac is None else h * fac
    return cast(ComplexArray, cache[key])


def signature_bands(base: Fit, cand: Fit, recs: Sequence[Record]) -> list[dict[str, Any]]:
    """Where a candidate changes the model most, in noise units (its located signature)."""
    out = []
    for ri, rec in enumerate(recs):
        hb = _model_response_cached(base, rec, ri)
        hc = _model_response_cached(cand, rec, ri)
        d = np.log(hc / hb)
        for ci, (o, i) in enumerate(rec.pairs):
            for aspect, part in (('magnitude', d[:, ci].real), ('phase', d[:, ci].imag)):
                zz = np.where(rec.mask[:, ci], part / rec.sigma[:, ci], 0.0)
                lam = float(np.sum(zz ** 2) / rec.kappa)
                if lam < 4.0:
                    continue
                k = int(np.argmax(np.abs(zz)))
                thr = 0.5 * abs(zz[k])
                a = k
                while a > 0 and abs(zz[a - 1]) >= thr:
                    a -= 1
                b = k
                while b < zz.size - 1 and abs(zz[b + 1]) >= thr:
                    b += 1
                entry: dict[str, Any] = {
                    'output': o, 'input': i, 'band_hz': [float(rec.f[a]), float(rec.f[b])],
                    'aspect': aspect, 'score': math.sqrt(lam),
                    'recording': rec.data.source, 'located_by': 'candidate signature'}
                if aspect == 'magnitude':
                    entry['mean_log_ratio'] = float(-np.mean(part[a:b + 1]))
                else:
                    entry['mean_phase_rad'] = float(-np.mean(part[a:b + 1]))
                out.append(entry)
    out.sort(key=lambda m: -m['score'])
    return out[:4]


def level_trend(st: Structure, recs: Sequence[Record], passive: Sequence[str],
                start: Mapping[str, float], template: BiodynamicModel, alpha: float
                ) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """Re-fit per run: does a parameter trend with vibration magnitude."""
    runs = [r for r in recs if r.level is not None]
    lev = np.log([cast(float, r.level) for r in runs])
    if np.ptp(lev) < math.log(1.3) or not passive:
        return [], None
    per = []
    for r in runs:
        f = fit_structure(dataclasses.replace(st, starts=[{}]), [r], passive, start, template,
                          max_nfev=60)
        per.append(f)
    out = []
    info: dict[str, Any] = {'levels': [r.level for r in runs], 'parameters': {}}
    zcrit = float(scipy.stats.norm.isf(alpha / (2.0 * len(passive))))
    best = None
    for n in passive:
        y = np.log([f.values[n] for f in per])
        se = np.array([f.se[n] / f.values[n] for f in per])
        if not np.all(np.isfinite(se)) or np.any(se <= 0):
            continue
        w = 1.0 / se ** 2
        xm = np.sum(w * lev) / w.sum()
        sxx = np.sum(w * (lev - xm) ** 2)
        if sxx <= 0:
            continue
        slope = float(np.sum(w * (lev - xm) * (y - np.sum(w * y) / w.sum())) / sxx)
        z = slope / math.sqrt(1.0 / sxx)
        info['parameters'][n] = {'values': [f.values[n] for f in per], 'slope': slope,
                                 'z': z}
        if abs(z) > zcrit and (best is None or abs(z) > abs(best[1])):
            best = (n, z, slope)
    if best is not None:
        # the channel whose per-run fits move most against the pooled fit
        ci = int(np.argmax([sum(float(np.nansum(f.residuals[0][:, c] ** 2)) for f in per)
                            for c in range(len(runs[0].pairs))])) if per else 0
        o, i = runs[0].pairs[ci]
        out.append({'output': o, 'input': i,
                    'band_hz': [float(runs[0].f[0]), float(runs[0].f[-1])], 'aspect': 'level',
                    'score': abs(best[1]), 'parameter': best[0],
                    'exponent': best[2], 'threshold': zcrit})
        info['trend'] = {'parameter': best[0], 'z': best[1], 'exponent': best[2]}
    return out, info


@dataclass
class LiveCheck:
    """
    One live check of the running model.

    Attributes
    ----------
    ready : bool
        Enough averages and a coupled channel: the check was made.
    n_averages : float
        Welch averages of the estimate.
    mismatches : list of dict
        Located mismatch bands (as the diagnosis document writes them).
    chi2_per_residual : float or None
        Of the running model on the estimate (None when not ready).
    channels : list of str
        Channels checked, ``output/input``.
    """

    ready: bool
    n_averages: float
    mismatches: list[dict[str, Any]] = field(default_factory=list)
    chi2_per_residual: float | None = None
    channels: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """As the diagnosis node reads it."""
        return {'ready': self.ready, 'n_averages': self.n_averages,
                'mismatches': self.mismatches, 'chi2_per_residual': self.chi2_per_residual,
                'channels': self.channels}


class LiveMonitor:
    """
    Compare a live transmissibility estimate with a fixed (running) model.

    The live check of the prediction node's model: no re-fit and no candidates (those need
    the offline diagnosis), only the located mismatches of :func:`diagnose` step 2 against
    the model as it runs, once the Welch estimate has ``min_averages`` averages.

    Parameters
    ----------
    model : BiodynamicModel
        The running model.
    band_hz : (lo, hi)
        Band [Hz].
    alpha : float
        Family-wise error rate of the band scan.
    min_averages : float
        Averages needed before deciding.
    min_coherence : float
        Bins below this coherence are not used.
    """

    def __init__(self, model: BiodynamicModel, band_hz: Sequence[float] = (0.5, 20.0),
                 alpha: float = ALPHA, min_averages: float = 20.0,
                 min_coherence: float = 0.3) -> None:
        if not 0.0 < alpha < 1.0:
            raise ConfigError(f'alpha={alpha} must be in (0, 1)')
        if not min_averages >= 2:
            raise ConfigError(f'min_averages={min_averages} must be >= 2')
        self.model = model
        self.band = (float(band_hz[0]), float(band_hz[1]))
        self.alpha = float(alpha)
        self.min_averages = float(min_averages)
        self.min_coherence = float(min_coherence)
        self._struct = Structure('none', 'running model', (), lambda v, lev: model)

    def check(self, data: FrfData) -> LiveCheck:
        """
        Check one estimate.

        Parameters
        ----------
        data : FrfData
            The live Welch estimate.

        Returns
        -------
        LiveCheck
            Not ready before ``min_averages`` or without a coupled channel.
        """
        out = LiveCheck(False, float(data.n_averages))
        if data.n_averages < self.min_averages:
            return out
        pairs, _ = coupled_pairs(self.model, data, self.band, self.min_coherence)
        if not pairs:
            return out
        try:
            rec = prepare(data, None, pairs, self.band, self.min_coherence)
        except FitError:
            return out
        z = record_residual(self.model, rec)
        chi2 = float(np.nansum(z ** 2))
        fit = Fit(self._struct, (), np.zeros(0, bool), np.zeros(0), {}, chi2, rec.n, {}, [z])
        return LiveCheck(True, out.n_averages, json_safe(scan(fit, [rec], self.alpha)),
                         chi2 / max(rec.n, 1), [f'{o}/{i}' for o, i in pairs])

    def update(self, data: FrfData) -> dict[str, Any]:
        """
        Check one estimate (:meth:`check` as a dict).

        Returns
        -------
        dict
            ``ready`` (enough averages and a coupled channel), ``n_averages``,
            ``mismatches`` (as in :class:`~wbv_ros.core.diagnose.verdict.Diagnosis`),
            ``chi2_per_residual`` (None when not ready), ``channels``.
        """
        return self.check(data).to_dict()
