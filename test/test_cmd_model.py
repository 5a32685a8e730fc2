# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros model`` and ``wbv-ros simulate NAME`` (then ``analyze``) through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from wbv_ros.cli import main
from wbv_ros.core.models import build_model, save_model_file


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def test_model_json_layout_and_thesis_check_peaks(tmp_path, capsys):
    path = tmp_path / 'm.json'
    code, out, _ = _run(capsys, 'model', 'supine_planar_rigid', '--json', str(path))
    assert code == 0
    doc = json.loads(path.read_text())
    assert {'model', 'stable', 'natural_frequencies_hz', 'channels'} <= set(doc)
    assert doc['model'] == 'supine_planar_rigid' and doc['stable'] is True
    assert all(isinstance(f, float) for f in doc['natural_frequencies_hz'])
    chans = {(c['output'], c['input']): c for c in doc['channels']}
    assert set(chans) == {('head.z', 'platform.z'), ('sternum.z', 'platform.z'),
                          ('pelvis.z', 'platform.z')}
    # research/thesis_check.md, rigid planar supine (L_b1x = 0.118 H): 0.1 Hz / 0.02
    for out_lab, (f, m) in {'head.z': (15.1, 2.67), 'sternum.z': (10.2, 1.37),
                            'pelvis.z': (11.7, 1.74)}.items():
        peaks = chans[(out_lab, 'platform.z')]['peaks']
        assert set(peaks[0]) == {'frequency_hz', 'magnitude'}
        assert peaks[0]['frequency_hz'] == pytest.approx(f, abs=0.1)
        assert peaks[0]['magnitude'] == pytest.approx(m, abs=0.02)
        mags = [p['magnitude'] for p in peaks]
        assert mags == sorted(mags, reverse=True)
        assert all(0.5 < p['frequency_hz'] < 20.0 for p in peaks)
    assert doc['family'] == 'supine_planar_rigid' and doc['modes']
    assert 'head.z / platform.z' in out and '15.11 Hz' in out and 'stable' in out


def test_model_options_files_and_unstable_models(tmp_path, capsys):
    code, out, _ = _run(capsys, 'model', 'seated_headneck_1dof_passive', '--set',
                        'anthropometry=winter', '--json', str(tmp_path / 'w.json'))
    assert code == 0 and 'UNSTABLE' in out
    doc = json.loads((tmp_path / 'w.json').read_text())
    assert doc['stable'] is False and doc['stability']['stiffness_min_eig'] < 0
    code, out, _ = _run(capsys, 'model', 'seated_headneck_2dof_passive', '--mass', '70',
                        '--height', '1.75', '--posture', 'flexion', '--quiet')
    assert code == 0 and out == ''
    path = tmp_path / 'sup.yaml'
    save_model_file(build_model('supine_planar_rigid'), path)
    code, _, _ = _run(capsys, 'model', str(path), '--set', 'k1=40000', '--json',
                      str(tmp_path / 'f.json'))
    assert code == 0
    peak = json.loads((tmp_path / 'f.json').read_text())['channels'][0]['peaks'][0]
    assert peak['frequency_hz'] != pytest.approx(15.11, abs=0.01)  # the override took effect


@pytest.mark.parametrize('argv,word', [
    (('model', 'no_such_model'), 'unknown model'),
    (('model', 'supine_planar_rigid', '--set', 'k1'), 'name=value'),
    (('model', 'supine_planar_rigid', '--set', 'nope=1'), 'nope'),
    (('model', 'supine_planar_rigid', '--mass', '-3'), 'mass_kg'),
    (('model', 'seated_headneck_1dof_passive', '--posture', 'handstand'), 'posture'),
    (('model', 'missing/file.yaml'), 'does not exist'),
    (('simulate', 'no_such_model', '--out', 'X'), 'unknown model'),
    (('simulate', 'rig', '--mass', '70', '--out', 'X'), 'rig'),
    (('simulate', 'seated_headneck_2dof_passive', '--segments', 'pelvis', '--out', 'X'),
     'pelvis'),
    (('simulate', 'seated_headneck_1dof_passive', '--set', 'anthropometry=winter', '--out',
      'X'), 'unstable'),
    (('simulate', 'supine_planar_rigid', '--duration', '0', '--out', 'X'), 'duration'),
    (('simulate', 'supine_planar_rigid', '--rms', '1,2', '--out', 'X'), '--rms'),
])
def test_bad_input_exits_2_with_one_line(argv, word, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and word in err
    assert not (tmp_path / 'X').exists()


def test_simulate_catalog_model_then_analyze_matches_the_model(tmp_path, capsys):
    bag = tmp_path / 'sup'
    code, out, _ = _run(capsys, 'simulate', 'supine_planar_rigid', '--out', str(bag),
                        '--duration', '32', '--storage', 'sqlite3', '--seed', '3')
    assert code == 0 and 'supine_planar_rigid' in out
    doc_path = tmp_path / 'a.json'
    code, _, _ = _run(capsys, 'analyze', str(bag), '--json', str(doc_path), '--quiet')
    assert code == 0
    doc = json.loads(doc_path.read_text())
    model = build_model('supine_planar_rigid')
    checked = 0
    for ch in doc['channels']:
        if ch['input'] != 'platform.z' or ch['output'] not in model.output_labels:
            continue
        f = np.asarray(ch['frequency_hz'])
        h1 = np.asarray(ch['h1_magnitude'])
        coh = np.asarray(ch['coherence'])
        ref = np.abs(model.frequency_response(f)[model.output_labels.index(ch['output']), 0])
        sel = (coh > 0.95) & (f >= 0.5) & (f <= 20.0)
        assert sel.sum() > 50
        assert np.max(np.abs(h1[sel] / ref[sel] - 1)) < 0.04
        checked += 1
    assert checked == 3
    # Axes the planar model does not describe move with the platform: H = 1.
    hx = next(c for c in doc['channels'] if c['output'] == 'head.x' and c['input'] == 'platform.x')
    f = np.asarray(hx['frequency_hz'])
    band = (f > 1) & (f < 19)
    assert np.asarray(hx['h1_magnitude'])[band] == pytest.approx(1.0, abs=0.03)


def test_simulate_default_rig_still_works(tmp_path, capsys):
    bag = tmp_path / 'rig'
    code, out, _ = _run(capsys, 'simulate', '--out', str(bag), '--duration', '3',
                        '--segments', 'head')
    assert code == 0 and Path(bag).is_dir() and 'rig body' in out
