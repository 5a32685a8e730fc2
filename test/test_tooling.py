# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""The linters the package claims: ruff (ruff.toml) and mypy (mypy.ini) run here, as in CI."""

from __future__ import annotations

import ast
import importlib.util
import os
import re
import subprocess
import sys

import pytest

from conftest import REPO

# The paths flake8 checks in test_package.py.
LINT_PATHS = ['wbv_ros', 'test', 'bench', 'launch', 'setup.py']


def _pending() -> list[str]:
    """Files of ruff.toml's PENDING list (``extend-exclude``), relative to the repository."""
    text = (REPO / 'ruff.toml').read_text()
    block = re.search(r'^extend-exclude = \[(.*?)^\]', text, re.S | re.M)
    assert block, 'ruff.toml: extend-exclude = [...] not found'
    return re.findall(r'"([^"]+)"', block.group(1))


def _need(module: str) -> None:
    if importlib.util.find_spec(module) is None:
        if os.environ.get('WBV_REQUIRE_LINTERS') == '1':  # .ci/run: a skip would hide a gap
            pytest.fail(f'{module} is not installed')
        pytest.skip(f'{module} is not installed (pip install -e ".[test]")')


def test_pending_list_names_files_that_exist():
    # A stale entry would hide nothing but mislead: the list is the remaining work.
    missing = [p for p in _pending() if not (REPO / p).is_file()]
    assert not missing, f'ruff.toml PENDING names files that are gone: {missing}'


def test_no_file_is_excused_from_the_linters():
    # Issue 12 emptied the list: every file is checked (ruff, mypy, __all__) like the others.
    assert _pending() == []


def test_ruff_check():
    _need('ruff')
    r = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                        '--output-format', 'concise', *LINT_PATHS],
                       capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]


@pytest.mark.slow
def test_mypy():
    _need('mypy')
    r = subprocess.run([sys.executable, '-m', 'mypy', '--config-file', 'mypy.ini'],
                       capture_output=True, text=True, cwd=REPO, timeout=900)
    assert r.returncode in (0, 1), r.stdout + r.stderr  # 2: mypy itself failed
    pending = set(_pending())
    findings = [line for line in r.stdout.splitlines()
                if ': error:' in line and line.split(':', 1)[0] not in pending]
    assert not findings, '\n'.join(findings[:60])


def test_linters_are_declared_and_pinned():
    setup = (REPO / 'setup.py').read_text()
    test_extra = re.search(r"'test': \[(.*?)\],\n", setup, re.S)
    assert test_extra, 'setup.py: no test extra'
    pins = (REPO / 'constraints.txt').read_text().splitlines()
    for tool in ('ruff', 'mypy'):
        assert f"'{tool}" in test_extra.group(1), f'{tool} missing from the test extra'
        assert any(line.startswith(f'{tool}==') for line in pins), f'{tool} not pinned'


def _bound_names(tree: ast.Module) -> set[str]:
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split('.')[0] for a in node.names}
    return names


def test_every_public_module_declares_all():
    # __all__ says what a module offers (and what `mypy --strict` lets others re-export).
    pending = set(_pending())
    missing, unbound = [], []
    for path in sorted((REPO / 'wbv_ros').rglob('*.py')):
        rel = path.relative_to(REPO).as_posix()
        if rel in pending or path.name == '__main__.py':
            continue
        tree = ast.parse(path.read_text())
        if path.name == '__init__.py' \
                and not {n for n in _bound_names(tree) if not n.startswith('_')}:
            continue  # a package docstring (and __version__) only
        decl = [n for n in tree.body if isinstance(n, ast.Assign)
                and any(isinstance(t, ast.Name) and t.id == '__all__' for t in n.targets)]
        if not decl:
            missing.append(rel)
            continue
        listed = ast.literal_eval(decl[0].value)
        unbound += [f'{rel}: {name}' for name in listed if name not in _bound_names(tree)]
    assert not missing, f'modules without __all__: {missing}'
    assert not unbound, f'__all__ names what the module does not define: {unbound}'


def test_package_is_marked_typed():
    # PEP 561: type checkers use the annotations of an installed wbv_ros only with py.typed.
    assert (REPO / 'wbv_ros' / 'py.typed').is_file()
    assert "'py.typed'" in (REPO / 'setup.py').read_text()
