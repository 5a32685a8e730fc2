# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Per-recording subject (offline.subject): sidecar files, --subject, and the fit it gives."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from wbv_ros.cli import main
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.fit import default_free, identify, IdentifyOptions
from wbv_ros.core.fit.synthetic import synthetic_frf, synthetic_recording
from wbv_ros.core.models import build_model
from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag
from wbv_ros.offline.subject import (
    parse_subject_options,
    read_sidecar,
    recording_subject,
    with_subjects,
)

#: Two people far apart in size (the nominal subject of the catalog is 81 kg, 1.82 m).
SUBJECTS = ((52.0, 1.58), (104.0, 1.96))


def _log_error(values: dict[str, float], truth: dict[str, float]) -> float:
    return math.sqrt(np.mean([math.log(values[k] / truth[k]) ** 2 for k in values]))


def test_per_subject_fit_beats_single_geometry(tmp_path: Path) -> None:
    fam = 'supine_planar_rigid'
    truths = [build_model(fam, m, h) for m, h in SUBJECTS]
    # as read from bags: no subject on the spectra; each bag has a sidecar
    recs, bags = [], []
    for i, tr in enumerate(truths):
        rec = synthetic_frf(tr, 200.0, seed=20 + i, source=f'bag{i}')
        recs.append(dataclasses.replace(rec, subject=None))
        bag = tmp_path / f'bag{i}'
        bag.mkdir()
        (bag / 'subject.yaml').write_text(f'mass_kg: {SUBJECTS[i][0]}\n'
                                          f'height_m: {SUBJECTS[i][1]}\n')
        bags.append(str(bag))
    template = build_model(fam)
    free = default_free(template)
    truth = {k: truths[0].params[k].value for k in free}
    start = {k: v * 1.3 for k, v in truth.items()}
    opt = IdentifyOptions(start=start, refit_undetermined=False, require_stable=False)
    single = identify(template, recs, opt)
    own = identify(template, with_subjects(recs, bags), opt)
    assert own.chi2_per_residual < 1.3 < single.chi2_per_residual
    assert _log_error(own.values, truth) < _log_error(single.values, truth)


def test_sidecar_and_option_sources(tmp_path: Path) -> None:
    bag = tmp_path / 'run1'
    bag.mkdir()
    (bag / 'subject.yaml').write_text('mass_kg: 70\nheight_m: 1.75\nposture: supine\n')
    plain = tmp_path / 'run2.csv'
    plain.write_text('t,platform.z\n')
    (tmp_path / 'run2.csv.subject.yaml').write_text('{mass_kg: 60.5, height_m: 1.6}\n')
    assert recording_subject(bag) == {'mass_kg': 70.0, 'height_m': 1.75, 'posture': 'supine'}
    assert recording_subject(plain) == {'mass_kg': 60.5, 'height_m': 1.6}
    assert recording_subject(tmp_path / 'none') is None
    # the option wins over the sidecar
    opts = parse_subject_options([f'{bag}=90,1.9'])
    assert recording_subject(bag, opts) == {'mass_kg': 90.0, 'height_m': 1.9}


@pytest.mark.parametrize('text, msg', [
    ('mass_kg: 70\n', 'missing height_m'),
    ('mass_kg: 70\nheight_m: 175\n', 'stature in metres'),
    ('mass: 70\nheight_m: 1.7\n', "unknown key 'mass'"),
    ('- 70\n', 'mapping'),
    ('mass_kg: seventy\nheight_m: 1.7\n', 'numbers'),
])
def test_bad_sidecar_is_one_line(tmp_path: Path, text: str, msg: str) -> None:
    side = tmp_path / 'subject.yaml'
    side.write_text(text)
    with pytest.raises(ConfigError, match=msg):
        read_sidecar(side)


@pytest.mark.parametrize('item', ['bag', 'bag=70', 'bag=70,x', '=70,1.7', 'bag=7,1.7'])
def test_bad_subject_option(item: str) -> None:
    with pytest.raises(ConfigError, match='--subject'):
        parse_subject_options([item])


def _bag(path: Path, fam: str, mass: float, height: float, seed: int) -> Path:
    """A rosbag2 of the model of one subject on a platform.x rig (gravity on z)."""
    model = build_model(fam, mass, height)
    u, y, _, outs = synthetic_recording(model, 120.0, 100.0, seed=seed,
                                        inputs=('platform.x',))
    n = u.shape[0]
    t = (1_700_000_000 * 10 ** 9 + np.arange(n) * 10_000_000).astype(np.int64)
    acc = {'platform': np.zeros((n, 3)), 'head': np.zeros((n, 3))}
    acc['platform'][:, 0] = u[:, 0]
    for j, lab in enumerate(outs):
        acc['head'][:, 'xyz'.index(lab.split('.')[1])] = y[:, j]
    for a in acc.values():
        a[:, 2] += 9.81
    topics = default_topics(['head'])
    write_imu_bag(path, {topics[s]: ImuSeries(t, a, f'{s}_imu') for s, a in acc.items()})
    return path


def test_cli_subject_from_sidecar_and_option(tmp_path: Path) -> None:
    fam = 'seated_headneck_2dof_passive'
    b1 = _bag(tmp_path / 'small', fam, 50.0, 1.55, 1)
    b2 = _bag(tmp_path / 'tall', fam, 100.0, 1.98, 2)
    (b1 / 'subject.yaml').write_text('mass_kg: 50\nheight_m: 1.55\n')

    def run(extra: list[str], name: str) -> dict:
        js = tmp_path / name
        with pytest.raises(SystemExit) as ex:
            main(['identify', str(b1), str(b2), '--model', fam, '--nperseg', '256',
                  '--json', str(js), '--quiet'] + extra)
        assert ex.value.code == 0
        return json.loads(js.read_text())

    own = run(['--subject', f'{b2}=100,1.98'], 'own.json')
    (b1 / 'subject.yaml').unlink()
    single = run([], 'single.json')
    assert own['fit']['chi2_per_residual'] < single['fit']['chi2_per_residual']
    with pytest.raises(SystemExit) as ex:
        main(['identify', str(b1), '--model', fam, '--subject', 'other=70,1.7'])
    assert ex.value.code == 2
