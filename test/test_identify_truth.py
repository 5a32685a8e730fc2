# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``identify`` tells the truth: bounds hit and poor fits are said; CSV recordings work too.

Recordings are the closed-form synthetic ones of test_identify_cli (60 s at 100 Hz); a CSV
holds the very samples of a bag, so both must identify the same values.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from test_identify_cli import _run, _write_bag, FAMILY
from wbv_ros.offline.bag import default_topics, read_imu_streams


@pytest.fixture(scope='module')
def rec(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp('identify_truth')
    bag = _write_bag(root / 'good', FAMILY, 1, duration=60.0)
    poor = _write_bag(root / 'poor', FAMILY, 2, duration=60.0, overrides={'c2': 0.5})
    # The same samples as a headerless CSV (rate from --fs, no time column).
    topics = default_topics(['head'])
    s = read_imu_streams(bag, topics)
    data = np.column_stack([s['platform'].acc, s['head'].acc])
    csv = root / 'good.csv'
    csv.write_text('\n'.join(','.join(repr(float(v)) for v in row) for row in data) + '\n')
    return {'bag': bag, 'poor': poor, 'csv': csv}


COLUMNS = 'platform.x,platform.y,platform.z,head.x,head.y,head.z'


def test_parameter_at_its_bound_says_so_everywhere(rec: dict[str, Path], tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    js, out, rep = tmp_path / 'id.json', tmp_path / 'id.yaml', tmp_path / 'rep'
    # k1 is 65.8 N m/rad in the data: a search range up to 20 must end on its upper bound.
    code = _run(['identify', str(rec['bag']), '--model', FAMILY, '--nperseg', '256',
                 '--free', 'k1,c1', '--bound', 'k1=1,20', '--workers', '1', '--json', str(js),
                 '--out', str(out), '--report', str(rep)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    line = next(x for x in cap.out.splitlines() if x.startswith('k1'))
    assert '(at bound: upper 20 N m/rad)' in line
    assert 'warning: k1 ended at its bound (upper bound 20 N m/rad)' in cap.err
    doc = json.loads(js.read_text())
    k1 = next(p for p in doc['parameters'] if p['name'] == 'k1')
    assert k1['at_bound'] and k1['bound'] == 'upper'
    assert k1['bound_value'] == 20.0 and k1['value'] == pytest.approx(20.0, rel=1e-4)
    c1 = next(p for p in doc['parameters'] if p['name'] == 'c1')
    assert not c1['at_bound'] and c1['bound'] is None
    assert any('k1 ended at its bound' in w for w in doc['warnings'])
    model = yaml.safe_load(out.read_text())
    assert 'at bound: upper bound 20 N m/rad' in model['parameters']['k1']['source']
    assert 'at bound' not in model['parameters']['c1']['source']
    assert model['fit']['at_bound'] == ['k1']
    assert model['fit']['at_bound_sides']['k1'] == {'side': 'upper', 'bound': 20.0}
    assert 'at upper bound' in (rep / 'report.md').read_text()


def test_poor_fit_warns_and_suggests_diagnose(rec: dict[str, Path], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    js = tmp_path / 'poor.json'
    # c2 is 5x its nominal in the data and not free: k1 alone cannot explain the recording.
    code = _run(['identify', str(rec['poor']), '--model', FAMILY, '--nperseg', '256',
                 '--free', 'k1', '--workers', '1', '--json', str(js)])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    doc = json.loads(js.read_text())
    chi2 = doc['fit']['chi2_per_residual']
    assert chi2 > 3.0
    warn = [w for w in doc['warnings'] if 'chi2/residual' in w]
    assert len(warn) == 1 and f'wbv-ros diagnose {rec["poor"]} --model {FAMILY}' in warn[0]
    assert f'warning: chi2/residual {chi2:.3g} > 3' in cap.err
    # A good fit prints no warning.
    code = _run(['identify', str(rec['bag']), '--model', FAMILY, '--nperseg', '256',
                 '--free', 'k1,c1', '--workers', '1'])
    assert code == 0 and 'warning' not in capsys.readouterr().err


def test_identify_and_diagnose_read_csv_like_analyze(rec: dict[str, Path], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    docs = {}
    for kind, argv in (('bag', [str(rec['bag'])]),
                       ('csv', [str(rec['csv']), '--fs', '100', '--columns', COLUMNS])):
        js = tmp_path / f'{kind}.json'
        code = _run(['identify', *argv, '--model', FAMILY, '--nperseg', '256',
                     '--free', 'k1,c1', '--workers', '1', '--json', str(js), '--quiet'])
        assert code == 0, capsys.readouterr().err
        docs[kind] = json.loads(js.read_text())
    for pb, pc in zip(docs['bag']['parameters'], docs['csv']['parameters']):
        assert pc['name'] == pb['name'] and pc['value'] == pytest.approx(pb['value'], rel=1e-6)
    assert docs['csv']['recordings'] == [str(rec['csv'])]
    js = tmp_path / 'diag.json'
    code = _run(['diagnose', str(rec['csv']), '--fs', '100', '--columns', COLUMNS, '--model',
                 FAMILY, '--nperseg', '256', '--effects', 'time_delay', '--json', str(js),
                 '--quiet'])
    assert code == 0, capsys.readouterr().err
    diag = json.loads(js.read_text())
    assert diag['recordings'] == [str(rec['csv'])] and diag['verdict']['effect'] == 'none'
    assert diag['gravity_evidence'] == []        # aligned sensors: gravity on +z
    assert diag['sensors'][str(rec['csv'])]['head']['gravity']['tilt_deg'] < 1.0
    # A file without platform or body columns is refused with one line.
    plat = tmp_path / 'plat.csv'
    plat.write_text('platform.z\n0.1\n0.2\n0.3\n')
    code = _run(['identify', str(plat), '--fs', '100', '--model', FAMILY])
    err = capsys.readouterr().err.strip()
    assert code == 2 and 'needs a platform and a body stream' in err
    assert len(err.splitlines()) == 1
