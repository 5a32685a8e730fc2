# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Hostile YAML: deep, huge, aliased, non-UTF-8 and tagged files end in one clear error."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from wbv_ros.core.errors import ConfigError, ModelError
from wbv_ros.core.files import read_yaml
from wbv_ros.core.models import build_model, load_model_file, save_model_file
from wbv_ros.core.params import load_params_file, TRANSMISSIBILITY_PARAMS


def test_plain_yaml_reads_as_safe_load(tmp_path):
    import yaml
    f = tmp_path / 'a.yaml'
    doc = {'a': [1, 2.5, 'x', None, True], 'b': {'c': {'d': [[1, 2], [3, 4]]}}}
    f.write_text(yaml.safe_dump(doc))
    assert read_yaml(f) == doc


@pytest.mark.parametrize('content, words', [
    (b'a: 1\nb: \xff\xfe\n', 'not UTF-8'),
    (b'[' * 100_000 + b']' * 100_000, 'nested'),
    (b'a: !!python/object/apply:os.system ["echo pwned"]\n', 'not valid YAML'),
    (b'a: [1, 2\n', 'not valid YAML'),
])
def test_hostile_yaml_is_one_config_error(tmp_path, content, words):
    f = tmp_path / 'bad.yaml'
    f.write_bytes(content)
    with pytest.raises(ConfigError, match=words) as err:
        read_yaml(f)
    assert str(err.value).startswith(str(f)) and '\n' not in str(err.value)


def test_deep_block_yaml_is_refused(tmp_path):
    f = tmp_path / 'deep.yaml'
    f.write_text(''.join(' ' * i + f'k{i}:\n' for i in range(200)) + ' ' * 200 + 'x: 1\n')
    with pytest.raises(ConfigError, match='nested'):
        read_yaml(f)


def test_billion_laughs_is_bounded(tmp_path):
    lines = ['a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    for i in range(1, 10):
        refs = ', '.join([f'*a{i - 1}'] * 10)
        lines.append(f'a{i}: &a{i} [{refs}]')
    f = tmp_path / 'laughs.yaml'
    f.write_text('\n'.join(lines) + '\n')
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match='aliases'):
        read_yaml(f)
    assert time.monotonic() - t0 < 30  # bounded work (not a timing claim: 1e10 nodes else)


def test_too_large_file_is_refused_before_parsing(tmp_path):
    f = tmp_path / 'big.yaml'
    f.write_bytes(b'# ' + b'x' * 1000 + b'\n')
    with pytest.raises(ConfigError, match='larger than'):
        read_yaml(f, max_bytes=500)


def test_params_and_model_loaders_use_it(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_bytes(b'/**:\n  ros__parameters:\n    fs_hz: \xff\n')
    with pytest.raises(ConfigError, match='not UTF-8'):
        load_params_file(f, TRANSMISSIBILITY_PARAMS)
    m = tmp_path / 'm.yaml'
    m.write_bytes(b'[' * 5000 + b']' * 5000)
    with pytest.raises(ModelError, match='nested'):
        load_model_file(m)


def test_a_large_matrix_model_file_loads_with_libyaml(tmp_path):
    import yaml
    if not getattr(yaml, '__with_libyaml__', False):
        pytest.skip('PyYAML without libyaml here')
    f = tmp_path / 'm.yaml'
    save_model_file(build_model('supine_planar_rigid'), f)
    text = f.read_text() + 'extra_matrix:\n' + ''.join(
        '- [' + ', '.join(['1.2345678901234'] * 500) + ']\n' for _ in range(500))
    f.write_text(text)  # ~4 MB
    doc = read_yaml(f)
    assert len(doc['extra_matrix']) == 500 and doc['extra_matrix'][0][0] == 1.2345678901234


def test_cli_with_hostile_params_file_exits_2_with_one_line(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_bytes(b'[' * 100_000 + b']' * 100_000)
    r = subprocess.run([sys.executable, '-m', 'wbv_ros.cli', 'model',
                        str(f)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
