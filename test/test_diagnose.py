# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Mismatch diagnosis on concealed effects (core.diagnose).

Each recording is a time-domain simulation of a catalog model with one hidden physical
element (or none), driven by band-limited random platform motion with sensor noise
(coherence about 0.9-0.95, like a real run), pushed through the streaming Welch core; the
diagnosis sees only the H1 / coherence of the whole record and of its two time halves
(held-out check). The diagnosis is always asked about the plain catalog structure, so it has
to re-fit the passive parameters first and then find what that re-fit cannot absorb.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
import json
import math

import numpy as np
import pytest

from wbv_ros.core.diagnose import diagnose, Diagnosis, EFFECTS, SCHEMA
from wbv_ros.core.diagnose.effects import (
    add_support_compliance,
    add_wobbling_mass,
    body_mass_on_axis,
)
from wbv_ros.core.errors import ConfigError, FitError
from wbv_ros.core.fit.synthetic import synthetic_recording
from wbv_ros.core.frf import frf_with_halves
from wbv_ros.core.models import build_model

NAME = 'supine_planar_rigid'
F = np.array([1e-3, 1.0, 3.0, 6.0, 10.0, 15.0])


def _truth(case: str, par: float) -> object:
    base = build_model(NAME)
    if case == 'delay':
        return build_model(NAME, overrides={'delay_s': par})
    if case == 'support':          # litter board: 6 kg on a spring, support mode at par Hz
        m_t = body_mass_on_axis(base) + 6.0
        k = m_t * (2 * math.pi * par) ** 2
        return add_support_compliance(base, 6.0, k, 2 * 0.3 * math.sqrt(k * m_t))
    if case == 'wobble':           # par kg of soft tissue on the sternum, tuned to 6 Hz
        w = 2 * math.pi * 6.0
        return add_wobbling_mass(base, 'sternum.z', par, par * w * w, 2 * 0.2 * par * w)
    return base


@lru_cache(maxsize=None)
def _case(case: str, par: float = 0.0, seed: int = 0, noise: float = 0.4,
          duration: float = 120.0) -> Diagnosis:
    truth = _truth(case, par)
    u, y, ins, outs = synthetic_recording(truth, duration, 100.0, seed=seed,
                                          output_noise=noise)
    if case == 'gain':             # head sensor calibration 5 % high: not in the library
        y[:, 0] *= par
    full, a, b = frf_with_halves(u, y, 100.0, 256, ins, outs, source=f'{case}:{seed}',
                                 subject=truth.subject)
    return diagnose(NAME, [full], halves=[(a, b)])


def _accepted(d: Diagnosis) -> dict:
    return next(c for c in d.candidates if c['accepted'])


def _heldout_falls(d: Diagnosis) -> None:
    fit = d.fit
    assert fit['heldout_before'] is not None and fit['heldout_after'] is not None
    assert fit['heldout_after'] < fit['heldout_before']
    assert fit['after'] < fit['before']


# ------------------------------------------------------------------ augmentations (physics)
def test_support_compliance_is_physical() -> None:
    base = build_model(NAME)
    stiff = add_support_compliance(base, 5.0, 1e10, 10.0)
    np.testing.assert_allclose(stiff.frequency_response(F), base.frequency_response(F),
                               rtol=5e-4)   # board mode at 1.7 kHz: (f / 1.7 kHz)^2
    soft = add_support_compliance(base, 6.0, 3e5, 2e3)
    h = soft.frequency_response(F)
    np.testing.assert_allclose(np.abs(h[:, :, 0]), 1.0, atol=1e-6)   # follows at 0 Hz
    assert soft.state_space().is_stable() and soft.ndof == base.ndof + 1
    assert np.linalg.eigvalsh(soft.mass).min() > 0
    assert abs(body_mass_on_axis(base) - sum(base.params[f'm{i}_kg'].value
                                             for i in (1, 2, 3))) < 1e-9
    # the board mode: the whole body (plus board) bounces on the support spring
    m_t = body_mass_on_axis(base) + 6.0
    f_board = math.sqrt(3e5 / m_t) / (2 * math.pi)
    assert min(abs(f - f_board) for f in soft.natural_frequencies_hz()) < 0.3 * f_board


def test_wobbling_mass_is_physical() -> None:
    base = build_model(NAME)
    tiny = add_wobbling_mass(base, 'sternum.z', 1e-6, 1.0, 1e-3)
    np.testing.assert_allclose(tiny.frequency_response(F), base.frequency_response(F),
                               atol=1e-6)
    w = add_wobbling_mass(base, 'sternum.z', 3.0, 3.0 * (2 * math.pi * 5) ** 2, 20.0)
    h = w.frequency_response(F)
    np.testing.assert_allclose(np.abs(h[:, :, 0]), 1.0, atol=1e-6)
    assert w.state_space().is_stable()
    assert not np.allclose(h[1], base.frequency_response(F)[1], rtol=1e-3)
    with pytest.raises(Exception):
        add_wobbling_mass(base, 'knee.z', 1.0, 1.0, 1.0)


def test_analytic_jacobian_matches_differences() -> None:
    from wbv_ros.core.diagnose.candidates import candidate_structures, Family
    from wbv_ros.core.diagnose.objective import Objective, prepare
    base = build_model(NAME)
    u, y, ins, outs = synthetic_recording(base, 40.0, 100.0, seed=3)
    full, _, _ = frf_with_halves(u, y, 100.0, 256, ins, outs)
    pairs = [(o, 'platform.z') for o in outs]
    rec = prepare(full, None, pairs, (0.5, 20.0), 0.3)
    passive = ['k1', 'k2', 'c2', 'kt1']
    structs, _ = candidate_structures(Family(base), passive, pairs, [None])
    for st in structs:
        obj = Objective(st, [rec], passive, base)
        vals = {k: base.params[k].value for k in passive}
        vals.update({e.name: st.starts[0].get(e.name, 0.01) for e in st.extras})
        u0 = obj.to_u(vals)
        obj.jac(u0)                       # fills the derivative cache
        ja = obj.jac(u0 + 1e-3)           # uses it
        jn = np.zeros_like(ja)
        for j in range(u0.size):
            h = 1e-6 * max(1.0, abs(u0[j]))
            e = np.zeros(u0.size)
            e[j] = h
            jn[:, j] = (obj(u0 + 1e-3 + e) - obj(u0 + 1e-3 - e)) / (2 * h)
        assert np.abs(ja - jn).max() < 1e-4 * np.abs(jn).max(), st.label


# ------------------------------------------------------------------ concealed effects
def test_delay_15ms_is_named_time_delay() -> None:
    d = _case('delay', 0.015)
    assert d.effect == 'time_delay'
    par = _accepted(d)['params']['delay_s']
    assert abs(par['value'] - 0.015) < 5e-4
    _heldout_falls(d)
    assert d.fit['heldout_after'] < 1.3
    assert any(m['aspect'] == 'phase' for m in d.mismatches)
    assert 'time delay' in d.summary and '0.015' in d.summary


def test_litter_board_under_a_rigid_model_is_support_compliance() -> None:
    # the board mode (40 Hz) is above the band: in band it mostly looks like softer
    # contacts, which the passive re-fit absorbs (chi2/residual stays near 1)
    d = _case('support', 40.0)
    assert d.fit['before'] < 1.6
    assert d.effect == 'support_compliance'
    p = _accepted(d)['params']
    assert 1.0 < p['support_m_kg']['value'] < 30.0
    f_s = math.sqrt(p['support_k']['value'] / (81.0 + p['support_m_kg']['value'])) / (
        2 * math.pi)
    assert 25.0 < f_s < 65.0
    _heldout_falls(d)
    assert d.mismatches


@pytest.mark.parametrize('seed', [1, 2])
def test_clean_data_give_none(seed: int) -> None:
    d = _case('none', seed=seed)
    assert d.effect == 'none', d.summary
    assert not d.mismatches
    assert not any(c['accepted'] for c in d.candidates)
    assert 0.8 < d.fit['before'] < 1.2


def test_structure_error_outside_the_library_is_unexplained() -> None:
    d = _case('gain', 1.05)
    assert d.effect == 'unexplained', d.summary
    assert any(m['output'] == 'head.z' and m['aspect'] == 'magnitude' and m['band_hz'][0] < 2
               for m in d.mismatches)
    assert not any(c['accepted'] for c in d.candidates)


def test_active_muscle_under_a_passive_model_is_muscle() -> None:
    # the stable (mirrored) realization of the thesis muscle law is what a subject does; its
    # phase is what a passive re-fit cannot absorb
    truth = build_model('seated_headneck_1dof_muscle')
    u, y, ins, outs = synthetic_recording(truth, 120.0, 100.0, seed=1, output_noise=0.1,
                                          inputs=('platform.x',))
    full, a, b = frf_with_halves(u, y, 100.0, 256, ins, outs, subject=truth.subject)
    d = diagnose('seated_headneck_1dof_passive', [full], halves=[(a, b)])
    assert d.effect == 'muscle', d.summary
    _heldout_falls(d)
    assert d.fit['after'] < 1.5


def _with_head_x(kind: str) -> Diagnosis:
    import scipy.signal
    base = build_model(NAME)
    u, y, ins, outs = synthetic_recording(base, 120.0, 100.0, seed=4, output_noise=0.4)
    rng = np.random.default_rng(9)
    if kind == 'tilt':          # head IMU tilted 6 deg: head.x sees sin(6 deg) head.z
        hx = math.sin(math.radians(6.0)) * y[:, 0]
    else:                       # a fore-aft head response with its own 6 Hz dynamics
        bb, aa = scipy.signal.iirpeak(6.0, 2.0, fs=100.0)
        hx = 0.3 * scipy.signal.lfilter(bb, aa, y[:, 0])
    y2 = np.column_stack([y, hx + 0.4 * rng.standard_normal(len(hx))])
    full, a, b = frf_with_halves(u, y2, 100.0, 256, ins, outs + ('head.x',))
    return diagnose(NAME, [full], halves=[(a, b)])


def test_tilted_sensor_is_sensor_offset_and_own_dynamics_is_cross_axis() -> None:
    tilt = _with_head_x('tilt')
    assert tilt.effect == 'sensor_offset', tilt.summary
    c = next(c for c in tilt.candidates if c['accepted'])
    assert abs(c['params']['tilt_deg']['value'] - 6.0) < 1.0
    assert any(m['output'] == 'head.x' for m in tilt.mismatches)
    cross = _with_head_x('coupling')
    assert cross.effect == 'cross_axis_coupling', cross.summary
    c = next(c for c in cross.candidates if c['accepted'])
    assert 4.5 < c['params']['peak_hz']['value'] < 8.0


def test_document_layout() -> None:
    doc = json.loads(json.dumps(_case('delay', 0.015).to_dict(), allow_nan=False))
    assert doc['schema'] == SCHEMA and doc['model'] == NAME
    assert doc['verdict']['effect'] in EFFECTS and doc['verdict']['summary']
    for m in doc['mismatches']:
        assert {'output', 'input', 'band_hz', 'aspect', 'score'} <= set(m)
        assert m['aspect'] in ('magnitude', 'phase', 'level')
        assert m['band_hz'][0] <= m['band_hz'][1]
    for c in doc['candidates']:
        assert {'effect', 'accepted', 'params', 'evidence'} <= set(c)
        assert c['effect'] in EFFECTS
    assert {'metric', 'before', 'after', 'heldout_before', 'heldout_after'} <= set(doc['fit'])
    assert sum(c['accepted'] for c in doc['candidates']) >= 1


def test_refusals() -> None:
    base = build_model(NAME)
    u, y, ins, outs = synthetic_recording(base, 20.0, 100.0, seed=1)
    full, a, b = frf_with_halves(u, y, 100.0, 256, ins, outs)
    with pytest.raises(ConfigError):
        diagnose(NAME, [full], levels=[1.0, 2.0])
    with pytest.raises(ConfigError):
        diagnose(NAME, [full], effects=['gremlins'])
    other = dataclasses.replace(full, output_labels=('knee.z', 'foot.z', 'hand.z'))
    with pytest.raises(FitError):
        diagnose(NAME, [other])                             # no channel in common
    with pytest.raises(FitError):
        diagnose(NAME, [])


# ------------------------------------------------------------------ slower cases
@pytest.mark.slow
def test_small_wobbling_mass_is_named() -> None:
    d = _case('wobble', 1.0, noise=0.15)
    assert d.fit['before'] < 1.5
    assert d.effect == 'wobbling_mass', d.summary
    c = _accepted(d)
    assert c['evidence']['variant'] == 'wobbling_mass@sternum.z'
    assert 0.3 < c['params']['wobble_m_kg']['value'] < 3.0
    _heldout_falls(d)


@pytest.mark.slow
def test_softening_across_three_magnitudes_is_amplitude_softening() -> None:
    base = build_model(NAME)
    recs, halves, levels = [], [], [0.5, 1.0, 2.0]
    for j, a in enumerate(levels):
        ov = {k: p.value * a ** -0.05 for k, p in base.params.items()
              if not p.derived and p.unit in ('N/m', 'N m/rad', 'N s/m', 'N m s/rad')}
        truth = build_model(NAME, overrides=ov)
        u, y, ins, outs = synthetic_recording(truth, 120.0, 100.0, seed=20 + j, input_rms=a,
                                              output_noise=0.4 * a)
        full, fa, fb = frf_with_halves(u, y, 100.0, 256, ins, outs, source=f'run{a}')
        recs.append(full)
        halves.append((fa, fb))
    d = diagnose(NAME, recs, halves=halves, levels=levels)
    assert d.effect == 'amplitude_softening', d.summary
    p = _accepted(d)['params']
    assert abs(p['beta_k']['value'] - 0.05) < 0.015
    assert any(m['aspect'] == 'level' for m in d.mismatches)
    _heldout_falls(d)


@pytest.mark.slow
@pytest.mark.parametrize('seed', [3, 4, 5, 6])
def test_more_clean_seeds_give_none(seed: int) -> None:
    assert _case('none', seed=seed).effect == 'none'
