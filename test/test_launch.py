# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""
The launch file, imported with stub ``launch`` / ``launch_ros`` modules (not on PyPI).

The stubs record what the file declares; the test checks it against the package: every
node, its executable (a setup.py console script), its parameter file (in config/, valid for
the node), the namespace and use_sim_time arguments, and that nothing is remapped (the
namespace moves the whole graph).
"""

from __future__ import annotations

import importlib.util
import re
import sys
import types
from typing import Any

import pytest
import yaml

from conftest import REPO

LAUNCH = REPO / 'launch' / 'wbv_monitor.launch.py'


class _Recorded:
    """A stub action: keeps its positional and keyword arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class LaunchConfiguration(_Recorded):
    @property
    def name(self) -> str:
        return self.args[0]


class IfCondition(_Recorded):
    pass


class DeclareLaunchArgument(_Recorded):
    @property
    def name(self) -> str:
        return self.args[0]


class Node(_Recorded):
    pass


class LaunchDescription(_Recorded):
    pass


def _stub_modules() -> dict[str, types.ModuleType]:
    def module(name: str, **attrs: Any) -> types.ModuleType:
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        return m
    return {
        'launch': module('launch', LaunchDescription=LaunchDescription),
        'launch.actions': module('launch.actions', DeclareLaunchArgument=DeclareLaunchArgument),
        'launch.conditions': module('launch.conditions', IfCondition=IfCondition),
        'launch.substitutions': module('launch.substitutions',
                                       LaunchConfiguration=LaunchConfiguration),
        'launch_ros': module('launch_ros'),
        'launch_ros.actions': module('launch_ros.actions', Node=Node),
        'ament_index_python': module('ament_index_python'),
        # The share directory of an installed package holds config/ as the checkout does.
        'ament_index_python.packages': module(
            'ament_index_python.packages',
            get_package_share_directory=lambda pkg: str(REPO) if pkg == 'wbv_ros' else
            pytest.fail(f'unknown package {pkg}')),
    }


@pytest.fixture
def description(monkeypatch: pytest.MonkeyPatch) -> LaunchDescription:
    for name, mod in _stub_modules().items():
        monkeypatch.setitem(sys.modules, name, mod)
    spec = importlib.util.spec_from_file_location('wbv_monitor_launch', LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    assert isinstance(ld, LaunchDescription)
    return ld


def _parts(ld: LaunchDescription) -> tuple[dict[str, DeclareLaunchArgument], list[Node]]:
    (actions,) = ld.args
    args = {a.name: a for a in actions if isinstance(a, DeclareLaunchArgument)}
    nodes = [a for a in actions if isinstance(a, Node)]
    assert len(args) + len(nodes) == len(actions)
    return args, nodes


def _console_scripts() -> dict[str, str]:
    text = (REPO / 'setup.py').read_text()
    return dict(re.findall(r"'(\w+) = (wbv_ros[\w.]+:main)'", text))


EXPECTED = {'transmissibility_node': 'wbv_transmissibility', 'prediction_node': 'wbv_prediction',
            'comfort_node': 'wbv_comfort', 'diagnosis_node': 'wbv_diagnosis',
            'dashboard_node': 'wbv_dashboard', 'simulated_rig_node': 'wbv_simulated_rig'}


def test_every_node_with_its_executable(description: LaunchDescription) -> None:
    args, nodes = _parts(description)
    got = {n.kwargs['executable']: n.kwargs['name'] for n in nodes}
    assert got == EXPECTED
    scripts = _console_scripts()
    for node in nodes:
        assert node.kwargs['package'] == 'wbv_ros'
        exe = node.kwargs['executable']
        if exe == 'dashboard_node' and not (REPO / 'wbv_ros' / 'nodes' / 'dashboard.py').exists():
            continue  # written on another branch: strict as soon as it is merged
        assert exe in scripts, f'{exe} is not a console script in setup.py'
    # Every *_node console script is launched.
    assert {s for s in scripts if s.endswith('_node')} <= set(got)


def test_namespace_use_sim_time_and_no_remapping(description: LaunchDescription) -> None:
    args, nodes = _parts(description)
    assert args['namespace'].kwargs['default_value'] == '/wbv'
    assert args['use_sim_time'].kwargs['default_value'] == 'false'
    for node in nodes:
        ns = node.kwargs['namespace']
        assert isinstance(ns, LaunchConfiguration) and ns.name == 'namespace'
        sim = [p for p in node.kwargs['parameters'] if isinstance(p, dict)]
        assert any(isinstance(d.get('use_sim_time'), LaunchConfiguration)
                   and d['use_sim_time'].name == 'use_sim_time' for d in sim), node.kwargs
        # Relative topic names: the namespace moves the graph, no remapping is needed.
        assert not node.kwargs.get('remappings')


def test_switches_and_dashboard_port(description: LaunchDescription) -> None:
    args, nodes = _parts(description)
    by_exe = {n.kwargs['executable']: n for n in nodes}
    switched = {exe: n.kwargs['condition'].args[0].name for exe, n in by_exe.items()
                if n.kwargs.get('condition') is not None}
    assert switched == {'simulated_rig_node': 'rig', 'prediction_node': 'predict',
                        'diagnosis_node': 'diagnose', 'dashboard_node': 'dashboard'}
    for switch in switched.values():
        assert switch in args
    assert args['rig'].kwargs['default_value'] == 'false'
    assert args['dashboard_port'].kwargs['default_value'] == '8765'
    port = [p for p in by_exe['dashboard_node'].kwargs['parameters']
            if isinstance(p, dict) and 'port' in p]
    assert port and port[0]['port'].name == 'dashboard_port'


def test_parameter_files_exist_and_are_valid(description: LaunchDescription) -> None:
    from test_package import _validators  # the same per-node checks as config/*.yaml
    from wbv_ros.core.params import load_params_file
    args, nodes = _parts(description)
    validators = _validators()
    for node in nodes:
        first = node.kwargs['parameters'][0]
        assert isinstance(first, LaunchConfiguration), node.kwargs
        assert first.name.endswith('_params_file')
        path = REPO / 'config' / args[first.name].kwargs['default_value'].split('/config/')[1]
        assert path.is_file(), path
        doc = yaml.safe_load(path.read_text())
        assert 'ros__parameters' in doc['/**']
        kind = path.stem.split('_')[0]
        if kind in validators:
            table, validate = validators[kind]
            assert validate(load_params_file(path, table, (node.kwargs['name'],))) is not None


NODE_MODULES = ('transmissibility', 'comfort', 'prediction', 'diagnosis', 'dashboard', 'rig')
NODE_HELPERS = {'runtime', 'messages', 'mounting', 'plotting_msgs'}


@pytest.mark.parametrize('name', NODE_MODULES)
def test_every_node_runs_on_the_runtime_and_imports_no_other_node(name):
    """One runtime (spin, levels, parameter glue); nodes share only its helpers."""
    import ast
    path = REPO / 'wbv_ros' / 'nodes' / f'{name}.py'
    tree = ast.parse(path.read_text())
    imported = set()
    for node in ast.walk(tree):  # inside functions too
        if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('wbv_ros.nodes'):
            imported.add((node.module or '').split('.')[-1])
    assert imported <= NODE_HELPERS, imported - NODE_HELPERS
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert 'spin_node' in names  # main() runs through runtime.spin_node
    assigned = {t.id for n in ast.walk(tree) if isinstance(n, ast.Assign)
                for t in ast.walk(n) if isinstance(t, ast.Name) and isinstance(t.ctx, ast.Store)}
    assert not assigned & {'OK', 'WARN', 'ERROR', 'IMU_QOS'}  # defined once, in runtime
    text = path.read_text()
    assert 'declare(self, P.' in text or 'declare(self, RIG_PARAMS' in text \
        or 'declare(self, DASHBOARD_PARAMS' in text or 'declare(self, PREDICTION_PARAMS' in text
