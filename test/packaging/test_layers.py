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
The layers import one way (docs/architecture.md), and no modules import each other in a cycle.

description <- control <- ros / recording <- analysis / apps; ros_common (the ROS plumbing) sits
on the description only; sim_bridge imports only the description and ros_common; the math imports
no ROS.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

# layer -> the package-internal layers it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    'phri_controller.description': set(),
    'phri_controller.control': {'phri_controller.description'},
    'phri_controller.ros_common': {'phri_controller.description'},
    'phri_controller.ros': {
        'phri_controller.description',
        'phri_controller.control',
        'phri_controller.ros_common',
    },
    'phri_controller.recording': {'phri_controller.description', 'phri_controller.ros_common'},
    'phri_controller.analysis': {
        'phri_controller.description',
        'phri_controller.control',
        'phri_controller.recording',
        'sim_bridge',
    },
    'phri_controller.apps': {
        'phri_controller.description',
        'phri_controller.control',
        'phri_controller.ros',
        'phri_controller.ros_common',
        'phri_controller.recording',
        'phri_controller.analysis',
        'sim_bridge',
    },
    'sim_bridge': {'phri_controller.description', 'phri_controller.ros_common'},
}
# modules that must not import ROS at all (math, physics, facts)
NO_ROS = (
    'phri_controller.description',
    'phri_controller.control',
    'phri_controller.analysis',
    'sim_bridge.world',
    'sim_bridge.contact',
    'sim_bridge.sensing',
    'sim_bridge.plant',
    'sim_bridge.models',
    'sim_bridge.surfaces',
    'sim_bridge.human',
    'sim_bridge.config',
    'sim_bridge.policy',
    'sim_bridge.scene',
)
ROS_MODULES = (
    'rclpy',
    'rcl_interfaces',
    'std_msgs',
    'sensor_msgs',
    'geometry_msgs',
    'rosgraph_msgs',
    'diagnostic_msgs',
    'std_srvs',
    'builtin_interfaces',
    'visualization_msgs',
    'tf2_msgs',
)


def modules() -> list[tuple[str, Path]]:
    out = []
    for root in ('phri_controller', 'sim_bridge'):
        for path in sorted((REPO / root).rglob('*.py')):
            name = '.'.join(path.relative_to(REPO).with_suffix('').parts).removesuffix('.__init__')
            out.append((name, path))
    return out


def imported(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f'{node.module}.{a.name}' for a in node.names}
    return names


def layer_of(module: str) -> str | None:
    for layer in sorted(ALLOWED, key=len, reverse=True):
        if module == layer or module.startswith(layer + '.'):
            return layer
    return None


@pytest.mark.parametrize('module, path', modules(), ids=[m for m, _ in modules()])
def test_imports_point_down_the_layers(module, path):
    own = layer_of(module)
    if own is None:  # the package roots themselves
        return
    for name in imported(path):
        other = layer_of(name)
        if other is not None and other != own:
            assert other in ALLOWED[own], (
                f'{module} imports {name}: {own} may import only {sorted(ALLOWED[own])}'
            )
    if module.startswith(NO_ROS):
        ros = sorted(n for n in imported(path) if n.split('.')[0] in ROS_MODULES)
        assert not ros, f'{module} must not import ROS, imports {ros}'


def project_imports() -> dict[str, set[str]]:
    """Return module -> the project modules it imports (anywhere in it, lazily or not)."""
    known = {name for name, _ in modules()}
    graph = {}
    for name, path in modules():
        targets = set()
        for imp in imported(path):
            while imp and imp not in known:
                imp = imp.rpartition('.')[0]
            if imp and imp != name:
                targets.add(imp)
        graph[name] = targets
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def test_the_cycle_finder_finds_a_cycle():
    assert import_cycles({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}}) == [['a', 'b', 'c']]
    assert import_cycles({'a': {'b'}, 'b': set()}) == []


def test_no_modules_import_each_other_in_a_cycle():
    cycles = import_cycles(project_imports())
    assert not cycles, f'import cycles: {cycles}'


def test_sim_bridge_is_covered():
    covered = [name for name, _ in modules() if layer_of(name) == 'sim_bridge']
    assert 'sim_bridge.node' in covered and 'sim_bridge.world' in covered
