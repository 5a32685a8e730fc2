# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros identify`` on simulated bags: outputs, hold-out, errors, the Dask path."""

from __future__ import annotations

import json
from pathlib import Path
import sys

import numpy as np
import pytest

from wbv_ros.cli import main
from wbv_ros.core.fit.synthetic import synthetic_recording
from wbv_ros.core.models import build_model, load_model_file
from wbv_ros.offline.bag import default_topics, ImuSeries, write_imu_bag

FAMILY = 'seated_headneck_2dof_passive'
AX = {'x': 0, 'y': 1, 'z': 2}


def _write_bag(path: Path, family: str, seed: int, duration: float = 150.0,
               overrides: dict[str, float] | None = None, fs: float = 100.0) -> Path:
    model = build_model(family, overrides=overrides)
    u, y, ins, outs = synthetic_recording(model, duration, fs, seed=seed,
                                          inputs=('platform.x',))
    n = u.shape[0]
    t = (1_700_000_000 * 10 ** 9 + np.arange(n) * int(round(1e9 / fs))).astype(np.int64)
    segs = list(dict.fromkeys(o.split('.')[0] for o in outs))
    acc = {s: np.zeros((n, 3)) for s in ['platform'] + segs}
    for j, lab in enumerate(ins):
        acc['platform'][:, AX[lab.split('.')[1]]] = u[:, j]
    for j, lab in enumerate(outs):
        seg, ax = lab.split('.')
        acc[seg][:, AX[ax]] = y[:, j]
    rng = np.random.default_rng(100 + seed)
    for a in acc.values():
        a += 0.003 * rng.standard_normal(a.shape)    # sensor noise on the idle axes too
        a[:, 2] += 9.81          # REP-145 specific force: gravity on z
    topics = default_topics(segs)
    write_imu_bag(path, {topics[s]: ImuSeries(t, a, f'{s}_imu') for s, a in acc.items()})
    return path


@pytest.fixture(scope='module')
def bags(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp('identify_bags')
    return [_write_bag(root / f'run{s}', FAMILY, s) for s in (1, 2, 3)]


def _run(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as ex:
        main(argv)
    return int(ex.value.code)


def test_identify_writes_model_json_report_and_holdout(bags: list[Path], tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    out, js, rep = tmp_path / 'id.yaml', tmp_path / 'id.json', tmp_path / 'report'
    code = _run(['identify', str(bags[0]), str(bags[1]), '--model', FAMILY, '--nperseg', '256',
                 '--free', 'k1,c1,k2,c2', '--holdout', str(bags[2]), '--out', str(out),
                 '--json', str(js), '--report', str(rep)])
    assert code == 0
    doc = json.loads(js.read_text())
    assert doc['schema'] == 'wbv_ros.identification/1'
    assert doc['recordings'] == [str(bags[0]), str(bags[1])]
    assert doc['stable'] is True
    names = [p['name'] for p in doc['parameters']]
    assert names == ['k1', 'c1', 'k2', 'c2']
    truth = build_model(FAMILY)
    for p in doc['parameters']:
        assert abs(p['value'] - truth.params[p['name']].value) < 4 * p['se']
    assert doc['holdout']['after']['chi2_per_residual'] < 1.5
    model = load_model_file(out)
    assert model.stability_report()['stable']
    assert model.provenance['fit']['free'] == names
    assert (rep / 'index.html').exists() and (rep / 'identify_head.png').exists()
    assert 'k1' in capsys.readouterr().out


def test_model_file_as_template_and_bad_input(bags: list[Path], tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'never.yaml'
    code = _run(['identify', str(bags[0]), '--model', FAMILY, '--free', 'k1,nope',
                 '--out', str(out), '--workers', '1'])
    err = capsys.readouterr().err.strip()
    assert code == 2 and 'nope' in err and len(err.splitlines()) == 1
    assert not out.exists()
    code = _run(['identify', str(bags[0]), '--model', FAMILY, '--band', '5,5.5',
                 '--out', str(out), '--workers', '1'])
    err = capsys.readouterr().err.strip()
    assert code == 2 and 'band too narrow' in err
    assert not out.exists()


def test_missing_dask_names_the_extra(bags: list[Path], monkeypatch: pytest.MonkeyPatch,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setitem(sys.modules, 'dask.distributed', None)
    code = _run(['identify', str(bags[0]), '--model', FAMILY, '--scheduler',
                 'tcp://127.0.0.1:1'])
    err = capsys.readouterr().err
    assert code == 2 and 'wbv_ros[dask]' in err


def test_dask_local_cluster(bags: list[Path], tmp_path: Path) -> None:
    distributed = pytest.importorskip('dask.distributed')
    js = tmp_path / 'dask.json'
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        code = _run(['identify', str(bags[0]), str(bags[1]), '--model', FAMILY,
                     '--nperseg', '256', '--scheduler', cluster.scheduler_address,
                     '--json', str(js), '--quiet'])
    assert code == 0
    doc = json.loads(js.read_text())
    assert doc['recordings'] == [str(bags[0]), str(bags[1])]
    assert doc['fit']['chi2_per_residual'] < 1.5
