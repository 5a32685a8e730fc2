# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The validation suite's cases.

A case is a subject, a truth (structure + one hidden physical effect, or none), its sensors and
excitation, the verdict expected of ``wbv-ros diagnose``.

Every case draws its subject (55-100 kg, 1.60-1.95 m), perturbs the passive tissue values
+/-30 % (log-uniform) and draws the IMU imperfections from its seed. The suite reads the
subject sheet (segment masses, inertias, lengths, posture, nominal tissue values) off the
catalog's parameter list for that subject, as a lab reads an anthropometry table; nothing of
the catalog's model building is used.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from truthgen import recorder as R, structures as S

RATES = (100.0, 120.0, 200.0, 250.0, 400.0)
_STIFF = ('N/m', 'N m/rad')
_DAMP = ('N s/m', 'N m s/rad')
SUPINE = 'supine_planar_rigid'
SEATED1 = 'seated_headneck_1dof_passive'
SEATED2 = 'seated_headneck_2dof_passive'


@dataclass
class Case:
    """One suite case."""

    cid: str
    truth: str                  # true effect class (the expected verdict, or a control)
    expected: str               # verdict expected of the diagnosis
    level: str                  # concealment level / realisation, in words
    model: str                  # catalog structure diagnosed
    fx: dict[str, Any] = field(default_factory=dict)
    offsets: dict[str, tuple[float, float]] = field(default_factory=dict)
    imu: dict[str, Any] = field(default_factory=dict)     # ImuSpec overrides per role / 'all'
    kind: str = 'flat'
    runs: tuple[float, ...] = (1.0,)    # z r.m.s. per run (several: amplitude softening)
    soft_beta: float = 0.0
    rate: float | None = None           # every IMU at this rate (controls)
    perturb: float = 0.3
    control: bool = False


def subject(model: str, rng: np.random.Generator) -> tuple[float, float]:
    """Draw a subject of the population: mass [kg], stature [m]."""
    return float(rng.uniform(55.0, 100.0)), float(rng.uniform(1.60, 1.95))


def sheet_for(model: str, mass: float, height: float, rng: np.random.Generator,
              perturb: float) -> tuple[dict[str, float], dict[str, float], Any]:
    """
    Build a subject's (truth sheet, nominal sheet, nominal catalog model).

    The nominal tissue values are the catalog's for that subject (seated: the neck stiffness raised
    with the subject's gravity moment so the posture stays statically stable), the truth's are
    perturbed by ``exp(U(-ln(1 + p), ln(1 + p)))`` each.
    """
    from wbv_ros.core.models import build_model
    over: dict[str, float] = {}
    if model == SEATED1:
        ref = build_model(model)
        gm = ref.params['m_kg'].value * R.G * ref.params['l0_m'].value
        sub = build_model(model, mass, height)
        gs = sub.params['m_kg'].value * R.G * sub.params['l0_m'].value
        over = {'k': ref.params['k'].value + gs - gm}
    elif model == SEATED2:
        ref = build_model(model)
        sub = build_model(model, mass, height)
        scale = (sub.params['m2_kg'].value * sub.params['L1_m'].value) / (
            ref.params['m2_kg'].value * ref.params['L1_m'].value)
        over = {'k1': ref.params['k1'].value * scale, 'k2': ref.params['k2'].value * scale}
    nominal_model = build_model(model, mass, height, overrides=over or None)
    nominal = {k: p.value for k, p in nominal_model.params.items()
               if isinstance(p.value, (int, float))}
    truth = dict(nominal)
    for k, p in nominal_model.params.items():
        if not p.derived and p.unit in _STIFF + _DAMP and not k.startswith('kb') \
                and not k.startswith('cb'):
            truth[k] = nominal[k] * math.exp(rng.uniform(-math.log1p(perturb),
                                                         math.log1p(perturb)))
    if model == SEATED1:     # keep the truth statically stable too
        gmo = truth['m_kg'] * R.G * truth['l0_m'] * math.cos(math.radians(truth['theta0_deg']))
        truth['k'] = max(truth['k'], 1.25 * gmo)
    return truth, nominal, nominal_model


def builder(model: str):  # noqa: ANN201 - a structure builder
    """Truth structure of a catalog structure name."""
    return {SUPINE: S.supine, SEATED1: S.seated_1dof, SEATED2: S.seated_2dof}[model]


def catalogue(quick: bool = False) -> list[Case]:
    """All cases (``quick``: one level per effect class + one clean control per rate)."""
    out: list[Case] = []

    def add(**kw: Any) -> None:
        out.append(Case(cid=f'c{len(out):03d}', **kw))

    # time delay: sensor latency of the head IMU stream; delayed neck reflex (seated)
    for ms in (5.0, 12.0, 25.0):
        add(truth='time_delay', expected='time_delay', level=f'body IMU latency {ms:g} ms',
            model=SUPINE, imu={'head': {'latency_s': ms * 1e-3},
                               'sternum': {'latency_s': ms * 1e-3},
                               'pelvis': {'latency_s': ms * 1e-3}})
    for ms in (20.0, 40.0):
        add(truth='time_delay', expected='time_delay', level=f'neck reflex delay {ms:g} ms',
            model=SEATED1, fx={'reflex': {'gain': 4.0, 'kd': 0.05, 'delay_s': ms * 1e-3}},
            kind='flat')
    # sensor offset: lever arm (along the body / above the segment point), mount tilt
    for cm in (3.0, 6.0, 10.0):
        add(truth='sensor_offset', expected='sensor_offset',
            level=f'head IMU lever arm {cm:g} cm along x', model=SUPINE,
            offsets={'head': (cm * 1e-2, 0.0)})
    for cm in (5.0, 10.0):
        add(truth='sensor_offset', expected='sensor_offset',
            level=f'head IMU {cm:g} cm above the segment point', model=SUPINE,
            offsets={'head': (0.0, cm * 1e-2)})
    for deg in (2.0, 4.0, 8.0):
        add(truth='sensor_offset', expected='sensor_offset', level=f'head IMU tilt {deg:g} deg',
            model=SUPINE, imu={'head': {'tilt_deg': deg}})
    # cross-axis coupling: inclined support, asymmetric (skewed) contact
    for deg in (1.0, 2.0, 3.0):
        add(truth='cross_axis_coupling', expected='cross_axis_coupling',
            level=f'support inclined {deg:g} deg', model=SUPINE, fx={'incline_deg': deg})
    for deg in (5.0, 10.0):
        add(truth='cross_axis_coupling', expected='cross_axis_coupling',
            level=f'contact axes skewed {deg:g} deg', model=SUPINE,
            fx={'contact_skew_deg': deg})
    # wobbling mass
    for seg, mw in (('torso', 1.0), ('torso', 2.5), ('torso', 5.0), ('pelvis', 3.0)):
        add(truth='wobbling_mass', expected='wobbling_mass',
            level=f'{mw:g} kg on the {seg} at 6 Hz', model=SUPINE,
            fx={'wobble': {'segment': seg, 'm': mw, 'f_hz': 6.0, 'zeta': 0.25}})
    # compliant support: litter board, cushion
    for s in (1.0, 4.0, 16.0):
        add(truth='support_compliance', expected='support_compliance',
            level=f'litter board 8 kg, springs x{s:g}', model=SUPINE,
            fx={'board': {'m': 8.0, 'k_scale': s, 'c_scale': math.sqrt(s)}})
    for fz in (8.0, 14.0):
        add(truth='support_compliance', expected='support_compliance',
            level=f'cushion 3 kg, {fz:g} Hz', model=SUPINE,
            fx={'cushion': {'m': 3.0, 'f_hz': fz, 'zeta': 0.3}})
    # amplitude softening across 3 runs
    for beta in (0.03, 0.06, 0.1):
        add(truth='amplitude_softening', expected='amplitude_softening',
            level=f'k, c ~ a^-{beta:g}', model=SUPINE, runs=(0.5, 1.0, 2.0), soft_beta=beta)
    # muscle (seated): Hill-type on the neck
    for kse, model in ((20.0, SEATED1), (60.0, SEATED1), (40.0, SEATED2)):
        add(truth='muscle', expected='muscle', level=f'Hill muscle k_se {kse:g} N m/rad',
            model=model, fx={'hill': {'k_se': kse, 'c_ce': 0.6, 'k_pe': 2.0, 'i_m': 2e-4}})
    # controls
    for r_i, rate in enumerate(RATES):
        for j in range(8):
            k = (j + r_i) % 3
            model = (SUPINE, SEATED1, SEATED2)[k] if j < 6 else SUPINE
            add(truth='none (clean)', expected='none', level=f'clean {rate:g} Hz #{j}',
                model=model, rate=rate, kind=('flat', 'pink', 'vehicle')[j % 3],
                control=True)
    for j in range(5):
        add(truth='none (wrong passive)', expected='none', level=f'passive +/-45 % #{j}',
            model=(SUPINE, SEATED2)[j % 2], perturb=0.45, control=True)
    for g in (1.05, 1.10):
        add(truth='unexplained (gain)', expected='unexplained',
            level=f'head IMU gain x{g:g}', model=SUPINE, imu={'head': {'gain': g}},
            control=True)
    for q in (3.0, 8.0):
        add(truth='unexplained (notch)', expected='unexplained',
            level=f'sternum IMU notch 8 Hz Q {q:g}', model=SUPINE,
            imu={'sternum': {'notch_hz': 8.0, 'notch_q': q}}, control=True)
    if quick:
        # one case per effect class (its middle level), every clean rate, one per control
        keep, seen = [], set()
        for c in out:
            same = [x for x in out if x.truth == c.truth]
            pick = same[len(same) // 2]
            if c.truth in seen:
                continue
            if c.truth == 'none (clean)':
                keep += [x for x in same if x.level.endswith('#0')]
            else:
                keep.append(pick)
            seen.add(c.truth)
        out = keep
    return out


def imu_specs(case: Case, sensors: list[str], rng: np.random.Generator
              ) -> tuple[R.ImuSpec, dict[str, R.ImuSpec]]:
    """Draw the case's platform and body IMUs (rates drawn from ``RATES`` unless fixed)."""
    def one(role: str) -> R.ImuSpec:
        rate = case.rate or float(rng.choice(RATES))
        kw = {'rate_hz': rate, 'bias_mps2': float(rng.uniform(0.01, 0.1))}
        kw.update(case.imu.get(role, {}))
        return R.ImuSpec(**kw)
    return one('platform'), {s: one(s) for s in sensors}


def generate(case: Case, seed: int, out_dir: Path, duration_s: float = 60.0,
             storage: str = 'sqlite3') -> dict[str, Any]:
    """
    Write the case's bag(s).

    Returns the truth sidecar (subject, sheet, effect, bags, model file when the nominal needs the
    subject's neck stiffness).
    """
    from wbv_ros.core.models import save_model_file
    rng = np.random.default_rng(seed)
    mass, height = subject(case.model, rng)
    truth, nominal, nominal_model = sheet_for(case.model, mass, height, rng, case.perturb)
    sensors = ['head', 'sternum', 'pelvis'] if case.model == SUPINE else ['head']
    real = R.Realities(skin_rms=float(rng.uniform(0.02, 0.08)),
                       breathing_n=float(rng.uniform(2.0, 6.0)),
                       postural_nm=float(rng.uniform(0.02, 0.08)) * (
                           1.0 if case.model == SUPINE else 0.3))
    rms = (0.15, 0.15, 1.0) if case.model == SUPINE else (0.6, 0.4, 1.0)
    out_dir.mkdir(parents=True, exist_ok=True)
    bags = []
    plat, body = imu_specs(case, sensors, rng)
    for j, a in enumerate(case.runs):
        fx = dict(case.fx)
        if case.soft_beta:
            fx['stiffness_scale'] = fx['damping_scale'] = a ** -case.soft_beta
        mech = builder(case.model)(truth, fx, case.offsets)
        rec = R.record(mech, fx, duration_s=duration_s, seed=seed * 10 + j, kind=case.kind,
                       rms=tuple(a * r for r in rms), platform=plat, body=body, real=real)
        path = out_dir / f'{case.cid}_run{j}'
        R.write_bag(path, rec, storage)
        bags.append(str(path))
    model_file = None
    if case.model != SUPINE:
        model_file = out_dir / f'{case.cid}_nominal.yaml'
        save_model_file(nominal_model, model_file)
    side = {'cid': case.cid, 'truth': case.truth, 'level': case.level, 'seed': seed,
            'mass_kg': mass, 'height_m': height, 'truth_sheet': truth,
            'nominal_sheet': nominal, 'bags': bags, 'fx': case.fx, 'imu': case.imu,
            'offsets': case.offsets,
            'model_file': None if model_file is None else str(model_file),
            'rates': {'platform': plat.rate_hz, **{s: b.rate_hz for s, b in body.items()}},
            'realities': dict(real.__dict__)}
    (out_dir / 'truth.json').write_text(json.dumps(side, indent=1, default=str))
    return side


def truth_frf(case: Case, side: dict[str, Any], f_hz: np.ndarray, run: int = 0
              ) -> dict[str, np.ndarray]:
    """
    Compute the exact transmissibility of the case's truth as its IMUs measure it.

    ``{sensor: (nf, 3, 3)}`` body-sensor axis x platform (world) axis, with the support
    inclination, the mount tilt, gain, notch and stream latency of each IMU (no noise, no Welch
    smoothing).
    """
    import scipy.signal

    from truthgen import mechanics as M
    fx = dict(case.fx)
    if case.soft_beta:
        fx['stiffness_scale'] = fx['damping_scale'] = case.runs[run] ** -case.soft_beta
    mech = builder(case.model)(side['truth_sheet'], fx, case.offsets)
    fb = S.reflex_feedback(mech, fx)
    h = M.frequency_response(mech, f_hz, fb)
    rot = S.support_rotation(fx)
    s = 2j * np.pi * np.asarray(f_hz, float)
    out = {}
    for name, hs in h.items():
        spec = case.imu.get(name, {})
        t = math.radians(spec.get('tilt_deg', 0.0))
        mount = np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0],
                          [-math.sin(t), 0, math.cos(t)]])
        hw = np.einsum('ij,fjk,kl->fil', mount, hs, rot.T) * spec.get('gain', 1.0)
        if spec.get('notch_hz'):
            bn, an = scipy.signal.iirnotch(spec['notch_hz'], spec.get('notch_q', 5.0),
                                           fs=R.FS_SIM)
            hz = scipy.signal.freqz(bn, an, worN=np.asarray(f_hz, float), fs=R.FS_SIM)[1]
            hw[:, 2, :] *= hz[:, None]
        if spec.get('latency_s'):
            hw = hw * np.exp(-s * spec['latency_s'])[:, None, None]
        out[name] = hw
    return out
