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


def test_package_xml_declares_what_the_code_imports():
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3' and root.findtext('name') == 'phri_controller'
    assert root.find('export/build_type').text == 'ament_python'
    declared = {e.text for e in root if e.tag.endswith('depend')}
    imported = set()
    for path in list((REPO / 'phri_controller').rglob('*.py')) + list(
        (REPO / 'sim_bridge').rglob('*.py')
    ):
        imported |= set(re.findall(r'^\s*(?:from|import) (\w+)', path.read_text(), re.M))
    ros_packages = {
        'rclpy',
        'std_msgs',
        'std_srvs',
        'sensor_msgs',
        'geometry_msgs',
        'rosgraph_msgs',
        'diagnostic_msgs',
        'rcl_interfaces',
        'builtin_interfaces',
        'ament_index_python',
    }
    missing = (imported & ros_packages) - declared
    assert not missing, f'package.xml lacks {missing}'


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
    assert (share / 'package.xml').is_file() and (share / 'launch' / 'phri.launch.py').is_file()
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
