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
sim_bridge_node over real DDS: a node subprocess and an in-test rclpy client.

Every wait is a bounded wait on a condition; rates are checked by counting messages per sim
second (stamps), never by wall timing. Semantics under test are those of docs/sim_node.md.
"""

from __future__ import annotations

import array
from dataclasses import dataclass, field
import functools
import math
from pathlib import Path
import re
import signal
import tempfile
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
import numpy as np
from phri_controller.description import topics
from phri_controller.description.robot import load_robot, SENSOR_FRAME, TOOL_FRAME
from phri_controller.description.scenario import load_scenario
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
import yaml

JOINT_NAMES = load_robot('baxter').joints  # the robot these tests drive

CONFIG = Path(__file__).resolve().parents[2] / 'config'

pytestmark = pytest.mark.ros

MS = 1_000_000  # ns
START_TIMEOUT = 60.0  # s: PyBullet start + discovery on a loaded 2-core machine
WAIT = 30.0  # s: bound of every other wait
# "At rest" in hold: joint friction of eq. (68) with an exact sgn() leaves a chatter of a few
# mrad/s on the wrist joints.
REST_SPEED = 0.02  # rad/s
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@dataclass
class Seen:
    clock: list[int] = field(default_factory=list)
    joint_states: list[JointState] = field(default_factory=list)
    wrist_ft: list[WrenchStamped] = field(default_factory=list)
    contact: list[WrenchStamped] = field(default_factory=list)
    normal: list[Vector3Stamped] = field(default_factory=list)
    tool_twist: list[TwistStamped] = field(default_factory=list)
    diagnostics: list[DiagnosticArray] = field(default_factory=list)


class SimProbe:
    """Subscribes to everything the sim publishes, publishes efforts, calls /sim/reset."""

    def __init__(self, client, sim) -> None:
        self.client = client
        self.sim = sim
        self.seen = Seen()
        node = client.node
        s = self.seen
        node.create_subscription(Clock, topics.CLOCK, lambda m: s.clock.append(ns(m.clock)), QOS)
        node.create_subscription(JointState, topics.JOINT_STATES, s.joint_states.append, QOS)
        node.create_subscription(WrenchStamped, topics.WRIST_FT, s.wrist_ft.append, QOS)
        node.create_subscription(WrenchStamped, topics.CONTACT_WRENCH, s.contact.append, QOS)
        node.create_subscription(Vector3Stamped, topics.SURFACE_NORMAL, s.normal.append, QOS)
        node.create_subscription(TwistStamped, topics.TOOL_TWIST_TRUTH, s.tool_twist.append, QOS)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, s.diagnostics.append, 100)
        self.pub = node.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, QOS)
        self.reset_client = node.create_client(Trigger, topics.SIM_RESET)

    def spin_until(self, predicate, timeout: float = WAIT, what: str = 'condition') -> None:
        ok = self.client.spin_until(lambda: predicate() or not self.sim.alive(), timeout)
        assert self.sim.alive(), f'sim died while waiting for {what}\n{self.sim.failure_report()}'
        assert ok, f'timed out waiting for {what}\n{self.sim.failure_report()}'

    def connected(self) -> None:
        """
        Wait until both directions are discovered.

        The sim's publishers and its /effort_commands subscription.
        """
        node = self.client.node
        self.spin_until(
            lambda: (
                self.pub.get_subscription_count() > 0
                and node.count_publishers(topics.JOINT_STATES) > 0
                and node.count_publishers(topics.CLOCK) > 0
                and node.count_publishers(topics.DIAGNOSTICS) > 0
                and bool(self.seen.diagnostics)
            ),
            START_TIMEOUT,
            'the sim to come up',
        )

    def send(self, values) -> None:
        msg = Float64MultiArray()
        msg.data = array.array('d', [float(v) for v in values])
        self.pub.publish(msg)

    def state_with_effort(self, effort: np.ndarray, after: int = -1) -> JointState:
        """Wait for a JointState newer than ``after`` ns whose applied effort is ``effort``."""
        found: list[JointState] = []

        def check() -> bool:
            for msg in reversed(self.seen.joint_states):
                if ns(msg.header.stamp) <= after:
                    break
                if np.array_equal(np.asarray(msg.effort), effort):
                    found.append(msg)
                    return True
            return False

        self.spin_until(check, what=f'a state with effort {effort} after {after} ns')
        return found[0]

    def lockstep(self, efforts: list[np.ndarray]) -> list[JointState]:
        """Send each effort after seeing the state the previous one produced."""
        states = []
        after = -1
        for effort in efforts:
            self.send(effort)
            state = self.state_with_effort(effort, after)
            after = ns(state.header.stamp)
            states.append(state)
        return states

    def diagnostics_count(self) -> int:
        return len(self.seen.diagnostics)

    def status(
        self, index: int = -1, name: str = 'sim_bridge: effort commands'
    ) -> DiagnosticStatus:
        for status in self.seen.diagnostics[index].status:
            if status.name == name:
                return status
        raise AssertionError(f'no status {name!r} in {self.seen.diagnostics[index]}')

    def wait_status(self, predicate, what: str) -> DiagnosticStatus:
        self.spin_until(
            lambda: bool(self.seen.diagnostics) and predicate(self.status()), what=what
        )
        return self.status()

    def reset(self) -> Trigger.Response:
        return self.client.call(self.reset_client, Trigger.Request(), WAIT)


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def stamps_after_start(messages) -> list[int]:
    """
    Return the stamps of the messages, without the start's state 0.

    State 0 is published before discovery, so it may or may not have been received.
    """
    return [ns(m.header.stamp) for m in messages if ns(m.header.stamp) > 0]


@functools.cache
def pressing_scenario() -> Path:
    """
    Return plane_friction starting 1 mm into the plane, with state and torque without lag.

    These tests drive the sim themselves, read its contact topics from the first step (the
    scenario's own start is 1 cm in free space) and match each published state to the command
    that made it (the profile's joint-state delay and actuator lag would shift them by steps).
    """
    scenario = load_scenario('plane_friction')
    scenario['name'] = 'plane_friction_pressing'
    sim = scenario['sim_bridge']
    sim['surface']['placement']['depth'] = 0.001
    sim['joint_sensing'] = {**sim.get('joint_sensing', {}), 'delay': 0.0}
    sim['actuator'] = {**sim.get('actuator', {}), 'time_constant': 0.0}
    path = Path(tempfile.mkdtemp(prefix='phri_sim_node_')) / 'plane_friction_pressing.yaml'
    path.write_text(yaml.safe_dump(scenario))
    return path


def sim_args(**params) -> list[str]:
    out = []
    # the test is the controller: the sim applies only the expected commander's efforts
    defaults = {'scenario': str(pressing_scenario()), 'expected_commander': 'test_client'}
    for key, value in {**defaults, **params}.items():
        if isinstance(value, bool):
            value = str(value).lower()
        out += ['-p', f'{key}:={value}']
    return out


def linear_speed(twist) -> float:
    return math.sqrt(twist.linear.x**2 + twist.linear.y**2 + twist.linear.z**2)


def start(ros_process, ros_client, **params) -> SimProbe:
    sim = ros_process('sim_bridge_node', *sim_args(**params))
    probe = SimProbe(ros_client, sim)
    probe.connected()
    return probe


def small_efforts(n: int) -> list[np.ndarray]:
    """Distinct, small commands (well inside every effort limit)."""
    return [np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-3 * (i + 1)]) for i in range(n)]


def test_lockstep_one_command_one_step_and_no_advance_without_commands(ros_process, ros_client):
    """
    N commands -> exactly N steps.

    /clock, /wrist_ft, ground truth and /joint_states each carry stamps 1..N ms (1 kHz per sim
    second), each state shows the command that produced it, and without commands the sim time stays
    (command_timeout far away).
    """
    probe = start(ros_process, ros_client, command_timeout=60.0)
    n = 40
    efforts = small_efforts(n)
    states = probe.lockstep(efforts)
    expected = [k * MS for k in range(1, n + 1)]
    probe.spin_until(
        lambda: (
            len(probe.seen.clock) >= n
            and len(probe.seen.wrist_ft) >= n
            and len(probe.seen.contact) >= n
            and len(probe.seen.normal) >= n
        ),
        what='all topics',
    )
    seen = probe.seen
    assert [ns(s.header.stamp) for s in states] == expected
    assert stamps_after_start(seen.joint_states) == expected
    assert [t for t in seen.clock if t > 0] == expected
    assert stamps_after_start(seen.wrist_ft) == expected
    assert stamps_after_start(seen.contact) == expected
    assert stamps_after_start(seen.normal) == expected
    assert list(states[0].name) == list(JOINT_NAMES)
    assert {m.header.frame_id for m in seen.wrist_ft} == {SENSOR_FRAME}
    assert {m.header.frame_id for m in seen.contact} == {SENSOR_FRAME}
    assert {m.header.frame_id for m in seen.normal} == {TOOL_FRAME}
    # the plane_friction start pose touches the plane: a unit normal, and the sensor sees a push
    normals = np.array([[m.vector.x, m.vector.y, m.vector.z] for m in seen.normal])
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)

    # no command: two more diagnostics periods pass, sim time stays at n ms, nothing is published
    count = probe.diagnostics_count()
    probe.spin_until(
        lambda: probe.diagnostics_count() >= count + 2, what='two diagnostics periods'
    )
    assert stamps_after_start(seen.joint_states) == expected
    assert max(seen.clock) == n * MS
    status = probe.status()
    assert status.level == DiagnosticStatus.OK, status
    assert 'waiting for the effort command' in status.message
    sim_values = values(probe.status(name='sim_bridge: simulation'))
    assert float(sim_values['sim_time']) == pytest.approx(n * 1e-3)
    assert sim_values['mode'] == 'lockstep'
    assert values(status)['commands_received'] == str(n)


def test_lockstep_below_the_physics_rate_applies_each_command_for_a_block(ros_process, ros_client):
    """
    publish_rate:=250 in lockstep: each command drives 4 physics steps and yields one state.

    /clock still ticks every 1 ms.
    """
    probe = start(ros_process, ros_client, command_timeout=60.0, publish_rate=250.0)
    n = 10
    states = probe.lockstep(small_efforts(n))
    assert [ns(m.header.stamp) for m in states] == [4 * k * MS for k in range(1, n + 1)]
    probe.spin_until(
        lambda: probe.seen.clock and probe.seen.clock[-1] == 4 * n * MS, what='the last /clock'
    )
    assert [t for t in probe.seen.clock if t > 0] == [k * MS for k in range(1, 4 * n + 1)]


def test_effort_moves_arm_and_timeout_holds_position(ros_process, ros_client):
    """
    After command_timeout (wall) without commands the lockstep sim holds position.

    It says so; a torque added to the hold torque accelerates a joint in its direction; when
    commands stop again the arm comes to rest near where it was.

    (command_timeout 1 s rather than the default 0.2 s, so that a test process stalled by a loaded
    machine does not look like a stopped controller.)
    """
    probe = start(ros_process, ros_client, command_timeout=1.0)
    status = probe.wait_status(lambda s: s.level == DiagnosticStatus.WARN, 'the hold warning')
    assert re.fullmatch(r'no effort command for \d+\.\d\d s: holding position', status.message), (
        status.message
    )
    assert values(status)['holding'] == 'true'
    # time moves while holding, and the hold keeps the arm still
    probe.spin_until(lambda: len(probe.seen.joint_states) >= 50, what='hold states')
    hold = probe.seen.joint_states[-1]
    assert np.max(np.abs(hold.velocity)) < REST_SPEED

    push = np.zeros(7)
    push[0], push[6] = 3.0, -0.02  # right_s0 positive, right_w2 negative
    command = np.asarray(hold.effort) + push
    states = probe.lockstep([command] * 100)
    v0 = np.asarray(states[0].velocity)
    v1 = np.asarray(states[-1].velocity)
    assert v1[0] - v0[0] > 0.02, (v0, v1)
    assert v1[6] - v0[6] < -0.02, (v0, v1)
    assert ns(states[-1].header.stamp) - ns(states[0].header.stamp) == 99 * MS
    # the ground-truth tool twist of each state: still in the hold, moving with the push (the
    # last pushed state's speed varies with the hold's torque when the push starts)
    probe.spin_until(
        lambda: (
            probe.seen.tool_twist
            and ns(probe.seen.tool_twist[-1].header.stamp) >= ns(states[-1].header.stamp)
        ),
        what='the tool twist of the last pushed state',
    )
    twists = {ns(m.header.stamp): m.twist for m in probe.seen.tool_twist}
    held = twists[ns(hold.header.stamp)]
    assert held.linear.x**2 + held.linear.y**2 + held.linear.z**2 < 1e-6  # 1 mm/s
    speeds = [linear_speed(twists[ns(state.header.stamp)]) for state in states]
    assert max(speeds) > 0.005, speeds  # 5x the hold's bound
    assert probe.seen.tool_twist[-1].header.frame_id == 'ft_sensor'
    status = probe.wait_status(lambda s: s.level == DiagnosticStatus.OK, 'lockstep after the hold')

    # commands stop: hold again, the arm comes to rest where the hold latched it
    latched = np.asarray(states[-1].position)
    last = ns(states[-1].header.stamp)
    probe.wait_status(lambda s: s.level == DiagnosticStatus.WARN, 'the second hold warning')

    probe.spin_until(
        lambda: ns(probe.seen.joint_states[-1].header.stamp) > last + 1000 * MS,
        what='1 s of sim time in hold',
    )
    rest = probe.seen.joint_states[-1]
    assert np.max(np.abs(rest.velocity)) < REST_SPEED, rest.velocity
    np.testing.assert_allclose(np.asarray(rest.position), latched, atol=5e-3)


def test_bad_efforts_rejected_throttled_and_node_keeps_answering(ros_process, ros_client):
    """
    Wrong length, NaN and inf never reach the physics; a good command afterwards is applied.

    No step, counted in /diagnostics, logged at most once per second per reason.
    """
    probe = start(ros_process, ros_client, command_timeout=60.0)
    t_first = time.monotonic()
    bad = [
        [0.0] * 6,
        [0.0] * 8,
        [],
        [math.nan] + [0.0] * 6,
        [0.0] * 6 + [math.inf],
        [-math.inf] * 7,
    ]
    for effort in bad:
        probe.send(effort)
    for _ in range(30):
        probe.send([1.0] * 5)
    good = small_efforts(1)[0]
    probe.send(good)
    state = probe.state_with_effort(good)
    assert ns(state.header.stamp) == 1 * MS, 'a rejected command made the sim step'
    assert stamps_after_start(probe.seen.joint_states) == [1 * MS]
    status = probe.wait_status(
        lambda s: values(s)['commands_rejected'] == '36', '36 rejections counted'
    )
    t_last = time.monotonic()
    v = values(status)
    assert v['rejected_wrong_length'] == '33' and v['rejected_non_finite'] == '3'
    assert v['commands_received'] == '1'
    assert all(np.all(np.isfinite(m.effort)) for m in probe.seen.joint_states)
    # still answering good commands
    probe.lockstep(small_efforts(3)[1:])
    assert probe.sim.alive()
    log = probe.sim.stderr()
    length_lines = [
        line
        for line in log.splitlines()
        if re.search(r'rejected effort command with \d+ values', line)
    ]
    nonfinite_lines = [
        line for line in log.splitlines() if 'rejected effort command with NaN/inf' in line
    ]
    allowed = 1 + math.ceil(t_last - t_first)  # one log per second per reason
    assert 1 <= len(length_lines) <= allowed, log
    assert 1 <= len(nonfinite_lines) <= allowed, log
    assert 'expected 7' in length_lines[0] and 'right_s0' in length_lines[0]
    assert 'right_s0' in nonfinite_lines[0]


@pytest.mark.parametrize(
    'param, name',
    [
        ('command_timeout:=-1.0', 'command_timeout'),
        ('command_timeout:=fast', 'command_timeout'),
        ('lockstep:=maybe', 'lockstep'),
        ('scenario:=no_such_scenario', 'scenario'),
        ('realtime_factor:=0.0', 'realtime_factor'),
        ('use_sim_time:=true', 'use_sim_time'),
        ('publish_rate:=300.0', 'publish_rate'),
    ],
)
def test_bad_parameter_exits_nonzero_naming_it(ros_process, param, name):
    sim = ros_process('sim_bridge_node', '-p', param)
    code = sim.wait_exit(START_TIMEOUT)
    assert code != 0, sim.failure_report()
    assert f"parameter '{name}'" in sim.stderr(), sim.failure_report()


def test_reset_returns_clock_to_zero_and_arm_to_start(ros_process, ros_client):
    probe = start(ros_process, ros_client, command_timeout=60.0)
    probe.lockstep(small_efforts(5))
    n_clock = len(probe.seen.clock)
    response = probe.reset()
    assert response.success, response.message
    probe.spin_until(lambda: 0 in probe.seen.clock[n_clock:], what='/clock back at 0')
    probe.spin_until(
        lambda: ns(probe.seen.joint_states[-1].header.stamp) == 0, what='state 0 after reset'
    )
    posture = load_scenario('plane_friction')['sim_bridge']['start_joints']
    np.testing.assert_allclose(
        np.asarray(probe.seen.joint_states[-1].position),
        load_robot('baxter').posture(posture),
        atol=1e-9,
    )
    np.testing.assert_allclose(np.asarray(probe.seen.joint_states[-1].velocity), 0.0, atol=1e-12)
    state = probe.lockstep(small_efforts(1))[0]
    assert ns(state.header.stamp) == 1 * MS
    probe.spin_until(lambda: probe.seen.clock[-1] == 1 * MS, what='/clock at 1 ms after the reset')
    clock = (
        probe.seen.clock[1:] if probe.seen.clock[0] == 0 else probe.seen.clock
    )  # start's 0, if seen
    assert clock == [k * MS for k in range(1, 6)] + [0, 1 * MS]


def test_resync_after_hold_applies_only_the_newest_command(ros_process, ros_client):
    """
    Commands that queued up while the sim was holding are dropped.

    They are answers to older states: lockstep resumes with the newest one, applied once.
    """
    probe = start(ros_process, ros_client, command_timeout=1.5, resync_window=0.3)
    probe.wait_status(lambda s: s.level == DiagnosticStatus.WARN, 'the hold warning')
    efforts = small_efforts(5)
    for effort in efforts:
        probe.send(effort)
    state = probe.state_with_effort(efforts[-1])
    after = ns(state.header.stamp)
    nxt = small_efforts(6)[-1]
    probe.send(nxt)
    second = probe.state_with_effort(nxt, after)
    assert ns(second.header.stamp) == after + MS, 'lockstep did not resume one command -> one step'
    applied = [np.asarray(m.effort) for m in probe.seen.joint_states]
    for effort in efforts[:-1]:
        assert not any(np.array_equal(a, effort) for a in applied), (
            f'stale command {effort} was applied'
        )
    assert sum(np.array_equal(a, efforts[-1]) for a in applied) == 1


def test_realtime_mode_rates_and_sim_time_command_timeout(ros_process, ros_client):
    """
    lockstep:=false, publish_rate:=500: /clock every 1 ms, states every 2 ms of sim time.

    A single command is applied for exactly command_timeout (0.2 s) of sim time, then the arm holds
    again and /diagnostics says so.
    """
    probe = start(
        ros_process, ros_client, lockstep=False, publish_rate=500.0, publish_ground_truth=False
    )
    seen = probe.seen
    probe.spin_until(lambda: len(seen.joint_states) >= 150, what='real-time states')
    stamps = np.array([ns(m.header.stamp) for m in seen.joint_states])
    assert np.all(np.diff(stamps) == 2 * MS), 'states not every 2 ms of sim time'
    assert (
        np.count_nonzero((stamps >= stamps[0]) & (stamps < stamps[0] + 200 * MS)) == 100
    )  # 500 per sim s
    clock = np.array(seen.clock)
    assert np.all(np.diff(clock) == MS), 'clock not every 1 ms of sim time'
    assert (
        probe.wait_status(lambda s: True, 'a status').level == DiagnosticStatus.WARN
    )  # nothing sent yet

    command = small_efforts(1)[0]
    probe.send(command)
    first = probe.state_with_effort(command)
    t0 = ns(first.header.stamp)
    probe.spin_until(
        lambda: ns(seen.joint_states[-1].header.stamp) > t0 + 300 * MS, what='0.3 s of sim time'
    )
    with_command = [
        ns(m.header.stamp)
        for m in seen.joint_states
        if np.array_equal(np.asarray(m.effort), command)
    ]
    assert len(with_command) == 100, (
        'a command should last command_timeout = 200 steps = 100 states'
    )
    assert with_command == list(range(t0, t0 + 200 * MS, 2 * MS))
    status = probe.wait_status(lambda s: s.level == DiagnosticStatus.WARN, 'the hold warning')
    assert 'holding position' in status.message
    sim_values = values(probe.status(name='sim_bridge: simulation'))
    assert sim_values['mode'] == 'realtime'
    assert float(sim_values['real_time_factor']) > 0.0


@pytest.mark.slow
@pytest.mark.parametrize(
    'scenario, sig',
    [
        ('plane_frictionless', signal.SIGTERM),
        ('plane_friction', signal.SIGINT),
        ('ball_align', signal.SIGTERM),
        ('ball_move', signal.SIGINT),
        ('mannequin', signal.SIGTERM),
    ],
)
def test_each_scenario_runs_from_the_params_file_and_stops_cleanly(
    ros_process, ros_client, scenario, sig
):
    """
    --params-file config/sim_bridge.yaml + -p scenario:=NAME: the sim comes up.

    It holds and publishes states and a finite wrench; SIGINT/SIGTERM end it with exit code 0.
    """
    sim = ros_process(
        'sim_bridge_node',
        '--params-file',
        str(CONFIG / 'sim_bridge.yaml'),
        '-p',
        f'scenario:={scenario}',
    )
    probe = SimProbe(ros_client, sim)
    probe.connected()
    probe.spin_until(
        lambda: len(probe.seen.joint_states) >= 10 and len(probe.seen.wrist_ft) >= 10,
        what='hold states',
    )
    wrench = probe.seen.wrist_ft[-1].wrench
    assert all(math.isfinite(x) for x in (wrench.force.x, wrench.force.y, wrench.force.z))
    assert values(probe.status(name='sim_bridge: simulation'))['scenario'] == scenario
    sim.proc.send_signal(sig)
    assert sim.wait_exit(WAIT) == 0, sim.failure_report()
    assert 'Traceback' not in sim.stderr(), sim.failure_report()
