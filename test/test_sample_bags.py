# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The committed sample bags hold what bags/README.md says, and make_bags.py re-creates them."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from conftest import REPO
from wbv_ros.offline.bag import read_imu_streams

BAGS = REPO / 'bags'
COUNTS = {
    'rig_head_mcap': {'/wbv/platform/imu': 2000, '/wbv/body/head/imu': 2500},
    'rig_trunk_sqlite3': {'/wbv/platform/imu': 1600, '/wbv/body/sternum/imu': 1600,
                          '/wbv/body/pelvis/imu': 3200},
    'rig_head_faults_mcap': {'/wbv/platform/imu': 2000, '/wbv/body/head/imu': 2376},
}


@pytest.mark.parametrize('name', sorted(COUNTS))
def test_topics_and_counts(name):
    with AnyReader([BAGS / name]) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == COUNTS[name]


def test_fault_bag_counters(tmp_path):
    out = tmp_path / 'f.json'
    r = subprocess.run([sys.executable, '-m', 'wbv_ros.cli', 'analyze',
                        str(BAGS / 'rig_head_faults_mcap'), '--json', str(out), '--quiet',
                        '--nperseg', '256'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    health = next(iter(json.loads(out.read_text())['health'].values()))
    head = health['streams']['head']
    for key, value in dict(breaks=1, non_finite=1, saturated=2, bridged_gaps=1,
                           duplicates=1, out_of_order=1).items():
        assert head[key] == value, key
    assert health['discarded_samples'] > 0
    assert health['streams']['platform']['accepted'] == 2000


def test_make_bags_recreates_the_committed_bags(tmp_path, monkeypatch):
    import importlib.util
    spec = importlib.util.spec_from_file_location('make_bags', BAGS / 'make_bags.py')
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, 'HERE', tmp_path)
    mod.main()
    for name, counts in COUNTS.items():
        roles = {t: t for t in counts}
        a = read_imu_streams(BAGS / name, roles)
        b = read_imu_streams(tmp_path / name, roles)
        for t in counts:
            assert np.array_equal(a[t].t_ns, b[t].t_ns), (name, t)
            # Values to floating-point tolerance: the simulation is re-run with whatever numpy
            # and scipy are installed, and their last bits differ between versions.
            np.testing.assert_allclose(b[t].acc, a[t].acc, rtol=1e-9, atol=1e-9,
                                       equal_nan=True, err_msg=f'{name} {t}')
