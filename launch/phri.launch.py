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

    ros2 launch phri_controller phri.launch.py robot:=panda scenario:=plane_friction record:=true

Starts the simulated robot (sim_bridge_node, a profile of config/robots), the controller
(controller_node, on sim time) and, with record:=true, the recorder (recorder_node, bag in
runs/<scenario>_<robot>_<time>). The
command timeline is then yours to play: see the README (`ros2 topic pub`, `ros2 service call`)
or run `phri demo`, which also plays the scenario's timeline and writes the report.
"""

from datetime import datetime

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    robot = LaunchConfiguration('robot')
    scenario = LaunchConfiguration('scenario')
    lockstep = LaunchConfiguration('lockstep')
    record = LaunchConfiguration('record')
    stamp = datetime.now().strftime('%Y%m%d_%H%M%S')
    output = PythonExpression(["'runs/' + '", scenario, "' + '_' + '", robot, f"' + '_{stamp}'"])
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'robot',
                default_value='baxter',
                description='robot profile name (config/robots/NAME.yaml) or a YAML path',
            ),
            DeclareLaunchArgument(
                'scenario',
                default_value='plane_friction',
                description='scenario name (config/scenarios/NAME.yaml) or a YAML path',
            ),
            DeclareLaunchArgument(
                'lockstep', default_value='true', description='sim waits for each effort command'
            ),
            DeclareLaunchArgument(
                'record', default_value='true', description='record every topic to an MCAP bag'
            ),
            Node(
                package='phri_controller',
                executable='recorder_node',
                name='recorder',
                output='screen',
                parameters=[{'output': output}],
                condition=IfCondition(record),
            ),
            Node(
                package='phri_controller',
                executable='controller_node',
                name='phri_controller',
                output='screen',
                parameters=[{'robot': robot, 'scenario': scenario, 'use_sim_time': True}],
            ),
            Node(
                package='phri_controller',
                executable='sim_bridge_node',
                name='sim_bridge',
                output='screen',
                parameters=[{'robot': robot, 'scenario': scenario, 'lockstep': lockstep}],
            ),
        ]
    )
