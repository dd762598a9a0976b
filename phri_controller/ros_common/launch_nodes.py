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
The launch files' side of :mod:`phri_controller.description.graph`: a graph as launch actions.

Imported only by ``launch/*.launch.py`` (it needs ``launch`` and ``launch_ros``, which a ROS
install has and this package's pip environment does not).
"""

from __future__ import annotations

from collections.abc import Mapping

from launch.actions import Shutdown
from launch_ros.actions import Node
from phri_controller.description.graph import NodeSpec


def node_action(spec: NodeSpec) -> Node:
    """
    Return the ``launch_ros`` Node of a graph node.

    The parameters after the params files, as :meth:`NodeSpec.ros_args` orders them; a required
    node ends the launch when it exits.
    """
    return Node(
        package=spec.package,
        executable=spec.executable,
        name=spec.name,
        namespace=spec.namespace,
        parameters=[*spec.params_files, dict(spec.parameters)],
        remappings=list(spec.remaps),
        output='screen',
        on_exit=Shutdown() if spec.required else None,
    )


def node_actions(graph: Mapping[str, NodeSpec]) -> list[Node]:
    """Return the Node actions of a graph, in its start order."""
    return [node_action(spec) for spec in graph.values()]
