# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros analyze`` as a vibration meter on real and faulty recordings: expected numbers and
flags from the independent reference meter of ``iso_reference`` (scipy filters built from the
ISO 8041-1 formulas, not the package's weighting code).

* the shipped faults bag: the two clipped head samples are left out (head VDV z back at the
  clean level, ~2.5 m/s^1.75 instead of 19.5) and overload z is set;
* the one-IMU Phidgets bag in its three formats (ROS 1, sqlite3, mcap) with ``--topic
  platform=/imu/data_raw``: comfort and exposure, no channels, one line why;
* the tram and bus floor CSVs with ``--exposure-hours 8``: A(8) over 8 h, crest factors and
  the additional-methods flags (the bus' x crest factor 17.6);
* two recordings of one day combined; ``--params-file config/comfort.yaml``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import iso_reference as R
from wbv_ros.cli import main
from wbv_ros.core.align import SATURATION_MPS2
from wbv_ros.offline.bag import read_imu_streams

REPO = Path(__file__).resolve().parents[1]
XYZ = 'platform.x,platform.y,platform.z'
PHIDGETS = ('phidgets_imu_upside_down.bag', 'phidgets_imu_upside_down_rosbag2',
            'phidgets_imu_upside_down_mcap')


def run(capsys: pytest.CaptureFixture[str], tmp_path: Path, *argv: str
        ) -> tuple[int, str, dict[str, Any]]:
    out = tmp_path / 'a.json'
    with pytest.raises(SystemExit) as exc:
        main(['analyze', *argv, '--json', str(out)])
    text, err = capsys.readouterr()
    code = int(exc.value.code or 0)
    assert code == 0, err
    return code, text, json.loads(out.read_text())


def check_location(d: dict[str, Any], ref: dict[str, Any], axes: str = 'xyz') -> None:
    for i, a in enumerate(axes):
        assert d['aw'][a] == pytest.approx(ref['aw'][i], rel=0.01), a
        assert d['vdv'][a] == pytest.approx(ref['vdv'][i], rel=0.01), a
        assert d['crest_factor'][a] == pytest.approx(ref['crest'][i], rel=0.02), a
    on, off = R.clear_flags(ref)
    got = {' '.join(r.split()[:-3]) for r in d['additional_methods']['reasons']}
    assert on <= got and not (off & got), (on, off, got)
    assert d['additional_methods']['advised'] == bool(got)


def test_faults_bag_clipped_samples_left_out_overload_marked(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = REPO / 'bags' / 'rig_head_faults_mcap'
    _, text, doc = run(capsys, tmp_path, str(bag))
    head = doc['comfort']['head']
    # reference: the head samples a screen keeps (finite, below 16 g, stamps increasing)
    s = read_imu_streams(bag, {'head': '/wbv/body/head/imu'})['head']
    finite = np.all(np.isfinite(s.acc), axis=1)
    below = np.all(np.abs(np.where(finite[:, None], s.acc, 0.0)) < SATURATION_MPS2, axis=1)
    prev = np.maximum.accumulate(np.concatenate([[s.t_ns[0] - 1], s.t_ns]))[:-1]
    keep = finite & below & (s.t_ns > prev)
    assert np.count_nonzero(~below) == 2
    ref = R.metrics(s.acc[keep], head['fs_hz'])
    check_location(head, ref)
    assert 2.0 < head['vdv']['z'] < 3.2  # not the 19.5 of the clipped samples
    assert head['overload'] == {'x': False, 'y': False, 'z': True}
    assert head['overload_samples']['z'] == 2
    assert doc['comfort']['platform']['overload'] == {'x': False, 'y': False, 'z': False}
    assert head['label'] != 'extremely uncomfortable'
    assert not head['health']['eav_exceeded']
    # the terminal table marks the values computed over the overload and says why
    row = next(ln for ln in text.splitlines() if ln.startswith('head '))
    assert row.count('*') >= 3
    assert 'head: overload on z (ISO 8041-1): 2 sample(s)' in text


@pytest.mark.parametrize('name', PHIDGETS)
def test_one_imu_phidgets_bag_every_format(realdata: Path, tmp_path: Path, name: str,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    path = realdata / 'imu_tools_phidgets' / name
    _, text, doc = run(capsys, tmp_path, str(path), '--topic', 'platform=/imu/data_raw',
                       '--exposure-hours', '8')
    assert doc['channels'] == [] and list(doc['comfort']) == ['platform']
    assert 'no transmissibility: it needs a platform IMU and a body IMU' in text
    d = doc['comfort']['platform']
    s = read_imu_streams(path, {'platform': '/imu/data_raw'})['platform']
    dt = np.diff(s.t_ns)
    fs = 1e9 / float(np.median(dt))  # the sensor's nominal rate (the filters' design rate)
    # the meter's time base is tracked from the stamps (issue 13): the mean rate over the
    # gap-free intervals (this sensor drops ~0.7 % of its samples: 8 ms intervals), so the
    # duration is the stamp time covered, not n / 250 Hz (0.7 % short)
    ok = dt <= 2.5e9 / fs
    mean_rate = np.count_nonzero(ok) * 1e9 / float(np.sum(dt[ok]))
    assert d['fs_hz'] == pytest.approx(mean_rate, rel=1e-4)
    assert d['duration_s'] == pytest.approx(float(np.sum(dt[ok])) / 1e9, rel=1e-3)
    assert d['rate_changes'] >= 1
    ref = R.metrics(s.acc, fs, exposure_s=8 * 3600.0)
    check_location(d, ref)
    assert d['health']['exposure_duration_s'] == pytest.approx(28800.0, rel=1e-12)
    assert d['health']['a8'] == pytest.approx(ref['a8'], rel=0.01)
    assert d['health']['vdv_exposure'] == pytest.approx(ref['vdv_exposure'], rel=0.01)
    assert d['overload'] == {'x': False, 'y': False, 'z': False}
    # z points down (upside down) and is accepted: the weightings remove gravity either way
    assert float(np.mean(s.acc[:, 2])) < -9.0
    assert '8 h' in next(ln for ln in text.splitlines() if ln.startswith('platform '))
    # the three formats give the same numbers
    key = tmp_path.parent / 'phidgets_values.json'
    values = {a: d['aw'][a] for a in 'xyz'}
    if key.exists():
        assert json.loads(key.read_text()) == pytest.approx(values, rel=1e-12)
    key.write_text(json.dumps(values))


def test_one_body_imu_alone(realdata: Path, tmp_path: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    path = realdata / 'imu_tools_phidgets' / PHIDGETS[0]
    _, text, doc = run(capsys, tmp_path, str(path), '--topic', 'head=/imu/data_raw')
    assert doc['channels'] == [] and list(doc['comfort']) == ['head']
    assert 'this recording has body only (head)' in text
    s = read_imu_streams(path, {'head': '/imu/data_raw'})['head']
    ref = R.metrics(s.acc, 1e9 / float(np.median(np.diff(s.t_ns))))
    check_location(doc['comfort']['head'], ref)


@pytest.mark.parametrize('name, vehicle', [('L3_Pionierska_RacianskeMyto.csv', 'tram'),
                                           ('L35_1915_Borska_Zaluhy.csv', 'bus')])
def test_tram_and_bus_daily_exposure_8_h(realdata: Path, tmp_path: Path, name: str,
                                         vehicle: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    path = realdata / 'bratislava_transit_500hz' / name
    _, text, doc = run(capsys, tmp_path, str(path), '--fs', '500', '--columns', XYZ,
                       '--exposure-hours', '8')
    d = doc['comfort']['platform']
    acc = np.loadtxt(path, skiprows=1)
    ref = R.metrics(acc, 500.0, exposure_s=8 * 3600.0)
    check_location(d, ref)
    h = d['health']
    assert h['exposure_duration_s'] == 28800.0
    assert h['a8'] == pytest.approx(ref['a8'], rel=0.01)
    assert h['vdv_exposure'] == pytest.approx(ref['vdv_exposure'], rel=0.01)
    # over 8 h the floor stays below the action value (0.5 m/s², 9.1 m/s^1.75)
    assert 0.1 < h['a8'] < 0.5 and not h['eav_exceeded']
    assert h['a8_axis'] == 'z'
    if vehicle == 'bus':
        assert d['crest_factor']['x'] == pytest.approx(17.6, abs=0.1)
        assert 'crest factor x 17.6 > 9' in d['additional_methods']['reasons']
        assert 'additional methods advised (6.3): crest factor x 17.6 > 9' in text
    row = next(ln for ln in text.splitlines() if ln.startswith('platform '))
    assert f"{h['a8']:.3f}" in row and '8 h' in row
    assert f"{d['crest_factor']['x']:.1f}" in row


def test_two_recordings_of_one_day_combined(realdata: Path, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    d = realdata / 'bratislava_transit_500hz'
    tram, bus = d / 'L3_Pionierska_RacianskeMyto.csv', d / 'L35_1915_Borska_Zaluhy.csv'
    _, _, doc = run(capsys, tmp_path, str(tram), str(bus), '--fs', '500', '--columns', XYZ,
                    '--exposure-hours', '3,5')
    r1 = R.metrics(np.loadtxt(tram, skiprows=1), 500.0)
    r2 = R.metrics(np.loadtxt(bus, skiprows=1), 500.0)
    k = np.array(R.K_HEALTH)
    t1, t2 = 3 * 3600.0, 5 * 3600.0
    a8 = max(math.sqrt(((k[i] * r1['aw'][i]) ** 2 * t1 + (k[i] * r2['aw'][i]) ** 2 * t2)
                       / 28800.0) for i in range(3))
    vdv = max(((k[i] * r1['vdv'][i]) ** 4 * t1 / r1['duration_s']
               + (k[i] * r2['vdv'][i]) ** 4 * t2 / r2['duration_s']) ** 0.25 for i in range(3))
    c = doc['comfort']['platform']
    assert c['recordings'] == 2 and c['combined'] == 'energy_equivalent'
    assert c['health']['exposure_duration_s'] == pytest.approx(t1 + t2)
    assert c['health']['a8'] == pytest.approx(a8, rel=0.01)
    assert c['health']['vdv_exposure'] == pytest.approx(vdv, rel=0.01)
    for i, a in enumerate('xyz'):
        assert c['vdv'][a] == pytest.approx((r1['vdv'][i] ** 4 + r2['vdv'][i] ** 4) ** 0.25,
                                            rel=0.01)
    by = doc['comfort_by_recording']
    assert by[str(tram)]['platform']['health']['exposure_duration_s'] == pytest.approx(t1)
    # one total: shared in proportion to the durations
    _, _, doc = run(capsys, tmp_path, str(tram), str(bus), '--fs', '500', '--columns', XYZ,
                    '--exposure-hours', '8')
    share = 28800.0 * r1['duration_s'] / (r1['duration_s'] + r2['duration_s'])
    assert doc['comfort_by_recording'][str(tram)]['platform']['health'][
        'exposure_duration_s'] == pytest.approx(share, rel=1e-9)


def test_params_file_of_the_comfort_node_accepted(realdata: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    path = realdata / 'bratislava_transit_500hz' / 'L35_1915_Most_Kutiky_neutral.csv'
    cfg = tmp_path / 'graph.yaml'
    cfg.write_text((REPO / 'config' / 'comfort.yaml').read_text().replace(
        'daily_duration_s: 0.0', 'daily_duration_s: 7200.0').replace(
        'posture: seated', 'posture: standing'))
    _, text, doc = run(capsys, tmp_path, str(path), '--fs', '500', '--columns', XYZ,
                       '--params-file', str(cfg))
    d = doc['comfort']['platform']
    assert d['posture'] == 'standing'
    assert d['health']['exposure_duration_s'] == 7200.0
    _, _, doc = run(capsys, tmp_path, str(path), '--fs', '500', '--columns', XYZ,
                    '--params-file', str(REPO / 'config' / 'comfort.yaml'))
    assert doc['comfort']['platform']['posture'] == 'seated'
    with pytest.raises(SystemExit) as exc:
        main(['analyze', str(path), '--fs', '500', '--columns', XYZ, '--exposure-hours', '30'])
    assert exc.value.code == 2
    assert 'exposure-hours' in capsys.readouterr().err
