# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The bad-input corpus of the ``wbv-ros`` command line (issue 13, "A command crashes" and
"A wrong number with exit 0").

Every case ends in the documented reaction: a result (exit 0), or ONE line on stderr and exit
2 -- never a traceback. Where a recording has a clean part, its estimate is kept (compared with
the analysis of the clean part alone). The cases whose cost could grow with a stamp value or a
file's size run in one subprocess under resource limits (``RLIMIT_AS`` 1 GB, a CPU budget per
case): a case that allocates by the stamp range or reads a 2 GB file whole fails there with a
MemoryError traceback instead of eating the machine. The inputs are made here, in tmp_path,
with rosbags' writer or as plain files; no test points at a system device except ``/proc/x``,
a path that cannot be created.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
import subprocess
import sys
from typing import Any, Callable

import numpy as np
import pytest

from wbv_ros.cli.main import main as wbv_main
from wbv_ros.core.rig import record, RigConfig
from wbv_ros.offline.bag import default_topics, imu_cdr, IMU_TYPE

REPO = Path(__file__).resolve().parents[1]
START_NS = 1_700_000_000 * 10 ** 9  # 2023 stamps, as in the sample bags
NPERSEG = '256'
DURATION_S = 8.0
AS_LIMIT = 1 << 30  # memory bound of every case [bytes of address space]
CPU_S = 25  # CPU budget of one case [s]: 10 s + reading a few MB, on a loaded 2-core box

Streams = dict[str, tuple[np.ndarray, np.ndarray]]


# -- inputs ---------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def clean() -> Streams:
    """Platform (200 Hz) and head (250 Hz) of the simulated rig, 8 s from a 2023 stamp."""
    body = RigConfig().body
    rec = record(RigConfig(seed=1, segments=('head',), body=body[:1]), DURATION_S,
                 start_ns=START_NS)
    return {k: (c.t_ns.copy(), c.acc.copy()) for k, c in rec.items()}


def write_bag(path: Path, streams: Streams, storage: str = 'sqlite3',
              payload: Callable[[str, int, bytes], bytes] | None = None,
              received: Streams | None = None) -> Path:
    """
    A rosbag2 bag of ``streams`` (role → stamps, accelerations) with rosbags' writer.

    ``payload(role, i, cdr)`` may replace the serialized message ``i`` of a role (garbage).
    Record time = the stamps of ``received`` (the clean recording: a bad stamp arrives on
    time), else the stamp; messages in record-time order.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = default_topics([r for r in streams if r != 'platform'])
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    rows = []
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        for role, (t, acc) in streams.items():
            conn = writer.add_connection(topics[role], IMU_TYPE, typestore=store)
            datas = imu_cdr(t, acc, f'{role}_imu')
            rec = t if received is None else received[role][0]
            for i, (ti, data) in enumerate(zip(rec.tolist(), datas)):
                if payload is not None:
                    data = payload(role, i, data)
                rows.append((int(ti), len(rows), conn, data))
        for ti, _, conn, data in sorted(rows, key=lambda r: (r[0], r[1])):
            writer.write(conn, ti, data)
    return path


def truncated(streams: Streams, t_end_ns: int) -> Streams:
    """The samples of every stream before ``t_end_ns``."""
    return {k: (t[t < t_end_ns], a[t < t_end_ns]) for k, (t, a) in streams.items()}


def with_head(streams: Streams, t: np.ndarray | None = None, acc: np.ndarray | None = None
              ) -> Streams:
    """A copy of ``streams`` with the head stamps or accelerations replaced."""
    out = {k: (v[0].copy(), v[1].copy()) for k, v in streams.items()}
    th, ah = out['head']
    out['head'] = (th if t is None else t, ah if acc is None else acc)
    return out


def write_csv(path: Path, t: np.ndarray | None, acc: np.ndarray, fmt: str = '%.9f') -> Path:
    """A plain platform-only file (comma separated, header line)."""
    cols = (['t'] if t is not None else []) + ['platform.x', 'platform.y', 'platform.z']
    data = acc if t is None else np.column_stack([t, acc])
    with open(path, 'w') as fh:
        fh.write(','.join(cols) + '\n')
        np.savetxt(fh, data, delimiter=',', fmt=fmt)
    return path


# -- running the command --------------------------------------------------------------------
def wbv(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """``wbv-ros ARGS`` in this process: (exit code, stdout, stderr)."""
    with pytest.raises(SystemExit) as ex:
        wbv_main([str(a) for a in args])
    out, err = capsys.readouterr()
    return int(ex.value.code or 0), out, err


def one_line_exit_2(code: int, err: str, *words: str) -> str:
    """The refusal: exit 2, exactly one line on stderr naming the problem, no traceback."""
    lines = err.strip().splitlines()
    assert code == 2, (code, err[-2000:])
    assert len(lines) == 1 and 'Traceback' not in err, err[-2000:]
    for w in words:
        assert w.lower() in lines[0].lower(), lines[0]
    return lines[0]


_DRIVER = r'''
import contextlib, io, json, resource, signal, sys, traceback
from wbv_ros.cli.main import main
import wbv_ros.offline.analyze, wbv_ros.offline.report, wbv_ros.core.seat  # imports not billed

class CpuBudget(Exception):
    pass

def _over(*_):
    raise CpuBudget()

signal.signal(signal.SIGXCPU, _over)
cases, budget = json.loads(sys.argv[1]), int(sys.argv[2])
hard = resource.getrlimit(resource.RLIMIT_CPU)[1]
results = {}
for name, argv in cases.items():
    ru = resource.getrusage(resource.RUSAGE_SELF)
    cpu0 = ru.ru_utime + ru.ru_stime
    resource.setrlimit(resource.RLIMIT_CPU, (int(cpu0) + 1 + budget, hard))
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main(argv)
            code = 0
        except SystemExit as ex:
            code = ex.code if isinstance(ex.code, int) else (0 if ex.code is None else 1)
        except CpuBudget:
            code, _ = 'cpu budget', err.write('CPU budget exceeded\n')
        except BaseException:  # what the interpreter would print: a traceback, exit 1
            traceback.print_exc(file=err)
            code = 1
    resource.setrlimit(resource.RLIMIT_CPU, (resource.RLIM_INFINITY, hard))
    ru = resource.getrusage(resource.RUSAGE_SELF)
    results[name] = {'code': code, 'stdout': out.getvalue()[-4000:],
                     'stderr': err.getvalue()[-4000:],
                     'cpu_s': ru.ru_utime + ru.ru_stime - cpu0}
sys.__stdout__.write(json.dumps(results))
'''


def run_limited(cases: dict[str, list[str]]) -> dict[str, dict[str, Any]]:
    """Run each ``wbv-ros`` argv in one subprocess under RLIMIT_AS and a per-case CPU budget."""
    import resource

    def limits() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (AS_LIMIT, AS_LIMIT))

    env = dict(os.environ, OPENBLAS_NUM_THREADS='1', MPLBACKEND='Agg',
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    r = subprocess.run([sys.executable, '-c', _DRIVER, json.dumps(cases), str(CPU_S)],
                       capture_output=True, text=True, env=env, preexec_fn=limits,
                       timeout=60 + 2 * CPU_S * len(cases), cwd=str(REPO))
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)  # type: ignore[no-any-return]


def z_channel(doc: dict[str, Any], output: str = 'head.z') -> dict[str, Any]:
    return next(c for c in doc['channels'] if c['output'] == output
                and c['input'] == 'platform.z')


def assert_estimate_kept(doc: dict[str, Any], ref: dict[str, Any], rtol: float = 1e-6) -> None:
    """The head.z / platform.z estimate equals that of the clean part alone."""
    got, want = z_channel(doc), z_channel(ref)
    assert doc['welch']['n_averages'] == ref['welch']['n_averages']
    np.testing.assert_allclose(got['frequency_hz'], want['frequency_hz'])
    np.testing.assert_allclose(np.array(got['h1_magnitude'], float),
                               np.array(want['h1_magnitude'], float), rtol=rtol)
    np.testing.assert_allclose(np.array(got['coherence'], float),
                               np.array(want['coherence'], float), rtol=rtol, atol=1e-9)


def assert_estimate_close(doc: dict[str, Any], ref: dict[str, Any]) -> None:
    """
    The head.z / platform.z |H1| in the 0.5-20 Hz band near that of the clean recording (a
    sample or a message dropped and bridged).
    """
    f = np.array(z_channel(ref)['frequency_hz'])
    band = (f >= 0.5) & (f <= 20.0)
    np.testing.assert_allclose(np.array(z_channel(doc)['h1_magnitude'], float)[band],
                               np.array(z_channel(ref)['h1_magnitude'], float)[band],
                               rtol=0.02, atol=0.02)


# -- the cases that must stay bounded (one subprocess under the limits) ---------------------
HEAVY: dict[str, Callable[[Path, Streams], tuple[list[str], Any]]] = {}


def heavy(fn: Callable[[Path, Streams], tuple[list[str], Any]]
          ) -> Callable[[Path, Streams], tuple[list[str], Any]]:
    HEAVY[fn.__name__] = fn
    return fn


def _analyze(bag: Path, tmp: Path, *extra: str) -> list[str]:
    return ['analyze', str(bag), '--nperseg', NPERSEG, '--json', str(tmp / 'out.json'),
            '--quiet', *extra]


@heavy
def all_zero_stamps(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    zero = {k: (np.zeros_like(t), a) for k, (t, a) in s.items()}
    return _analyze(write_bag(tmp / 'bag', zero), tmp), None


@heavy
def zero_stamp_first(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    t = s['head'][0].copy()
    t[0] = 0
    return _analyze(write_bag(tmp / 'bag', with_head(s, t), received=s), tmp), None


@heavy
def zero_stamp_middle(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    t = s['head'][0].copy()
    t[t.size // 2] = 0
    return _analyze(write_bag(tmp / 'bag', with_head(s, t), received=s), tmp), None


def _jump(tmp: Path, s: Streams, jump_s: float) -> tuple[list[str], Any]:
    # The head's clock jumps forward for the last 0.7 s of the recording.
    t = s['head'][0].copy()
    cut = int(t[0] + (DURATION_S - 0.7) * 1e9)
    t[t >= cut] += int(jump_s * 1e9)
    return _analyze(write_bag(tmp / 'bag', with_head(s, t), received=s), tmp), cut


@heavy
def jump_1e5_s(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return _jump(tmp, s, 1e5)


@heavy
def jump_1e6_s(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return _jump(tmp, s, 1e6)


@heavy
def last_stamp_1e8_s_ahead(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    t = s['head'][0].copy()
    t[-1] += int(1e8 * 1e9)
    return _analyze(write_bag(tmp / 'bag', with_head(s, t), received=s), tmp), \
        int(s['head'][0][-1])


@heavy
def sparse_2gb_csv(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    f = tmp / 'sparse.csv'
    with open(f, 'w') as fh:
        fh.write('t,platform.x,platform.y,platform.z\n')
        fh.truncate(2 ** 31)  # a hole: 2 GB of NUL bytes that take no disk
    return ['analyze', str(f), '--quiet'], None


@heavy
def csv_epoch_ns(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    t, acc = s['platform']
    f = write_csv(tmp / 'ns.csv', t.astype(np.float64), acc, fmt='%.17g')
    return ['analyze', str(f), '--quiet'], None


@heavy
def csv_fs_1e300(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    f = write_csv(tmp / 'nofs.csv', None, s['platform'][1])
    return ['analyze', str(f), '--fs', '1e300', '--quiet'], None


@heavy
def csv_fs_1e_300(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    f = write_csv(tmp / 'nofs.csv', None, s['platform'][1])
    return ['analyze', str(f), '--fs', '1e-300', '--quiet'], None


@heavy
def csv_picosecond_steps(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    acc = s['platform'][1]
    f = write_csv(tmp / 'ps.csv', np.arange(len(acc)) * 1e-12, acc, fmt='%.6e')
    return ['analyze', str(f), '--quiet'], None


@heavy
def bag_fs_1e300(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return _analyze(write_bag(tmp / 'bag', s), tmp, '--fs', '1e300'), None


@heavy
def bag_fs_1e_300(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return _analyze(write_bag(tmp / 'bag', s), tmp, '--fs', '1e-300'), None


@heavy
def simulate_duration_1e12(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return ['simulate', 'rig', '--out', str(tmp / 'sim'), '--duration', '1e12'], None


@heavy
def simulate_duration_inf(tmp: Path, s: Streams) -> tuple[list[str], Any]:
    return ['simulate', 'rig', '--out', str(tmp / 'sim'), '--duration', 'inf'], None


@pytest.fixture(scope='module')
def limited(clean: Streams, tmp_path_factory: pytest.TempPathFactory
            ) -> dict[str, tuple[dict[str, Any], Path, Any]]:
    """Every HEAVY case run once: name → (result, its directory, its extra datum)."""
    cases, where = {}, {}
    for name, make in HEAVY.items():
        d = tmp_path_factory.mktemp(name)
        argv, extra = make(d, clean)
        cases[name] = argv
        where[name] = (d, extra)
    res = run_limited(cases)
    return {k: (res[k], *where[k]) for k in cases}


@pytest.fixture(scope='module')
def reference(clean: Streams, tmp_path_factory: pytest.TempPathFactory
              ) -> Callable[..., dict[str, Any]]:
    """
    The JSON of the clean recording analysed alone: all of it, its part before a stamp
    (``t_end``), or without the head's first sample (``head_from=1``).
    """
    cache: dict[tuple[int | None, int], dict[str, Any]] = {}

    def get(t_end: int | None = None, head_from: int = 0) -> dict[str, Any]:
        key = (t_end, head_from)
        if key not in cache:
            d = tmp_path_factory.mktemp('ref')
            s = clean if t_end is None else truncated(clean, t_end)
            s = with_head(s, s['head'][0][head_from:], s['head'][1][head_from:])
            with pytest.raises(SystemExit) as ex:
                wbv_main(_analyze(write_bag(d / 'bag', s), d))
            assert ex.value.code == 0
            cache[key] = json.loads((d / 'out.json').read_text())
        return cache[key]
    return get


def _ok(res: dict[str, Any]) -> None:
    assert res['code'] == 0 and 'Traceback' not in res['stderr'], res['stderr'][-3000:]


def _refused(res: dict[str, Any], *words: str) -> str:
    return one_line_exit_2(res['code'], res['stderr'], *words)


def test_all_zero_stamps_are_one_line(limited):
    res, _, _ = limited['all_zero_stamps']
    _refused(res, 'stamp')


@pytest.mark.parametrize('where', ['first', 'middle'])
def test_one_zero_stamp_in_one_stream_keeps_the_estimate(limited, reference, where):
    res, d, _ = limited[f'zero_stamp_{where}']
    _ok(res)
    doc = json.loads((d / 'out.json').read_text())
    head = doc['health'][str(d / 'bag')]['streams']['head']
    if where == 'first':
        # the lone sample at t = 0 is a piece of its own, left out: the rest is the clean
        # recording without that sample
        assert head['breaks'] >= 1
        assert_estimate_kept(doc, reference(head_from=1))
    else:
        assert head['out_of_order'] == 1  # dropped and bridged: the estimate barely moves
        assert_estimate_close(doc, reference())


@pytest.mark.parametrize('jump', ['1e5', '1e6'])
def test_a_forward_clock_jump_is_a_break_and_keeps_the_estimate(limited, reference, jump):
    res, d, cut = limited[f'jump_{jump}_s']
    _ok(res)
    doc = json.loads((d / 'out.json').read_text())
    assert doc['health'][str(d / 'bag')]['streams']['head']['breaks'] >= 1
    assert_estimate_kept(doc, reference(cut))


def test_a_stamp_1e8_s_ahead_is_pushed_counted_and_bounded(limited, reference):
    res, d, last = limited['last_stamp_1e8_s_ahead']
    _ok(res)
    doc = json.loads((d / 'out.json').read_text())
    head = doc['health'][str(d / 'bag')]['streams']['head']
    assert head['received'] == int(DURATION_S * 250)  # the far sample reached the aligner
    assert head['breaks'] >= 1
    assert_estimate_kept(doc, reference(last))


def test_a_2gb_sparse_csv_is_refused_without_reading_it_whole(limited):
    res, _, _ = limited['sparse_2gb_csv']
    _refused(res, 'sparse.csv')


def test_csv_time_in_epoch_nanoseconds_is_refused_with_the_unit(limited):
    res, _, _ = limited['csv_epoch_ns']
    _refused(res, 'seconds')


@pytest.mark.parametrize('name', ['csv_fs_1e300', 'csv_fs_1e_300', 'bag_fs_1e300',
                                  'bag_fs_1e_300'])
def test_an_absurd_fs_is_refused(limited, name):
    res, _, _ = limited[name]
    _refused(res, 'fs')


def test_picosecond_time_steps_are_refused(limited):
    res, _, _ = limited['csv_picosecond_steps']
    _refused(res, 'ns')


@pytest.mark.parametrize('name', ['simulate_duration_1e12', 'simulate_duration_inf'])
def test_simulate_unbounded_duration_is_refused(limited, name):
    res, d, _ = limited[name]
    _refused(res, '--duration')
    assert not (d / 'sim').exists()


# -- the quick cases (in this process) ------------------------------------------------------
def test_simulate_start_nan_is_refused(capsys, tmp_path):
    code, _, err = wbv(capsys, 'simulate', 'rig', '--out', tmp_path / 'sim', '--duration', '2',
                       '--start', 'nan')
    one_line_exit_2(code, err, '--start')
    assert not (tmp_path / 'sim').exists()


def test_garbage_payload_on_an_imu_connection(capsys, tmp_path, clean, reference):
    rng = np.random.default_rng(7)
    bad = int(clean['head'][0].size // 2)

    def garbage(role: str, i: int, data: bytes) -> bytes:
        return rng.bytes(5) if role == 'head' and i == bad else data
    bag = write_bag(tmp_path / 'bag', clean, payload=garbage)
    code, _, err = wbv(capsys, *_analyze(bag, tmp_path))
    assert 'Traceback' not in err
    if code == 2:  # refused: one line naming the bag and the topic
        one_line_exit_2(code, err, str(bag), '/wbv/body/head/imu')
    else:  # or the message dropped (and counted) with the estimate of the rest kept
        assert code == 0, err
        doc = json.loads((tmp_path / 'out.json').read_text())
        assert_estimate_close(doc, reference())


@pytest.fixture(scope='module')
def small_csv(tmp_path_factory: pytest.TempPathFactory, clean: Streams) -> Path:
    """A platform-only plain file, 8 s at 200 Hz (fast to analyse)."""
    t, acc = clean['platform']
    return write_csv(tmp_path_factory.mktemp('csv') / 'plat.csv', (t - t[0]) * 1e-9, acc)


@pytest.mark.parametrize('band, word', [('5', 'two numbers'), ('-10,-5', '--band'),
                                        ('1,2,3', 'two numbers'), ('20,5', '--band'),
                                        ('nan,5', '--band')])
def test_a_bad_band_is_refused(capsys, tmp_path, small_csv, band, word):
    code, _, err = wbv(capsys, 'analyze', small_csv, f'--band={band}', '--json',
                       tmp_path / 'x.json')
    one_line_exit_2(code, err, word)
    assert not (tmp_path / 'x.json').exists()


@pytest.mark.parametrize('band', ['[a, b]', '[5]', '[1, 2, 3]', '[.nan, 5]', 'x'])
@pytest.mark.parametrize('recording', ['csv', 'bag'])
def test_a_bad_band_in_a_params_file_is_refused(capsys, tmp_path, small_csv, band, recording):
    # a platform-only file computes no transmissibility: the band is checked all the same
    p = tmp_path / 'p.yaml'
    p.write_text(f'/**:\n  ros__parameters:\n    band_hz: {band}\n')
    rec = small_csv if recording == 'csv' else REPO / 'bags' / 'rig_head_mcap'
    code, _, err = wbv(capsys, 'analyze', rec, '--params-file', p)
    one_line_exit_2(code, err, 'band_hz', str(p))


@pytest.mark.parametrize('content, word', [
    (b'/**:\n  ros__parameters:\n    fs_hz: \xff\xfe\n', 'UTF-8'),
    (b'[' * 100_000 + b']' * 100_000, 'nested')])
def test_a_hostile_params_file_is_one_line(capsys, tmp_path, small_csv, content, word):
    p = tmp_path / 'p.yaml'
    p.write_bytes(content)
    code, _, err = wbv(capsys, 'analyze', small_csv, '--params-file', p)
    one_line_exit_2(code, err, word)


@pytest.mark.parametrize('content, word', [
    (b'name: x\n\xff\xfe\n', 'UTF-8'), (b'[' * 100_000 + b']' * 100_000, 'nested')])
def test_a_hostile_model_file_is_one_line(capsys, tmp_path, content, word):
    f = tmp_path / 'm.yaml'
    f.write_bytes(content)
    one_line_exit_2(*wbv(capsys, 'model', f)[::2], word)


def test_a_4mb_matrix_in_a_model_file_is_read_quickly(capsys, tmp_path):
    from wbv_ros.core.models import build_model, save_model_file
    f = tmp_path / 'm.yaml'
    save_model_file(build_model('supine_planar_rigid'), f)
    f.write_text(f.read_text() + 'extra_matrix:\n' + ''.join(
        '- [' + ', '.join(['1.2345678901234'] * 500) + ']\n' for _ in range(500)))
    assert f.stat().st_size > 4_000_000
    code, out, err = wbv(capsys, 'model', f, '--quiet')
    # libyaml reads it in well under a second (pure Python took > 60 s); the unknown key
    # is a result or a one-line refusal, never a hang or a traceback
    assert 'Traceback' not in err
    if code != 0:
        one_line_exit_2(code, err)


@pytest.mark.parametrize('path, word', [('/proc/x', '/proc'),
                                        ('{tmp}/afile/out.json', 'not a directory'),
                                        ('', 'empty')])
@pytest.mark.parametrize('option', ['--json', '--report'])
def test_a_bad_output_path_is_refused_before_any_work(capsys, tmp_path, small_csv, path,
                                                      word, option):
    (tmp_path / 'afile').write_text('x')
    code, _, err = wbv(capsys, 'analyze', small_csv, option, path.format(tmp=tmp_path))
    one_line_exit_2(code, err, word)
    assert (tmp_path / 'afile').read_text() == 'x'


def test_json_then_a_bad_report_writes_nothing(capsys, tmp_path, small_csv):
    (tmp_path / 'afile').write_text('x')
    code, _, err = wbv(capsys, 'analyze', small_csv, '--json', tmp_path / 'ok.json',
                       '--report', tmp_path / 'afile' / 'sub')
    one_line_exit_2(code, err, 'afile')
    assert not (tmp_path / 'ok.json').exists()


def test_play_at_a_vanishing_rate_is_refused(capsys):
    code, _, err = wbv(capsys, 'play', REPO / 'bags' / 'rig_head_mcap', '--rate', '1e-300')
    one_line_exit_2(code, err, '--rate')


@pytest.mark.parametrize('args, word', [(('--speed', '0'), '--speed'),
                                        (('--speed', 'inf'), '--speed'),
                                        (('--duration', 'nan'), '--duration')])
def test_demo_with_a_bad_speed_is_refused(capsys, args, word):
    one_line_exit_2(*wbv(capsys, 'demo', *args)[::2], word)


@pytest.mark.parametrize('where, value', [('head', 1e300), ('platform', 1e9)])
def test_one_huge_sample_is_screened_and_counted(capsys, tmp_path, clean, reference, where,
                                                 value):
    # 1e300 refused the whole recording; 1e9 on the platform gave a_w z 7.19e6 m/s², exit 0
    s = {k: (t.copy(), a.copy()) for k, (t, a) in clean.items()}
    s[where][1][s[where][1].shape[0] // 2, 2] = value
    bag = write_bag(tmp_path / 'bag', s)
    code, _, err = wbv(capsys, *_analyze(bag, tmp_path))
    assert code == 0, err
    doc = json.loads((tmp_path / 'out.json').read_text())
    assert doc['health'][str(bag)]['streams'][where]['saturated'] == 1
    assert_estimate_close(doc, reference())
    got = doc['comfort'][where]
    assert got['overload_samples']['z'] == 1
    ref = reference()['comfort'][where]['aw']['z']
    assert got['aw']['z'] == pytest.approx(ref, rel=0.05)
    assert doc['sensors'][str(bag)][where]['gravity'] is not None  # |g| finite


@pytest.mark.parametrize('seed', [10, 11, 13])  # 10: an inf |g|; 13: a frame_id byte
def test_a_bit_flipped_sqlite_bag_gives_no_wild_number(capsys, tmp_path, clean, reference,
                                                       seed):
    bag = write_bag(tmp_path / 'bag', clean)
    db = next(bag.glob('*.db3'))
    raw = bytearray(db.read_bytes())
    rng = np.random.default_rng(seed)
    for pos in rng.integers(0, len(raw) * 8, 10):
        raw[pos // 8] ^= 1 << (pos % 8)
    db.write_bytes(bytes(raw))
    code, _, err = wbv(capsys, *_analyze(bag, tmp_path))
    assert 'Traceback' not in err
    if code == 2:
        one_line_exit_2(code, err)
        return
    assert code == 0, err
    doc = json.loads((tmp_path / 'out.json').read_text())
    ref = reference()['comfort']
    for loc, d in doc['comfort'].items():
        for axis, v in (d.get('aw') or {}).items():
            if v is not None:  # what a flipped bit does to a value is screened out
                assert v < 2 * ref[loc]['aw'][axis] + 0.1, (loc, axis, v)


def test_readme_example_says_why_there_are_no_peaks(capsys):
    code, out, err = wbv(capsys, 'analyze', REPO / 'bags' / 'rig_head_mcap')
    assert code == 0, err
    assert 'nan' not in out.lower()
    assert '2 averages' in err and '3 inputs' in err, err


def test_recordings_with_different_channels_combine_or_refuse(capsys, tmp_path):
    code, out, err = wbv(capsys, 'analyze', REPO / 'bags' / 'rig_head_mcap',
                         REPO / 'bags' / 'rig_trunk_sqlite3', '--json', tmp_path / 'o.json')
    assert 'Traceback' not in err
    # head vs sternum + pelvis: no output in common, so nothing to combine
    one_line_exit_2(code, err, 'in common', 'rig_head_mcap: head', 'sternum')
    assert not (tmp_path / 'o.json').exists()


def test_recordings_sharing_some_channels_combine_those(capsys, tmp_path, clean):
    # one recording with head and pelvis, one with head only: head is combined
    pel = (clean['head'][0] + 1000, clean['head'][1] * 0.9)
    two = dict(clean, pelvis=pel)
    a = write_bag(tmp_path / 'a', two)
    b = write_bag(tmp_path / 'b', clean)
    code, out, err = wbv(capsys, 'analyze', a, b, '--nperseg', NPERSEG, '--json',
                         tmp_path / 'o.json')
    assert code == 0, err
    doc = json.loads((tmp_path / 'o.json').read_text())
    assert {c['output'].split('.')[0] for c in doc['channels']} == {'head'}
    assert 'pelvis' in err  # said which channels were left out of the combination
    assert all(math.isfinite(v) for v in z_channel(doc)['h1_magnitude'] if v is not None)


# The aligner's rate estimator has hysteresis (core/align.py): a wandering rate neither
# restarts the averages at every step nor leaves no estimate.
def test_a_rate_wandering_30_percent_per_second_keeps_an_estimate(capsys, tmp_path):
    # Sampled exactly at wandering instants: each second its own rate, 200 Hz +-30 %, picked
    # from a 4 kHz truth (no interpolation error of the input itself).
    body = RigConfig().body
    fast = dataclasses_replace_rates(RigConfig(seed=4, segments=('head',), body=body[:1]))
    rec = record(fast, 24.0, start_ns=START_NS)
    rng = np.random.default_rng(4)
    streams = {}
    for role, ch in rec.items():
        t = ch.t_ns - ch.t_ns[0]
        picks, now = [], 0.0
        while now < 23.5:
            rate = 200.0 * (1.0 + rng.uniform(-0.3, 0.3))
            second_end = math.floor(now) + 1.0
            while now < second_end:
                picks.append(int(round(now * 4000.0)))
                now += 1.0 / rate
        idx = np.unique(np.clip(picks, 0, t.size - 1))
        streams[role] = (ch.t_ns[idx], ch.acc[idx])
    bag = write_bag(tmp_path / 'bag', streams)
    code, _, err = wbv(capsys, *_analyze(bag, tmp_path, '--fs', '200'))
    assert code == 0, err
    doc = json.loads((tmp_path / 'out.json').read_text())
    health = doc['health'][str(bag)]
    assert health['restarts'] <= 2 and doc['welch']['n_averages'] >= 10, health
    # against the rig's closed form (0.78 Hz bins: the resonance peak is 18 % low even at a
    # steady 200 Hz, hence the tolerance)
    ch = z_channel(doc)
    f = np.array(ch['frequency_hz'])
    truth = np.abs(fast.transmissibility(f)[('head.z', 'platform.z')])
    band = (f > 2.0) & (f < 15.0)
    np.testing.assert_allclose(np.array(ch['h1_magnitude'], float)[band], truth[band],
                               rtol=0.25)


def dataclasses_replace_rates(cfg: RigConfig) -> RigConfig:
    """``cfg`` with every IMU at 4 kHz and no jitter (the truth the wander picks from)."""
    import dataclasses
    spec = lambda s: dataclasses.replace(s, rate_hz=4000.0, jitter_s=0.0)  # noqa: E731
    return dataclasses.replace(cfg, platform=spec(cfg.platform),
                               body=tuple(spec(b) for b in cfg.body))
