# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""One home each: the NaN → null helper, the atomic write (user's umask), the schema strings."""

from __future__ import annotations

import ast
import json
import math
import os
from pathlib import Path
import re
import stat

import numpy as np

from wbv_ros.core.exposure_record import read_record, record_doc, write_record
from wbv_ros.core.files import json_safe

PKG = Path(__file__).resolve().parents[1] / 'wbv_ros'


def _modules() -> list[tuple[Path, ast.Module]]:
    return [(p, ast.parse(p.read_text(encoding='utf-8'))) for p in sorted(PKG.rglob('*.py'))]


def test_json_safe_replaces_every_non_finite_number_and_numpy_type():
    doc = {'a': math.nan, 3: [1.5, math.inf, (np.float64('nan'), np.int64(4))],
           'arr': np.array([1.0, np.nan, -np.inf]), 'ok': np.arange(3.0), 'b': np.bool_(True),
           'n': None, 's': 'x', 'i': np.array([1, 2])}
    out = json_safe(doc)
    assert out == {'a': None, '3': [1.5, None, [None, 4]], 'arr': [1.0, None, None],
                   'ok': [0.0, 1.0, 2.0], 'b': True, 'n': None, 's': 'x', 'i': [1, 2]}
    assert type(out['b']) is bool and type(out['3'][2][1]) is int
    json.dumps(out, allow_nan=False)  # would raise on any NaN left


def test_one_nan_to_none_helper_in_the_package():
    """No other ``x if isfinite(x) else None`` conversion: they all call json_safe.

    (A number rounded for an error message, ``round(x, 2) if ... else None``, is not one.)
    """
    found = []
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.IfExp) and isinstance(node.orelse, ast.Constant) and \
                    node.orelse.value is None and re.search(r'isfinite|isnan',
                                                            ast.unparse(node.test)) and \
                    not ast.unparse(node.body).startswith('round('):
                found.append(f'{path.relative_to(PKG)}:{node.lineno}')
    assert [f for f in found if not f.startswith('core/files.py')] == [], found


def test_each_schema_string_is_written_once():
    seen: dict[str, list[str]] = {}
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    re.fullmatch(r'wbv_ros\.[a-z_]+/\d+', node.value):
                seen.setdefault(node.value, []).append(f'{path.relative_to(PKG)}:{node.lineno}')
    assert 'wbv_ros.analysis/1' in seen and 'wbv_ros.identification/1' in seen
    assert {k: v for k, v in seen.items() if len(v) > 1} == {}


def test_one_atomic_write_in_the_package():
    """Only core/files.py makes temporary files to rename (mkstemp would leave 0600)."""
    users = [str(p.relative_to(PKG)) for p, tree in _modules()
             if any(isinstance(n, ast.Attribute) and n.attr in ('mkstemp', 'NamedTemporaryFile')
                    for n in ast.walk(tree))]
    assert users == ['core/files.py']


def test_exposure_record_gets_the_users_umask(tmp_path):
    path = tmp_path / 'state' / 'exposure.json'
    old = os.umask(0o027)
    try:
        write_record(path, record_doc({}, written_unix_s=1.0))
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    parts, problem = read_record(path, lambda name: None, now_unix_s=2.0, max_age_s=1e9)
    assert parts == {} and "continued" in str(problem), problem
    assert not [p for p in path.parent.iterdir() if p != path]  # no temporary file left
