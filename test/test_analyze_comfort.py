# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
``wbv-ros analyze`` on plain accelerometer files: comfort block of the JSON, report, errors.

Real data: the Bratislava tram and bus floor recordings (500 Hz, space separated, header
'x y z', no time column; realdata/SOURCES.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from wbv_ros.cli import main
from wbv_ros.core.comfort import comfort_metrics

REALDATA = Path(__file__).resolve().parents[1].parent / 'shared' / 'realdata'
TRANSIT = REALDATA / 'bratislava_transit_500hz'
FS = 250.0
G = np.array([0.0, 0.0, 9.81])
XYZ = 'platform.x,platform.y,platform.z'


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(['analyze', *argv])
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


@pytest.fixture(scope='module')
def record() -> np.ndarray:
    rng = np.random.default_rng(11)
    return 0.4 * rng.standard_normal((int(12 * FS), 3))


def _write(path: Path, cols: list[np.ndarray], delim: str = ',', header: str | None = None
           ) -> Path:
    data = np.column_stack(cols)
    np.savetxt(path, data, delimiter=delim, fmt='%.9f', header=header or '', comments='')
    if header is None:
        path.write_text(path.read_text().lstrip('\n'))
    return path


def test_csv_with_time_column_platform_and_head(tmp_path: Path, record: np.ndarray,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    plat = record + G
    head = 2.0 * record + G
    t = 1000.0 + np.arange(plat.shape[0]) / FS
    f = _write(tmp_path / 'rig.csv', [t, plat, np.zeros(t.size), head],
               header='time,px,py,pz,junk,hx,hy,hz')
    out = tmp_path / 'a.json'
    code, text, err = run(capsys, str(f), '--columns',
                          f't,{XYZ},-,head.x,head.y,head.z', '--nperseg', '256',
                          '--json', str(out))
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc['schema'] == 'wbv_ros.analysis/1' and doc['welch']['fs_hz'] == FS
    assert len(doc['channels']) == 9
    zz = next(c for c in doc['channels'] if c['output'] == 'head.z' and c['input'] ==
              'platform.z')
    np.testing.assert_allclose(zz['h1_magnitude'][1:], 2.0, rtol=1e-6)
    m = comfort_metrics(plat, FS)
    c = doc['comfort']['platform']
    assert c['posture'] == 'seated' and c['fs_hz'] == FS
    for i, a in enumerate('xyz'):
        assert c['aw'][a] == pytest.approx(m.a_w[i], rel=1e-6)  # %.9f in the file
        assert c['vdv'][a] == pytest.approx(m.vdv[i], rel=1e-6)
        assert c['mtvv'][a] == pytest.approx(m.mtvv[i], rel=1e-6)
        assert c['crest_factor'][a] == pytest.approx(m.crest_factor[i], rel=1e-5)
    assert c['vector_sum'] == pytest.approx(m.vector_sum, rel=1e-6) and c['label'] == m.label
    h = doc['comfort']['head']
    for a in 'xyz':
        assert h['seat']['aw'][a] == pytest.approx(2.0, rel=1e-6)
        assert h['seat']['vdv'][a] == pytest.approx(2.0, rel=1e-6)
        assert h['weighted_transmissibility'][a] == pytest.approx(2.0, rel=1e-5)
    assert 'platform' in text and m.label in text


@pytest.mark.parametrize('delim', [',', '\t', ' '])
def test_csv_with_fs_no_header_any_delimiter(tmp_path: Path, record: np.ndarray, delim: str,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    plat = record[:, 2] + 9.81
    f = _write(tmp_path / 'z.txt', [np.arange(plat.size), plat], delim=delim)
    out = tmp_path / 'z.json'
    # A map starting with '-' needs the --columns=... form (argparse would take it for an
    # option).
    code, _, err = run(capsys, str(f), '--fs', str(FS), '--columns=-,platform.z',
                       '--json', str(out), '--quiet')
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc['channels'] == [] and doc['welch']['n_averages'] == 0
    c = doc['comfort']['platform']
    assert c['aw']['x'] is None and c['aw']['y'] is None and c['axes'] == ['z']
    acc = np.zeros((plat.size, 3))
    acc[:, 2] = plat
    m = comfort_metrics(acc, FS)
    assert c['aw']['z'] == pytest.approx(m.a_w[2], rel=1e-6)
    assert c['vector_sum'] == pytest.approx(m.a_w[2], rel=1e-6)


def test_header_names_columns_posture_and_several_files(tmp_path: Path, record: np.ndarray,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    t = np.arange(record.shape[0]) / FS
    a = _write(tmp_path / 'a.csv', [t, record + G], header='t,platform.x,platform.y,platform.z')
    b = _write(tmp_path / 'b.csv', [t, 3.0 * record + G],
               header='t,platform.x,platform.y,platform.z')
    out = tmp_path / 'ab.json'
    code, _, err = run(capsys, str(a), str(b), '--posture', 'standing', '--json', str(out),
                       '--quiet')
    assert code == 0, err
    doc = json.loads(out.read_text())
    c = doc['comfort']['platform']
    assert c['posture'] == 'standing' and c['combined'] == 'energy_equivalent'
    per = doc['comfort_by_recording']
    aw = [per[str(p)]['platform']['aw']['z'] for p in (a, b)]
    assert aw[1] == pytest.approx(3.0 * aw[0], rel=1e-6)
    assert c['aw']['z'] == pytest.approx(np.sqrt((aw[0] ** 2 + aw[1] ** 2) / 2), rel=1e-9)
    vdv = [per[str(p)]['platform']['vdv']['z'] for p in (a, b)]
    assert c['vdv']['z'] == pytest.approx((vdv[0] ** 4 + vdv[1] ** 4) ** 0.25, rel=1e-9)
    assert c['duration_s'] == pytest.approx(2 * record.shape[0] / FS)


def test_low_rate_file_is_refused_with_reason(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    acc = 0.3 * np.random.default_rng(2).standard_normal((500, 3)) + G
    f = _write(tmp_path / 'slow.csv', [acc])
    out = tmp_path / 's.json'
    code, text, err = run(capsys, str(f), '--fs', '50', '--columns', XYZ, '--json', str(out))
    assert code == 0, err
    c = json.loads(out.read_text())['comfort']['platform']
    assert c['label'] is None and 'fs=50' in c['refused'] and c['aw']['z'] is None
    assert 'refused' in text


@pytest.mark.parametrize('content,argv,word', [
    ('1,2,3\n4,5\n', ['--fs', '100', '--columns', XYZ], 'line 2'),
    ('1,2,3\n4,abc,6\n', ['--fs', '100', '--columns', XYZ], "'abc'"),
    ('0,1,2,3\n0.01,1,2,3\n0.005,1,2,3\n', ['--columns', 't,' + XYZ], 'not increasing'),
    ('1,2,3\n4,5,6\n', ['--columns', XYZ], '--fs'),
    ('1,2,3\n4,5,6\n', ['--fs', '100', '--columns', 'platform.x,platform.q,platform.z'],
     'platform.q'),
    ('1,2,3\n4,5,6\n', ['--fs', '100', '--columns', 'platform.x,platform.x,platform.z'],
     'twice'),
    ('x y z\n1 2 3\n4 5 6\n', ['--fs', '100'], '--columns'),
    ('1,2,nan\n4,5,6\n', ['--fs', '100', '--columns', XYZ], 'non-finite'),
    ('', ['--fs', '100', '--columns', XYZ], 'no data'),
])
def test_bad_csv_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                    content: str, argv: list[str], word: str) -> None:
    f = tmp_path / 'bad.csv'
    f.write_text(content)
    out = tmp_path / 'bad.json'
    code, _, err = run(capsys, str(f), *argv, '--json', str(out))
    assert code == 2, err
    assert err.count('\n') == 1 and word in err, err
    assert not out.exists()


def test_missing_file_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, str(tmp_path / 'nope.csv'), '--fs', '100', '--columns', XYZ)
    assert code == 2 and err.count('\n') == 1 and 'nope.csv' in err


def _transit(name: str) -> Path:
    if not TRANSIT.is_dir():
        pytest.skip(f'real data not present: {TRANSIT}')
    return TRANSIT / name


@pytest.mark.parametrize('name', ['L3_Pionierska_RacianskeMyto.csv',
                                  'L35_1915_Borska_Zaluhy.csv'])
def test_real_tram_and_bus_floor(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 name: str) -> None:
    f = _transit(name)
    out, rep = tmp_path / 'r.json', tmp_path / 'report'
    code, text, err = run(capsys, str(f), '--fs', '500', '--columns', XYZ, '--report',
                          str(rep), '--json', str(out))
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc['channels'] == []
    c: dict[str, Any] = doc['comfort']['platform']
    data = np.loadtxt(f, skiprows=1)
    m = comfort_metrics(data, 500.0)
    assert c['duration_s'] == pytest.approx(data.shape[0] / 500.0)
    for i, a in enumerate('xyz'):
        assert c['aw'][a] == pytest.approx(m.a_w[i], rel=1e-12)
        assert c['vdv'][a] == pytest.approx(m.vdv[i], rel=1e-12)
    # Floor of a tram / city bus: z a_w of 0.1-0.3 m/s² (SOURCES.md: unweighted 0.5-80 Hz
    # r.m.s. 0.31 / 0.28 m/s², Wk lowers it), VDV over a few minutes about 1 m/s^1.75.
    assert 0.1 < c['aw']['z'] < 0.3 and 0.5 < c['vdv']['z'] < 2.5
    assert c['label'] == 'not uncomfortable' and c['health']['eav_exceeded'] is False
    md = (rep / 'report.md').read_text()
    assert c['label'] in md and f"{c['aw']['z']:.3g}" in md
    for png in ('comfort_platform.png', 'third_octave_platform.png'):
        assert (rep / png).stat().st_size > 10_000
    assert '<table' in (rep / 'index.html').read_text()
    assert c['label'] in text
