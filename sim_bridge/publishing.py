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
The sim node's state topics: ``/clock``, ``/wrist_ft``, the ground truth and ``/joint_states``.

:class:`StatePublisher` owns their publishers and messages (reused every step, every header
sharing one stamp) and the latched ``/robot_description``; the node says when to publish.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
import numpy as np
from phri_controller.description import topics
from phri_controller.description.robot import SENSOR_FRAME, TOOL_FRAME
from phri_controller.ros_common.messages import (
    fill_stamp,
    fill_twist,
    fill_vector3,
    fill_wrench,
    JointStateBuffer,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

if TYPE_CHECKING:  # the node imports PyBullet only once its parameters are good
    from sim_bridge.world import SimWorld

STATE_QOS = QoSProfile(depth=topics.RECORDED_HISTORY, reliability=ReliabilityPolicy.RELIABLE)


class StatePublisher:
    """Publishes a :class:`SimWorld`'s state: what the robot measures and the ground truth."""

    def __init__(self, node: Node, world: SimWorld, dt_ns: int) -> None:
        self.world = world
        self.dt_ns = dt_ns
        self.stamp = Time()
        self.clock_msg = Clock()
        self.clock_msg.clock = self.stamp
        self.joint_state = JointStateBuffer(world.joint_names)
        self.joint_state.msg.header.stamp = self.stamp
        self.wrist_ft = WrenchStamped()
        self.wrist_ft.header.frame_id = SENSOR_FRAME
        self.wrist_ft.header.stamp = self.stamp
        self.contact_wrench = WrenchStamped()
        self.contact_wrench.header.frame_id = SENSOR_FRAME
        self.contact_wrench.header.stamp = self.stamp
        self.surface_normal = Vector3Stamped()
        self.surface_normal.header.frame_id = TOOL_FRAME
        self.surface_normal.header.stamp = self.stamp
        self.tool_twist = TwistStamped()
        self.tool_twist.header.frame_id = SENSOR_FRAME  # the frame whose twist the law tracks
        self.tool_twist.header.stamp = self.stamp
        self.zero3 = np.zeros(3)

        self.pub_clock = node.create_publisher(Clock, topics.CLOCK, STATE_QOS)
        self.pub_wrist_ft = node.create_publisher(WrenchStamped, topics.WRIST_FT, STATE_QOS)
        self.pub_contact = node.create_publisher(WrenchStamped, topics.CONTACT_WRENCH, STATE_QOS)
        self.pub_normal = node.create_publisher(Vector3Stamped, topics.SURFACE_NORMAL, STATE_QOS)
        self.pub_tool_twist = node.create_publisher(
            TwistStamped, topics.TOOL_TWIST_TRUTH, STATE_QOS
        )
        self.pub_joint_states = node.create_publisher(
            type(self.joint_state.msg), topics.JOINT_STATES, STATE_QOS
        )
        # the URDF in use, latched (robot_state_publisher's convention): a controller or a
        # recorder that comes later still gets it
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.pub_description = node.create_publisher(String, topics.ROBOT_DESCRIPTION, latched)

    def publish_description(self) -> None:
        """Publish the nominal robot's URDF (what the controller models) on the latched topic."""
        self.pub_description.publish(String(data=self.world.urdf_path.read_text()))

    def publish(self, steps: int, *, state: bool, ground_truth: bool) -> None:
        """
        Publish /clock at sim time ``steps`` * dt and, if ``state``, the state after it.

        The state in this order: /wrist_ft (+ the ground truth), /joint_states, /sim/tool_twist.
        """
        fill_stamp(self.stamp, steps * self.dt_ns)
        self.pub_clock.publish(self.clock_msg)
        if not state:
            return
        world = self.world
        self.pub_wrist_ft.publish(fill_wrench(self.wrist_ft, world.measured_wrench()))
        if ground_truth:
            self.pub_contact.publish(fill_wrench(self.contact_wrench, world.contact_wrench()))
            normal = world.surface_normal()
            self.pub_normal.publish(
                fill_vector3(self.surface_normal, self.zero3 if normal is None else normal)
            )
        q, qdot, effort = world.joint_state()
        self.pub_joint_states.publish(self.joint_state.fill(q, qdot, effort))
        # after the state, off the controller's critical path, and only for a subscriber (the
        # link velocity costs about a fifth of a world step)
        if ground_truth and self.pub_tool_twist.get_subscription_count():
            v_e, w_e = world.frame_velocity(SENSOR_FRAME)
            self.pub_tool_twist.publish(fill_twist(self.tool_twist, np.concatenate((v_e, w_e))))
