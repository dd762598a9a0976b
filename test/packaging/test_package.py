# Copyright 2026 phri_controller developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The package as ROS tooling sees it.

package.xml is format 3 with every dependency the code imports, `colcon build` installs the
executables where `ros2 run` looks for them, and the installed share folder (config, scenarios,
launch file) is what the code finds.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
EXECUTABLES = ('sim_bridge_node', 'controller_node', 'recorder_node', 'phri')


# top-level import -> the rosdep key (a ROS package or a rosdep rule) that installs it
EXEC_KEYS = {
    'ament_index_python': 'ament_index_python',
    'builtin_interfaces': 'builtin_interfaces',
    'coal': 'coal',
    'diagnostic_msgs': 'diagnostic_msgs',
    'geometry_msgs': 'geometry_msgs',
    'hppfcl': 'coal',  # coal's former name, imported where an older Pinocchio install has it
    'launch': 'launch',
    'launch_ros': 'launch_ros',
    'lifecycle_msgs': 'lifecycle_msgs',
    'matplotlib': 'python3-matplotlib',
    'mcap': 'mcap-ros2-support',  # the mcap library comes with it
    'mcap_ros2': 'mcap-ros2-support',
    'numba': 'python3-numba',
    'numpy': 'python3-numpy',
    'pinocchio': 'pinocchio',
    'pybullet': 'python3-pybullet-pip',
    'pybullet_utils': 'python3-pybullet-pip',
    'rcl_interfaces': 'rcl_interfaces',
    'rclpy': 'rclpy',
    'rosgraph_msgs': 'rosgraph_msgs',
    'sensor_msgs': 'sensor_msgs',
    'std_msgs': 'std_msgs',
    'std_srvs': 'std_srvs',
    'tf2_msgs': 'tf2_msgs',
    'visualization_msgs': 'visualization_msgs',
    'yaml': 'python3-yaml',
}
# imports no rosdep key installs: the pip requirement (requirements.txt) that brings each
PIP_ONLY = {
    'ray': 'ray',  # phri sweep --ray only
    'foxglove': 'foxglove-sdk',  # phri demo --foxglove only (no rosdep key)
    'zstandard': 'mcap',  # a dependency of the mcap library
}
TEST_KEYS = {
    'ament_copyright': 'ament_copyright',
    'ament_flake8': 'ament_flake8',
    'ament_pep257': 'ament_pep257',
    'hypothesis': 'python3-hypothesis',
    'mypy': 'python3-mypy',
    'pytest': 'python3-pytest',
    'rosbags': 'python3-rosbags-pip',
}


def third_party_imports(*roots: str) -> dict[str, set[str]]:
    """Return top-level import -> the files that import it, for imports outside the project."""
    local = {'phri_controller', 'sim_bridge'} | {
        p.stem for p in (REPO / 'test').rglob('*.py')
    }  # the tests' own helper modules
    found: dict[str, set[str]] = {}
    for root in roots:
        for path in (REPO / root).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names = [node.module]
                else:
                    continue
                for name in names:
                    top = name.split('.')[0]
                    if top not in sys.stdlib_module_names and top not in local:
                        found.setdefault(top, set()).add(str(path.relative_to(REPO)))
    return found


def declared(tag: str) -> set[str]:
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text for e in root.iter(tag)}


def requirements() -> set[str]:
    text = (REPO / 'requirements.txt').read_text()
    return {m.lower() for m in re.findall(r'^([A-Za-z0-9_.-]+)==', text, re.M)}


def test_package_xml_is_format_3_for_an_ament_python_package():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3' and root.findtext('name') == 'phri_controller'
    assert root.find('export/build_type').text == 'ament_python'


def test_every_import_of_the_package_is_a_declared_exec_depend():
    keys = declared('exec_depend')
    unknown, missing = [], []
    imports = third_party_imports('phri_controller', 'sim_bridge', 'launch')
    for name, files in sorted(imports.items()):
        if name in PIP_ONLY:
            assert PIP_ONLY[name] in requirements(), f'{name}: needs {PIP_ONLY[name]} (pip)'
        elif name not in EXEC_KEYS:
            unknown.append(f'{name} ({sorted(files)[0]})')
        elif EXEC_KEYS[name] not in keys:
            missing.append(f'{EXEC_KEYS[name]} (for {name}, {sorted(files)[0]})')
    assert not unknown, f'imports with no rosdep key in this test: {unknown}'
    assert not missing, f'package.xml lacks <exec_depend> {missing}'


def test_every_import_of_the_tests_is_a_declared_dependency():
    keys = declared('test_depend') | declared('exec_depend')
    imports = third_party_imports('test')
    unknown = sorted(set(imports) - set(TEST_KEYS) - set(EXEC_KEYS) - set(PIP_ONLY))
    assert not unknown, f'test imports with no rosdep key in this test: {unknown}'
    missing = sorted(
        {TEST_KEYS.get(n) or EXEC_KEYS.get(n) for n in imports if n not in PIP_ONLY} - keys
    )
    assert not missing, f'package.xml lacks {missing}'


def test_the_pytest_plugins_the_suite_needs_are_test_depends():
    ini = (REPO / 'pytest.ini').read_text()
    keys = declared('test_depend')
    assert '--timeout' in ini and 'python3-pytest-timeout' in keys
    make = (REPO / 'Makefile').read_text()
    assert '--dist loadgroup' in make and 'python3-pytest-xdist' in keys


def test_the_import_check_finds_an_undeclared_import(tmp_path, monkeypatch):
    (tmp_path / 'phri_controller').mkdir()
    (tmp_path / 'phri_controller' / 'mod.py').write_text('import numpy\nimport nonesuch.sub\n')
    monkeypatch.setattr(sys.modules[__name__], 'REPO', tmp_path)
    assert set(third_party_imports('phri_controller')) == {'numpy', 'nonesuch'}


@pytest.mark.slow
def test_colcon_build_installs_the_executables_and_share_files(tmp_path):
    colcon = Path(sys.executable).parent / 'colcon'
    src = tmp_path / 'ws' / 'src' / 'phri_controller'
    shutil.copytree(
        REPO,
        src,
        ignore=shutil.ignore_patterns(
            '.venv',
            '.git',
            'runs',
            'build',
            'install',
            'log',
            '__pycache__',
            '*.egg-info',
            '.pytest_cache',
        ),
    )
    env = dict(os.environ, COLCON_HOME=str(tmp_path / 'colcon_home'))
    done = subprocess.run(
        [str(colcon), 'build', '--packages-select', 'phri_controller'],
        cwd=tmp_path / 'ws',
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    prefix = tmp_path / 'ws' / 'install' / 'phri_controller'
    for exe in EXECUTABLES:
        assert (prefix / 'lib' / 'phri_controller' / exe).is_file(), exe  # where `ros2 run` looks
    share = prefix / 'share' / 'phri_controller'
    assert (share / 'package.xml').is_file() and all(
        (share / 'launch' / name).is_file() for name in ('sim.launch.py', 'robot.launch.py')
    )
    assert {p.stem for p in (share / 'config' / 'scenarios').glob('*.yaml')} >= {
        'plane_frictionless',
        'plane_friction',
        'ball_align',
        'ball_move',
        'mannequin',
    }
    assert (
        prefix.parent
        / 'phri_controller'
        / 'share'
        / 'ament_index'
        / 'resource_index'
        / 'packages'
        / 'phri_controller'
    ).is_file()
    site = next(prefix.glob('lib/python3*/site-packages'))
    probe = subprocess.run(
        [
            sys.executable,
            '-c',
            'import phri_controller, phri_controller.description.scenario as s; '
            'print(phri_controller.__file__); print(s.config_dir())',
        ],
        env=dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site)),
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert probe.returncode == 0, probe.stderr
    module, config = probe.stdout.split()
    assert module.startswith(str(prefix)) and Path(config) == share / 'config'


@pytest.mark.parametrize('exe', EXECUTABLES)
def test_every_executable_answers_help_without_starting(exe, tmp_path):
    done = subprocess.run(
        [str(Path(sys.executable).parent / exe), '--help'],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env=dict(os.environ, ROS_LOG_DIR=str(tmp_path)),
    )
    assert done.returncode == 0, done.stderr
    assert 'usage' in done.stdout.lower()
    assert not (tmp_path / 'runs').exists()  # nothing was recorded or run


def test_params_files_and_docs_table_are_generated_from_the_declarations():
    from phri_controller.apps import params

    files = params.generated()
    assert {p.relative_to(REPO).as_posix() for p in files} == {
        'config/phri_controller.yaml',
        'config/sim_bridge.yaml',
        'config/recorder.yaml',
        'docs/parameters.md',
    }
    for path, text in files.items():
        assert path.read_text() == text, (
            f'{path.relative_to(REPO)} is out of date: run `phri params --write`'
        )
    # every declared parameter is in its node's file and the docs, with its default
    for node in params.NODES:
        committed = yaml.safe_load((REPO / node.file).read_text())[node.node]['ros__parameters']
        for _, group in node.groups:
            for spec in group.specs():
                default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
                assert committed[spec.name] == default, (node.file, spec.name)
                assert f'| `{spec.name}` |' in files[REPO / 'docs' / 'parameters.md']
