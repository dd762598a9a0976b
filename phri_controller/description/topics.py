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

"""Topic and service names of the contract in docs/architecture.md, stated once (remappable)."""

from __future__ import annotations

# History depth of every publisher a recorder is meant to capture (the sim's streams, the
# controller's commands and telemetry): with reliable delivery a stalled reader (a recorder on a
# loaded machine) can only be repaired from what the publisher still holds; at 1 kHz 3000
# messages carry it through a stall of a few seconds (test_recorder's stall test).
RECORDED_HISTORY = 3000

# sim -> all
JOINT_STATES = '/joint_states'  # sensor_msgs/JointState
ROBOT_DESCRIPTION = '/robot_description'  # std_msgs/String, transient local: the URDF in use
WRIST_FT = '/wrist_ft'  # geometry_msgs/WrenchStamped, frame ft_sensor, noisy
CLOCK = '/clock'  # rosgraph_msgs/Clock
SURFACE_NORMAL = '/sim/surface_normal'  # geometry_msgs/Vector3Stamped, frame tool (ground truth)
CONTACT_WRENCH = (
    '/sim/contact_wrench'  # geometry_msgs/WrenchStamped, frame ft_sensor (ground truth)
)
# geometry_msgs/TwistStamped, frame ft_sensor (tool axes): the ground truth of TOOL_TWIST below
TOOL_TWIST_TRUTH = '/sim/tool_twist'
SIM_RESET = '/sim/reset'  # std_srvs/Trigger
DIAGNOSTICS = '/diagnostics'  # diagnostic_msgs/DiagnosticArray

# controller -> sim
EFFORT_COMMANDS = '/effort_commands'  # std_msgs/Float64MultiArray, order of the `joints` parameter

# user -> controller (node name phri_controller, so ~/x is /phri_controller/x)
CONTROLLER_NODE = 'phri_controller'
# its /diagnostics status, named as diagnostic_updater names a task: '<node name>: <task>'
CONTROLLER_STATUS = f'{CONTROLLER_NODE}: controller'
DESIRED_FORCE = '/phri_controller/desired_force'  # std_msgs/Float64, N, >= 0
DESIRED_VELOCITY = '/phri_controller/desired_velocity'  # geometry_msgs/TwistStamped, tool frame
ENGAGE = '/phri_controller/engage'  # std_srvs/SetBool
ZERO_FT = '/phri_controller/zero_ft'  # std_srvs/Trigger
# std_srvs/Trigger: one static free-space sample (averaged wrench + orientation) of the tool
PAYLOAD_SAMPLE = '/phri_controller/payload_sample'
# std_srvs/Trigger: fit mass, centre of mass and bias to the samples, adopt them (control/payload)
PAYLOAD_IDENTIFY = '/phri_controller/payload_identify'

# the run itself: std_msgs/String (JSON {scenario, time_offset, timeline}), transient local;
# published by `phri demo` when its timeline starts, so a bag says what was commanded when
RUN = '/phri/run'

# controller telemetry (all stamped with sim time)
WRENCH_FILTERED = (
    '/phri_controller/wrench_filtered'  # WrenchStamped, ft_sensor, bias-free, averaged
)
# WrenchStamped, ft_sensor: force.z = -f_d(ramped), torque = tau_d
WRENCH_REFERENCE = '/phri_controller/wrench_reference'
TOOL_POSE = '/phri_controller/tool_pose'  # PoseStamped, base: the tool frame (tip)
# TwistStamped, ft_sensor: v_e, w_e (the sensor frame's twist, tool axes)
TOOL_TWIST = '/phri_controller/tool_twist'
TWIST_REFERENCE = (
    '/phri_controller/twist_reference'  # TwistStamped, tool: v_d in use (after deadman)
)
MISALIGNMENT = (
    '/phri_controller/misalignment'  # QuaternionStamped, tool: q (eq. 27/28) or e (eq. 57)
)
# std_msgs/Float64MultiArray, labelled: layout.dim[0].label names the elements, comma-separated
# (ARRAY_LABEL_SEPARATOR), and the first is ARRAY_STAMP, the sim time (s) of the joint state the
# step answered (the message type has no header)
ARRAY_LABEL_SEPARATOR = ','
ARRAY_STAMP = 'stamp'
# Float64MultiArray: stamp, then S_i of eq. (18), rad/s, labelled by joint name, `joints` order
SLIDING_SURFACE = '/phri_controller/sliding_surface'
# Float64MultiArray: stamp, then W (Thm 5), W - int v_d^T B_e v_d (Thm 9), the tank level; J
PASSIVITY = '/phri_controller/passivity'
PASSIVITY_LABELS = ('W', 'excess_work', 'tank')
# std_msgs/String, latched: the lifecycle state (unconfigured, inactive, finalized), 'stopping'
# (the safe-state hold after deactivate) or, while active, the controller's mode (passive,
# engaging, approaching, in_contact, retracting, faulted)
MODE = '/phri_controller/mode'
