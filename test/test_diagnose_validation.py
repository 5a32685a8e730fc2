# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
A fixed subset of bench/validate_diagnosis.py (its own time-domain generator).

Cases with a poor passive re-fit (delay 7 ms, litter board mode at 12 Hz) are the ones where
the re-fit absorbs part of the effect; the controls must stay ``none`` / ``unexplained``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys
from types import ModuleType

import pytest

_PATH = Path(__file__).resolve().parents[1] / 'bench' / 'validate_diagnosis.py'


def _module() -> ModuleType:
    spec = importlib.util.spec_from_file_location('validate_diagnosis', _PATH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules['validate_diagnosis'] = mod
    spec.loader.exec_module(mod)
    return mod


V = _module()
SUBSET = ('7 ms', 'k_b x4', 'k x1.3, c x0.8 #0', 'head gain x1.05')


@pytest.fixture(scope='module')
def rows() -> list[dict]:
    cases = [c for c in V.cases(False, 60.0, 256) if c.level in SUBSET]
    assert len(cases) == len(SUBSET)
    return [V.run_case(c, 5) for c in cases]


def test_subset_verdicts_and_heldout(rows: list[dict]) -> None:
    for r in rows:
        assert r['correct'], (r['truth'], r['level'], r['verdict'], r['summary'])
        if r['expected'] not in ('none', 'unexplained'):
            assert r['heldout_after'] < r['heldout_before']
            assert r['concealment_excess'] > 0
    rep = V.report(rows)
    assert all(a['accuracy'] == 1.0 for a in rep['accuracy'].values())
    assert all(f['false_alarms'] == 0 for f in rep['false_alarm'].values())
    assert rep['heldout_correct']['n'] == 2 and rep['heldout_correct']['all_improve']


def test_generator_is_unbiased_for_the_truth() -> None:
    from wbv_ros.core.diagnose import diagnose
    from wbv_ros.core.models import build_model
    truth = build_model('supine_planar_rigid', overrides={'delay_s': 0.007})
    u, y, ins, outs = V.record(truth, 60.0, 3)
    full, _ = V.welch_halves(u, y, ins, outs, 256, 'truth')
    d = diagnose(truth, [full], refit=False)
    assert d.fit['before'] < 1.3 and d.effect == 'none', d.summary


def test_wilson_interval() -> None:
    lo, hi = V.wilson(9, 10)
    assert abs(lo - 0.5958) < 1e-3 and abs(hi - 0.9821) < 1e-3
    assert V.wilson(0, 0) == (0.0, 1.0)
