# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Package hygiene: layering, declared dependencies, installed files, launch, style."""

from __future__ import annotations

import ast
import py_compile
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
import yaml

from conftest import REPO

PKG = REPO / 'wbv_ros'
SOURCES = sorted(p for p in REPO.rglob('*.py') if '.venv' not in p.parts
                 and 'build' not in p.parts and 'install' not in p.parts)

# Import name → package.xml key (rosdep keys of the ROS and Python packages we use).
ROSDEP = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm',
    'rosbags': 'python3-rosbags-pip', 'apsw': 'python3-apsw', 'rclpy': 'rclpy',
    'sensor_msgs': 'sensor_msgs',
    'std_msgs': 'std_msgs', 'diagnostic_msgs': 'diagnostic_msgs', 'std_srvs': 'std_srvs',
    'rosgraph_msgs': 'rosgraph_msgs', 'builtin_interfaces': 'builtin_interfaces',
    'rcl_interfaces': 'rcl_interfaces', 'ament_index_python': 'ament_index_python',
    'launch': 'launch', 'launch_ros': 'launch_ros', 'jinja2': 'python3-jinja2',
    'aiohttp': 'python3-aiohttp', 'geometry_msgs': 'geometry_msgs',
}
OPTIONAL = {'dask', 'distributed', 'control'}  # extras, imported lazily


def test_core_and_offline_do_not_import_rclpy():
    code = ('import sys, importlib, pkgutil, wbv_ros.core, wbv_ros.offline\n'
            'for pkg in (wbv_ros.core, wbv_ros.offline):\n'
            '    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):\n'
            '        importlib.import_module(m.name)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rcl_interfaces",'
            ' "sensor_msgs", "std_msgs", "diagnostic_msgs")]\n'
            'assert not bad, bad\n'
            'core = [m for m in list(sys.modules) if m.startswith("wbv_ros.core")]\n'
            'print(len(core))\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr


def test_core_source_imports_neither_rclpy_nor_rosbags():
    for path in (PKG / 'core').rglob('*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ''] if isinstance(node, ast.ImportFrom) else []
            for n in names:
                assert n.split('.')[0] not in ('rclpy', 'rosbags'), (path, n)


def _third_party_imports() -> set[str]:
    found = set()
    stdlib = set(sys.stdlib_module_names)
    for path in PKG.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                mods = [node.module or '']
            else:
                continue
            for m in mods:
                top = m.split('.')[0]
                if top and top not in stdlib and top != 'wbv_ros':
                    found.add(top)
    return found


def test_every_import_is_a_declared_dependency():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3'
    declared = {e.text for e in root if e.tag in ('exec_depend', 'depend')}
    for top in sorted(_third_party_imports() - OPTIONAL):
        assert top in ROSDEP, f'{top}: add its rosdep key to ROSDEP and package.xml'
        assert ROSDEP[top] in declared, f'{top} is imported but {ROSDEP[top]} is not declared'
    tests = {e.text for e in root if e.tag == 'test_depend'}
    assert {'python3-pytest', 'python3-hypothesis'} <= tests


def test_setup_installs_entry_points_config_and_launch():
    text = (REPO / 'setup.py').read_text()
    assert "'wbv-ros = wbv_ros.cli:main'" in text
    for script in re.findall(r"'(\w+) = (wbv_ros[\w.]+):main'", text):
        module = script[1]
        assert (REPO / (module.replace('.', '/') + '.py')).exists(), module
    cfg = (REPO / 'setup.cfg').read_text()
    assert 'install_scripts=$base/lib/wbv_ros' in cfg
    assert (REPO / 'resource' / 'wbv_ros').exists()
    # The ROS wheels are an extra, never a hard requirement (no second rclpy under colcon).
    hard = text[text.index('install_requires'):text.index('extras_require')]
    assert 'ros-jazzy' not in hard


def test_launch_file_compiles_and_names_what_exists():
    for launch in (REPO / 'launch').glob('*.launch.py'):
        py_compile.compile(str(launch), doraise=True)
        text = launch.read_text()
        setup_text = (REPO / 'setup.py').read_text()
        for exe in re.findall(r"executable='(\w+)'", text):
            assert f"'{exe} = " in setup_text, exe
        for cfg in re.findall(r"'config', '([\w.]+)'", text):
            assert (REPO / 'config' / cfg).exists(), cfg


def _validators() -> dict[str, tuple]:
    from wbv_ros.core import params
    from wbv_ros.core.predict import PREDICTION_PARAMS, predictor_from_params
    # The dashboard's table lives with it: here its file must bind 127.0.0.1 on a valid port.
    dash = params._flatten(yaml.safe_load((REPO / 'config' / 'dashboard.yaml').read_text())
                           ['/**']['ros__parameters'])
    out = {'transmissibility': (params.TRANSMISSIBILITY_PARAMS, params.pipeline_config),
           'comfort': (params.COMFORT_PARAMS, params.comfort_config),
           'prediction': (PREDICTION_PARAMS, predictor_from_params),
           'dashboard': (tuple(params.Param(k, v, '') for k, v in dash.items()),
                         lambda v: v if v['host'] == '127.0.0.1' and 0 < int(v['port']) < 65536
                         else None)}
    out['diagnosis'] = (params.DIAGNOSIS_PARAMS, params.diagnosis_config)
    try:  # node modules import rclpy
        from wbv_ros.nodes.rig import rig_config_from_params
    except ImportError:
        return out
    out['simulated'] = (params.RIG_PARAMS, rig_config_from_params)
    return out


@pytest.mark.parametrize('path', sorted((REPO / 'config').glob('*.yaml')), ids=lambda p: p.name)
def test_parameter_files_validate(path):
    from wbv_ros.core.params import load_params_file
    doc = yaml.safe_load(path.read_text())
    assert '/**' in doc and 'ros__parameters' in doc['/**']
    node = path.stem.split('_')[0]
    validators = _validators()
    if node in ('simulated', 'diagnosis') and node not in validators:
        pytest.skip(f'{node}: its node module needs rclpy')
    table, validate = validators[node]
    assert validate(load_params_file(path, table)) is not None


def test_every_python_file_has_the_license_header():
    for path in SOURCES:
        head = path.read_text().splitlines()[:2]
        assert head == ['# Copyright 2026 wbv_ros contributors',
                        '# SPDX-License-Identifier: Apache-2.0'], path


def test_flake8_ament_settings():
    flake8 = pytest.importorskip('flake8')
    del flake8
    r = subprocess.run([sys.executable, '-m', 'flake8', '--max-line-length', '99',
                        '--extend-ignore', 'W503,W504', 'wbv_ros', 'test', 'bench', 'launch',
                        'setup.py'], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert r.returncode == 0, r.stdout[-3000:]
