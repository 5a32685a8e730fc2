# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Sensor mounting: rotations against scipy, the gravity estimate, and a tilted-sensor bag.

The tilted bag is the simulated rig with a known rotation applied to each IMU (scipy
``Rotation``, the independent truth): analysed with the mounting given it must give the
untilted recording's numbers, and the gravity estimate must read back the applied tilt.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from wbv_ros.cli import main
from wbv_ros.core.errors import ConfigError, DataError
from wbv_ros.core.mounting import (
    gravity_estimate,
    GravityTracker,
    level_mounting,
    Mounting,
    parse_mountings,
    parse_window,
    STANDARD_GRAVITY,
)
from wbv_ros.core.rig import record, RigConfig
from wbv_ros.offline.bag import default_topics, ImuSeries, read_imu_streams, write_imu_bag

RPY = [(0.0, 0.0, 0.0), (20.0, -30.0, 40.0), (180.0, 0.0, 90.0), (-75.0, 89.0, 170.0),
       (5.0, 12.0, -135.0), (0.0, 90.0, 0.0)]


# ------------------------------------------------------------------------------ rotations
@pytest.mark.parametrize('rpy', RPY)
def test_rpy_and_quaternion_match_scipy(rpy: tuple[float, float, float]) -> None:
    truth = Rotation.from_euler('xyz', rpy, degrees=True)  # fixed axes = tf2 setRPY
    m = Mounting.from_rpy_deg(*rpy)
    assert np.allclose(m.matrix, truth.as_matrix(), atol=1e-12)
    v = np.random.default_rng(1).standard_normal((50, 3))
    assert np.allclose(m.apply(v), truth.apply(v), atol=1e-12)
    q = Mounting.from_quaternion(*truth.as_quat())
    assert np.allclose(q.matrix, truth.as_matrix(), atol=1e-12)
    assert np.allclose(m.quaternion(), truth.as_quat(canonical=True), atol=1e-9) or \
        np.allclose(m.quaternion(), -truth.as_quat(canonical=True), atol=1e-9)
    back = Rotation.from_euler('xyz', m.rpy_deg(), degrees=True)
    assert np.allclose(back.as_matrix(), truth.as_matrix(), atol=1e-9)


def test_clipped_rows_pass_unrotated_so_the_screen_still_sees_them() -> None:
    m = Mounting.from_rpy_deg(0.0, 45.0, 0.0)
    v = np.array([[156.9, 0.0, 9.8], [1.0, 0.0, 9.8]])
    out = m.apply(v, keep_level=156.9)
    assert np.array_equal(out[0], v[0])            # stays at the clipping level
    assert np.allclose(out[1], Rotation.from_euler('y', 45, degrees=True).apply(v[1]))


@pytest.mark.parametrize('text, msg', [
    ('head=1,2', 'roll,pitch,yaw'), ('head', 'location=roll'), ('head=a,b,c', 'roll,pitch'),
    ('head=quat:0,0,0,2', 'norm 1'), ('head=0,0,0 head=1,0,0', 'twice'),
    ('=0,0,0', 'location='), ('head=nan,0,0', 'roll,pitch')])
def test_bad_mountings_are_refused_naming_the_item(text: str, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        parse_mountings(text)


def test_mountings_parse_from_one_string_or_items_and_drop_identities() -> None:
    got = parse_mountings('head=0,90,0; platform=quat:0,0,0,1 sternum=rpy:10,0,0')
    assert set(got) == {'head', 'sternum'}        # the identity quaternion rotates nothing
    assert np.allclose(got['head'].matrix, Rotation.from_euler('y', 90, degrees=True)
                       .as_matrix())
    with pytest.raises(ConfigError, match='not a sensor here'):
        parse_mountings(['pelvis=0,0,1'], known=['platform', 'head'])
    assert parse_window('0,5') == (0.0, 5.0) and parse_window('3') == (0.0, 3.0)
    with pytest.raises(ConfigError, match='start < end'):
        parse_window('5,1')


# -------------------------------------------------------------------------------- gravity
def _rest(rpy: tuple[float, float, float], gain: float = 1.0, n: int = 2000,
          noise: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """A sensor at rest mounted with ``rpy``: gravity R^T (0, 0, g) plus noise."""
    rng = np.random.default_rng(7)
    g = Rotation.from_euler('xyz', rpy, degrees=True).inv().apply([0.0, 0.0, STANDARD_GRAVITY])
    t = np.arange(n, dtype=np.int64) * 5_000_000
    return t, gain * (g + noise * rng.standard_normal((n, 3)))


def test_gravity_reads_back_roll_pitch_tilt_and_a_three_percent_gain_error() -> None:
    t, acc = _rest((12.0, -7.0, 63.0), gain=1.03)  # yaw is not observable from gravity
    est = gravity_estimate(t, acc, name='head')
    assert est is not None
    assert est.magnitude_mps2 == pytest.approx(10.10, abs=0.01)   # 1.03 * 9.80665
    assert est.gain == pytest.approx(1.03, abs=1e-3)
    assert est.roll_deg == pytest.approx(12.0, abs=0.05)
    assert est.pitch_deg == pytest.approx(-7.0, abs=0.05)
    tilt = math.degrees(math.acos(math.cos(math.radians(12)) * math.cos(math.radians(7))))
    assert est.tilt_deg == pytest.approx(tilt, abs=0.05)
    assert any('off the z axis' in w for w in est.warnings)
    assert any('+3.0 %' in w and 'gain' in w for w in est.warnings)
    # Levelling takes the tilt out (yaw stays): the levelled mean lies on +z.
    lev = level_mounting(est)
    assert np.allclose(lev.apply(acc.mean(axis=0)[None])[0, :2], 0.0, atol=1e-9)
    # With the mounting given, the warnings are judged after it: only the gain is left.
    est2 = gravity_estimate(t, acc, mounting=Mounting.from_rpy_deg(12.0, -7.0, 63.0))
    assert est2 is not None and est2.residual_tilt_deg == pytest.approx(0.0, abs=0.05)
    assert [w for w in est2.warnings if 'gain' not in w] == []


def test_upside_down_and_gravity_free_streams() -> None:
    t, acc = _rest((180.0, 0.0, 0.0))
    est = gravity_estimate(t, acc, name='platform')
    assert est is not None and est.tilt_deg == pytest.approx(180.0, abs=0.5)
    assert 'points down the z axis' in est.warnings[0]
    free = gravity_estimate(t, acc - acc.mean(axis=0), name='x')
    assert free is not None and not free.has_gravity and free.warnings == ()
    with pytest.raises(DataError, match='not gravity'):
        level_mounting(free)
    # The live tracker (first window_s of the stream) agrees with the offline estimate.
    tr = GravityTracker('platform', window_s=5.0)
    for k in range(0, t.size, 300):
        tr.push(t[k:k + 300], acc[k:k + 300])
    live = tr.estimate()
    off = gravity_estimate(t, acc, (0.0, 5.0), name='platform')
    assert live is not None and off is not None and live.samples == off.samples
    assert np.allclose(live.vector, off.vector, atol=1e-12)


def test_phidgets_upside_down_recording_is_flagged(realdata: Path) -> None:
    bag = realdata / 'imu_tools_phidgets' / 'phidgets_imu_upside_down.bag'
    s = read_imu_streams(bag, {'platform': '/imu/data_raw'})['platform']
    est = gravity_estimate(s.t_ns, s.acc, name='platform')
    assert est is not None
    # SOURCES.md: mean acceleration about (-0.17, -0.09, -9.88) m/s^2.
    assert est.vector[2] == pytest.approx(-9.88, abs=0.02)
    assert est.tilt_deg == pytest.approx(178.9, abs=0.3)
    assert est.gain == pytest.approx(9.88 / STANDARD_GRAVITY, abs=0.003)
    assert 'upside-down' in est.warnings[0]
    fixed = gravity_estimate(s.t_ns, s.acc, mounting=Mounting.from_rpy_deg(180.0, 0.0, 0.0))
    assert fixed is not None and not any('z axis' in w for w in fixed.warnings)


# --------------------------------------------------------------------- tilted-sensor bag
HEAD_RPY = (25.0, -40.0, 30.0)
PLATFORM_RPY = (180.0, 0.0, 90.0)    # upside down and turned, like the Phidgets recording


@pytest.fixture(scope='module')
def rig_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same rig recording aligned and with each IMU tilted by a known rotation."""
    root = tmp_path_factory.mktemp('mounting')
    rec = record(RigConfig(segments=('head',), seed=4), 45.0, start_ns=1_700_000_000 * 10 ** 9)
    topics = default_topics(['head'])
    tilt = {'platform': PLATFORM_RPY, 'head': HEAD_RPY}
    out = {}
    for kind in ('aligned', 'tilted'):
        streams = {}
        for name, c in rec.items():
            acc = c.acc
            if kind == 'tilted':  # what a sensor mounted with R reads: R^T a_iso
                acc = Rotation.from_euler('xyz', tilt[name], degrees=True).inv().apply(acc)
            streams[topics[name]] = ImuSeries(c.t_ns, acc, f'{name}_imu')
        out[kind] = write_imu_bag(root / kind, streams, storage='mcap')
    return out


def _analyze(argv: list[str], tmp: Path, name: str, capsys: pytest.CaptureFixture[str]
             ) -> tuple[dict, str]:
    path = tmp / f'{name}.json'
    with pytest.raises(SystemExit) as ex:
        main(['analyze', *argv, '--json', str(path), '--nperseg', '512'])
    err = capsys.readouterr().err
    assert ex.value.code == 0, err
    return json.loads(path.read_text()), err


def _h1(doc: dict, out: str, inp: str) -> np.ndarray:
    ch = next(c for c in doc['channels'] if c['output'] == out and c['input'] == inp)
    return np.array(ch['h1_magnitude'])


def test_tilted_bag_with_its_mounting_gives_the_aligned_numbers(
        rig_bags: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ref, err = _analyze([str(rig_bags['aligned'])], tmp_path, 'ref', capsys)
    assert 'warning' not in err
    mount = ['--mounting', 'head=' + ','.join(map(str, HEAD_RPY)),
             '--mounting', 'platform=' + ','.join(map(str, PLATFORM_RPY))]
    got, err = _analyze([str(rig_bags['tilted']), *mount], tmp_path, 'mounted', capsys)
    assert 'warning' not in err
    # Same a_w and H1 (the rotation and its inverse cancel to rounding): 1e-9 relative.
    for loc in ('platform', 'head'):
        for a in 'xyz':
            assert got['comfort'][loc]['aw'][a] == pytest.approx(ref['comfort'][loc]['aw'][a],
                                                                 rel=1e-9)
    for o in 'xyz':
        assert np.allclose(_h1(got, f'head.{o}', f'platform.{o}'),
                           _h1(ref, f'head.{o}', f'platform.{o}'), rtol=1e-9, atol=1e-12)
    # The gravity estimate reads back the applied tilt (roll and pitch; the vibration's mean
    # and the rig's bias leave < 0.5 deg), and nothing is left after the mounting.
    sensors = got['sensors'][str(rig_bags['tilted'])]
    g = sensors['head']['gravity']
    assert g['roll_deg'] == pytest.approx(HEAD_RPY[0], abs=0.5)
    assert g['pitch_deg'] == pytest.approx(HEAD_RPY[1], abs=0.5)
    tilt = math.degrees(math.acos(math.cos(math.radians(HEAD_RPY[0]))
                                  * math.cos(math.radians(HEAD_RPY[1]))))
    assert g['tilt_deg'] == pytest.approx(tilt, abs=0.5)
    assert g['residual_tilt_deg'] == pytest.approx(0.0, abs=0.5)
    assert g['gain'] == pytest.approx(1.0, abs=0.01) and g['warnings'] == []
    assert sensors['platform']['gravity']['tilt_deg'] == pytest.approx(180.0, abs=0.5)
    assert sensors['head']['mounting']['rpy_deg'] == pytest.approx(list(HEAD_RPY), abs=1e-6)
    assert ref['sensors'][str(rig_bags['aligned'])]['head']['mounting'] is None


def test_tilted_bag_without_mounting_warns_and_differs(
        rig_bags: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ref, _ = _analyze([str(rig_bags['aligned'])], tmp_path, 'ref', capsys)
    raw, err = _analyze([str(rig_bags['tilted'])], tmp_path, 'raw', capsys)
    assert 'warning: platform: gravity points down the z axis' in err
    assert 'warning: head: gravity lies 46.' in err        # acos(cos 25 cos 40) = 46.1 deg
    assert raw['sensors'][str(rig_bags['tilted'])]['head']['mounting'] is None
    assert abs(raw['comfort']['head']['aw']['z'] / ref['comfort']['head']['aw']['z'] - 1) > 0.1
    # Levelling from rest takes roll and pitch out (yaw stays: gravity cannot see it), so the
    # vertical a_w comes back within 1 %.
    lev, err = _analyze([str(rig_bags['tilted']), '--level-from-rest', '0,45'], tmp_path,
                        'levelled', capsys)
    assert 'warning' not in err
    for loc in ('platform', 'head'):
        assert lev['comfort'][loc]['aw']['z'] == pytest.approx(ref['comfort'][loc]['aw']['z'],
                                                               rel=0.01)
    m = lev['sensors'][str(rig_bags['tilted'])]['head']['mounting']
    assert m['source'] == 'level_from_rest'


@pytest.mark.parametrize('argv, msg', [
    (['--mounting', 'head=1,2'], 'roll,pitch,yaw'),
    (['--mounting', 'knee=0,0,10'], 'no such sensor'),
    (['--level-from-rest', '5,1'], 'start < end'),
    (['--level-from-rest', '100,200'], 'no sample of platform in that window')])
def test_bad_mounting_options_exit_2_with_one_line(
        rig_bags: dict[str, Path], argv: list[str], msg: str,
        capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ex:
        main(['analyze', str(rig_bags['aligned']), *argv])
    err = capsys.readouterr().err
    assert ex.value.code == 2
    assert len(err.strip().splitlines()) == 1 and msg in err, err


def test_params_file_mounting_is_the_nodes_parameter(rig_bags: dict[str, Path], tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    ref, _ = _analyze([str(rig_bags['aligned'])], tmp_path, 'ref', capsys)
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    welch:\n      nperseg: 512\n'
                      f"    mounting: 'head={','.join(map(str, HEAD_RPY))}; "
                      f"platform={','.join(map(str, PLATFORM_RPY))}'\n")
    got, err = _analyze([str(rig_bags['tilted']), '--params-file', str(params), '--fs', 'auto'],
                        tmp_path, 'params', capsys)
    assert 'warning' not in err
    assert got['comfort']['head']['aw']['z'] == pytest.approx(ref['comfort']['head']['aw']['z'],
                                                              rel=1e-9)


def test_diagnose_gravity_evidence_names_the_tilted_sensors(rig_bags: dict[str, Path]) -> None:
    from wbv_ros.offline.recording import MountingOptions, read_recording
    from wbv_ros.offline.report_diagnose import gravity_evidence
    rec = read_recording(rig_bags['tilted'], {})
    ev = gravity_evidence({rec.path: rec.sensors})
    assert {e['sensor'] for e in ev} == {'platform', 'head'}
    head = next(e for e in ev if e['sensor'] == 'head')
    assert head['roll_deg'] == pytest.approx(HEAD_RPY[0], abs=0.5)
    mounted = read_recording(rig_bags['tilted'], {}, options=MountingOptions(
        {'head': Mounting.from_rpy_deg(*HEAD_RPY),
         'platform': Mounting.from_rpy_deg(*PLATFORM_RPY)}))
    assert gravity_evidence({mounted.path: mounted.sensors}) == []


@pytest.mark.parametrize('name, gain, tilt', [('L3_Pionierska_RacianskeMyto.csv', 1.036, 1.5),
                                              ('L35_1915_Most_Kutiky_neutral.csv', 1.033, 3.5)])
def test_transit_floor_csvs_show_the_plus_three_percent_gain(realdata: Path, name: str,
                                                             gain: float, tilt: float) -> None:
    # SOURCES.md: z mean 10.1-10.15 m/s^2, "scale/offset off by about +3 %".
    from wbv_ros.offline.recording import read_recording
    rec = read_recording(realdata / 'bratislava_transit_500hz' / name, {}, fs=500.0,
                         columns=['platform.x', 'platform.y', 'platform.z'])
    g = rec.sensors['platform']['gravity']
    assert g['gain'] == pytest.approx(gain, abs=0.002)
    assert g['tilt_deg'] == pytest.approx(tilt, abs=0.1)
    assert rec.warnings == [w for w in rec.warnings if 'gain' in w] and len(rec.warnings) == 1
    assert '+3.' in rec.warnings[0] and rec.sensors['platform']['mounting'] is None
