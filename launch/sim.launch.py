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
The graph `phri demo` starts, for a real ROS 2 Jazzy install.

    ros2 launch phri_controller sim.launch.py robot:=panda scenario:=plane_friction

Starts the simulated robot (sim_bridge_node), the controller (controller_node, on sim time)
and, with record:=true, the recorder (recorder_node, bag in
<bag_dir>/<scenario>_<robot>_<YYYYmmdd_HHMMSS>), as
phri_controller.description.graph.sim_graph describes them: the same nodes and parameters as
`phri demo`. The launch ends when the sim exits. The command timeline is then yours to play
(`ros2 topic pub`, `ros2 service call`), or run `phri demo`, which also plays the scenario's
timeline and writes the report.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from phri_controller.description.graph import (
    DEFAULT_SCENARIO,
    launch_flag,
    run_directory,
    sim_graph,
)
from phri_controller.description.robot import DEFAULT_ROBOT
from phri_controller.ros_common.launch_nodes import node_actions

ARGUMENTS = (
    ('robot', DEFAULT_ROBOT, 'robot profile name (config/robots/NAME.yaml) or a YAML path'),
    ('scenario', DEFAULT_SCENARIO, 'scenario name (config/scenarios/NAME.yaml) or a YAML path'),
    ('namespace', '', "the nodes' namespace ('' = the root)"),
    ('params_file', '', "a ROS params file of yours, for every node ('' = none)"),
    ('bag_dir', 'runs', 'the folder the run directory <scenario>_<robot>_<time> is made in'),
    ('record', 'true', 'record the run to an MCAP bag'),
    ('lockstep', 'true', 'the sim waits for each effort command'),
)


def nodes(context):
    """Return the graph's Node actions for the launch arguments given."""
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    record = launch_flag(arg['record'], 'record')
    graph = sim_graph(
        arg['scenario'],
        arg['robot'],
        run_directory(arg['scenario'], arg['robot'], arg['bag_dir']) if record else None,
        namespace=arg['namespace'],
        params_file=arg['params_file'],
        lockstep=launch_flag(arg['lockstep'], 'lockstep'),
    )
    return node_actions(graph)


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            *(
                DeclareLaunchArgument(name, default_value=default, description=text)
                for name, default, text in ARGUMENTS
            ),
            OpaqueFunction(function=nodes),
        ]
    )
