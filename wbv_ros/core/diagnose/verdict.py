# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Model-mismatch diagnosis: locate where a re-fitted model fails, name the missing physics.

Pipeline (research/discrepancy.md section 3, reduced to what FRF data support):

1. **Re-fit** the nominal structure's own parameters (:func:`~wbv_ros.core.fit.identify`,
   then a polish on exactly the residual used below). Every later comparison is against this
   re-fitted model, never the nominal one, so wrong passive values alone are not "missing
   physics".
2. **Locate.** Residual ``r = ln(H_meas / H_model)`` (model smoothed by the Welch kernel), its
   real part (log magnitude) and imaginary part (phase) standardised by the noise of the H1
   estimate from coherence and averages (``FrfData.relative_variance``). Windowed sums of the
   standardised residual over 1...31 neighbouring bins, scaled by the exact variance of the
   sum under the Hann bin correlation (4/9 to the next bin, 1/36 to the one after), are tested
   against a Bonferroni threshold over every window, position, aspect, channel and record
   (alpha = 0.01): contiguous significant windows form a mismatch band. Across runs at
   different vibration magnitudes each run is re-fitted alone and the log of every parameter
   is regressed on the log magnitude ('level' aspect).
3. **Explain.** Each candidate effect is a physical element added to the structure (see
   :mod:`wbv_ros.core.diagnose.effects` and the options of the catalog) and fitted with the
   passive parameters free again. A candidate is accepted when all hold: the likelihood-ratio
   statistic ``(chi2_base - chi2_cand) / kappa_s`` (kappa_s = 1 + 2 sum rho_l: the
   bin-correlation inflation of a smooth direction, Hann 1.94) gives a
   Holm-adjusted p < alpha over the candidates tried, ``Delta BIC >= 6``, and the held-out
   chi-square falls (2-fold: fit on one half of each recording's segments, score on the other,
   and back; or runs given as held out). The augmented model must then leave no significant
   band, otherwise the verdict is ``unexplained`` (partially explained). Candidates within
   ``Delta BIC < 2`` of the best are reported as not distinguishable, with the experiment that
   would separate them.

Public API::

    diagnose(model, records, *, halves=None, levels=None, band_hz=(0.5, 20), ...) -> Diagnosis
    Diagnosis.to_dict()          # the wbv_ros.diagnosis/1 document (DESIGN.md)
    LiveMonitor(model, band_hz, alpha, min_averages).update(frf) -> dict   # live node
    EFFECTS                      # effect ids

Sensor tilt, lever arm and cross-axis coupling are judged from the channels the model
predicts as zero (:mod:`wbv_ros.core.diagnose.cross`: a null test of the measured cross
spectrum, then the physics that explains it); the verdict names them when the coupled channels
are explained. Sensor latency (a whole IMU stream late) is the ``time_delay@sensor`` variant.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, cast

import numpy as np
import scipy.stats

from wbv_ros.core.diagnose.candidates import (
    Candidate,
    candidate_structures,
    Evidence,
    Extra,
    Family,
    HeldOutCheck,
    Skipped,
    Structure,
    SYNC_TOLERANCE_S,
)
from wbv_ros.core.diagnose.cross import cross_evidence
from wbv_ros.core.diagnose.locate import level_trend, scan, signature_bands
from wbv_ros.core.diagnose.objective import (
    ALPHA,
    coupled_pairs,
    Fit,
    fit_structure,
    prepare,
    Record,
    record_residual,
    score,
)
from wbv_ros.core.errors import ConfigError, FitError
from wbv_ros.core.files import json_safe
from wbv_ros.core.fit.identify import identify, IdentifyOptions
from wbv_ros.core.fit.params import default_free
from wbv_ros.core.frf import FrfData
from wbv_ros.core.models import build_model
from wbv_ros.core.models.model import BiodynamicModel

__all__ = ['ALPHA', 'BIC_ACCEPT', 'BIC_AMBIGUOUS', 'diagnose', 'Diagnosis', 'EFFECTS',
           'SCHEMA']

SCHEMA = 'wbv_ros.diagnosis/1'
EFFECTS = ('none', 'unexplained', 'muscle', 'support_compliance', 'time_delay',
           'amplitude_softening', 'cross_axis_coupling', 'sensor_offset', 'wobbling_mass')
#: Minimum BIC gain of an accepted candidate, and the gap under which two are not told apart.
BIC_ACCEPT = 6.0
BIC_AMBIGUOUS = 2.0
#: What separates two candidates that the data cannot tell apart.
_SEPARATE = {
    frozenset({'support_compliance', 'wobbling_mass'}):
        'an accelerometer on the support surface (board / cushion) under the body: a support '
        'compliance moves it, a wobbling mass does not',
    frozenset({'time_delay', 'muscle'}):
        'a relaxed / tensed muscle contrast (or EMG): a sensor delay does not change with '
        'muscle state',
    frozenset({'support_compliance', 'amplitude_softening'}):
        'runs at 3 or more vibration magnitudes with the same spectrum shape',
    frozenset({'wobbling_mass', 'amplitude_softening'}):
        'runs at 3 or more vibration magnitudes with the same spectrum shape',
    frozenset({'sensor_offset', 'wobbling_mass'}):
        'a second accelerometer on the same segment at a known distance',
    frozenset({'sensor_offset', 'support_compliance'}):
        'a second accelerometer on the same segment at a known distance',
    frozenset({'time_delay', 'sensor_offset'}):
        'a co-located reference accelerometer pair to measure channel skew',
    frozenset({'muscle', 'wobbling_mass'}):
        'a relaxed / tensed contrast with EMG at the same vibration: a muscle element '
        'changes with activation, a wobbling soft-tissue mass does not',
    frozenset({'muscle', 'support_compliance'}):
        'an accelerometer on the seat surface: a compliant support moves it, a muscle does '
        'not',
}
_DEFAULT_SEPARATE = 'a repeat with a second sensor on the affected segment'
#: Variant pairs whose elements share their low-frequency form and are told apart by a
#: larger BIC gap: a Hill muscle's and a delayed reflex's joint impedances agree to second
#: order in s (stiffness, damping, a negative inertia) and part only at w T ~ 1.
_PAIR_MARGIN = {frozenset({'muscle@hill', 'time_delay@reflex'}): 10.0}
_SEPARATE_VARIANTS = {
    frozenset({'muscle@hill', 'time_delay@reflex'}):
        'a platform step or impulse (a reflex torque and its EMG start only after the loop '
        'latency, a muscle\'s visco-elastic force at once), or excitation up to ~1/(2 T) where '
        'the two joint impedances part',
}


def _margin(a: Candidate, b: Candidate) -> float:
    """BIC gap under which two candidates are not told apart."""
    return _PAIR_MARGIN.get(frozenset({a.evidence.variant or '', b.evidence.variant or ''}),
                            BIC_AMBIGUOUS)


def _prefer(accepted: list[Candidate]) -> None:
    """
    Put a Hill muscle before a reflex delay within their margin when the latency is not resolved.

    A time delay is named only when its latency stands 3 standard errors off zero; otherwise
    the same joint impedance is the muscle's, and the words say both fit.
    """
    if len(accepted) < 2 or accepted[0].evidence.variant != 'time_delay@reflex':
        return
    lat = accepted[0].params.get('reflex_delay_s', {})
    se = lat.get('se')
    if se is not None and math.isfinite(se) and lat['value'] > 3.0 * se:
        return
    for k, c in enumerate(accepted[1:], start=1):
        if c.evidence.variant == 'muscle@hill' and _bic(accepted[0]) - _bic(c) < _margin(
                accepted[0], c):
            accepted.insert(0, accepted.pop(k))
            return


#: Parameter names of the base structure's nuisances (clock sync, resampling margin).
_NUISANCE_PREFIXES = ('sync_', 'resample_')


# ---------------------------------------------------------------------------------- result
@dataclass
class Diagnosis:
    """
    Outcome of :func:`diagnose`.

    Attributes
    ----------
    model : str
        Model name.
    effect : str
        Verdict effect id (``EFFECTS``).
    summary : str
        Plain words for an engineer.
    mismatches : list of dict
        Located mismatches (``output``, ``input``, ``band_hz`` [Hz], ``aspect``, ``score``
        in standard deviations; plus ``recording`` and the mean log ratio / phase).
    candidates : list of dict
        ``effect``, ``accepted``, ``params`` (value, se, unit), ``evidence``.
    fit : dict
        ``metric`` ('chi2_per_residual'), ``before`` (re-fitted nominal), ``after``
        (augmented), ``heldout_before``, ``heldout_after`` (None without held-out data),
        ``nominal`` (catalog values, before the re-fit).
    base_model, final_model : BiodynamicModel
        Re-fitted nominal structure and the accepted augmented model (the base when none).
    records : list of FrfData
        Recordings diagnosed.
    levels : list of float or None
        Vibration magnitudes of the records [m/s^2 rms].
    final_models_by_level : dict
        The final model at each record's level (one entry when no level dependence).
    notes : list of str
        What the diagnosis did on the way (re-fit, tests, channels).
    candidate_list : list of Candidate
        The typed candidates behind ``candidates`` (same order).
    """

    model: str
    effect: str
    summary: str
    mismatches: list[dict[str, Any]]
    candidates: list[dict[str, Any]]
    fit: dict[str, Any]
    base_model: BiodynamicModel | None = None
    final_model: BiodynamicModel | None = None
    records: list[FrfData] = field(default_factory=list)
    levels: list[float] | None = None
    final_models_by_level: dict[Any, BiodynamicModel] = field(
        default_factory=dict, repr=False)
    notes: list[str] = field(default_factory=list)
    candidate_list: list[Candidate] = field(default_factory=list, repr=False)

    def to_dict(self) -> dict[str, Any]:
        """Return the ``wbv_ros.diagnosis/1`` document (JSON types; inf/NaN as None)."""
        return cast('dict[str, Any]', json_safe({
            'schema': SCHEMA, 'model': self.model,
            'verdict': {'effect': self.effect, 'summary': self.summary},
            'mismatches': self.mismatches, 'candidates': self.candidates, 'fit': self.fit,
            'notes': self.notes,
        }))


# ---------------------------------------------------------------------------------- diagnose
@dataclass
class _Context:
    """What every step of one diagnosis shares: the records, the channels, the base fit."""

    band: tuple[float, float]
    data: list[FrfData]
    levels: list[float | None]
    pairs: list[tuple[str, str]]
    recs: list[Record]
    nominal: BiodynamicModel            # the structure as given (before the re-fit)
    template: BiodynamicModel           # re-fitted
    passive: list[str]
    fam: Family
    base_struct: Structure
    base: Fit
    start: dict[str, float]
    nominal_start: dict[str, float]
    nominal_chi2: float
    halves: Sequence[tuple[FrfData, FrfData]] | None
    heldout: Sequence[FrfData] | None
    min_coherence: float
    alpha: float
    refit: bool
    resampled: bool
    notes: list[str]

    @property
    def kappa(self) -> float:
        """Largest bin-correlation factor of the records."""
        return max(r.kappa for r in self.recs)

    @property
    def kappa_lr(self) -> float:
        """Bin-correlation inflation of the likelihood-ratio statistic (smooth direction)."""
        return max(r.kappa_smooth for r in self.recs)


@dataclass
class _Located:
    """Step 2: the mismatch map of the base fit."""

    mismatches: list[dict[str, Any]]
    glob_z: float
    level_info: dict[str, Any] | None
    cross_mm: list[dict[str, Any]]
    cross_cands: list[Candidate]
    scan_stats: dict[str, float] = field(default_factory=dict)


def diagnose(model: str | BiodynamicModel, records: FrfData | Sequence[FrfData], *,
             halves: Sequence[tuple[FrfData, FrfData]] | None = None,
             heldout: Sequence[FrfData] | None = None,
             levels: Sequence[float] | None = None, band_hz: Sequence[float] = (0.5, 20.0),
             effects: Sequence[str] | None = None, refit: bool = True,
             min_coherence: float = 0.3, alpha: float = ALPHA,
             mass_kg: float | None = None, height_m: float | None = None,
             posture: str | None = None, seed: int = 0, resampled: bool = False,
             progress: Callable[[int, int], None] | None = None) -> Diagnosis:
    """
    Diagnose what a (re-fitted) model structure misses in recordings.

    Parameters
    ----------
    model : str or BiodynamicModel
        Catalog name (built for ``mass_kg``/``height_m``/``posture``) or a model (file).
    records : FrfData or sequence of FrfData
        Recordings (e.g. runs at different vibration magnitudes); fitted jointly.
    halves : sequence of (FrfData, FrfData), optional
        Two disjoint halves of each record (same order): the 2-fold held-out check
        (:func:`~wbv_ros.core.frf.frf_with_halves`).
    heldout : sequence of FrfData, optional
        Recordings not used in the fit (their ``levels`` are then not known: only for
        level-independent structures). Used when ``halves`` is None.
    levels : sequence of float, optional
        Vibration magnitude of each record [m/s^2 rms], for the level aspect and
        ``amplitude_softening``.
    band_hz : (lo, hi)
        Band [Hz].
    effects : sequence of str, optional
        Candidate effects to try (default all that apply).
    refit : bool
        Re-fit the structure's own parameters first (default; False diagnoses the model as
        given).
    min_coherence : float
        Bins below this coherence are not used.
    alpha : float
        Family-wise error rate of the band scan and of the candidate tests.
    mass_kg, height_m : float, optional
        Subject body mass [kg] and stature [m] of a catalog model given by name.
    posture : str, optional
        Seated posture of a catalog model given by name.
    seed : int
        Seed of the identification's multi-start.
    resampled : bool
        The spectra come from streams resampled onto a common grid (bags: the aligner's
        cubic interpolation at each stream's own clock): its bias bound is an equivalence
        margin of the mismatch scan
        (:func:`~wbv_ros.core.diagnose.objective.interpolation_margin`).
    progress : callable, optional
        Called as ``progress(done, total)`` around each candidate fit (a progress bar).

    Returns
    -------
    Diagnosis

    Raises
    ------
    FitError
        The recordings cannot support a diagnosis (no common channel, too short).
    ConfigError
        Bad arguments (lengths of ``levels`` / ``halves``, unknown effect).
    """
    band, data = _check_arguments(records, halves, levels, band_hz, effects)
    nominal = model if isinstance(model, BiodynamicModel) else build_model(
        model, mass_kg, height_m, posture)
    ctx = _set_up(nominal, data, levels, band, halves, heldout, refit, min_coherence, alpha,
                  seed, resampled)
    located = _locate(ctx)
    tried, fits = _try_candidates(ctx, effects, progress)
    accepted, ho_base = _check_heldout(ctx, tried, fits)
    return _decide(ctx, located, tried, fits, accepted, ho_base, levels)


def _check_arguments(records: FrfData | Sequence[FrfData],
                     halves: Sequence[tuple[FrfData, FrfData]] | None,
                     levels: Sequence[float] | None, band_hz: Sequence[float],
                     effects: Sequence[str] | None) -> tuple[tuple[float, float], list[FrfData]]:
    """Return the band and the records, after checking the arguments against each other."""
    band = (float(band_hz[0]), float(band_hz[1]))
    if not 0.0 <= band[0] < band[1]:
        raise ConfigError(f'band_hz={list(band)} must be lo < hi')
    recs_in = [records] if isinstance(records, FrfData) else list(records)
    if not recs_in:
        raise FitError('no recordings to diagnose')
    if levels is not None and len(levels) != len(recs_in):
        raise ConfigError(f'{len(levels)} levels for {len(recs_in)} recordings')
    if halves is not None and len(halves) != len(recs_in):
        raise ConfigError(f'{len(halves)} halves for {len(recs_in)} recordings')
    if effects is not None:
        bad = [e for e in effects if e not in EFFECTS]
        if bad:
            raise ConfigError(f'unknown effect {bad[0]!r}; effects: {list(EFFECTS[2:])}')
    return band, recs_in


def _channels(template: BiodynamicModel, data: Sequence[FrfData], band: tuple[float, float],
              min_coherence: float) -> list[tuple[str, str]]:
    """List the channels the model couples, coherent in some record and present in every one."""
    pairs: list[tuple[str, str]] = []
    for rec in data:
        inside, _ = coupled_pairs(template, rec, band, min_coherence)
        pairs += [p for p in inside if p not in pairs]
    if not pairs:
        raise FitError(f'no channel of the recordings is coupled in {template.family} with '
                       f'coherence >= {min_coherence:g}')
    for rec in data:
        pairs = [p for p in pairs if p[0] in rec.output_labels and p[1] in rec.input_labels]
    return pairs


def _set_up(nominal: BiodynamicModel, data: list[FrfData], levels: Sequence[float] | None,
            band: tuple[float, float], halves: Sequence[tuple[FrfData, FrfData]] | None,
            heldout: Sequence[FrfData] | None, refit: bool, min_coherence: float,
            alpha: float, seed: int, resampled: bool) -> _Context:
    """Step 1: the records prepared, the nominal structure re-fitted, the base fit."""
    lv: list[float | None] = list(levels) if levels is not None else [None] * len(data)
    notes: list[str] = []
    pairs = _channels(nominal, data, band, min_coherence)
    recs = [prepare(d, lev, pairs, band, min_coherence, resampled) for d, lev in zip(data, lv)]
    as_given = Structure('none', 'nominal', (), lambda v, lev: nominal)
    nominal_chi2 = score(as_given, recs, {}) / max(sum(r.n for r in recs), 1)
    template = nominal
    passive: list[str] = []
    if refit:
        template, passive = _refit_nominal(nominal, data, recs, band, pairs, min_coherence,
                                           seed, notes)
        # log-parametrised re-fits: signed entries (off-diagonal joint matrices) stay fixed
        passive = [n for n in passive if template.params[n].value > 0]
    fam = Family(template)
    base_struct = _base_structure(fam, passive, pairs, resampled)
    start = {k: template.params[k].value for k in passive}
    base = fit_structure(base_struct, recs, passive, start, template) if passive else Fit(
        base_struct, (), np.zeros(0, bool), np.zeros(0), {}, score(base_struct, recs, {}),
        sum(r.n for r in recs), {}, [record_residual(template, r) for r in recs])
    nominal_start = {k: nominal.params[k].value for k in passive if k in nominal.params}
    if len(nominal_start) != len(passive):
        nominal_start = {}
    return _Context(band, data, lv, pairs, recs, nominal, template, passive, fam, base_struct,
                    base, {k: base.values[k] for k in passive}, nominal_start, nominal_chi2,
                    halves, heldout, min_coherence, alpha, refit, resampled, notes)


def _base_structure(fam: Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]],
                    resampled: bool) -> Structure:
    """Build the re-fitted nominal structure (with the clock and resampling nuisances of bags)."""
    plain = Structure('none', 'nominal (re-fitted)', (),
                      lambda v, lev: fam.build({k: v[k] for k in passive}))
    if not resampled:
        return plain
    # separate sensor clocks: the base may shift each body stream within the clock-sync
    # tolerance (a nuisance), so that a within-tolerance offset is never 'physics'
    # and scale |H| within the aligner's interpolation margin (the grid resampling of
    # each stream at its own clock phase)
    segs = sorted({o.split('.')[0] for o, _ in pairs})
    lat = {f'sync_{g}_s': g for g in segs}
    shp = {f'resample_{g}': g for g in segs}
    return Structure(
        'none', 'nominal (re-fitted, clock-sync and resampling tolerance)',
        tuple(Extra(k, 's', -SYNC_TOLERANCE_S, SYNC_TOLERANCE_S, False,
                    f'{g} stream offset within the clock-sync tolerance')
              for k, g in lat.items())
        + tuple(Extra(k, '1', -1.0, 1.0, False,
                      f'{g} |H| within the resampling margin') for k, g in shp.items()),
        plain.build, [{**{k: 0.0 for k in lat}, **{k: 0.0 for k in shp}}],
        latency=lat, shape=shp)


def _locate(ctx: _Context) -> _Located:
    """Step 2: mismatch bands, global adequacy, level trend and the zero-predicted channels."""
    base, recs = ctx.base, ctx.recs
    scan_stats: dict[str, float] = {}
    mismatches = scan(base, recs, ctx.alpha, scan_stats)
    kappa = ctx.kappa
    nu = min(r.nu for r in recs)
    var_z2 = 2.0 if not math.isfinite(nu) else (2.0 * nu - 2.0) / (nu - 4.0)   # t law
    glob_z = (base.chi2 - (base.n - base.n_params)) / math.sqrt(var_z2 * base.n * kappa)
    level_mm, level_info = level_trend(ctx.base_struct, recs, ctx.passive, ctx.start,
                                       ctx.template, ctx.alpha) \
        if sum(x is not None for x in ctx.levels) >= 3 and len(recs) >= 3 else ([], None)
    mismatches += level_mm
    cross_mm, cross_cands, cross_notes = cross_evidence(
        ctx.nominal, ctx.data, ctx.band, ctx.alpha, kappa,
        ctx.fam.build({k: base.values[k] for k in ctx.passive}), ctx.min_coherence,
        ctx.halves)
    ctx.notes += cross_notes
    return _Located(mismatches, glob_z, level_info, cross_mm, cross_cands, scan_stats)


def _try_candidates(ctx: _Context, effects: Sequence[str] | None,
                    progress: Callable[[int, int], None] | None
                    ) -> tuple[list[Candidate | Skipped], dict[str, Fit]]:
    """Step 3: fit every candidate structure, test it against the base (Holm, floors)."""
    # a stream latency needs separately clocked streams (resampled bags)
    structs, skipped = candidate_structures(ctx.fam, ctx.passive, ctx.pairs, ctx.levels,
                                            ctx.resampled)
    if effects is not None:
        structs = [s for s in structs if s.effect in effects]
    structs = [_nested(s, ctx) for s in structs]
    # the same candidates on the nominal values of the parameters the re-fit does not free:
    # a poor base fit has pushed them to absorb part of the effect
    nominal_structs: dict[str, Structure] = {}
    if ctx.refit and ctx.base.chi2_red > 2.0 and ctx.nominal_start:
        nominal_structs = {s.label: _nested(s, ctx) for s in candidate_structures(
            Family(ctx.nominal), ctx.passive, ctx.pairs, ctx.levels, ctx.resampled)[0]}
    cands: list[Candidate] = []
    fits: dict[str, Fit] = {}
    for n_done, st in enumerate(structs):
        if progress is not None:
            progress(n_done, len(structs))
        try:
            fc = _fit_candidate(ctx, st, nominal_structs.get(st.label))
        except FitError as err:
            cands.append(Candidate(st.effect, False, {},
                                   Evidence(variant=st.label, error=str(err))))
            continue
        fits[st.label] = fc
        cands.append(_test_candidate(ctx, st, fc))
    if progress is not None:
        progress(len(structs), len(structs))
    _holm(cands)
    _apply_floors(cands, structs, ctx.alpha)
    return [*cands, *skipped], fits


def _nested(st: Structure, ctx: _Context) -> Structure:
    """
    Give a candidate the base structure's nuisance parameters (clock sync, resampling).

    The likelihood-ratio test needs the candidate to nest the base: without the base's
    nuisances the candidate can fit worse than the base although its element explains a real
    deviation (the statistic clipped at 0). A stream latency of its own replaces the base's
    sync offset of that stream. Starts from the base's nuisance values.
    """
    nb = ctx.base_struct
    if not nb.latency and not nb.shape:
        return st
    own_lat = set(st.latency.values())
    lat = {k: g for k, g in nb.latency.items() if g not in own_lat}
    shp = {k: g for k, g in nb.shape.items() if k not in st.shape}
    names = set(lat) | set(shp)
    extras = st.extras + tuple(e for e in nb.extras if e.name in names)
    nuis = {k: ctx.base.values.get(k, 0.0) for k in names}
    # an own stream latency starts at the base's sync offset of that stream (nested start)
    sync = {k: ctx.base.values.get(n, 0.0) for k, g in st.latency.items()
            for n, h in nb.latency.items() if h == g}
    starts = [{**nuis, **x, **{k: v for k, v in sync.items() if x.get(k, 0.0) == 0.0}}
              for x in st.starts]
    return dataclasses.replace(st, extras=extras, starts=starts,
                               latency={**st.latency, **lat}, shape={**st.shape, **shp})


def _fit_candidate(ctx: _Context, st: Structure, on_nominal: Structure | None) -> Fit:
    """Fit a candidate from the base values (and from the nominal ones after a poor base)."""
    fc = fit_structure(st, ctx.recs, ctx.passive, ctx.start, ctx.template)
    if ctx.base.chi2_red > 2.0 and ctx.nominal_start:
        # a poor base fit distorts the passive values: also start from the nominal
        alt = fit_structure(st, ctx.recs, ctx.passive, ctx.nominal_start, ctx.template)
        if alt.chi2 < fc.chi2:
            fc = alt
        if on_nominal is not None:
            alt = fit_structure(on_nominal, ctx.recs, ctx.passive, ctx.nominal_start,
                                ctx.nominal)
            if alt.chi2 < fc.chi2:
                fc = alt
    return fc


def _estimates(fc: Fit, st: Structure) -> dict[str, dict[str, Any]]:
    """Return the added parameters of a fitted candidate as the document writes them."""
    return {e.name: {'value': fc.values[e.name], 'se': fc.se[e.name], 'unit': e.unit,
                     'description': e.description} for e in _own_extras(st)}


def _own_extras(st: Structure) -> list[Extra]:
    """Return the parameters a candidate's element adds (without the base's nuisances)."""
    return [e for e in st.extras if not e.name.startswith(_NUISANCE_PREFIXES)]


def _test_candidate(ctx: _Context, st: Structure, fc: Fit) -> Candidate:
    """Likelihood-ratio test and information criteria of a candidate against the base."""
    q = len(_own_extras(st))
    scale = max(1.0, fc.chi2_red)
    # a candidate changes the model smoothly over the bins: the statistic's inflation by the
    # Welch bin correlation is that of a smooth direction (kappa_smooth), not kappa
    lr = max(ctx.base.chi2 - fc.chi2, 0.0) / (ctx.kappa_lr * scale)
    n_eff = ctx.base.n / ctx.kappa
    return Candidate(st.effect, False, _estimates(fc, st), Evidence(
        variant=st.label, what=st.what, n_params=q, lrt_statistic=lr,
        p_value=float(scipy.stats.chi2.sf(lr, q)), delta_aic=lr - 2.0 * q,
        delta_bic=lr - q * math.log(max(n_eff, 2.0)), chi2_per_residual=fc.chi2_red))


def _holm(cands: Sequence[Candidate]) -> None:
    """Holm-adjusted p over the candidates tried (``p_holm``)."""
    def p_of(c: Candidate) -> float:
        return 1.0 if c.evidence.p_value is None else c.evidence.p_value

    order = sorted(range(len(cands)), key=lambda k: p_of(cands[k]))
    m = len(order)
    running = 0.0
    for rank, k in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p_of(cands[k])))
        cands[k].evidence.p_holm = running


def _apply_floors(cands: Sequence[Candidate], structs: Sequence[Structure],
                  alpha: float) -> None:
    """Reject a candidate whose every parameter lies within the set-up tolerance."""
    floors = {st.label: {e.name: e.floor for e in st.extras if e.floor > 0} for st in structs}
    for c in cands:
        ev = c.evidence
        fl = floors.get(ev.variant or '', {})
        if fl and ev.p_holm is not None and ev.p_holm < alpha and all(
                abs(c.params[k]['value']) < v for k, v in fl.items()):
            ev.p_holm_before_floor = ev.p_holm
            ev.p_holm = 1.0
            ev.below_floor = fl


def _significant(cands: Sequence[Candidate | Skipped], alpha: float) -> list[Candidate]:
    """
    Select the tested candidates below alpha (Holm) with Delta BIC >= BIC_ACCEPT, best first.

    The others are told why not.
    """
    tested = [c for c in cands if isinstance(c, Candidate) and c.tested]
    prelim = [c for c in tested if _p_holm(c) < alpha
              and (c.evidence.delta_bic if c.evidence.delta_bic is not None else -1.0)
              >= BIC_ACCEPT]
    prelim.sort(key=lambda c: -(c.evidence.delta_bic or 0.0))
    for c in tested:
        if c in prelim:
            continue
        ev = c.evidence
        assert ev.p_holm is not None
        ev.rejected_because = (
            f'every parameter within the set-up tolerance {ev.below_floor}'
            if ev.below_floor is not None else 'not significant after Holm correction'
            if ev.p_holm >= alpha else f'Delta BIC below {BIC_ACCEPT:g}')
    return prelim


def _check_heldout(ctx: _Context, cands: Sequence[Candidate | Skipped], fits: Mapping[str, Fit]
                   ) -> tuple[list[Candidate], tuple[float, int] | None]:
    """Step 3b: the significant candidates that also improve held-out data (accepted)."""
    prelim = _significant(cands, ctx.alpha)
    ho_base = None
    if prelim and (ctx.halves is not None or ctx.heldout):
        ho_base = _heldout(ctx, ctx.base_struct, ctx.start)
    accepted: list[Candidate] = []
    n_checked = 0
    for c in prelim:
        ev = c.evidence
        assert ev.delta_bic is not None
        if accepted and ev.delta_bic < _bic(accepted[0]) - _margin(accepted[0], c):
            ev.rejected_because = (
                f'explains less than {accepted[0].effect} (Delta BIC '
                f'{ev.delta_bic:.1f} vs {_bic(accepted[0]):.1f})')
            continue
        if n_checked >= 3:
            ev.rejected_because = 'not checked on held-out data (3 already)'
            continue
        fc = fits[ev.variant or '']
        ev.heldout_checked = True
        if ho_base is not None:
            n_checked += 1
            ho = _heldout(ctx, fc.structure, {**ctx.start, **fc.values})
            ev.heldout = HeldOutCheck(ho_base[0] / ho_base[1], ho[0] / ho[1], ho[1])
            if not ho[0] < ho_base[0]:
                ev.rejected_because = 'no improvement on held-out data'
                continue
        accepted.append(c)
    _prefer(accepted)
    for c in accepted:
        c.accepted = True
    return accepted, ho_base


def _p_holm(c: Candidate) -> float:
    """Holm-adjusted p of a candidate (1 when not tested)."""
    return 1.0 if c.evidence.p_holm is None else c.evidence.p_holm


def _bic(c: Candidate) -> float:
    """Delta BIC of a tested candidate."""
    assert c.evidence.delta_bic is not None
    return c.evidence.delta_bic


def _decide(ctx: _Context, located: _Located, tried: Sequence[Candidate | Skipped],
            fits: dict[str, Fit], accepted: list[Candidate],
            ho_base: tuple[float, int] | None, levels: Sequence[float] | None) -> Diagnosis:
    """Step 4: the verdict, its words, the final model; the document's lists built here."""
    best = accepted[0] if accepted else None
    best_fit = fits[best.evidence.variant or ''] if best else ctx.base
    post_mm: list[dict[str, Any]] = []
    if best is not None:
        best_fit, post_mm = _remaining(ctx, best, best_fit, fits)
    verdict = _verdict(ctx, located, accepted, best, best_fit, post_mm)
    fit = _fit_summary(ctx, located, verdict, ho_base, tried)
    summary = _summary(ctx.template, verdict.effect, verdict.best, verdict.ambiguous,
                       verdict.mismatches, fit, located.level_info, post_mm,
                       verdict.cross_best)
    if verdict.coupled_too:
        summary = (f'The channels {ctx.template.family} couples deviate beyond what a re-fit '
                   'or a library element explains, and a channel it predicts as zero '
                   'responds: ' + _lower_first(summary.split('. ', 1)[-1].lstrip())
                   + ' The same coupling changes the direct channels (the model structure '
                   'lacks the coupled fore-aft and vertical motion).')
    final_fit = verdict.final_fit
    final_models = {}
    for rec in ctx.recs:
        if rec.level not in final_models:
            final_models[rec.level] = final_fit.structure.build(final_fit.values, rec.level)
    base_model = ctx.fam.build({k: ctx.base.values[k] for k in ctx.passive})
    cands = [c for c in tried if isinstance(c, Candidate)] + located.cross_cands + [
        s.candidate() for s in tried if isinstance(s, Skipped)]
    # the named candidate first, then the other accepted ones (not distinguishable), by BIC
    cands.sort(key=lambda c: (not c.accepted, c is not verdict.best,
                              -(c.evidence.delta_bic or -1e9)))
    if verdict.ambiguous:
        assert verdict.best is not None
        ctx.notes.append('not distinguishable with these data: ' + ', '.join(
            c.effect for c in [verdict.best] + verdict.ambiguous))
    return Diagnosis(ctx.template.name, verdict.effect, summary, verdict.mismatches,
                     [c.to_dict() for c in cands], fit, base_model,
                     final_models[ctx.recs[0].level], list(ctx.data),
                     None if levels is None else [float(x) for x in levels], final_models,
                     ctx.notes, cands)


def _remaining(ctx: _Context, best: Candidate, best_fit: Fit, fits: dict[str, Fit]
               ) -> tuple[Fit, list[dict[str, Any]]]:
    """Return the best candidate's remaining mismatch bands (after a wider re-fit if it helps)."""
    post_mm = scan(best_fit, ctx.recs, ctx.alpha)
    if post_mm and ctx.refit:
        # the base re-fit was distorted by the effect itself (few parameters came out
        # determined): the named element with every passive parameter free again
        wide = _wide_refit(best_fit.structure.label, ctx.nominal, ctx.pairs, ctx.levels,
                           ctx.recs, {**best_fit.values}, ctx.passive, ctx)
        if wide is not None and wide.chi2 < best_fit.chi2:
            post_wide = scan(wide, ctx.recs, ctx.alpha)
            if len(post_wide) < len(post_mm):
                best_fit, post_mm = wide, post_wide
                fits[best.evidence.variant or ''] = wide
                best.params = _estimates(wide, wide.structure)
                best.evidence.passive_refit = 'all default free parameters'
    best.evidence.remaining_mismatches = len(post_mm)
    return best_fit, post_mm


@dataclass
class _Verdict:
    """The decision: effect, the candidate that names it, and what it leaves."""

    effect: str
    best: Candidate | None
    final_fit: Fit
    ambiguous: list[Candidate]
    mismatches: list[dict[str, Any]]
    cross_best: Candidate | None
    coupled_too: bool


def _verdict(ctx: _Context, located: _Located, accepted: list[Candidate],
             best: Candidate | None, best_fit: Fit, post_mm: list[dict[str, Any]]
             ) -> _Verdict:
    """Name the effect from the accepted candidates, the bands and the cross channels."""
    mismatches = located.mismatches
    ambiguous = [c for c in accepted[1:] if c.effect != best.effect
                 and _bic(best) - _bic(c) < _margin(best, c)] if best else []
    if best is not None and not post_mm:
        effect = best.effect
        if not mismatches:
            mismatches = signature_bands(ctx.base, best_fit, ctx.recs)
    elif best is not None:
        effect = 'unexplained'
        best.accepted = False
        best.evidence.rejected_because = 'leaves significant mismatch bands'
        for c in accepted:
            c.accepted = False
        ambiguous = []
    elif mismatches or located.glob_z > 4.0:
        effect = 'unexplained'
    else:
        effect = 'none'
    cross_best = next((c for c in located.cross_cands if c.accepted), None)
    coupled_too = False
    if effect == 'none' and cross_best is not None:
        effect = cross_best.effect
    elif effect == 'unexplained' and cross_best is not None and \
            cross_best.evidence.explained_by == 'own dynamics':
        # a coupling with its own dynamics (asymmetric contact) also changes the direct
        # channels: the cross channel names it, the coupled channels cannot be re-fitted
        effect = 'cross_axis_coupling'
        coupled_too = True
        best = None
        best_fit = ctx.base
        ambiguous = []
    final_fit = best_fit if effect not in ('none', 'unexplained') else ctx.base
    return _Verdict(effect, best, final_fit, ambiguous, mismatches + located.cross_mm,
                    cross_best, coupled_too)


def _fit_summary(ctx: _Context, located: _Located, verdict: _Verdict,
                 ho_base: tuple[float, int] | None,
                 tried: Sequence[Candidate | Skipped] = ()) -> dict[str, Any]:
    """Return the document's ``fit``: chi2/residual before and after, held out, nominal."""
    best = verdict.best
    ho_after = None
    ho_before = None if ho_base is None else ho_base[0] / ho_base[1]
    if best is not None and best.evidence.heldout is not None:
        ho_after = best.evidence.heldout.chi2_per_residual_after if \
            verdict.effect == best.effect else ho_before
    fit = {'metric': 'chi2_per_residual', 'before': ctx.base.chi2_red,
           'after': verdict.final_fit.chi2_red, 'heldout_before': ho_before,
           'heldout_after': ho_after if ho_before is not None else None,
           'nominal': ctx.nominal_chi2, 'global_adequacy_z': located.glob_z,
           'n_residuals': ctx.base.n}
    if ho_before is not None and ho_after is None:
        fit['heldout_after'] = ho_before
    fit['detection'] = _detection(ctx, located, tried)
    return fit


def _detection(ctx: _Context, located: _Located, tried: Sequence[Candidate | Skipped]
               ) -> dict[str, Any]:
    """
    Return the margins of the detection decision (the document's ``fit.detection``).

    The band scan's largest score against its Bonferroni threshold, and the strongest
    coupled-channel candidate's Holm-adjusted likelihood-ratio p and Delta BIC against the
    acceptance levels: on a clean recording they say how far from a false alarm it was.
    """
    tested = [c for c in tried if isinstance(c, Candidate) and c.tested
              and c.evidence.p_holm is not None]
    top = min(tested, key=lambda c: _p_holm(c), default=None)
    st = located.scan_stats
    return {
        'scan_max_z': st.get('max_z'), 'scan_threshold': st.get('threshold'),
        'lrt_best': None if top is None else top.evidence.variant,
        'lrt_statistic': None if top is None else top.evidence.lrt_statistic,
        'lrt_n_params': None if top is None else top.evidence.n_params,
        'lrt_p_holm': None if top is None else top.evidence.p_holm,
        # a candidate rejected only because its every parameter lies within the set-up
        # tolerance: its p before that floor is the statistic's own margin
        'lrt_p_holm_before_floor': min(
            (c.evidence.p_holm_before_floor for c in tested
             if c.evidence.p_holm_before_floor is not None), default=None),
        'lrt_delta_bic': None if top is None else top.evidence.delta_bic,
        'alpha': ctx.alpha, 'bic_accept': BIC_ACCEPT,
        'noise_scale': ctx.base.chi2_red}


def _wide_refit(label: str, nominal: BiodynamicModel, pairs: Sequence[tuple[str, str]],
                lv: Sequence[float | None], recs: Sequence[Record], start: Mapping[str, float],
                passive: Sequence[str], ctx: _Context | None = None) -> Fit | None:
    """
    Fit a candidate (by label) on the nominal structure, every default free passive re-fitted.

    None when that adds nothing or fails.
    """
    wide = [n for n in default_free(nominal) if nominal.params[n].value > 0]
    if not set(wide) - set(passive):
        return None
    structs = {st.label: st for st in candidate_structures(Family(nominal), wide, pairs, lv)[0]}
    st = structs.get(label)
    if st is None:
        return None
    if ctx is not None:
        st = _nested(st, ctx)
    vals = {k: nominal.params[k].value for k in wide}
    vals.update({e.name: start[e.name] for e in st.extras if e.name in start})
    try:
        return fit_structure(dataclasses.replace(st, starts=[{}]), recs, wide, vals, nominal,
                             max_nfev=100)
    except FitError:
        return None


def _refit_nominal(template: BiodynamicModel, data: Sequence[FrfData], recs: Sequence[Record],
                   band: tuple[float, float], pairs: Sequence[tuple[str, str]],
                   min_coherence: float, seed: int, notes: list[str]
                   ) -> tuple[BiodynamicModel, list[str]]:
    """
    Re-fit the structure's own parameters.

    Return the re-fitted template and the parameters the data determine (the passive set
    every candidate re-fits).

    :func:`identify` first; when it gives up (e.g. a delay the structure cannot follow makes
    every standard error huge), a plain fit of the default free parameters on the diagnosis
    residual, keeping those with a relative standard error below 0.5.
    """
    try:
        idr = identify(template, list(data), IdentifyOptions(
            band_hz=band, channels=list(pairs), min_coherence=min_coherence, seed=seed,
            starts=1))
        passive = [n for n in idr.free if n not in idr.undetermined]
        out = dataclasses.replace(idr.model, name=template.name)
        notes.append(f'nominal structure re-fitted by identify: {len(passive)} of '
                     f'{len(idr.free)} parameters determined ({", ".join(passive)})')
        return out, passive
    except FitError as err:
        notes.append(f'identify gave up ({err}); re-fitted on the diagnosis residual')
    fam = Family(template)
    free = [n for n in default_free(template) if template.params[n].value > 0]
    for _ in range(2):
        def nominal_build(v: Mapping[str, float], lev: float | None,
                          fr: tuple[str, ...] = tuple(free)) -> BiodynamicModel:
            return fam.build({k: v[k] for k in fr})

        st = Structure('none', 'nominal', (), nominal_build)
        f = fit_structure(st, recs, free, {k: template.params[k].value for k in free}, template)
        kappa = max(r.kappa for r in recs)
        scale = math.sqrt(kappa * max(1.0, f.chi2_red))
        keep = [n for n in free if f.se[n] / scale * math.sqrt(kappa) / f.values[n] < 0.5]
        if len(keep) == len(free) or not keep:
            break
        free = keep
    out = fam.build({k: f.values[k] for k in free})
    notes.append(f'{len(free)} parameters re-fitted ({", ".join(free)})')
    return out, free


def _heldout(ctx: _Context, st: Structure, start: Mapping[str, float]) -> tuple[float, int]:
    """Held-out chi-square and residual count (2-fold over halves, or on held-out runs)."""
    passive, template, recs, halves = ctx.passive, ctx.template, ctx.recs, ctx.halves
    pairs, band, min_coherence, lv = ctx.pairs, ctx.band, ctx.min_coherence, ctx.levels
    if halves is not None:
        rs = bool(recs and recs[0].margin is not None and np.any(recs[0].margin))
        a = [prepare(h[0], lev, pairs, band, min_coherence, rs) for h, lev in zip(halves, lv)]
        b = [prepare(h[1], lev, pairs, band, min_coherence, rs) for h, lev in zip(halves, lv)]
        chi2, n = 0.0, 0
        for train, test in ((a, b), (b, a)):
            names = list(passive) + [e.name for e in st.extras]
            f = fit_structure(dataclasses.replace(st, starts=[{}]), train, passive,
                              {k: start[k] for k in names if k in start}, template, max_nfev=60)
            chi2 += score(st, test, f.values)
            n += sum(r.n for r in test)
        return chi2, n
    heldout = ctx.heldout
    assert heldout is not None
    rs = bool(recs and recs[0].margin is not None and np.any(recs[0].margin))
    test = [prepare(h, None, pairs, band, min_coherence, rs) for h in heldout]
    return score(st, test, dict(start)), sum(r.n for r in test)


# ---------------------------------------------------------------------------------- words
def _lower_first(text: str) -> str:
    return text[:1].lower() + text[1:]


def _fmt(v: float, se: float | None, unit: str) -> str:
    unit = '' if unit == '1' else ' ' + unit
    if se is None or not math.isfinite(se):
        return f'{v:.3g}{unit}'
    return f'{v:.3g} ± {se:.2g}{unit}'


def _summary(template: BiodynamicModel, effect: str, best: Candidate | None,
             ambiguous: Sequence[Candidate], mismatches: Sequence[dict[str, Any]],
             fit: Mapping[str, Any], level_info: Mapping[str, Any] | None,
             post_mm: Sequence[dict[str, Any]], cross: Candidate | None = None) -> str:
    """Word the verdict: the main finding, then the channel the model predicts as zero."""
    text = _summary_main(template, effect, best, ambiguous, mismatches, fit, post_mm)
    if cross is None:
        return text
    ev = cross.evidence
    kind = ev.explained_by
    fits = ev.fits or []
    lead = (f' The {ev.output} channel responds to {ev.input} although '
            f'{template.family} predicts it as zero (null test z = {ev.null_z:.1f})')
    if kind == 'tilt':
        p = cross.params['tilt_deg']
        text += (f'{lead}: its ratio to {fits[0]["reference"]} is a real constant, '
                 f"i.e. the sensor is tilted by {_fmt(p['value'], p['se'], 'deg')} "
                 '(re-mount it or rotate the data).')
    elif kind == 'lever_arm':
        p = cross.params['lever_arm_m']
        text += (f"{lead}: it follows the model's pitch acceleration of the segment, i.e. "
                 f"the sensor sits {_fmt(100 * p['value'], 100 * (p['se'] or 0), 'cm')} "
                 'above the segment point and the rotation leaks into the fore-aft axis.')
    elif kind == 'incline':
        p = cross.params['incline_deg']
        ref = next(x['reference'] for x in fits if x['kind'] == 'incline')
        text += (f'{lead}: it is a real constant times {ref}, i.e. the support (and the '
                 f"body on it) is inclined by {_fmt(p['value'], p['se'], 'deg')}: the "
                 'platform motion couples into the body axis the model leaves out.')
    else:
        ps = cross.params
        text += (f' The {ev.output} channel responds to {ev.input} although '
                 f'{template.family} predicts it as zero (transmissibility up to '
                 f"{ps['peak_magnitude']['value']:.2g} at {ps['peak_hz']['value']:.1f} Hz, "
                 'frequency-dependent, so not a sensor tilt): cross-axis coupling '
                 'the model structure lacks.')
    return text


def _summary_main(template: BiodynamicModel, effect: str, best: Candidate | None,
                  ambiguous: Sequence[Candidate], mismatches: Sequence[dict[str, Any]],
                  fit: Mapping[str, Any], post_mm: Sequence[dict[str, Any]]) -> str:
    """Word the main finding: where, how much, which element explains it."""
    name = template.family
    parts = []
    located = [m for m in mismatches if m.get('score') is not None]
    located.sort(key=lambda m: (not (effect == 'amplitude_softening'
                                     and m['aspect'] == 'level'), -(m['score'] or 0)))
    if located:
        m = located[0]
        if m['aspect'] == 'level':
            parts.append(f"the fitted {m['parameter']} changes with vibration magnitude "
                         f"(exponent {m['exponent']:+.2f} per log unit, z = {m['score']:.1f})")
        elif m['aspect'] == 'magnitude':
            pct = 100.0 * (math.exp(m.get('mean_log_ratio', 0.0)) - 1.0)
            parts.append(f"the {m['output']} response to {m['input']} at "
                         f"{m['band_hz'][0]:.1f}-{m['band_hz'][1]:.1f} Hz is "
                         f"{abs(pct):.0f} % {'above' if pct > 0 else 'below'} the re-fitted "
                         f"{name} model (z = {m['score']:.1f})")
        else:
            deg = math.degrees(m.get('mean_phase_rad', 0.0))
            parts.append(f"the {m['output']} response to {m['input']} at "
                         f"{m['band_hz'][0]:.1f}-{m['band_hz'][1]:.1f} Hz "
                         f"{'leads' if deg > 0 else 'lags'} the re-fitted {name} model by "
                         f"{abs(deg):.0f} deg (z = {m['score']:.1f})")
    ho = ''
    if fit.get('heldout_before') is not None:
        ho = (f"; on held-out data chi2/residual falls from {fit['heldout_before']:.3g} to "
              f"{fit['heldout_after']:.3g}")
    if effect in ('sensor_offset', 'cross_axis_coupling') and best is None:
        return (f'The re-fitted {name} model explains the channels it couples '
                f"(chi2/residual {fit['before']:.3g}).")
    if effect == 'none':
        return (f'No mismatch beyond the measurement noise: the re-fitted {name} model '
                f"explains the recordings (chi2/residual {fit['before']:.3g}; nominal "
                f"parameters gave {fit['nominal']:.3g}). No element needs to be added.")
    if effect == 'unexplained':
        text = (f"Something is missing from {name}: " + (parts[0] if parts else
                f"chi2/residual {fit['before']:.3g} is above the noise") + '. ')
        if best is not None:
            text += (f"The best candidate ({best.effect}) improves the fit but leaves "
                     f'{len(post_mm)} significant band(s): no candidate in the library '
                     'explains it. ')
        else:
            text += 'No candidate element in the library explains it. '
        return text + ('Check the sensors and the set-up, or extend the model structure '
                       'in the flagged band.')
    assert best is not None
    params = '; '.join(f"{p['description']} {_fmt(p['value'], p['se'], p['unit'])}"
                       for p in best.params.values())
    ev = best.evidence
    what = ev.what or ''
    text = ((parts[0][0].upper() + parts[0][1:] + '. ') if parts else '')
    text += (f"{what[0].upper() + what[1:]} explains it ({params}): "
             f"chi2/residual {fit['before']:.3g} -> {fit['after']:.3g} (Delta BIC "
             f"{ev.delta_bic:.0f}, LRT p = {ev.p_holm:.1g}){ho}.")
    if ambiguous:
        others = ', '.join(c.effect if c.evidence.variant in (None, c.effect) else
                           f'{c.effect} ({c.evidence.variant})' for c in ambiguous)
        sep = _SEPARATE_VARIANTS.get(
            frozenset({ev.variant or '', ambiguous[0].evidence.variant or ''}),
            _SEPARATE.get(frozenset({best.effect, ambiguous[0].effect}), _DEFAULT_SEPARATE))
        text += (f' These data cannot tell it from {others} (Delta BIC within '
                 f'{_margin(best, ambiguous[0]):g}); {sep} would separate them.')
    return text
