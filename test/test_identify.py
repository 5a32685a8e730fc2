# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Identification core: recovery of thesis presets from simulated rigs, refusals, hold-out.

The data come from the model's realized state space driven by band-limited noise, with sensor
noise on every channel, estimated by the streaming Welch core (``core.fit.synthetic``). Every
fit starts from a perturbed parameter set (log-normal, sigma 0.3), so recovering the preset is
not a matter of starting there.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from wbv_ros.core.errors import FitError
from wbv_ros.core.fit import (
    combine_geometric_mean,
    default_free,
    FrfData,
    identify,
    IdentifyOptions,
    prediction_error,
)
from wbv_ros.core.fit.synthetic import synthetic_frf
from wbv_ros.core.models import build_model, load_model_file, save_model_file

#: Table 14 litter ratios (thesis_check section 4: k_b/(k+k_b), c_b/(c+c_b)).
TABLE14_MU = {'mu_k1': 0.5249, 'mu_k2': 0.1779, 'mu_k3': 0.2042,
              'mu_c1': 0.4230, 'mu_c2': 0.0948, 'mu_c3': 0.2306}
SEATED_X = ('platform.x',)


@lru_cache(maxsize=None)
def _data(family: str, seed: int = 1, duration: float = 300.0, output_noise: float = 0.03,
          inputs: tuple[str, ...] | None = None) -> FrfData:
    return synthetic_frf(build_model(family), duration, seed=seed, inputs=inputs,
                         output_noise=output_noise, source=f'sim:{family}:{seed}')


def _perturbed(family: str, free: tuple[str, ...], seed: int = 7, sigma: float = 0.3
               ) -> dict[str, float]:
    truth = build_model(family)
    rng = np.random.default_rng(seed)
    return {k: truth.params[k].value * float(np.exp(rng.normal(0.0, sigma))) for k in free}


def _z_scores(res, family: str) -> dict[str, float]:  # type: ignore[no-untyped-def]
    truth = build_model(family)
    return {k: (res.values[k] - truth.params[k].value) / res.standard_errors[k]
            for k in res.free if k not in res.undetermined}


@pytest.mark.parametrize('family,inputs', [
    ('supine_planar_rigid', None),
    ('seated_headneck_1dof_passive', SEATED_X),
    ('seated_headneck_2dof_passive', SEATED_X),
])
def test_recovers_thesis_preset_within_standard_errors(family: str,
                                                       inputs: tuple[str, ...] | None) -> None:
    data = _data(family, inputs=inputs)
    truth = build_model(family)
    free = default_free(truth)
    res = identify(family, data, IdentifyOptions(start=_perturbed(family, free)))
    z = _z_scores(res, family)
    assert len(z) >= 0.7 * len(free), res.undetermined
    assert max(abs(v) for v in z.values()) < 4.0, z
    assert np.mean([abs(v) < 2.0 for v in z.values()]) >= 0.75, z
    assert 0.7 < res.chi2_per_residual < 1.4
    assert res.model.stability_report()['stable']
    for k in z:
        assert res.relative_se[k] < 0.5


def test_planar_supine_flags_what_the_data_do_not_determine() -> None:
    family = 'supine_planar_rigid'
    free = default_free(build_model(family))
    start = _perturbed(family, free)
    res = identify(family, _data(family), IdentifyOptions(start=start))
    # cr1 = 1e-3 N m s/rad is at the thesis' lower bound and has no visible effect
    assert 'cr1' in res.undetermined
    for k in res.undetermined:
        assert res.values[k] == pytest.approx(start[k])          # start kept, not a bound
        assert not res.relative_se[k] <= 0.5


def test_litter_mu_of_table14_recovered_with_human_fixed() -> None:
    family = 'supine_planar_litter'
    truth = build_model(family)
    free = default_free(truth)
    assert set(free) == {'kb1', 'kb2', 'kb3', 'cb1', 'cb2', 'cb3'}    # stage 2 only
    res = identify(family, _data(family), IdentifyOptions(start=_perturbed(family, free, seed=11)))
    assert not res.undetermined
    for k, mu in TABLE14_MU.items():
        val, se = res.derived[k]
        assert abs(val - mu) < 2e-3, (k, val, mu)
        exact = build_model(family)
        i = k[-1]
        kind = 'k' if k.startswith('mu_k') else 'c'
        kb = exact.params[f'{kind}b{i}'].value
        true_mu = kb / (exact.params[f'{kind}{i}'].value + kb)
        assert abs(val - true_mu) < 4.0 * se, (k, val, true_mu, se)
    # human parameters untouched (two-stage procedure)
    for k in ('k1', 'c2', 'kr1', 'ct2'):
        assert res.model.params[k].value == truth.params[k].value


def test_refuses_low_coherence() -> None:
    data = _data('supine_planar_rigid', seed=3, duration=60.0, output_noise=30.0)
    with pytest.raises(FitError, match='coherence too low'):
        identify('supine_planar_rigid', data)


def test_refuses_short_recording() -> None:
    data = synthetic_frf(build_model('supine_planar_rigid'), 12.0, seed=4)
    assert data.n_averages < 8
    with pytest.raises(FitError, match='too short'):
        identify('supine_planar_rigid', data)


def test_refuses_narrow_band() -> None:
    with pytest.raises(FitError, match='band too narrow'):
        identify('supine_planar_rigid', _data('supine_planar_rigid'),
                 IdentifyOptions(band_hz=(5.0, 6.0)))


def test_refuses_when_nothing_is_determined() -> None:
    # the relative pelvis rotation elements only: invisible in the planar z/z channels
    data = _data('supine_planar_rigid')
    with pytest.raises(FitError, match='do not determine') as err:
        identify('supine_planar_rigid', data, IdentifyOptions(free=['cr1']))
    # the diagnosis quotes this text in its notes: plain numbers, not numpy reprs
    assert 'np.' not in str(err.value) and 'relative standard errors [' in str(err.value)


def test_held_out_recording_is_predicted() -> None:
    family = 'seated_headneck_2dof_passive'
    free = default_free(build_model(family))
    start = _perturbed(family, free, seed=5, sigma=0.5)
    fit_data = _data(family, seed=1, inputs=SEATED_X)
    held = _data(family, seed=2, inputs=SEATED_X)
    res = identify(family, fit_data, IdentifyOptions(start=start))
    template = build_model(family, overrides=start)
    before = prediction_error(template, held, res.band_hz)
    after = prediction_error(res.model, held, res.band_hz)
    assert after['chi2_per_residual'] < 1.4
    assert before['chi2_per_residual'] > 10 * after['chi2_per_residual']
    assert after['rms_log_magnitude'] < 0.05


def test_identified_model_is_stable_and_round_trips(tmp_path) -> None:  # type: ignore
    family = 'supine_planar_rigid'
    free = default_free(build_model(family))
    res = identify(family, _data(family), IdentifyOptions(start=_perturbed(family, free)))
    rep = res.model.stability_report()
    assert rep['stable'] and rep['stiffness_min_eig'] >= -1e-9
    assert rep['damping_min_eig'] >= -1e-9
    path = tmp_path / 'identified.yaml'
    save_model_file(res.model, path)
    back = load_model_file(path)
    f = np.linspace(0.5, 20.0, 50)
    np.testing.assert_allclose(back.frequency_response(f), res.model.frequency_response(f),
                               rtol=1e-12)
    for k in free:
        assert back.params[k].value == res.model.params[k].value
    fit = back.provenance['fit']
    assert fit['free'] == list(free)
    assert set(fit['standard_errors']) == set(free)
    assert back.provenance['recordings'] == [_data(family).source]
    assert 'wbv_ros' in back.provenance['software']
    text = path.read_text()
    save_model_file(back, path)
    assert path.read_text() == text


def test_confidence_band_brackets_the_fit() -> None:
    family = 'seated_headneck_1dof_passive'
    res = identify(family, _data(family, inputs=SEATED_X))
    f = np.linspace(0.5, 10.0, 40)
    band = res.confidence_band(f)
    mag = np.abs(band['h'])
    assert np.all(band['magnitude_lo'] <= mag) and np.all(mag <= band['magnitude_hi'])
    o, i = res.model.output_labels.index('head.x'), res.model.input_labels.index('platform.x')
    assert np.all(band['log_magnitude_se'][o, i] > 0)
    assert np.all(band['log_magnitude_se'][o, i] < 0.05)


def test_thesis_objective_and_geometric_mean() -> None:
    family = 'seated_headneck_1dof_passive'
    recs = [_data(family, seed=s, inputs=SEATED_X) for s in (1, 2)]
    start = {'k': 12.0, 'c': 0.6}
    res_t = identify(family, recs, IdentifyOptions(start=start, objective='thesis'))
    before = prediction_error(build_model(family, overrides=start), recs)['thesis_objective']
    assert res_t.thesis_objective < 0.1 * before
    res_g = identify(family, recs, IdentifyOptions(start=start, combine='geometric_mean'))
    res_j = identify(family, recs, IdentifyOptions(start=start))
    gm = combine_geometric_mean(recs)
    assert gm.n_averages == sum(r.n_averages for r in recs)
    for k in ('k', 'c'):
        assert abs(res_g.values[k] - res_j.values[k]) < 4 * res_j.standard_errors[k]
    assert res_j.sources == tuple(r.source for r in recs)
