# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The effects library of the diagnosis.

Each candidate is the nominal structure plus one physical element
(:mod:`wbv_ros.core.diagnose.effects` and the options of the catalog).

:func:`candidate_structures` lists the structures that apply to a model and recordings;
:class:`Candidate` and :class:`Evidence` are what the diagnosis found for each (the entries of
the ``candidates`` list of the ``wbv_ros.diagnosis/1`` document, built by ``to_dict``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import dataclasses
from dataclasses import dataclass, field
import math
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from wbv_ros.core.diagnose.effects import (
    add_hill_muscle,
    add_partial_support,
    add_reflex_loop,
    add_support_compliance,
    add_wobbling_mass,
    body_mass_on_axis,
    Contact,
)
from wbv_ros.core.fit.params import template_overrides
from wbv_ros.core.models import build_model, list_models
from wbv_ros.core.models.model import BiodynamicModel

if TYPE_CHECKING:
    from wbv_ros.core.diagnose.objective import Record

ComplexArray = NDArray[np.complex128]

__all__ = ['Candidate', 'candidate_structures', 'contact_elements', 'Evidence', 'Extra', 'Family',
           'HeldOutCheck', 'HILL_INERTIA', 'Skipped', 'Structure', 'SYNC_TOLERANCE_S']


#: Muscle inertia of the Hill candidate [kg m^2] (fixed: small against the head's, its
#: mode lies far above the band; the data do not determine it).
HILL_INERTIA = 1e-4


_STIFF_UNITS = ('N/m', 'N m/rad')


_DAMP_UNITS = ('N s/m', 'N m s/rad')


@dataclass(frozen=True)
class Extra:
    """One parameter a candidate adds."""

    name: str
    unit: str
    lo: float
    hi: float
    log: bool
    description: str
    #: smallest |value| that counts as the effect (below: within the set-up's tolerance)
    floor: float = 0.0


#: Residual clock offset between IMU streams that a synchronised ROS set-up leaves [s]; a
#: stream latency below it is not named.
SYNC_TOLERANCE_S = 5e-4


@dataclass
class Structure:
    """A model structure: nominal, or nominal + one candidate element."""

    effect: str
    label: str
    extras: tuple[Extra, ...]
    build: Callable[[Mapping[str, float], float | None], BiodynamicModel]
    starts: list[dict[str, float]] = field(default_factory=lambda: [{}])
    what: str = ''
    cache_derivs: bool = True
    #: stream latencies: extra parameter -> body segment whose IMU stream it delays
    #: (everything that sensor measures, the rigid-body part included: H e^(-s T))
    latency: dict[str, str] = field(default_factory=dict)
    #: resampling nuisance: extra parameter -> body segment whose |H| it scales by
    #: ``exp(beta m(f))`` (m: the interpolation margin, |beta| <= 1)
    shape: dict[str, str] = field(default_factory=dict)

    def factor(self, vals: Mapping[str, float], rec: 'Record') -> ComplexArray | None:
        """Per-bin, per-pair factor of the stream latencies and the resampling nuisance."""
        if not self.latency and not self.shape:
            return None
        s = 2j * np.pi * rec.f
        out = np.ones((rec.f.size, len(rec.pairs)), complex)
        for name, seg in self.latency.items():
            for ci, (o, _) in enumerate(rec.pairs):
                if o.split('.')[0] == seg:
                    out[:, ci] *= np.exp(-s * vals[name])
        if rec.margin is not None:
            for name, seg in self.shape.items():
                for ci, (o, _) in enumerate(rec.pairs):
                    if o.split('.')[0] == seg:
                        out[:, ci] *= np.exp(vals[name] * rec.margin[:, ci, 0])
        return out


class Family:
    """Builds the nominal structure for given passive values (subject and options fixed)."""

    def __init__(self, template: BiodynamicModel) -> None:
        self.template = template
        self.family = template.family
        self.subject = dict(template.subject)
        self.base = template_overrides(template)
        self.name = template.name

    def build(self, values: Mapping[str, float], family: str | None = None,
              extra_overrides: Mapping[str, Any] | None = None) -> BiodynamicModel:
        """Build the model with these passive ``values`` (optionally of another family)."""
        ov = dict(self.base)
        ov.update({k: float(v) for k, v in values.items()})
        if extra_overrides:
            ov.update(extra_overrides)
        fam = family or self.family
        if fam != self.family:
            ov = {k: v for k, v in ov.items()
                  if k in build_model(fam, self.subject['mass_kg'], self.subject['height_m'],
                                      self.subject['posture']).params
                  or k in values or (extra_overrides and k in extra_overrides)}
        return build_model(fam, self.subject['mass_kg'], self.subject['height_m'],
                           self.subject['posture'], ov, model_name=self.name)


@dataclass
class HeldOutCheck:
    """chi-square per residual on held-out data before and after adding the element."""

    chi2_per_residual_before: float
    chi2_per_residual_after: float
    n_residuals: int

    def to_dict(self) -> dict[str, Any]:
        """Return the document's ``heldout`` entry."""
        return {'chi2_per_residual_before': self.chi2_per_residual_before,
                'chi2_per_residual_after': self.chi2_per_residual_after,
                'n_residuals': self.n_residuals}


#: Order of the evidence entries in the document (fields left None are not written).
_EVIDENCE_ORDER = (
    'variant', 'what', 'output', 'input', 'aspect', 'null_z', 'n_params', 'lrt_statistic',
    'p_value', 'n_bins', 'limit', 'fits', 'explained_by', 'delta_aic', 'delta_bic',
    'chi2_per_residual', 'p_holm', 'p_holm_before_floor', 'below_floor', 'heldout',
    'passive_refit', 'remaining_mismatches', 'rejected_because', 'error', 'applicable',
    'reason')


@dataclass
class Evidence:
    """
    Why a candidate was accepted or rejected.

    Attributes
    ----------
    variant : str, optional
        Structure label (``time_delay@sensor``, ``wobbling_mass@head.z``, ``cross@o/i``).
    what : str, optional
        The element in words.
    n_params : int, optional
        Parameters the element adds.
    lrt_statistic, p_value : float, optional
        Likelihood-ratio statistic over the bin-correlation factor and its chi-square p
        (cross channels: the null test's p).
    delta_aic, delta_bic : float, optional
        Information-criterion gains against the re-fitted nominal structure.
    chi2_per_residual : float, optional
        Of the augmented fit.
    p_holm : float, optional
        Holm-adjusted p over the candidates tried (1 when every parameter is below its
        set-up floor; then ``p_holm_before_floor`` and ``below_floor`` say so).
    heldout : HeldOutCheck, optional
        The held-out check; ``heldout_checked`` with None: checked without held-out data.
    passive_refit, remaining_mismatches, rejected_because : optional
        What the decision did with it.
    output, input, aspect, null_z, n_bins, limit, fits, explained_by : optional
        Channel evidence of a cross-channel candidate (:mod:`~wbv_ros.core.diagnose.cross`).
    error : str, optional
        The fit failed.
    applicable, reason : optional
        The effect does not apply to the model (and why).
    """

    variant: str | None = None
    what: str | None = None
    n_params: int | None = None
    lrt_statistic: float | None = None
    p_value: float | None = None
    delta_aic: float | None = None
    delta_bic: float | None = None
    chi2_per_residual: float | None = None
    p_holm: float | None = None
    p_holm_before_floor: float | None = None
    below_floor: dict[str, float] | None = None
    heldout: HeldOutCheck | None = None
    heldout_checked: bool = False
    passive_refit: str | None = None
    remaining_mismatches: int | None = None
    rejected_because: str | None = None
    output: str | None = None
    input: str | None = None
    aspect: str | None = None
    null_z: float | None = None
    n_bins: int | None = None
    limit: float | None = None
    fits: list[dict[str, Any]] | None = None
    explained_by: str | None = None
    error: str | None = None
    applicable: bool | None = None
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """Return the document's ``evidence`` entry (only the fields that are set)."""
        out: dict[str, Any] = {}
        for name in _EVIDENCE_ORDER:
            if name == 'heldout':
                if self.heldout_checked:
                    out[name] = None if self.heldout is None else self.heldout.to_dict()
                continue
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        return out


@dataclass
class Candidate:
    """
    One candidate effect and what the data said about it.

    Attributes
    ----------
    effect : str
        Effect id (``EFFECTS`` of :mod:`wbv_ros.core.diagnose.verdict`).
    accepted : bool
        Named by the diagnosis.
    params : dict
        Added parameters: name -> ``{'value', 'se', 'unit', 'description'}``.
    evidence : Evidence
        The tests behind the decision.
    """

    effect: str
    accepted: bool
    params: dict[str, dict[str, Any]]
    evidence: Evidence

    @property
    def tested(self) -> bool:
        """Went through the likelihood-ratio test (has a Holm-adjusted p)."""
        return self.evidence.p_holm is not None

    def to_dict(self) -> dict[str, Any]:
        """Return the document's ``candidates`` entry."""
        return {'effect': self.effect, 'accepted': self.accepted, 'params': self.params,
                'evidence': self.evidence.to_dict()}


@dataclass(frozen=True)
class Skipped:
    """An effect of the library that does not apply to the model."""

    effect: str
    reason: str

    def candidate(self) -> Candidate:
        """As a (rejected, not applicable) candidate."""
        return Candidate(self.effect, False, {}, Evidence(applicable=False, reason=self.reason))


def candidate_structures(fam: Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]],
                         levels: Sequence[float | None], streams: bool = True
                         ) -> tuple[list[Structure], list[Skipped]]:
    """
    Every candidate structure of the library that applies to the model and the records.

    Parameters
    ----------
    fam : Family
        Builds the (re-fitted) nominal structure.
    passive : sequence of str
        Passive parameters every candidate re-fits.
    pairs : sequence of (output, input)
        Channels of the records.
    levels : sequence of float or None
        Vibration magnitude of each record [m/s^2 rms] (None: not known).
    streams : bool
        Separately clocked IMU streams (bags): the stream-latency variant applies.

    Returns
    -------
    (structures, skipped)
        Structures to fit, and the effects that do not apply (with the reason).
    """
    tmpl = fam.template
    skipped: list[Skipped] = []
    out = _delay_structures(fam, passive, pairs, streams)
    z_in = next((i for i in tmpl.input_labels if i.endswith('.z')), tmpl.input_labels[0])
    if not tmpl.muscles:
        out.append(_support_structure(fam, passive, z_in))
        cushion = _cushion_structure(fam, passive, z_in)
        if cushion is not None:
            out.append(cushion)
    else:
        skipped.append(Skipped('support_compliance', 'model has muscle elements'))
    out += _wobbling_structures(fam, passive, pairs, z_in)
    offset = _offset_structure(fam, passive, pairs)
    if offset is not None:
        out.append(offset)
    else:
        skipped.append(Skipped('sensor_offset', f'{tmpl.family} has no sensor-offset parameter'))
    softening = _softening_structure(fam, passive, levels)
    if softening is not None:
        out.append(softening)
    else:
        skipped.append(Skipped('amplitude_softening', 'needs 3 or more runs at different '
                               'vibration magnitudes (levels)'))
    # active muscle on the first joint (seated passive structures): Hill network, thesis law
    if tmpl.family.endswith('_passive') and not tmpl.muscles:
        out.append(_hill_structure(fam, passive))
        # the delayed reflex on the same joint: time delay inside the neuromuscular loop
        out.append(_reflex_structure(fam, passive))
    if tmpl.family.endswith('_passive') and tmpl.family.replace('_passive', '_muscle') \
            in list_models():
        out += _thesis_muscle_structures(fam, passive)
    else:
        skipped.append(Skipped('muscle', f'no muscle realization of {tmpl.family} in the '
                               'catalog'))
    return out, skipped


def _passive_build(fam: Family, passive: Sequence[str]
                   ) -> Callable[[Mapping[str, float], float | None], BiodynamicModel]:
    """Build of the nominal structure from the passive values (level-independent)."""
    def build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({k: vals[k] for k in passive})
    return build


def _delay_structures(fam: Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]],
                      streams: bool) -> list[Structure]:
    """Time delay on the body response, and the latency of each body IMU stream."""
    d0 = float(fam.template.delay_s)

    def delay_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({k: vals[k] for k in passive},
                         extra_overrides={'delay_s': d0 + vals['delay_s']})

    out = [Structure(
        'time_delay', 'time_delay',
        (Extra('delay_s', 's', 0.0, 0.2, False, 'time delay on the body response',
               SYNC_TOLERANCE_S),),
        delay_build, [{'delay_s': 0.005}, {'delay_s': 0.03}],
        'a time delay e^(-s Td) on the body response (neuromuscular or sensor)')]
    # stream latency of the body IMUs: everything a sensor measures is late
    segs = sorted({o.split('.')[0] for o, _ in pairs}) if streams else []
    if segs:
        lat = {f'latency_{g}_s': g for g in segs}
        out.append(Structure(
            'time_delay', 'time_delay@sensor',
            tuple(Extra(k, 's', -0.05, 0.1, False,
                        f'latency of the {g} IMU stream against the platform IMU',
                        SYNC_TOLERANCE_S) for k, g in lat.items()),
            _passive_build(fam, passive), [{k: 0.0 for k in lat}],
            'a latency of the body IMU stream(s): the whole measured response, rigid-body '
            'part included, arrives late (sensor or transport delay, not physiology)',
            latency=lat))
    return out


def _support_structure(fam: Family, passive: Sequence[str], z_in: str) -> Structure:
    """Build a compliant support (mass on a spring-damper) under the body along ``z_in``."""
    m_body = body_mass_on_axis(fam.template, z_in)
    base_build = _passive_build(fam, passive)

    def support_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return add_support_compliance(base_build(vals, level), vals['support_m_kg'],
                                      vals['support_k'], vals['support_c'], z_in)

    starts = []
    for f_s in (6.0, 12.0):
        m_b = max(0.1 * m_body, 1.0)
        k = (m_b + m_body) * (2 * math.pi * f_s) ** 2
        starts.append({'support_m_kg': m_b, 'support_k': k,
                       'support_c': 2 * 0.3 * math.sqrt(k * (m_b + m_body))})
    return Structure(
        'support_compliance', 'support_compliance',
        (Extra('support_m_kg', 'kg', max(0.02 * m_body, 0.2), max(m_body, 2.0), True,
               'support mass (board + body mass not in the model)'),
         Extra('support_k', 'N/m', 1e2, 1e8, True, 'support stiffness'),
         Extra('support_c', 'N s/m', 1.0, 1e6, True, 'support damping')),
        support_build, starts,
        f'a compliant support (mass on a spring-damper) under the body along {z_in}')


def contact_elements(fam: Family) -> list[Contact]:
    """
    List the model's contact elements (parameters described 'contact'): gap vector, k, c.

    The gap comes from the stiffness matrix's change per unit of the contact stiffness
    (rank one, ``e e^T``); the damper is the parameter of the same index (``k2`` - ``c2``).
    """
    tmpl = fam.template
    out = []
    for name, p in tmpl.params.items():
        if p.unit != 'N/m' or p.description != 'contact' or p.derived or p.value <= 0:
            continue
        damper = 'c' + name[1:]
        dk = fam.build({name: p.value + 1.0}).stiffness - fam.build({name: p.value}).stiffness
        lam, vec = np.linalg.eigh(0.5 * (dk + dk.T))
        if lam[-1] <= 0 or np.sum(np.abs(lam) > 1e-6 * lam[-1]) != 1:
            continue                 # not a single spring between the body and the support
        gap = vec[:, -1] * math.sqrt(lam[-1])
        gap = gap * np.sign(gap[np.argmax(np.abs(gap))])
        c = tmpl.params[damper].value if damper in tmpl.params else 0.0
        out.append(Contact(name, gap, p.value, c))
    return out


def _cushion_structure(fam: Family, passive: Sequence[str], z_in: str) -> Structure | None:
    """
    Build a compliant layer with its own mass under the trunk (every contact but the head's).

    None when the model has no separate head contact (then it is the whole-body support).
    """
    tmpl = fam.template
    contacts = contact_elements(fam)
    labels = tmpl.dof_labels

    def on_head(ct: Contact) -> bool:
        return labels[int(np.argmax(np.abs(ct.gap)))].startswith('head')

    trunk = [ct for ct in contacts if not on_head(ct)]
    if not trunk or len(trunk) == len(contacts):
        return None
    base_build = _passive_build(fam, passive)
    dof = [int(np.argmax(np.abs(ct.gap))) for ct in trunk]
    be = tmpl.b_input[:, tmpl.input_labels.index(z_in)]
    m_on = float(sum(abs(be[d]) for d in dof))

    def cushion_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        model = base_build(vals, level)
        now = [dataclasses.replace(ct, k=model.params[ct.name].value,
                                   c=model.params['c' + ct.name[1:]].value
                                   if 'c' + ct.name[1:] in model.params else 0.0)
               for ct in trunk]
        return add_partial_support(model, now, vals['cushion_m_kg'], vals['cushion_k'],
                                   vals['cushion_c'], z_in)

    starts = []
    for f_s in (7.0, 14.0):
        m_c = max(0.04 * m_on, 0.5)
        k = (m_c + m_on) * (2 * math.pi * f_s) ** 2
        starts.append({'cushion_m_kg': m_c, 'cushion_k': k,
                       'cushion_c': 2 * 0.3 * math.sqrt(k * (m_c + m_on))})
    on = ', '.join(labels[d].split('.')[0] for d in dof)
    return Structure(
        'support_compliance', 'support_compliance@cushion',
        (Extra('cushion_m_kg', 'kg', max(0.005 * m_on, 0.1), max(0.5 * m_on, 2.0), True,
               f'mass of the compliant layer under the {on}'),
         Extra('cushion_k', 'N/m', 1e2, 1e8, True, 'layer stiffness'),
         Extra('cushion_c', 'N s/m', 1.0, 1e6, True, 'layer damping')),
        cushion_build, starts,
        f'a compliant layer with its own mass (cushion, mattress) under the {on} along {z_in}, '
        'the head on the rigid support')


def _wobbling_structures(fam: Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]],
                         z_in: str) -> list[Structure]:
    """List a wobbling mass on each fitted output along an excited axis."""
    tmpl = fam.template
    base_build = _passive_build(fam, passive)
    m_tot = body_mass_on_axis(tmpl, z_in) if z_in in tmpl.input_labels else 10.0
    out = []
    seen = set()
    for out_lab, inp in pairs:
        if out_lab in seen or out_lab not in tmpl.output_labels:
            continue
        o = tmpl.output_labels.index(out_lab)
        if np.max(np.abs(tmpl.s_u[o])) < 0.5:
            continue
        seen.add(out_lab)

        def wob_build(vals: Mapping[str, float], level: float | None,
                      lab: str = out_lab) -> BiodynamicModel:
            return add_wobbling_mass(base_build(vals, level), lab, vals['wobble_m_kg'],
                                     vals['wobble_k'], vals['wobble_c'])

        mw = max(0.03 * m_tot, 0.1)
        starts = [{'wobble_m_kg': mw, 'wobble_k': mw * (2 * math.pi * fw) ** 2,
                   'wobble_c': 2 * 0.3 * mw * 2 * math.pi * fw} for fw in (4.0, 9.0)]
        out.append(Structure(
            'wobbling_mass', f'wobbling_mass@{out_lab}',
            (Extra('wobble_m_kg', 'kg', max(0.002 * m_tot, 0.01), max(0.3 * m_tot, 0.5),
                   True, f'wobbling mass at {out_lab}'),
             Extra('wobble_k', 'N/m', 1.0, 1e7, True, 'wobbling-mass stiffness'),
             Extra('wobble_c', 'N s/m', 0.01, 1e5, True, 'wobbling-mass damping')),
            wob_build, starts, f'a wobbling soft-tissue mass on the {out_lab} segment'))
    return out


def _offset_structure(fam: Family, passive: Sequence[str], pairs: Sequence[tuple[str, str]]
                      ) -> Structure | None:
    """Sensor offsets (lever arms) of the catalog's parameters (None: the model has none)."""
    tmpl = fam.template
    offs = [k for k, p in tmpl.params.items() if p.unit == 'm'
            and 'sensor offset' in p.description]
    offs = [k for k in offs if any(
        tmpl.params[k].description.startswith(o.split('.')[0]) for o, _ in pairs)] or offs
    if not offs:
        return None

    def off_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({**{k: vals[k] for k in passive},
                          **{k: tmpl.params[k].value + vals[k] for k in offs}})

    return Structure(
        'sensor_offset', 'sensor_offset',
        tuple(Extra(k, 'm', -0.15, 0.15, False, tmpl.params[k].description) for k in offs),
        off_build, [{k: 0.0 for k in offs}],
        'sensors away from the segment points the model reads (lever arm)')


def _softening_structure(fam: Family, passive: Sequence[str], levels: Sequence[float | None]
                         ) -> Structure | None:
    """Stiffness and damping as powers of the vibration magnitude (None: too few levels)."""
    tmpl = fam.template
    lv = [x for x in levels if x is not None and x > 0]
    if not (len(lv) >= 3 and len(set(np.round(lv, 6))) >= 2 and max(lv) / min(lv) >= 1.3
            and len(lv) == len(levels)):
        return None
    a_ref = float(np.exp(np.mean(np.log(lv))))
    stiff = [k for k, p in tmpl.params.items() if not p.derived and p.unit in _STIFF_UNITS]
    damp = [k for k, p in tmpl.params.items() if not p.derived and p.unit in _DAMP_UNITS]

    def soft_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        ratio = (level or a_ref) / a_ref
        cur = {k: tmpl.params[k].value for k in stiff + damp}
        cur.update({k: vals[k] for k in passive})
        fk = ratio ** (-vals['beta_k'])
        fc = ratio ** (-vals['beta_c'])
        return fam.build({k: v * (fk if k in stiff else fc) for k, v in cur.items()})

    return Structure(
        'amplitude_softening', 'amplitude_softening',
        (Extra('beta_k', '1', -1.5, 1.5, False,
               f'stiffness exponent: k = k0 (a / {a_ref:.3g} m/s^2)^-beta_k'),
         Extra('beta_c', '1', -1.5, 1.5, False,
               f'damping exponent: c = c0 (a / {a_ref:.3g} m/s^2)^-beta_c')),
        soft_build, [{'beta_k': 0.0, 'beta_c': 0.0}],
        'stiffness and damping that change with vibration magnitude',
        cache_derivs=False)


def _joint_scales(tmpl: BiodynamicModel) -> tuple[float, float]:
    """Largest free joint stiffness [N m/rad] and damping [N m s/rad]: start and bound scales."""
    k0 = max((p.value for p in tmpl.params.values() if p.unit == 'N m/rad'
              and not p.derived), default=10.0)
    c0 = max((p.value for p in tmpl.params.values() if p.unit == 'N m s/rad'
              and not p.derived), default=0.5)
    return k0, c0


def _hill_structure(fam: Family, passive: Sequence[str]) -> Structure:
    """Active muscle as a causal Hill-type network on the first joint."""
    tmpl = fam.template
    base_build = _passive_build(fam, passive)
    k0, c0 = _joint_scales(tmpl)

    def hill_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return add_hill_muscle(base_build(vals, level), 0, vals['hill_k_se'],
                               vals['hill_c_ce'], vals['hill_k_pe'], HILL_INERTIA)

    return Structure(
        'muscle', 'muscle@hill',
        (Extra('hill_k_se', 'N m/rad', 1e-2, 1e4, True, 'series elastic element'),
         Extra('hill_c_ce', 'N m s/rad', 1e-3, 1e3, True, 'contractile damper'),
         Extra('hill_k_pe', 'N m/rad', 1e-3, 1e4, True, 'parallel elastic element')),
        hill_build, [{'hill_k_se': 3 * k0, 'hill_c_ce': c0, 'hill_k_pe': 0.3 * k0},
                     {'hill_k_se': 10 * k0, 'hill_c_ce': 3 * c0, 'hill_k_pe': k0}],
        f'a Hill-type muscle on {tmpl.dof_labels[0]} (series elastic spring to a '
        'contractile damper parallel to a parallel elastic spring)')


def _reflex_structure(fam: Family, passive: Sequence[str]) -> Structure:
    """
    Time delay inside the neuromuscular loop: a delayed reflex torque on the first joint.

    The reflex feeds back the joint's own angle and rate with a latency (research: neck
    stretch / vestibulo-collic reflexes, 20-80 ms); only its delayed part differs from the
    passive joint, which the passive parameters re-fit.
    """
    tmpl = fam.template
    base_build = _passive_build(fam, passive)
    k0, c0 = _joint_scales(tmpl)

    def reflex_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return add_reflex_loop(base_build(vals, level), 0, vals['reflex_k'], vals['reflex_c'],
                               vals['reflex_delay_s'], static=True)

    return Structure(
        'time_delay', 'time_delay@reflex',
        (Extra('reflex_k', 'N m/rad', 1e-3 * k0, k0, True, 'reflex position gain'),
         Extra('reflex_c', 'N m s/rad', 1e-4 * c0, c0, True, 'reflex velocity gain'),
         Extra('reflex_delay_s', 's', 0.0, 0.2, False, 'reflex loop latency',
               SYNC_TOLERANCE_S)),
        reflex_build, [{'reflex_k': 0.3 * k0, 'reflex_c': 0.3 * c0, 'reflex_delay_s': 0.02},
                       {'reflex_k': 0.3 * k0, 'reflex_c': 0.3 * c0, 'reflex_delay_s': 0.05}],
        f'a reflex torque on {tmpl.dof_labels[0]} fed back with a latency (time delay inside '
        'the neuromuscular loop: -(k_r + c_r s) e^(-s T) on the joint)')


def _thesis_muscle_structures(fam: Family, passive: Sequence[str]) -> list[Structure]:
    """Build the catalog's muscle realization of a passive structure (thesis muscle law)."""
    tmpl = fam.template
    mfam = tmpl.family.replace('_passive', '_muscle')
    mm = build_model(mfam, tmpl.subject['mass_kg'], tmpl.subject['height_m'],
                     tmpl.subject['posture'])
    mus = [k for k, p in mm.params.items() if k not in tmpl.params
           and p.unit in ('N m/rad', 'N m s/rad', 's^2')]
    if not mus:
        return []

    def mus_build(vals: Mapping[str, float], level: float | None) -> BiodynamicModel:
        return fam.build({**{k: vals[k] for k in passive}, **{k: vals[k] for k in mus}},
                         family=mfam)

    ext = []
    for k in mus:
        lo, hi = {'N m/rad': (1e-3, 1e5), 'N m s/rad': (1e-4, 1e4),
                  's^2': (1e-7, 1e-1)}[mm.params[k].unit]
        ext.append(Extra(k, mm.params[k].unit, lo, hi, True, mm.params[k].description))
    return [Structure(
        'muscle', 'muscle', tuple(ext), mus_build,
        [{k: min(max(mm.params[k].value, e.lo * 1.01), e.hi / 1.01) for k, e in zip(mus, ext)}],
        'an active muscle element (thesis muscle law) on the joint')]
