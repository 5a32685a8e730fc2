# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
Imports go one way: core <- offline <- nodes <- cli (docs/ARCHITECTURE.md).

Every module's syntax tree is walked, imports inside functions included (an import deferred
into a function is still a dependency), and so are ``importlib.import_module('wbv_ros...')``
calls with a literal name.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re

from conftest import REPO

PKG = REPO / 'wbv_ros'
LAYERS = ('core', 'offline', 'nodes', 'cli')  # each may import only the ones before it
ROS = {'rclpy', 'rcl_interfaces', 'sensor_msgs', 'std_msgs', 'diagnostic_msgs', 'std_srvs',
       'geometry_msgs', 'rosgraph_msgs', 'builtin_interfaces', 'launch', 'launch_ros'}
# What each layer must not import from outside the package: core is pure numerics; offline
# reads bags with rosbags but never needs a ROS graph.
FORBIDDEN_EXTERNAL = {'core': ROS | {'rosbags'}, 'offline': ROS}

# PENDING (issue 12): imports against the direction in files other engineers are moving right
# now, as (file, imported module). To be emptied when the parallel work lands; an entry that no
# longer occurs fails too, so the list never outlives its reason.
ALLOWED: set[tuple[str, str]] = set()
ALLOWED_PRIVATE: set[tuple[str, str]] = set()


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix('').parts)
    if parts[-1] == '__init__':
        parts.pop()
    return '.'.join(parts)


def _layer(module: str) -> str | None:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 and parts[0] == 'wbv_ros' and parts[1] in LAYERS \
        else None


def _imports(source: str, here: str, is_package: bool = False
             ) -> list[tuple[int, str, list[str]]]:
    """``(line, module, names)`` of every import in ``source`` (module ``here``), resolved."""
    package = here if is_package else here.rpartition('.')[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = package.split('.')[:len(package.split('.')) - node.level + 1]
                base = '.'.join(anchor + ([base] if base else []))
            out.append((node.lineno, base, [a.name for a in node.names]))
        elif isinstance(node, ast.Call) and node.args \
                and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str) \
                and getattr(node.func, 'attr', getattr(node.func, 'id', '')) == 'import_module':
            out.append((node.lineno, node.args[0].value, []))
    return out


Finding = tuple[str, int, str, str]  # file, line, imported module, what is wrong


def _classify(rel: str, here: str, imports: list[tuple[int, str, list[str]]]
              ) -> tuple[list[Finding], list[Finding]]:
    """Direction violations and private names imported from another layer."""
    direction: list[Finding] = []
    private: list[Finding] = []
    src = _layer(here)
    if src is None:
        return direction, private
    for line, module, names in imports:
        dst = _layer(module)
        top = module.split('.')[0]
        if dst is not None and LAYERS.index(dst) > LAYERS.index(src):
            direction.append((rel, line, module, f'{src} imports {dst}'))
        elif top in FORBIDDEN_EXTERNAL.get(src, ()):
            direction.append((rel, line, module, f'{src} imports {top}'))
        if dst is not None and dst != src:
            for name in names:
                if name.startswith('_'):
                    private.append((rel, line, f'{module}.{name}',
                                    f'{src} uses the private {name} of {dst}'))
            if any(p.startswith('_') and not p.startswith('__') for p in module.split('.')):
                private.append((rel, line, module, f'{src} uses a private module of {dst}'))
    return direction, private


def _violations() -> tuple[list[Finding], list[Finding]]:
    direction: list[Finding] = []
    private: list[Finding] = []
    for path in sorted(PKG.rglob('*.py')):
        here = _module_name(path)
        d, p = _classify(path.relative_to(REPO).as_posix(), here,
                         _imports(path.read_text(), here, path.name == '__init__.py'))
        direction += d
        private += p
    return direction, private


def _check(found: list[Finding], allowed: set[tuple[str, str]]) -> None:
    bad = [f'{f}:{line}: {what} ({mod})' for f, line, mod, what in found
           if (f, mod) not in allowed]
    stale = allowed - {(f, mod) for f, _, mod, _ in found}
    assert not bad, 'imports against core <- offline <- nodes <- cli:\n' + '\n'.join(bad)
    assert not stale, f'allowlist entries that no longer occur (remove them): {sorted(stale)}'


def test_imports_go_one_way():
    _check(_violations()[0], ALLOWED)


def test_no_private_names_across_layers():
    _check(_violations()[1], ALLOWED_PRIVATE)


def test_the_walker_finds_deferred_relative_and_dynamic_imports():
    # The check itself must be able to fail: a module of core with every kind of hidden import.
    source = ('import numpy\n'
              'def f():\n'
              '    from ..nodes import runtime\n'
              '    import rclpy\n'
              '    from wbv_ros.offline.bag import _anyreader\n'
              '    return importlib.import_module("wbv_ros.cli.main")\n')
    here = 'wbv_ros.core.probe'
    direction, private = _classify('probe.py', here, _imports(source, here))
    assert [(line, mod) for _, line, mod, _ in direction] == [
        (3, 'wbv_ros.nodes'), (4, 'rclpy'), (5, 'wbv_ros.offline.bag'), (6, 'wbv_ros.cli.main')]
    assert [mod for _, _, mod, _ in private] == ['wbv_ros.offline.bag._anyreader']
    # The other way round is allowed.
    here = 'wbv_ros.nodes.n'
    up = _classify('n.py', here, _imports('from ..core import spectral\n', here))
    assert up == ([], [])


def test_core_docstring_names_every_module():
    # The package docstring is the table of contents of core: it must not drift again.
    import wbv_ros.core
    doc = wbv_ros.core.__doc__ or ''
    named = set(re.findall(r'``(\w+)``', doc))
    modules = {p.stem for p in (PKG / 'core').glob('*.py') if p.name != '__init__.py'}
    modules |= {p.parent.name for p in (PKG / 'core').glob('*/__init__.py')}  # subpackages
    assert not modules - named, f'wbv_ros/core/__init__.py does not name {sorted(modules - named)}'
