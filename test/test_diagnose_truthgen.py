# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The independent truth generator of the diagnosis suite (bench/truthgen) against the catalog,
closed forms and the product's bag reader.

The generator's mechanics share no model-building code with ``wbv_ros.core.models``: agreement
of the two on the nominal structures (to the difference of their gravity constants) is a check
of both.
"""

from __future__ import annotations

from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))

from truthgen import (  # noqa: E402
    mechanics as M,
    recorder as R,
    structures as S,
)
from wbv_ros.core.models import build_model  # noqa: E402

F = np.geomspace(0.5, 20.0, 30)


def _sheet(model) -> dict:
    return {k: p.value for k, p in model.params.items() if isinstance(p.value, (int, float))}


@pytest.mark.parametrize('name, build, fx, overrides', [
    ('supine_planar_rigid', S.supine, {}, None),
    ('supine_planar_litter', S.supine, {'board': {'m': 8.0}}, {'litter_form': 'series'}),
    ('seated_headneck_1dof_passive', S.seated_1dof, {}, None),
    ('seated_headneck_2dof_passive', S.seated_2dof, {}, None),
])
def test_nominal_structures_agree_with_the_catalog(name, build, fx, overrides) -> None:
    cat = build_model(name, 70.0, 1.75, overrides=overrides)
    mech = build(_sheet(cat), fx)
    h_truth = M.frequency_response(mech, F)
    h_cat = cat.frequency_response(F)
    for oi, out in enumerate(cat.output_labels):
        seg, ax = out.split('.')
        for ii, inp in enumerate(cat.input_labels):
            ht = h_truth[seg][:, 'xyz'.index(ax), 'xyz'.index(inp.split('.')[1])]
            ref = h_cat[oi, ii]
            # 9.80665 (truth) against the catalog's 9.81 m/s^2 on the seated pendulums
            np.testing.assert_allclose(ht, ref, rtol=5e-3, atol=1e-3 * np.abs(ref).max())


def test_planar_supine_fore_aft_is_decoupled_unless_the_support_is_inclined() -> None:
    sheet = _sheet(build_model('supine_planar_rigid'))
    level = M.frequency_response(S.supine(sheet), F)['head']
    assert np.abs(level[:, 0, 2]).max() < 1e-9          # head.x / platform.z
    tilted = M.frequency_response(S.supine(sheet, {'incline_deg': 2.0}), F)['head']
    # support frame: the platform's vertical has a fore-aft component sin(2 deg) at 0 Hz,
    # amplified by the body's fore-aft shear mode
    assert np.abs(tilted[:, 0, 2]).max() > 0.0
    skew = M.frequency_response(S.supine(sheet, {'contact_skew_deg': 5.0}), F)['sternum']
    assert np.abs(skew[:, 0, 2]).max() > 0.01


def test_lever_arm_adds_pitch_times_distance() -> None:
    sheet = _sheet(build_model('supine_planar_rigid'))
    mech0 = S.supine(sheet)
    mech1 = S.supine(sheet, offsets={'head': (0.05, 0.04)})
    j0, a0 = mech0.sensor_maps()['head']
    j1, _ = mech1.sensor_maps()['head']
    np.testing.assert_allclose(j1[2] - j0[2], 0.05 * a0, atol=1e-8)    # z: + r_x theta
    np.testing.assert_allclose(j1[0] - j0[0], -0.04 * a0, atol=1e-8)   # x: - r_z theta


def test_foh_simulation_matches_the_frequency_response_on_a_sine() -> None:
    sheet = _sheet(build_model('supine_planar_rigid'))
    mech = S.supine(sheet)
    m, c, k, b = mech.matrices()
    n = mech.n
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
    bm = np.vstack([np.zeros((n, 3)), minv @ b])
    fs, f0 = 2000.0, 9.0
    t = np.arange(int(6 * fs)) / fs
    u = np.zeros((t.size, 3))
    u[:, 2] = np.sin(2 * np.pi * f0 * t)
    x = M.simulate_linear(a, bm, u, fs)
    q, qd = x[:, :n], x[:, n:]
    qdd = (-q @ k.T - qd @ c.T + u @ b.T) @ minv.T
    jac, _ = mech.sensor_maps()['sternum']
    y = u[:, 2] + qdd @ jac[2]
    tail = t > 4.0
    # least-squares phasor of the steady state
    basis = np.column_stack([np.sin(2 * np.pi * f0 * t[tail]), np.cos(2 * np.pi * f0 * t[tail])])
    coef = np.linalg.lstsq(basis, y[tail], rcond=None)[0]
    h_sim = coef[0] + 1j * coef[1]
    h_ref = M.frequency_response(mech, np.array([f0]))['sternum'][0, 2, 2]
    assert abs(h_sim / h_ref - 1.0) < 1e-4


def test_recording_has_the_sensor_realities_and_reads_back(tmp_path: Path) -> None:
    from wbv_ros.offline.bag import read_imu_streams
    sheet = _sheet(build_model('supine_planar_rigid'))
    rec = R.record(S.supine(sheet), {}, duration_s=6.0, seed=2, kind='pink',
                   platform=R.ImuSpec(250.0), body={'head': R.ImuSpec(120.0),
                                                    'sternum': R.ImuSpec(400.0)})
    bag = R.write_bag(tmp_path / 'rec', rec)
    streams = read_imu_streams(bag, {'platform': '/wbv/platform/imu',
                                     'head': '/wbv/body/head/imu',
                                     'sternum': '/wbv/body/sternum/imu'})
    for role, rate in (('platform', 250.0), ('head', 120.0), ('sternum', 400.0)):
        s = streams[role]
        dt = np.diff(s.t_ns) * 1e-9
        assert abs(np.mean(dt) * rate - 1.0) < 1e-3                   # its own rate
        assert np.abs(dt - 1.0 / rate).max() <= 1.0e-3 + 1e-6         # +/-0.5 ms jitter
        assert 9.5 < np.mean(s.acc[:, 2]) < 10.1                      # gravity on z (+bias)
    # the body IMU reports angular rate (pitch rate on y)
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conn = [c for c in reader.connections if c.topic == '/wbv/body/head/imu']
        msgs = [(ts, reader.deserialize(raw, c.msgtype))
                for c, ts, raw in reader.messages(connections=conn)]
    wy = [m.angular_velocity.y for _, m in msgs]
    assert np.std(wy) > 0.0
    # logged after the stamp (transport lag)
    lag = [ts - (m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec) for ts, m in msgs]
    assert min(lag) > 0


def test_vehicle_floor_is_read_at_run_time() -> None:
    if not R.REALDATA.is_dir():
        pytest.skip('../shared/realdata is not beside this checkout')
    a = R.vehicle_floor(np.random.default_rng(0), 20000, 2000.0)
    assert a.shape == (20000, 3) and np.all(np.std(a, axis=0) > 0.01)
    assert np.abs(np.mean(a, axis=0)).max() < 0.1        # gravity removed
