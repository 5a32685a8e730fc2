# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Acceptance of issue 6: a litter recording diagnosed with the rigid-support model.

``wbv-ros simulate supine_planar_litter --set litter_form=series`` records the supine body on
a litter board (the contacts in series with the board mass and the Table 14 board springs):
a real extra degree of freedom. ``wbv-ros diagnose --model supine_planar_rigid`` must re-fit
the rigid structure, find what it cannot absorb and name ``support_compliance`` with the
board's mass and springs, improve the fit on held-out data and write the report.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from wbv_ros.cli import main
from wbv_ros.core.models import build_model
from wbv_ros.core.models.supine import LITTER_BOARD_KG, TABLE14


def _run(argv: list[str]) -> int:
    with pytest.raises(SystemExit) as ex:
        main(argv)
    return int(ex.value.code)


def test_series_litter_is_a_real_extra_dof_and_default_is_unchanged() -> None:
    lumped = build_model('supine_planar_litter')
    series = build_model('supine_planar_litter', overrides={'litter_form': 'series'})
    assert lumped.ndof == 6 and 'litter_form' not in lumped.options
    assert series.ndof == 7 and series.dof_labels[-1] == 'board.z'
    assert series.params['mb_kg'].value == LITTER_BOARD_KG
    assert series.state_space().is_stable()
    with pytest.raises(Exception):
        build_model('supine_planar_litter', overrides={'litter_form': 'stacked'})


def test_litter_bag_under_rigid_model_is_support_compliance(tmp_path: Path) -> None:
    bag = tmp_path / 'litter'
    assert _run(['simulate', 'supine_planar_litter', '--out', str(bag), '--set',
                 'litter_form=series', '--duration', '90', '--seed', '1']) == 0
    out = tmp_path / 'd.json'
    rep = tmp_path / 'report'
    assert _run(['diagnose', str(bag), '--model', 'supine_planar_rigid', '--nperseg', '512',
                 '--json', str(out), '--report', str(rep), '--quiet']) == 0
    doc = json.loads(out.read_text())
    assert doc['verdict']['effect'] == 'support_compliance', doc['verdict']['summary']
    acc = [c for c in doc['candidates'] if c['accepted']]
    assert acc and acc[0]['effect'] == 'support_compliance'
    p = acc[0]['params']
    # the board: its mass and the Table 14 springs / dampers in parallel
    assert abs(p['support_m_kg']['value'] - LITTER_BOARD_KG) < 0.2 * LITTER_BOARD_KG
    kb = sum(TABLE14[f'kb{i}'] for i in (1, 2, 3))
    assert abs(p['support_k']['value'] / kb - 1.0) < 0.05
    fit = doc['fit']
    assert fit['after'] < 1.3 < fit['before']
    assert fit['heldout_after'] < fit['heldout_before']
    assert fit['heldout_after'] < 1.3
    pngs = sorted(rep.glob('*.png'))
    assert pngs and all(p.stat().st_size > 0 for p in pngs)
    assert (rep / 'index.html').stat().st_size > 0
