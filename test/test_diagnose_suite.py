# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
A fixed subset of the bag suite (bench/validate_diagnosis_bags.py): recordings of the
independent truth generator (bench/truthgen) written as rosbag2 bags and diagnosed through
the ``wbv-ros diagnose`` command line, as a user runs it.

One case per effect class the diagnosis names today and one clean control per IMU rate;
effect classes it misses on these recordings are listed in ``KNOWN_MISSES`` (not asserted,
so the test is not weakened into passing).
"""

from __future__ import annotations

from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))

from truthgen import cases as C  # noqa: E402
import validate_diagnosis_bags as V  # noqa: E402

pytestmark = pytest.mark.slow
DURATION_S = 40.0
SEED = 11
CATALOGUE = {c.cid: c for c in C.catalogue()}
#: case id -> what it is (the expected verdict is the case's own)
SUBSET = {
    'c001': 'time_delay: body IMU stream latency 12 ms',
    'c004': 'time_delay: neck reflex delayed 40 ms inside the loop (seated 1-DOF)',
    'c025': 'support_compliance: cushion 3 kg at 8 Hz under the trunk',
    'c008': 'sensor_offset: head IMU 5 cm above the segment point (fore-aft cross channel)',
    'c020': 'wobbling_mass: 5 kg on the torso at 6 Hz',
    'c030': 'muscle: Hill-type neck muscle, k_se 20 N m/rad (seated 1-DOF)',
    'c014': 'cross_axis_coupling: support inclined 2 deg',
    'c023': 'support_compliance: litter board 8 kg on springs x4',
    'c029': 'amplitude_softening: k, c ~ a^-0.1 across three magnitudes',
    'c033': 'clean 100 Hz (supine)',
    'c041': 'clean 120 Hz (seated 1-DOF)',
    'c049': 'clean 200 Hz (seated 2-DOF)',
    'c057': 'clean 250 Hz (supine)',
    'c065': 'clean 400 Hz (seated 1-DOF)',
}
#: recovered element parameters (truth inside)
PARAMS = {
    'c001': {'latency_head_s': (0.011, 0.013), 'latency_sternum_s': (0.011, 0.013)},
    'c014': {'incline_deg': (1.5, 2.5)},
    'c004': {'reflex_delay_s': (0.03, 0.05)},
}
#: recovered element parameters checked against the truth with their own standard error:
#: truth, largest relative SE (the 3 kg cushion: ±0.25 kg at 60 s, ±1 kg at 40 s on seed 11)
TRUTH_SE = {'c025': {'cushion_m_kg': (3.0, 0.5)}}
#: effect classes whose case the diagnosis gets wrong today (see the README's validation)
KNOWN_MISSES: dict[str, str] = {}


@pytest.mark.parametrize('cid', sorted(SUBSET))
def test_subset_case_through_bags_and_the_cli(cid: str, tmp_path: Path) -> None:
    case = CATALOGUE[cid]
    side = C.generate(case, SEED, tmp_path, DURATION_S)
    assert all(Path(b, 'metadata.yaml').is_file() for b in side['bags'])
    doc, err, _ = V.diagnose_cli(side, case, tmp_path / 'd.json', in_process=True)
    assert doc is not None, err
    assert doc['schema'] == 'wbv_ros.diagnosis/1'
    effect = doc['verdict']['effect']
    assert effect == case.expected, (SUBSET[cid], doc['verdict']['summary'])
    if case.control:
        assert not any(c['accepted'] for c in doc['candidates'])
        return
    named = next(c for c in doc['candidates'] if c['accepted'] and c['effect'] == effect)
    ev = named['evidence']
    for key, (lo, hi) in PARAMS.get(cid, {}).items():
        assert lo < abs(named['params'][key]['value']) < hi, (key, named['params'][key])
    for key, (truth, rel) in TRUTH_SE.get(cid, {}).items():
        p = named['params'][key]
        assert 0 < p['se'] <= rel * truth and abs(p['value'] - truth) <= 3 * p['se'], (key, p)
    if ev.get('aspect') == 'cross':
        # found in a channel the model predicts as zero
        assert any(m['aspect'] == 'cross' for m in doc['mismatches'])
    else:
        fit = doc['fit']
        assert fit['after'] < fit['before']
        if fit['heldout_before'] is not None:
            assert fit['heldout_after'] < fit['heldout_before']
