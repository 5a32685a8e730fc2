# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The kept meter against the old results: ``wbv-ros analyze`` comfort of the sample bags.

``test/data/analyze_comfort_main.json`` holds the comfort block of main before the comfort
subpackage (one meter per axis, the rate fixed from the first 64 stamp intervals). The one
vectorized meter must give the same values to 1e-12 wherever the time base does not enter
(a_w, MTVV, peaks, crest factors, running r.m.s., labels, SEAT a_w, T_w, counters). The rig
bags' stamps jitter, so the tracked rate (the mean over the stamps) differs slightly from the
median of the first intervals: the time-base values must then follow the closed forms
``T' = T r``, ``VDV' = VDV r**0.25``, ``A(8)' = A(8) r**0.5`` with ``r = fs_old / fs_new``,
and ``fs_new`` must be the bag's mean stamp rate (read independently with rosbags).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from wbv_ros.cli.main import main as cli_main
from wbv_ros.offline.bag import read_imu_streams

REPO = Path(__file__).resolve().parents[1]
OLD = json.loads((REPO / 'test' / 'data' / 'analyze_comfort_main.json').read_text())['comfort']
RTOL = 1e-12
SAME = ('aw', 'mtvv', 'peak', 'crest_factor', 'mtvv_ratio', 'vdv_ratio', 'vector_sum', 'label',
        'labels', 'weightings', 'samples', 'gaps', 'overload_samples', 'overload', 'axes',
        'weighted_transmissibility', 'bandwidth_hz', 'additional_methods_advised')


def _close(a: Any, b: Any, rtol: float = RTOL, where: str = '') -> None:
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _close(a[k], b[k], rtol, f'{where}.{k}')
    elif isinstance(a, float) and isinstance(b, float):
        assert b == pytest.approx(a, rel=rtol, abs=0.0), where
    else:
        assert a == b, where


@pytest.fixture(scope='module', params=sorted(OLD))
def analysed(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
             ) -> tuple[str, dict[str, Any]]:
    out = tmp_path_factory.mktemp('json') / 'a.json'
    with pytest.raises(SystemExit) as done:
        cli_main(['analyze', str(REPO / 'bags' / request.param), '--json', str(out)])
    assert done.value.code == 0
    return request.param, json.loads(out.read_text())['comfort']


def test_values_without_time_base_equal_main(analysed: tuple[str, dict[str, Any]]) -> None:
    bag, new = analysed
    for loc, old in OLD[bag].items():
        for key in SAME:
            if key in old:
                _close(old[key], new[loc][key], where=f'{bag}.{loc}.{key}')
        if 'seat' in old:
            _close(old['seat']['aw'], new[loc]['seat']['aw'], where=f'{bag}.{loc}.seat')
        # running r.m.s. and the additional-method flags do not depend on the time base
        _close(old['running_rms'], new[loc]['running_rms'])
        _close(old['additional_methods'], new[loc]['additional_methods'])


def test_time_base_follows_the_mean_stamp_rate(analysed: tuple[str, dict[str, Any]]) -> None:
    bag, new = analysed
    streams = read_imu_streams(REPO / 'bags' / bag,
                               {loc: f'/wbv/{"platform" if loc == "platform" else "body/" + loc}'
                                     '/imu' for loc in OLD[bag]})
    for loc, old in OLD[bag].items():
        t = np.unique(streams[loc].t_ns)
        dt = np.diff(t)
        mean_rate = dt.size * 1e9 / float(dt.sum())  # no gaps in these bags
        assert new[loc]['fs_hz'] == pytest.approx(mean_rate, rel=1e-4)
        r = old['fs_hz'] / new[loc]['fs_hz']
        assert new[loc]['duration_s'] == pytest.approx(old['duration_s'] * r, rel=RTOL)
        # the duration is the stamp time covered (+ one period), not n / (first rate)
        assert new[loc]['duration_s'] == pytest.approx((t[-1] - t[0]) / 1e9 + 1 / mean_rate,
                                                       rel=1e-4)
        for a in 'xyz':
            assert new[loc]['vdv'][a] == pytest.approx(old['vdv'][a] * r ** 0.25, rel=RTOL)
        if old['health'] is not None:
            h, ho = new[loc]['health'], old['health']
            assert h['a8'] == pytest.approx(ho['a8'] * r ** 0.5, rel=RTOL)
            assert h['vdv_exposure'] == pytest.approx(ho['vdv_exposure'] * r ** 0.25, rel=RTOL)
            assert h['time_to_eav_s'] == pytest.approx(ho['time_to_eav_s'], rel=RTOL)
        assert new[loc]['rate_changes'] == (0 if r == 1.0 else 1)
        assert new[loc]['screened'] == {'saturated': 0, 'non_finite': 0, 'duplicates': 0,
                                        'out_of_order': 0}
