# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""``wbv-ros diagnose`` on bags written by ``wbv-ros simulate`` (the simulated rig)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wbv_ros.cli import main

NAME = 'supine_planar_rigid'


def _run(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as ex:
        main(argv)
    return int(ex.value.code)


@pytest.fixture(scope='module')
def delay_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp('diagnose') / 'delay15'
    assert _run(['simulate', NAME, '--out', str(bag), '--set', 'delay_s=0.015',
                 '--duration', '60', '--seed', '3']) == 0
    return bag


def test_diagnose_names_the_delay_and_writes_json_and_report(
        delay_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'd.json'
    rep = tmp_path / 'report'
    code = _run(['diagnose', str(delay_bag), '--model', NAME, '--json', str(out),
                 '--report', str(rep), '--effects', 'time_delay,support_compliance'])
    assert code == 0
    doc = json.loads(out.read_text())
    assert doc['schema'] == 'wbv_ros.diagnosis/1' and doc['model'] == NAME
    assert doc['verdict']['effect'] == 'time_delay'
    acc = [c for c in doc['candidates'] if c['accepted']]
    assert abs(acc[0]['params']['delay_s']['value'] - 0.015) < 1e-3
    assert doc['fit']['heldout_after'] < doc['fit']['heldout_before']
    assert doc['levels_mps2'][0] > 0.5
    for name in ('index.html', 'report.md', 'diagnose_head.png', 'diagnose_candidates.png'):
        assert (rep / name).stat().st_size > 0
    assert 'verdict time_delay' in capsys.readouterr().out


@pytest.mark.parametrize('argv,needle', [
    (['diagnose', 'no/such/bag', '--model', NAME], 'no such bag'),
    (['diagnose', 'BAG', '--model', 'no_such_model'], 'unknown model'),
    (['diagnose', 'BAG', '--model', NAME, '--effects', 'gremlins'], '--effects'),
    (['diagnose', 'BAG', '--model', NAME, '--levels', '1,2'], '--levels'),
    (['diagnose', 'BAG', '--model', NAME, '--band', '5'], '--band'),
])
def test_bad_input_exits_2_with_one_line(delay_bag: Path, tmp_path: Path, argv: list[str],
                                         needle: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'never.json'
    argv = [str(delay_bag) if a == 'BAG' else a for a in argv] + ['--json', str(out)]
    assert _run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_several_bags_at_different_magnitudes(tmp_path: Path) -> None:
    bags = []
    for n, rms in enumerate(('0.5', '1.0', '2.0')):
        bag = tmp_path / f'run{n}'
        assert _run(['simulate', NAME, '--out', str(bag), '--duration', '60', '--seed',
                     str(10 + n), '--rms', f'0,0,{rms}']) == 0
        bags.append(str(bag))
    out = tmp_path / 'd.json'
    assert _run(['diagnose', *bags, '--model', NAME, '--json', str(out), '--quiet']) == 0
    doc = json.loads(out.read_text())
    lv = doc['levels_mps2']
    assert lv[0] < lv[1] < lv[2] and abs(lv[2] / lv[0] - 4.0) < 0.5
    tried = [c['effect'] for c in doc['candidates'] if 'delta_bic' in c['evidence']]
    assert 'amplitude_softening' in tried          # level candidates need >= 3 magnitudes
    assert doc['verdict']['effect'] == 'none', doc['verdict']['summary']
