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
The launch files start the nodes `phri demo` starts, with the same parameters and remaps.

There is no ``launch``/``launch_ros`` here: the launch files are imported with stand-in
modules for ``launch``, ``launch.actions``, ``launch.substitutions`` and ``launch_ros.actions``
that record what they are given (the argument names of the Jazzy API). Each ``Node`` is turned
into what launch_ros would pass the process (name, namespace, params files, parameters,
remaps), and compared with `phri demo`'s command lines, whose module must be the one
setup.py's entry point of the node's executable runs.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path
import re
import sys
import types
from typing import Any

from phri_controller.apps import demo
from phri_controller.description.graph import (
    NodeSpec,
    ROS2_CONTROL_EFFORT,
    ROS2_CONTROL_WRENCH,
    sim_graph,
)
from phri_controller.description.robot import build_urdf, load_robot
from phri_controller.description.topics import EFFORT_COMMANDS, WRIST_FT
import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]


class Recorded:
    """A stand-in for a launch class: keeps its positional and keyword arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class LaunchDescription(Recorded):
    pass


class DeclareLaunchArgument(Recorded):
    pass


class OpaqueFunction(Recorded):
    pass


class Shutdown(Recorded):
    pass


class Node(Recorded):
    pass


class LaunchConfiguration(Recorded):
    """Its value is the context's (a dict of the launch arguments here)."""

    def perform(self, context: dict[str, str]) -> str:
        return context[self.args[0]]


def stand_ins() -> dict[str, types.ModuleType]:
    """Return the stand-in modules, by name."""
    modules = {}
    for name, classes in (
        ('launch', [LaunchDescription]),
        ('launch.actions', [DeclareLaunchArgument, OpaqueFunction, Shutdown]),
        ('launch.substitutions', [LaunchConfiguration]),
        ('launch_ros', []),
        ('launch_ros.actions', [Node]),
    ):
        module = types.ModuleType(name)
        for cls in classes:
            setattr(module, cls.__name__, cls)
        modules[name] = module
    return modules


@pytest.fixture
def launch_file(monkeypatch):
    """Return a function that runs a launch file with arguments: its Node stand-ins."""
    for name, module in stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.delitem(sys.modules, 'phri_controller.ros_common.launch_nodes', raising=False)

    def run(name: str, **arguments: str) -> list[Node]:
        spec = importlib.util.spec_from_file_location(name, REPO / 'launch' / name)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
        assert isinstance(description, LaunchDescription)
        entities = description.args[0]
        declared = {
            e.args[0]: e.kwargs['default_value']
            for e in entities
            if isinstance(e, DeclareLaunchArgument)
        }
        assert set(arguments) <= set(declared), set(arguments) - set(declared)
        context = {**declared, **arguments}
        nodes = []
        for entity in entities:
            if isinstance(entity, OpaqueFunction):
                nodes += entity.kwargs['function'](context)
        assert all(isinstance(n, Node) for n in nodes)
        return nodes

    yield run
    sys.modules.pop('phri_controller.ros_common.launch_nodes', None)


def entry_points() -> dict[str, str]:
    """Return setup.py's console scripts: executable -> module."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    scripts = next(
        node.values[node.keys.index(key)]
        for node in ast.walk(tree)
        if isinstance(node, ast.Dict)
        for key in node.keys
        if isinstance(key, ast.Constant) and key.value == 'console_scripts'
    )
    pairs = (re.match(r'(\S+) = ([\w.]+):main', e.value).groups() for e in scripts.elts)
    return dict(pairs)


def launched(node: Node) -> dict[str, Any]:
    """Return what launch_ros passes a Node's process, as plain data."""
    kw = node.kwargs
    files = [p for p in kw['parameters'] if isinstance(p, str)]
    parameters: dict[str, Any] = {}
    for p in kw['parameters']:
        if isinstance(p, dict):
            parameters.update(p)
    return {
        'executable': kw['executable'],
        'package': kw['package'],
        'name': kw['name'],
        'namespace': '/' + kw['namespace'].strip('/') if kw['namespace'].strip('/') else '',
        'params_files': files,
        'parameters': parameters,
        'remaps': [tuple(r) for r in kw.get('remappings') or []],
        'required': isinstance(kw.get('on_exit'), Shutdown),
    }


def demo_node(command: list[str]) -> dict[str, Any]:
    """Return what a `phri demo` command line gives its node, as plain data."""
    assert command[1] == '-m' and command[3] == '--ros-args', command
    modules = {module: exe for exe, module in entry_points().items()}
    out: dict[str, Any] = {
        'executable': modules[command[2]],
        'package': 'phri_controller',
        'namespace': '',
        'params_files': [],
        'parameters': {},
        'remaps': [],
    }
    args = iter(command[4:])
    for flag in args:
        value = next(args)
        if flag == '--params-file':
            out['params_files'].append(value)
            continue
        key, text = value.split(':=', 1)
        if flag == '-p':
            out['parameters'][key] = yaml.safe_load(text)
        elif key == '__node':
            out['name'] = text
        elif key == '__ns':
            out['namespace'] = text
        else:
            assert flag == '-r', flag
            out['remaps'].append((key, text))
    return out


def graph_commands(*args: Any, **kwargs: Any) -> dict[str, list[str]]:
    """
    Return ``phri demo``'s commands as a launch file starts them: with autostart.

    ``phri demo`` drives the lifecycle transitions itself; a launch file leaves them to the node.
    """
    return demo.graph_commands(*args, autostart=True, **kwargs)


def same_graph(nodes: list[Node], commands: dict[str, list[str]]) -> None:
    """Assert the launch file's nodes are the demo's: each field, node by node, in order."""
    assert len(nodes) == len(commands), ([n.kwargs['name'] for n in nodes], list(commands))
    for node, (role, command) in zip(nodes, commands.items()):
        got, want = launched(node), demo_node(command)
        got.pop('required')
        assert got == want, f'{role}: launch {got} != demo {want}'


def test_sim_launch_defaults_start_the_demo_graph(launch_file, tmp_path):
    nodes = launch_file('sim.launch.py', bag_dir=str(tmp_path))
    bag = Path(launched(nodes[0])['parameters']['output'])
    assert bag.parent == tmp_path and re.fullmatch(r'plane_friction_baxter_\d{8}_\d{6}', bag.name)
    same_graph(nodes, graph_commands('plane_friction', bag))
    assert [launched(n)['required'] for n in nodes] == [False, False, True]  # ends with the sim


def test_sim_launch_arguments_reach_the_nodes_as_phri_demo_passes_them(launch_file, tmp_path):
    params = tmp_path / 'mine.yaml'
    params.write_text('/**:\n  ros__parameters:\n    telemetry_decimation: 10\n')
    nodes = launch_file(
        'sim.launch.py',
        robot='panda',
        scenario='ball_align',
        namespace='arm',
        params_file=str(params),
        bag_dir=str(tmp_path),
        lockstep='false',
    )
    bag = Path(launched(nodes[0])['parameters']['output'])
    commands = graph_commands(
        'ball_align', bag, robot='panda', realtime=True, namespace='arm', params_file=str(params)
    )
    same_graph(nodes, commands)
    assert {launched(n)['namespace'] for n in nodes} == {'/arm'}
    assert all(launched(n)['params_files'] == [str(params)] for n in nodes)


def test_sim_launch_without_recording_starts_no_recorder(launch_file):
    nodes = launch_file('sim.launch.py', record='false')
    assert [n.kwargs['executable'] for n in nodes] == ['controller_node', 'sim_bridge_node']
    with pytest.raises(ValueError, match='launch argument record: must be true or false'):
        launch_file('sim.launch.py', record='maybe')


def test_robot_launch_is_the_demo_controller_on_wall_time_remapped_to_ros2_control(
    launch_file, tmp_path
):
    params = tmp_path / 'gains.yaml'
    params.write_text('/**:\n  ros__parameters:\n    force_ramp_rate: 1.0\n')
    nodes = launch_file('robot.launch.py', robot='fr3', params_file=str(params))
    assert len(nodes) == 1  # urdf: topic: the robot's bringup publishes the description
    got = launched(nodes[0])
    demo = demo_node(graph_commands('plane_friction', tmp_path, robot='fr3')['controller'])
    # the demo's controller, but on wall time, with no scenario, a params file and the remaps
    demo['parameters'].update(use_sim_time=False)
    del demo['parameters']['scenario']
    demo.update(
        params_files=[str(params)],
        remaps=[(EFFORT_COMMANDS, ROS2_CONTROL_EFFORT), (WRIST_FT, ROS2_CONTROL_WRENCH)],
    )
    assert got.pop('required')  # the launch ends with the controller
    assert got == demo
    assert ROS2_CONTROL_EFFORT == '/effort_controller/commands'
    assert ROS2_CONTROL_WRENCH == '/force_torque_sensor_broadcaster/wrench'


def test_robot_launch_publishes_the_modelled_urdf_of_a_profile_with_a_file(launch_file):
    nodes = launch_file('robot.launch.py', robot='panda', namespace='left')
    rsp = launched(nodes[1])
    assert (rsp['package'], rsp['executable'], rsp['namespace']) == (
        'robot_state_publisher',
        'robot_state_publisher',
        '/left',
    )
    assert rsp['parameters']['robot_description'] == build_urdf(load_robot('panda'))
    assert launched(nodes[0])['namespace'] == '/left'
    nodes = launch_file('robot.launch.py', robot='panda', publish_description='false')
    assert [n.kwargs['executable'] for n in nodes] == ['controller_node']


def test_the_comparison_sees_a_changed_parameter_or_remap(launch_file, tmp_path):
    """The checks above can fail: one parameter or one remap more, and the graphs differ."""
    nodes = launch_file('sim.launch.py', bag_dir=str(tmp_path))
    bag = Path(launched(nodes[0])['parameters']['output'])
    commands = graph_commands('plane_friction', bag)
    controller = nodes[1].kwargs
    controller['parameters'][-1] = {**controller['parameters'][-1], 'use_sim_time': False}
    with pytest.raises(AssertionError, match='controller'):
        same_graph(nodes, commands)
    controller['parameters'][-1]['use_sim_time'] = True
    controller['remappings'] = [(EFFORT_COMMANDS, '/elsewhere')]
    with pytest.raises(AssertionError, match='controller'):
        same_graph(nodes, commands)


def test_a_node_spec_gives_its_arguments_in_launch_ros_order():
    spec = NodeSpec(
        'controller_node',
        'phri_controller',
        'phri_controller.ros.controller_node',
        namespace='/arm',
        params_files=('a.yaml',),
        parameters={'use_sim_time': True, 'joints': ['j1', 'j2'], 'K': 1.5},
        remaps=(('/effort_commands', '/x'),),
    )
    assert spec.ros_args() == [
        '-r', '__node:=phri_controller', '-r', '__ns:=/arm', '--params-file', 'a.yaml',
        '-p', 'use_sim_time:=true', '-p', 'joints:=[j1,j2]', '-p', 'K:=1.5',
        '-r', '/effort_commands:=/x',
    ]  # fmt: skip


def test_the_graph_refuses_a_bad_namespace_or_a_missing_params_file():
    with pytest.raises(ValueError, match='namespace'):
        sim_graph(namespace='9lives')
    with pytest.raises(ValueError, match='params file'):
        sim_graph(params_file='/nonesuch.yaml')
