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
The controller alone, against a ros2_control robot, on a real ROS 2 Jazzy install.

    ros2 launch phri_controller robot.launch.py robot:=fr3 params_file:=/path/to/mine.yaml

Starts controller_node on wall time (use_sim_time false), its /effort_commands remapped onto a
JointGroupEffortController's commands topic (effort_topic) and its /wrist_ft onto a
force_torque_sensor_broadcaster's wrench (wrench_topic), and robot_state_publisher with the
URDF the controller models (left out for a profile with urdf: topic, whose description the
robot's bringup publishes, or with publish_description:=false), as
phri_controller.description.graph.robot_graph describes them. The launch ends when the
controller exits. docs/robots.md has the franka_ros2 recipe and the hazards of a forward
controller.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from phri_controller.description.graph import (
    launch_flag,
    robot_graph,
    ROS2_CONTROL_EFFORT,
    ROS2_CONTROL_WRENCH,
)
from phri_controller.ros_common.launch_nodes import node_actions

ARGUMENTS = (
    ('robot', 'fr3', 'robot profile name (config/robots/NAME.yaml) or a YAML path'),
    ('namespace', '', "the controller's namespace ('' = the root)"),
    ('params_file', '', "a ROS params file of yours for the controller ('' = none)"),
    ('scenario', '', "a scenario whose phri_controller section seeds the gains ('' = none)"),
    ('effort_topic', ROS2_CONTROL_EFFORT, "the JointGroupEffortController's commands topic"),
    ('wrench_topic', ROS2_CONTROL_WRENCH, "the force_torque_sensor_broadcaster's wrench"),
    ('publish_description', 'true', 'start robot_state_publisher with the modelled URDF'),
)


def nodes(context):
    """Return the graph's Node actions for the launch arguments given."""
    arg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    graph = robot_graph(
        arg['robot'],
        namespace=arg['namespace'],
        params_file=arg['params_file'],
        scenario=arg['scenario'],
        effort_topic=arg['effort_topic'],
        wrench_topic=arg['wrench_topic'],
        publish_description=launch_flag(arg['publish_description'], 'publish_description'),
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
