# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The meter's overload indication, partial-exposure combination and exposure record (core).

Truths: a clean recording (the clipped one must give its VDV within 1 %), the ISO 2631-1 /
2002/44/EC combination formulas written out here, and hand-made corrupt records.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wbv_ros.core.align import AlignConfig, SATURATION_MPS2, screen_samples, StreamAligner
from wbv_ros.core.comfort import (
    combine_metrics,
    ComfortMeter,
    health_exposure,
    LocationMeter,
    MeterSettings,
    preset,
    split_exposure,
    T0_S,
)
from wbv_ros.core.errors import ConfigError
from wbv_ros.core.exposure_record import read_record, record_doc, RecordError, write_record
from wbv_ros.core.params import COMFORT_PARAMS, load_node_params, TRANSMISSIBILITY_PARAMS
from wbv_ros.core.rig import record, RigConfig

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def head() -> tuple[np.ndarray, np.ndarray]:
    rec = record(RigConfig(), duration_s=20.0, start_ns=1_700_000_000 * 10**9)
    return rec['head'].t_ns, rec['head'].acc


def _metered(t: np.ndarray, acc: np.ndarray) -> LocationMeter:
    lm = LocationMeter('head', MeterSettings())
    for k in range(0, t.size, 100):  # live-sized pushes
        lm.push(t[k:k + 100], acc[k:k + 100])
    return lm


def test_clipped_samples_same_vdv_overload_only_where_clipped(head) -> None:
    t, acc = head
    clipped = acc.copy()
    idx = [900, 901, 2500]
    clipped[idx, 2] = SATURATION_MPS2  # a 16 g sensor at its range
    clean, dirty = _metered(t, acc).metrics(), _metered(t, clipped)
    m = dirty.metrics()
    for i in range(3):
        assert m.vdv[i] == pytest.approx(clean.vdv[i], rel=0.01)
        assert m.a_w[i] == pytest.approx(clean.a_w[i], rel=0.01)
    assert m.overload == (False, False, True) and clean.overload == (False, False, False)
    assert dirty.counters.saturated == 3 and dirty.overload_samples.tolist() == [0, 0, 3]
    # what the bug did: the clipped samples in the meter multiply the VDV
    raw = ComfortMeter(dirty.fs)
    raw.update(clipped)
    assert raw.metrics().vdv[2] > 3.0 * clean.vdv[2]


def test_one_screen_one_clipping_level_for_every_consumer() -> None:
    t = np.arange(5, dtype=np.int64) * 5_000_000
    acc = np.zeros((5, 3))
    acc[2, 1] = -SATURATION_MPS2
    sc = screen_samples('s', t, acc, None)  # the default level is the shared one
    assert sc.saturated == 1 and sc.saturated_axes == (0, 1, 0) and sc.t.size == 4
    assert AlignConfig(fs=200.0).saturation_mps2 == SATURATION_MPS2
    assert MeterSettings().saturation_mps2 == SATURATION_MPS2
    al = StreamAligner(AlignConfig(fs=200.0), ['a'])
    al.push('a', t, acc)
    assert al.counters()['a'].saturated == 1


def _part(fs: float, seconds: float, rms: float, seed: int):
    rng = np.random.default_rng(seed)
    m = ComfortMeter(fs)
    m.update(rms * rng.standard_normal((int(seconds * fs), 3)) + [0, 0, 9.81])
    return m.metrics()


def test_combined_partial_exposures_energy_and_fourth_power_sums() -> None:
    p1, p2 = _part(200.0, 30.0, 0.3, 1), _part(200.0, 20.0, 0.8, 2)
    t1, t2 = 2 * 3600.0, 5 * 3600.0  # exposure times the two parts stand for
    c = combine_metrics([p1, p2], [t1, t2])
    k = np.array([1.4, 1.4, 1.0])
    a8_axes = [math.sqrt(((k[i] * p1.a_w[i]) ** 2 * t1 + (k[i] * p2.a_w[i]) ** 2 * t2) / T0_S)
               for i in range(3)]
    vdv_axes = [((k[i] * p1.vdv[i]) ** 4 * t1 / 30.0 + (k[i] * p2.vdv[i]) ** 4 * t2 / 20.0)
                ** 0.25 for i in range(3)]
    assert c.health.a8 == pytest.approx(max(a8_axes), rel=1e-12)
    assert c.health.vdv_exposure == pytest.approx(max(vdv_axes), rel=1e-12)
    assert c.health.exposure_duration_s == pytest.approx(t1 + t2)
    for i in range(3):
        assert c.vdv[i] == pytest.approx((p1.vdv[i] ** 4 + p2.vdv[i] ** 4) ** 0.25, rel=1e-12)
        assert c.a_w[i] == pytest.approx(math.sqrt((p1.a_w[i] ** 2 * 30 + p2.a_w[i] ** 2 * 20)
                                                   / 50), rel=1e-12)
    assert c.duration_s == pytest.approx(50.0) and c.parts == 2
    # the same A(8) as the directive's sum of partial A_i(8) (its Eq. for n operations)
    worst = int(np.argmax(a8_axes))
    a8_i = [k[worst] * p.a_w[worst] * math.sqrt(t / T0_S) for p, t in ((p1, t1), (p2, t2))]
    assert c.health.a8 == pytest.approx(math.sqrt(sum(a * a for a in a8_i)), rel=1e-12)
    # one part over its own duration is the meter's own exposure
    one = combine_metrics([p1])
    assert one.health.a8 == pytest.approx(p1.health.a8, rel=1e-12)
    assert one.health.vdv_exposure == pytest.approx(p1.health.vdv_exposure, rel=1e-12)
    # a total shared in proportion to the durations
    assert split_exposure([30.0, 20.0], 8 * 3600.0) == pytest.approx([17280.0, 11520.0])
    with pytest.raises(ConfigError):
        split_exposure([30.0, 20.0], [3600.0])
    assert health_exposure((1.4, 1.4, 1.0), []) is None


def test_exposure_record_round_trip_and_corrupt_records(tmp_path: Path) -> None:
    p1, p2 = _part(200.0, 12.0, 0.3, 3), _part(200.0, 8.0, 0.5, 4)
    path = tmp_path / 'sub' / 'rec.json'
    write_record(path, record_doc({'platform': [p1, p2]}, 1000.0))
    assert not [f for f in path.parent.iterdir() if f.name != 'rec.json']  # no temp left
    seated = preset('seated')
    parts, note = read_record(path, lambda n: seated, 1100.0, 3600.0)
    assert 'continued' in note
    got = combine_metrics(parts['platform'])
    want = combine_metrics([p1, p2])
    assert got.health.a8 == pytest.approx(want.health.a8, rel=1e-12)
    assert got.vdv == pytest.approx(want.vdv, rel=1e-12)
    # too old: a new shift
    parts, note = read_record(path, lambda n: seated, 1000.0 + 7200.0, 3600.0)
    assert parts == {} and 'new shift' in note
    # another preset: refused, never mixed
    with pytest.raises(RecordError, match='weightings'):
        read_record(path, lambda n: preset('recumbent', 'head'), 1100.0, 3600.0)
    # missing file: nothing to continue
    assert read_record(tmp_path / 'none.json', lambda n: seated, 0.0, 1.0) == ({}, None)
    doc = json.loads(path.read_text())
    bad_docs = ['{not json', json.dumps({'schema': 'other'}),
                json.dumps(dict(doc, written_unix_s='yesterday'))]
    for field, value in (('duration_s', -1.0), ('a_w', [1.0, 2.0]), ('overload', [1, 0, 0]),
                         ('vdv', [1.0, None, 2.0])):
        d = json.loads(path.read_text())
        d['locations']['platform'][0][field] = value
        bad_docs.append(json.dumps(d))
    d = json.loads(path.read_text())
    del d['locations']['platform'][1]['mtvv']
    bad_docs.append(json.dumps(d))
    for text in bad_docs:
        path.write_text(text)
        with pytest.raises(RecordError):
            read_record(path, lambda n: seated, 1100.0, 3600.0)


def test_params_file_with_several_nodes(tmp_path: Path) -> None:
    tables = {'wbv_transmissibility': TRANSMISSIBILITY_PARAMS, 'wbv_comfort': COMFORT_PARAMS}
    # a file written for the comfort node alone (/**) is the comfort node's
    vals, notes = load_node_params(REPO / 'config' / 'comfort.yaml', tables)
    assert vals['wbv_comfort']['predicted'] is True
    assert vals['wbv_transmissibility']['fs_hz'] == 200.0  # not the comfort fs_hz 0
    f = tmp_path / 'graph.yaml'
    f.write_text('/**:\n  ros__parameters:\n    segments: [head]\n'
                 'wbv_transmissibility:\n  ros__parameters:\n    welch:\n      nperseg: 512\n'
                 '/wbv/wbv_comfort:\n  ros__parameters:\n    posture: standing\n'
                 '    exposure:\n      daily_duration_s: 14400.0\n'
                 'wbv_prediction:\n  ros__parameters:\n    model: rig\n')
    vals, notes = load_node_params(f, tables)
    assert vals['wbv_transmissibility']['welch.nperseg'] == 512
    assert vals['wbv_transmissibility']['segments'] == ['head']
    assert vals['wbv_comfort']['segments'] == ['head']
    assert vals['wbv_comfort']['posture'] == 'standing'
    assert vals['wbv_comfort']['exposure.daily_duration_s'] == 14400.0
    assert len(notes) == 1 and 'wbv_prediction' in notes[0] and 'ignored' in notes[0]
    f.write_text('wbv_comfort:\n  ros__parameters:\n    predicted_typo: true\n')
    with pytest.raises(ConfigError, match='predicted_typo'):
        load_node_params(f, tables)
    f.write_text('/**:\n  ros__parameters:\n    nonsense: 1\n    posture: seated\n')
    with pytest.raises(ConfigError, match='nonsense'):
        load_node_params(f, tables)
