# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Property-based tests of the input readers (hypothesis; bounded, fast): the CSV reader, the
model-file loader, the parameter validator and the bag reader give a result that holds its
invariants or one line of :class:`~wbv_ros.core.errors.WbvError` -- never another exception.

The targets are bench/fuzz.py's (its atheris run explores the same functions for longer,
coverage-guided); here hypothesis drives them with raw bytes and with structured inputs
near the valid ones, where the interesting edges are.
"""

from __future__ import annotations

import math
from pathlib import Path
import sys

from hypothesis import given, HealthCheck, Phase, settings, strategies as st
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))
import fuzz  # noqa: E402
from wbv_ros.core.errors import ConfigError, WbvError  # noqa: E402

FAST = settings(max_examples=60, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.fixture(scope='module')
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp('fuzz')


# -- CSV reader ----------------------------------------------------------------------------
_TOKENS = st.sampled_from(['0', '1', '-1', '1e300', '-1e300', '1e-300', 'nan', 'inf', '1.5',
                           '1.7e18', '1.7e9', '1e-12', 'x', '', ' ', 'platform.x', 't',
                           'head.z', '#', '\t', '\x00', '\xff', '1,2'])
_LINE = st.lists(_TOKENS, max_size=6).map(','.join)
_TEXT = st.lists(_LINE, max_size=12).map('\n'.join)


@FAST
@given(data=st.binary(max_size=400))
def test_csv_reader_on_raw_bytes(work, data):
    fuzz.csv_target(data, work)


@FAST
@given(sel=st.integers(0, 255), text=_TEXT)
def test_csv_reader_on_near_valid_text(work, sel, text):
    fuzz.csv_target(bytes([sel]) + text.encode('utf-8', 'surrogatepass'), work)


@FAST
@given(acc=st.lists(st.tuples(*[st.floats(-100, 100, allow_nan=False)] * 3), min_size=2,
                    max_size=30),
       start=st.floats(0, 2e9), dt=st.floats(1e-6, 10.0))
def test_csv_reader_reads_back_what_was_written(work, acc, start, dt):
    from wbv_ros.offline.analyze import read_accel_file
    a = np.array(acc)
    t = start + dt * np.arange(len(a))
    f = work / 'round.csv'
    with open(f, 'w') as fh:
        fh.write('t,platform.x,platform.y,platform.z\n')
        np.savetxt(fh, np.column_stack([t, a]), delimiter=',', fmt='%.17g')
    try:
        out = read_accel_file(f, None, None)
    except WbvError as err:  # steps below 1 ns once rounded at 2e9 s: refused, one line
        assert 'finer than the 1 ns' in str(err) or 'not increasing' in str(err), err
        return
    s = out.streams['platform']
    np.testing.assert_array_equal(s.acc, a)
    np.testing.assert_array_equal(s.t_ns, np.round(t * 1e9).astype(np.int64))


# -- model files ---------------------------------------------------------------------------
@pytest.fixture(scope='module')
def model_text(tmp_path_factory: pytest.TempPathFactory) -> str:
    from wbv_ros.core.models import build_model, save_model_file
    f = tmp_path_factory.mktemp('model') / 'm.yaml'
    save_model_file(build_model('supine_planar_rigid'), f)
    return f.read_text()


@FAST
@given(data=st.binary(max_size=400))
def test_model_loader_on_raw_bytes(work, data):
    fuzz.model_target(data, work)


_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20),
                     st.floats(allow_nan=True, allow_infinity=True),
                     st.text(max_size=8), st.just('!!python/object:os.system'))


@FAST
@given(pick=st.integers(0, 10 ** 6), value=_SCALARS)
def test_model_loader_on_one_changed_value(work, model_text, pick, value):
    # a valid model file with one scalar replaced: the loader's checks, not YAML's
    import yaml
    lines = model_text.splitlines()
    slots = [i for i, ln in enumerate(lines) if ': ' in ln and not ln.rstrip().endswith(':')]
    i = slots[pick % len(slots)]
    key = lines[i].split(': ', 1)[0]
    lines[i] = f'{key}: {yaml.safe_dump(value, default_flow_style=True).strip()}'
    if lines[i].endswith('...'):
        lines[i] = lines[i][:-3].rstrip()
    fuzz.model_target('\n'.join(lines).encode(), work)


# -- parameter validators ------------------------------------------------------------------
_VALUES = st.one_of(_SCALARS, st.lists(_SCALARS, max_size=4),
                    st.lists(st.floats(-1e6, 1e6), max_size=4))


@FAST
@given(data=st.binary(max_size=300))
def test_params_file_on_raw_bytes(work, data):
    fuzz.params_target(b'/**:\n  ros__parameters:\n' + data, work)


@FAST
@given(changes=st.dictionaries(st.integers(0, 200), _VALUES, max_size=4))
def test_validators_on_changed_values(changes):
    from wbv_ros.core.params import COMFORT_PARAMS, defaults, TRANSMISSIBILITY_PARAMS
    trans, comfort = defaults(TRANSMISSIBILITY_PARAMS), defaults(COMFORT_PARAMS)
    for k, v in changes.items():
        table = trans if k % 2 else comfort
        keys = sorted(table)
        table[keys[(k // 2) % len(keys)]] = v
    fuzz.params_values_target(trans, comfort)


@FAST
@given(lo=st.floats(allow_nan=True), hi=st.floats(allow_nan=True))
def test_band_check_accepts_exactly_the_valid_bands(lo, hi):
    from wbv_ros.core.params import check_band
    valid = math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi
    try:
        assert check_band([lo, hi]) == (lo, hi) and valid
    except ConfigError as err:
        assert not valid and '\n' not in str(err)


# -- bag reader ----------------------------------------------------------------------------
@pytest.fixture(scope='module')
def bag(work: Path) -> fuzz.BagTemplate:
    return fuzz.BagTemplate(work)


@settings(max_examples=25, deadline=None, database=None, report_multiple_bugs=False,
          phases=[Phase.explicit, Phase.generate],  # a bag per example: no slow shrinking
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(payloads=st.lists(st.binary(max_size=200), min_size=1, max_size=4))
def test_bag_reader_on_garbage_payloads(bag, payloads):
    bag.read(payloads)


def test_bag_reader_reads_the_template_back(bag):
    # the target itself is sound: the template's own messages read back
    from wbv_ros.offline.bag import imu_cdr
    t = 1_700_000_000 * 10 ** 9 + np.arange(4, dtype=np.int64)
    bag.read(imu_cdr(t, np.ones((4, 3))))
