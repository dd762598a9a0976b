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
controller_node as a managed node, and its sensor QoS, over real DDS.

* With ``autostart:=false`` it waits unconfigured; a configure with a bad profile leaves it
  unconfigured and names the reason (through ``phri lifecycle set``, as a user sees it).
* With the sim: nothing is commanded while inactive and engage is refused; activate commands
  the safe state (the arm stays at rest); deactivate while pressing: the ground-truth contact
  force does not rise, and the safe-state torque stops after ``stop_hold_time``.
* Best-effort sensor streams are answered: ``/wrist_ft`` by default, ``/joint_states``
  through its ``qos_overrides`` parameter, which the graph shows on the subscription.
"""

from __future__ import annotations

import os
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
from phri_controller.apps.lifecycle import LifecycleClient
from phri_controller.description import labels, topics
from phri_controller.description.robot import load_robot
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool
import yaml

pytestmark = pytest.mark.ros

START_TIMEOUT = 90.0  # s of wall time: PyBullet/Pinocchio starts and discovery on 2 loaded cores
HOLD = 0.5  # s: controller_node's stop_hold_time default
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


class _Loop:
    """The RosClient as the SpinLoop that LifecycleClient expects."""

    def __init__(self, client) -> None:
        self.spin_until = client.spin_until


def test_waits_unconfigured_and_a_bad_profile_fails_configure_with_the_reason(
    ros_process, ros_client, ros_env, tmp_path
):
    profile = yaml.safe_load(load_robot('baxter').source.read_text())
    profile['joints'] = [profile['joints'][0]] * 2  # a joint named twice: not a usable profile
    bad = tmp_path / 'bad_baxter.yaml'
    bad.write_text(yaml.safe_dump(profile))
    ctl = ros_process('controller_node', '-p', f'robot:={bad}', '-p', 'autostart:=false')
    lifecycle = LifecycleClient(ros_client.node, _Loop(ros_client))
    assert lifecycle.state(START_TIMEOUT) == 'unconfigured', ctl.failure_report()
    engage = ros_client.node.create_client(SetBool, topics.of_node(topics.ENGAGE))
    refused = ros_client.call(engage, SetBool.Request(data=True), timeout=START_TIMEOUT)
    assert not refused.success and 'not active: unconfigured' in refused.message
    assert 'configure failed' not in ctl.stderr()  # autostart false: no configure yet

    done = subprocess.run(
        [sys.executable, '-m', 'phri_controller.apps.lifecycle', 'lifecycle', 'set', 'configure'],
        env={**os.environ, **ros_env},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'configure failed' in done.stderr and 'joints' in done.stderr, done.stderr
    assert lifecycle.state(10.0) == 'unconfigured'
    diagnostics = []
    ros_client.node.create_subscription(
        DiagnosticArray,
        topics.DIAGNOSTICS,
        lambda m: diagnostics.extend(s for s in m.status if s.name == labels.CONTROLLER_STATUS),
        10,
    )
    assert ros_client.spin_until(lambda: diagnostics, 10.0)
    assert diagnostics[-1].level == b'\x02' and 'configure failed' in diagnostics[-1].message
    assert ctl.alive()


class Graph:
    """The test's view: sim time, ground-truth force and joint speeds, commands with their time."""

    def __init__(self, client) -> None:
        node = client.node
        self.client = client
        self.t: float | None = None
        self.contact: list[tuple[float, float]] = []  # (sim time, pressing force N)
        self.qdot = None
        self.efforts: list[float] = []  # sim time at which each controller command arrived
        self.modes: list[str] = []
        node.create_subscription(Clock, topics.CLOCK, self._on_clock, QOS)
        node.create_subscription(
            WrenchStamped,
            topics.CONTACT_WRENCH,
            lambda m: self.contact.append((self.t, -m.wrench.force.z)),
            QOS,
        )
        node.create_subscription(
            JointState, topics.JOINT_STATES, lambda m: setattr(self, 'qdot', m.velocity), QOS
        )
        node.create_subscription(
            Float64MultiArray, topics.EFFORT_COMMANDS, lambda m: self.efforts.append(self.t), QOS
        )
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        latched.durability = 1  # transient local
        node.create_subscription(
            String, topics.of_node(topics.MODE), lambda m: self.modes.append(m.data), latched
        )
        self.force = node.create_publisher(Float64, topics.of_node(topics.DESIRED_FORCE), 10)
        self.engage = node.create_client(SetBool, topics.of_node(topics.ENGAGE))

    def _on_clock(self, m: Clock) -> None:
        self.t = m.clock.sec + m.clock.nanosec * 1e-9

    def run_for(self, seconds: float, timeout: float = 120.0) -> None:
        start = self.t
        assert self.client.spin_until(lambda: self.t - start >= seconds, timeout), (
            f'sim time did not advance {seconds} s (at {self.t})'
        )


def test_lifecycle_with_the_sim(ros_process, ros_client):
    sim = ros_process(
        'sim_bridge_node', '-p', 'scenario:=plane_friction', '-p', 'command_timeout:=0.3'
    )
    ctl = ros_process(
        'controller_node',
        '-p',
        'scenario:=plane_friction',
        '-p',
        'use_sim_time:=true',
        '-p',
        'autostart:=false',
    )
    graph = Graph(ros_client)
    lifecycle = LifecycleClient(ros_client.node, _Loop(ros_client))
    assert lifecycle.state(START_TIMEOUT) == 'unconfigured', ctl.failure_report()
    assert ros_client.spin_until(lambda: graph.t is not None, START_TIMEOUT), sim.failure_report()

    assert lifecycle.change('configure', START_TIMEOUT) == (True, '')
    assert lifecycle.state(10.0) == 'inactive'
    graph.run_for(0.5)  # the sim steps on its own (command_timeout) while nobody commands
    assert graph.efforts == [], 'an inactive controller commanded the robot'
    refused = ros_client.call(graph.engage, SetBool.Request(data=True))
    assert not refused.success and 'not active: inactive' in refused.message

    assert lifecycle.change('activate', 30.0) == (True, '')
    graph.run_for(2.0)
    assert graph.efforts, 'an active controller did not command the safe state'
    # the passive hold carries the arm (gravity compensation and damping): it creeps at most;
    # unheld (zero torque) it falls at over 1 rad/s within 2 s
    assert np.abs(graph.qdot).max() < 0.2, list(graph.qdot)
    assert ros_client.spin_until(lambda: graph.modes and graph.modes[-1] == 'passive', 10.0), (
        graph.modes
    )

    graph.force.publish(Float64(data=10.0))
    ros_client.engage(graph.engage, lambda: graph.run_for(0.05))
    graph.run_for(4.0)  # the approach, the ramp
    pressed = graph.contact[-1][1]
    assert pressed == pytest.approx(10.0, abs=0.5)

    assert lifecycle.change('deactivate', 30.0) == (True, '')
    t_off = graph.t
    graph.run_for(HOLD + 1.0)
    after = [f for t, f in graph.contact if t >= t_off]
    assert max(after) <= pressed + 0.5, f'the contact force rose to {max(after):.2f} N'
    held = [t for t in graph.efforts if t >= t_off]
    assert held, 'no safe-state command after deactivate'
    print(
        f'\ndeactivate at {pressed:.2f} N: peak after it {max(after):.2f} N, last command '
        f'{max(held) - t_off:.3f} s of sim time later (hold {HOLD} s)'
    )
    assert max(held) <= t_off + HOLD + 0.05, (
        f'commands went on {max(held) - t_off:.3f} s of sim time after deactivate'
    )
    assert lifecycle.state(10.0) == 'inactive'
    refused = ros_client.call(graph.engage, SetBool.Request(data=True))
    assert not refused.success and 'not active' in refused.message
    assert sim.alive() and ctl.alive()


def test_best_effort_sensor_streams_are_answered_and_qos_is_overridable(ros_process, ros_client):
    """
    The test is a robot driver publishing best effort (SensorDataQoS-like).

    /wrist_ft takes it by default; /joint_states is reliable by default (lockstep, see
    controller_node) and takes it through its qos_overrides parameter.
    """
    robot = load_robot('baxter')
    ctl = ros_process(
        'controller_node',
        '-p',
        'qos_overrides./joint_states.subscription.reliability:=best_effort',
    )
    node = ros_client.node
    states = node.create_publisher(JointState, topics.JOINT_STATES, BEST_EFFORT)
    wrenches = node.create_publisher(WrenchStamped, topics.WRIST_FT, BEST_EFFORT)
    answers = []
    node.create_subscription(Float64MultiArray, topics.EFFORT_COMMANDS, answers.append, QOS)
    msg = JointState(name=list(robot.joints), position=[0.0] * robot.n)
    msg.velocity = [0.0] * robot.n
    wrench = WrenchStamped()
    wrench.header.frame_id = 'ft_sensor'

    def publish_until_answered() -> bool:
        stamp = node.get_clock().now().to_msg()
        msg.header.stamp = wrench.header.stamp = stamp
        wrenches.publish(wrench)
        states.publish(msg)
        return bool(answers)

    assert ros_client.spin_until(publish_until_answered, START_TIMEOUT), ctl.failure_report()
    assert len(answers[-1].data) == robot.n and np.all(np.isfinite(answers[-1].data))

    def reliability(topic: str) -> ReliabilityPolicy:
        (info,) = [
            i
            for i in node.get_subscriptions_info_by_topic(topic)
            if i.node_name == topics.CONTROLLER_NODE
        ]
        return info.qos_profile.reliability

    assert reliability(topics.JOINT_STATES) == ReliabilityPolicy.BEST_EFFORT  # the override
    assert reliability(topics.WRIST_FT) == ReliabilityPolicy.BEST_EFFORT  # SensorDataQoS
