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
``sim_bridge_node``: the ROS face of the simulated Baxter (node name ``sim_bridge``).

A thin adapter around :class:`sim_bridge.world.SimWorld`: it steps the world at 1 kHz, publishes
``/clock``, ``/wrist_ft`` (+ the ground truth ``/sim/contact_wrench``, ``/sim/surface_normal``),
``/joint_states`` and the ground truth ``/sim/tool_twist`` (in that order, every step), applies
``/effort_commands``, serves ``/sim/reset`` and reports on ``/diagnostics``. The full behaviour
is documented in ``docs/sim_node.md``; in short:

* ``lockstep:=true`` (default): after publishing state k the sim waits for the effort command
  that answers it and then steps with it, so time only moves with the controller. If no valid
  command arrives within ``command_timeout`` seconds of *wall* time, the sim falls back to
  Baxter's position hold and keeps stepping at the real-time pace (``realtime_factor``),
  publishing every state and a WARN on ``/diagnostics``. The first command after a hold (or
  after start/reset) starts a short *resync*: the sim waits until the command stream has been
  quiet for ``resync_window`` s (at most ``command_timeout``), then steps with the newest
  command, which answers the newest state; from then on it is one command -> one step again.
* ``lockstep:=false``: the sim steps on the wall clock (period ``dt / realtime_factor``) with
  the latest command, and holds position once the latest command is older than
  ``command_timeout`` seconds of *sim* time. Steps that fall due back to back (the loop behind
  the wall clock) first run the command callbacks that are ready, so the latest command is the
  newest that arrived, not one queued behind the catch-up steps.

Bad commands (wrong length, NaN, inf) are rejected with a throttled log, counted on
``/diagnostics`` and never reach the physics.

One commander (docs/safety.md): commands are applied only while exactly one publisher is matched
on ``/effort_commands`` (DDS's matched count, seen before a new publisher's first message) and
the graph names it as the node ``expected_commander``. Otherwise the sim applies no command
from anyone, holds its position as after ``command_timeout`` (the hold steps on the wall clock,
so no publisher drives the lockstep clock), and says ERROR on ``/diagnostics`` naming the
publishers' nodes; it resumes, with a resync, once the expected commander alone remains.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
import math
import sys
import time
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
import numpy as np
from phri_controller.description import topics
from phri_controller.description.parameters import param, Parameters
from phri_controller.description.robot import (
    DEFAULT_ROBOT,
    load_robot,
    robot_problem,
    SENSOR_FRAME,
    TOOL_FRAME,
)
from phri_controller.description.scenario import (
    load_scenario,
    scenario_path,
    sim_section,
)
from phri_controller.ros_common.commanders import CommanderGuard, publisher_nodes, UNKNOWN_NODE
from phri_controller.ros_common.messages import (
    fill_stamp,
    fill_twist,
    fill_vector3,
    fill_wrench,
    JointStateBuffer,
)
from phri_controller.ros_common.parameters import (
    declare,
    on_set,
    ParameterError,
    require_parameter_value,
)
from phri_controller.ros_common.process import run_node, ThrottledLog
from rclpy.context import Context
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock
from sim_bridge.policy import Action, LockstepPolicy, RealtimePolicy, reject_reason
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger

NODE_NAME = 'sim_bridge'
STATE_QOS = QoSProfile(depth=topics.RECORDED_HISTORY, reliability=ReliabilityPolicy.RELIABLE)
COMMAND_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
REJECT_LOG_PERIOD = 1.0  # s of wall time between two logs of the same rejection reason
MAX_STEPS_PER_TICK = 20  # catch-up bound of the wall-clock pacing, so callbacks keep being served
MAX_DISPATCH_BETWEEN_STEPS = 100  # = COMMAND_QOS depth: a real-time drain ends even in a flood
GRAPH_PERIOD = 0.1  # s of wall time between two reads of /effort_commands' publishers
GRAPH_PERIOD_UNNAMED = 0.01  # s, while a matched publisher's node is not in the graph yet


def _check_scenario(value: str) -> str | None:
    try:
        scenario_path(value)
    except ValueError as err:
        return str(err)
    return None


@dataclass(frozen=True)
class SimNodeParams(Parameters):
    """Every parameter of sim_bridge_node (docs/sim_node.md, docs/parameters.md)."""

    robot: str = param(
        DEFAULT_ROBOT,
        'robot profile: a name (config/robots/NAME.yaml) or the path of a profile YAML file',
        read_only=True,
        check=robot_problem,
    )
    scenario: str = param(
        'plane_friction',
        'scenario name (a file config/scenarios/NAME.yaml) or path to a scenario '
        'YAML file; the sim reads its sim_bridge section',
        read_only=True,
        check=_check_scenario,
    )
    joints: tuple[str, ...] = param(
        (),
        "order of the values in /effort_commands ([] = the robot's joints, base to tip; "
        "ros2_control's JointGroupEffortController convention: the same list as the "
        "controller's `joints`)",
        read_only=True,
        kind='str[]',
    )
    expected_commander: str = param(
        topics.CONTROLLER_NODE,
        'the node whose /effort_commands are applied (a bare name, or /namespace/name); the sim '
        "applies none while another publisher is matched too ('' = any single publisher)",
    )
    lockstep: bool = param(
        True,
        'true: each physics step waits for the effort command answering the latest state; '
        'false: step on the wall clock with the latest command',
        read_only=True,
    )
    command_timeout: float = param(
        0.2,
        'without a valid effort command for this long the arm holds its position '
        '(wall time in lockstep, sim time otherwise), s',
        positive=True,
    )
    publish_rate: float = param(
        1000.0,
        'rate of /joint_states, /wrist_ft and the ground truth, Hz; must divide the '
        'physics rate (1/dt); /clock is published every physics step',
        positive=True,
        read_only=True,
    )
    seed: int = param(0, 'seed of the sensor noise generator', minimum=0, read_only=True)
    gui: bool = param(False, 'open the PyBullet GUI (needs a display)', read_only=True)
    publish_ground_truth: bool = param(
        True, 'publish /sim/contact_wrench, /sim/surface_normal and /sim/tool_twist'
    )
    realtime_factor: float = param(
        1.0,
        'target sim seconds per wall second when stepping on the wall clock '
        "(lockstep:=false, and lockstep's position-hold fallback)",
        positive=True,
        maximum=100.0,
    )
    resync_window: float = param(
        0.02,
        'wall time the command stream must be quiet before lockstep resumes after a '
        'hold, start or reset (drops commands that answered older states), s',
        minimum=0.0,
        maximum=1.0,
    )
    diagnostics_rate: float = param(
        2.0, 'rate of /diagnostics on the wall clock, Hz', positive=True, maximum=100.0
    )


PARAMS_FILE_HEADER = (
    'Defaults of sim_bridge_node (node name sim_bridge), in ros__parameters form:\n'
    '  sim_bridge_node --ros-args --params-file config/sim_bridge.yaml -p scenario:=ball_align\n'
    'Generated from the declarations (`phri params --write`); see docs/sim_node.md for the '
    'semantics.\nuse_sim_time must stay false: this node publishes /clock.'
)


def publish_decimation(publish_rate: float, dt: float) -> int:
    """Physics steps per published state; ParameterError unless ``publish_rate`` divides 1/dt."""
    steps = 1.0 / (publish_rate * dt)
    n = round(steps)
    if n < 1 or abs(steps - n) > 1e-6 * steps:
        raise ParameterError(
            'publish_rate',
            f'must divide the physics rate {1.0 / dt:g} Hz '
            f'(e.g. {1.0 / dt:g}, {0.5 / dt:g}, {0.1 / dt:g}), got {publish_rate:g}',
        )
    return n


# --------------------------------------------------------------------------- the node


@dataclass
class Counters:
    commands: int = 0
    rejected_length: int = 0
    rejected_nonfinite: int = 0
    saturated: int = 0
    hold_steps: int = 0
    steps_total: int = 0
    refused_commander: int = 0  # valid commands not applied: not exactly one expected commander


class SimBridge:
    """The sim_bridge node: owns the SimWorld, the publishers and the stepping policy."""

    def __init__(self, context: Context, *, world_factory: Any = None) -> None:
        self.node = Node(NODE_NAME, context=context)
        self.log = self.node.get_logger()
        self.params = declare(self.node, SimNodeParams)
        on_set(self.node, [(lambda: self.params, self._on_parameters)])
        require_parameter_value(
            self.node, 'use_sim_time', False, 'the simulator is the source of /clock'
        )

        try:
            self.robot = load_robot(self.params.robot)
        except (ValueError, OSError) as err:
            raise ParameterError('robot', str(err)) from err
        try:
            scenario = load_scenario(self.params.scenario)
            from sim_bridge.world import (  # PyBullet only once parameters are good
                SimConfig,
                SimWorld,
            )

            config = SimConfig.from_dict(sim_section(scenario, self.robot), self.robot)
        except ValueError as err:
            raise ParameterError('scenario', f'{self.params.scenario!r}: {err}') from err
        joints = self.robot.joints
        self.command_joints = tuple(self.params.joints) or joints
        if sorted(self.command_joints) != sorted(joints):
            raise ParameterError(
                'joints', f'must list each of {list(joints)} once, got {list(self.command_joints)}'
            )
        self.scenario_name = str(scenario['name'])
        self.world = SimWorld(config, self.robot, seed=self.params.seed, gui=self.params.gui)
        self.dt = float(self.world.dt)
        self.dt_ns = round(self.dt * 1e9)
        try:
            self.decimation = publish_decimation(self.params.publish_rate, self.dt)
        except ParameterError:
            self.world.close()
            raise
        self.n_joints = self.world.n
        self.effort_limits = np.asarray(self.world.effort_limits, dtype=np.float64)
        self.command_order = np.array([joints.index(name) for name in self.command_joints])
        self.limits_in_command_order = self.effort_limits[self.command_order]

        self.lockstep = bool(self.params.lockstep)
        self.command_timeout = float(self.params.command_timeout)
        self.timeout_steps = self._timeout_steps(self.command_timeout)
        self.publish_ground_truth = bool(self.params.publish_ground_truth)
        self.lockstep_policy = LockstepPolicy(
            self.command_timeout, self.params.resync_window, self.dt / self.params.realtime_factor
        )
        self.realtime_policy = RealtimePolicy(self.dt / self.params.realtime_factor)
        self.diagnostics_period = 1.0 / self.params.diagnostics_rate

        # state, preallocated
        self.steps = 0  # physics steps since start/reset; sim time = steps * dt
        self.since_state = 0  # physics steps since the last published state
        self.command = np.zeros(self.n_joints)
        self.have_command = False
        self.command_step = 0  # step count when the latest valid command arrived (realtime mode)
        self.holding = False
        self.hold_since_wall = time.monotonic()
        self.last_command_wall = -math.inf
        self.counters = Counters()
        self.efforts_at_tick = 0  # _efforts_seen() when the previous loop_tick ended
        self.reject_log = ThrottledLog(self.log, REJECT_LOG_PERIOD)

        # messages, reused every step; every header shares one stamp object
        self.stamp = Time()
        self.clock_msg = Clock()
        self.clock_msg.clock = self.stamp
        self.joint_state = JointStateBuffer(self.world.joint_names)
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

        n = self.node
        self.pub_clock = n.create_publisher(Clock, topics.CLOCK, STATE_QOS)
        self.pub_wrist_ft = n.create_publisher(WrenchStamped, topics.WRIST_FT, STATE_QOS)
        self.pub_contact = n.create_publisher(WrenchStamped, topics.CONTACT_WRENCH, STATE_QOS)
        self.pub_normal = n.create_publisher(Vector3Stamped, topics.SURFACE_NORMAL, STATE_QOS)
        self.pub_tool_twist = n.create_publisher(TwistStamped, topics.TOOL_TWIST_TRUTH, STATE_QOS)
        self.pub_joint_states = n.create_publisher(
            type(self.joint_state.msg), topics.JOINT_STATES, STATE_QOS
        )
        self.pub_diagnostics = n.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        # one commander: DDS's matched count on every (un)match, the graph then and every
        # GRAPH_PERIOD
        self.guard = CommanderGuard(topics.EFFORT_COMMANDS, self.params.expected_commander)
        self.pending: np.ndarray | None = None  # a command that came before its sender's name
        self.matched = 0
        self.graph_next = 0.0
        self.sub_effort = n.create_subscription(
            Float64MultiArray,
            topics.EFFORT_COMMANDS,
            self._on_effort,
            COMMAND_QOS,
            event_callbacks=SubscriptionEventCallbacks(matched=self._on_matched),
        )
        self.srv_reset = n.create_service(Trigger, topics.SIM_RESET, self._on_reset)
        # the URDF in use, latched (robot_state_publisher's convention): a controller or a
        # recorder that comes later still gets it
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.pub_description = n.create_publisher(String, topics.ROBOT_DESCRIPTION, latched)
        self.pub_description.publish(String(data=self.world.urdf_path.read_text()))

        # diagnostics bookkeeping
        now = time.monotonic()
        self.diag_next = now
        self.diag_last_wall = now
        self.diag_last_steps = 0
        self.diag_step_time = 0.0
        self.diag_step_max = 0.0
        self.diag_steps = 0
        self.last_status: tuple[int, str] | None = None

        self.log.info(
            f'scenario {self.scenario_name!r}, '
            f'{"lockstep" if self.lockstep else "real-time"} mode, '
            f'dt {self.dt * 1e3:g} ms, states every {self.decimation} step(s), command_timeout '
            f'{self.command_timeout:g} s'
        )
        self._start(now)

    # ------------------------------------------------------------------ stepping

    def _start(self, now: float) -> None:
        """Publish state 0 and arm the policies (start and reset)."""
        self.steps = 0
        self.since_state = 0
        self.have_command = False
        self.holding = False
        self.hold_since_wall = now
        self.lockstep_policy.start(now)
        self.realtime_policy.start(now)
        self._publish(state=True)

    def _step_block(self, effort: np.ndarray) -> None:
        """Lockstep: one command -> ``decimation`` physics steps -> one published state."""
        for _ in range(self.decimation - 1):
            self._step(effort, publish=False)
        self._step(effort, publish=True)

    def _step(self, effort: np.ndarray | None, publish: bool | None = None) -> None:
        """One physics step; the state is published every ``decimation`` steps (or as told)."""
        t0 = time.perf_counter()
        self.world.step(effort)
        elapsed = time.perf_counter() - t0
        self.diag_step_time += elapsed
        if elapsed > self.diag_step_max:
            self.diag_step_max = elapsed
        self.diag_steps += 1
        self.steps += 1
        self.counters.steps_total += 1
        if effort is None:
            self.counters.hold_steps += 1
        self.since_state += 1
        if publish is None:
            publish = self.since_state >= self.decimation
        self._publish(state=publish)

    def _publish(self, *, state: bool) -> None:
        """/clock, /wrist_ft (+ ground truth), /joint_states, then /sim/tool_twist."""
        fill_stamp(self.stamp, self.steps * self.dt_ns)
        self.pub_clock.publish(self.clock_msg)
        if not state:
            return
        self.since_state = 0
        self.pub_wrist_ft.publish(fill_wrench(self.wrist_ft, self.world.measured_wrench()))
        if self.publish_ground_truth:
            self.pub_contact.publish(fill_wrench(self.contact_wrench, self.world.contact_wrench()))
            normal = self.world.surface_normal()
            self.pub_normal.publish(
                fill_vector3(self.surface_normal, self.zero3 if normal is None else normal)
            )
        q, qdot, effort = self.world.joint_state()
        self.pub_joint_states.publish(self.joint_state.fill(q, qdot, effort))
        # after the state, off the controller's critical path, and only for a subscriber (the
        # link velocity costs about a fifth of a world step)
        if self.publish_ground_truth and self.pub_tool_twist.get_subscription_count():
            v_e, w_e = self.world.frame_velocity(SENSOR_FRAME)
            self.pub_tool_twist.publish(fill_twist(self.tool_twist, np.concatenate((v_e, w_e))))

    def _set_holding(self, holding: bool, now: float) -> None:
        if holding == self.holding:
            return
        self.holding = holding
        if holding:
            self.hold_since_wall = now
            if self.guard.verdict.apply:  # otherwise the commander verdict has said why
                self.log.warning(
                    f'no effort command for {self.command_timeout:g} s: holding position'
                )
        else:
            self.log.info('effort commands resumed: leaving position hold')
        self._publish_diagnostics(now)

    # ------------------------------------------------------------------ callbacks

    def _on_matched(self, info: Any) -> None:
        """Re-judge when a publisher of /effort_commands comes or goes (before its 1st message)."""
        self.matched = int(info.current_count)
        self._read_graph()

    def _read_graph(self) -> None:
        """Re-read the publishers of /effort_commands; act at once if the verdict changed."""
        names = publisher_nodes(self.node, topics.EFFORT_COMMANDS)
        changed = self.guard.on_graph(names, self.matched)
        unnamed = (
            UNKNOWN_NODE in self.guard.publishers
        )  # the graph lags the match: look again soon
        self.graph_next = time.monotonic() + (GRAPH_PERIOD_UNNAMED if unnamed else GRAPH_PERIOD)
        if changed:
            self._on_verdict()

    def _on_verdict(self) -> None:
        """Act on a new commander verdict: stop applying commands at once, or allow them again."""
        verdict = self.guard.verdict
        now = time.monotonic()
        if verdict.error:
            self.pending = None
            self.have_command = False
            self.lockstep_policy.hold(now)
            self.log.error(verdict.reason)
        elif verdict.apply:
            self.log.info(f'{verdict.reason}: applying its commands')
        self._publish_diagnostics(now)
        if verdict.apply and self.pending is not None:  # it came while the name was unknown
            values, self.pending = self.pending, None
            self._take(values)

    def _on_effort(self, msg: Float64MultiArray) -> None:
        values = np.frombuffer(msg.data, dtype=np.float64) if len(msg.data) else np.zeros(0)
        reason = reject_reason(values, self.n_joints)
        if reason is not None:
            self._reject(reason, values)
            return
        self.counters.commands += 1
        matched = self.sub_effort.get_publisher_count()
        if matched != self.matched:
            # a new publisher's first message can be dispatched before its matched event: judge
            # the publishers as DDS has matched them now, before this message can be applied
            self.matched = matched
            self._read_graph()
        if not self.guard.verdict.apply:
            if self.guard.verdict.error:
                self.counters.refused_commander += 1
                return
            # one publisher the graph does not name yet: keep its newest command until it does
            self.pending = values.copy()
            self._read_graph()
            return
        self._take(values)

    def _take(self, values: np.ndarray) -> None:
        """Apply a valid command from the one expected commander (lockstep: step on it)."""
        self.command[self.command_order] = values  # to the world's (the robot's) joint order
        self.have_command = True
        if np.any(np.abs(values) > self.limits_in_command_order):
            self.counters.saturated += 1
        now = time.monotonic()
        self.last_command_wall = now
        self.command_step = self.steps
        if self.lockstep:
            if self.lockstep_policy.on_command(now) is Action.STEP_COMMAND:
                self._step_block(self.command)
        else:
            self._set_holding(False, now)

    def _reject(self, reason: str, values: np.ndarray) -> None:
        if reason == 'length':
            self.counters.rejected_length += 1
            self.reject_log.warn(
                'length',
                f'rejected effort command with {values.size} values: expected '
                f'{self.n_joints}, in the order {list(self.command_joints)}; not applied '
                f'({self.counters.rejected_length} rejected so far)',
            )
        else:
            self.counters.rejected_nonfinite += 1
            bad = [self.command_joints[i] for i in np.flatnonzero(~np.isfinite(values))]
            self.reject_log.warn(
                'nonfinite',
                f'rejected effort command with NaN/inf for {bad}; not applied '
                f'({self.counters.rejected_nonfinite} rejected so far)',
            )

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.world.reset()
        now = time.monotonic()
        self._start(now)
        self.log.info('reset: time back to 0')
        self._publish_diagnostics(now)
        response.success = True
        response.message = f'scenario {self.scenario_name!r} reset, sim time 0'
        return response

    def _on_parameters(self, new: SimNodeParams) -> None:
        """Adopt accepted runtime changes (the read-only parameters cannot change)."""
        self.params = new
        self.command_timeout = new.command_timeout
        self.timeout_steps = self._timeout_steps(new.command_timeout)
        self.lockstep_policy.command_timeout = new.command_timeout
        self.publish_ground_truth = new.publish_ground_truth
        self.lockstep_policy.hold_period = self.dt / new.realtime_factor
        self.realtime_policy.period = self.dt / new.realtime_factor
        self.lockstep_policy.resync_window = new.resync_window
        self.diagnostics_period = 1.0 / new.diagnostics_rate
        if new.expected_commander != self.guard.expected:
            self.guard.expected = new.expected_commander
            self._read_graph()

    def _timeout_steps(self, timeout: float) -> int:
        """command_timeout in whole physics steps (real-time mode counts sim time in steps)."""
        return max(1, round(timeout / self.dt))

    # ------------------------------------------------------------------ loop

    def _efforts_seen(self) -> int:
        """Count the /effort_commands callbacks so far (each counts one of these)."""
        c = self.counters
        return c.commands + c.rejected_length + c.rejected_nonfinite

    def _dispatch_ready(self) -> None:
        """
        Run the /effort_commands callbacks that are ready now, before a real-time step.

        The node's loop dispatches one callback per ``spin_once`` and then ticks. When real-time
        steps fall due back to back (the loop behind the wall clock), the commands published
        meanwhile would wait behind every catch-up step, which would apply an older command
        while newer ones queue (and drop out of the KEEP_LAST queue). So the ready callbacks run
        first, the newest command wins. An empty ``spin_once(0)`` costs about 0.1 ms
        (EventsExecutor), so the loop drains only where a command may be waiting: between two
        steps of one tick, or when the loop's own ``spin_once`` has just taken a command.
        """
        executor = self.node.executor
        if executor is None:
            return
        for _ in range(MAX_DISPATCH_BETWEEN_STEPS):
            seen = self._efforts_seen()
            executor.spin_once(timeout_sec=0.0)
            if self._efforts_seen() == seen:
                return

    def loop_tick(self) -> float:
        """Step what is due now; return how long the loop may block (s)."""
        now = time.monotonic()
        if now >= self.graph_next:
            self._read_graph()
        if self.lockstep:
            policy = self.lockstep_policy
            for _ in range(MAX_STEPS_PER_TICK):
                action = policy.poll(now)
                if action is Action.NONE:
                    break
                self._set_holding(action is Action.STEP_HOLD, now)
                if action is Action.STEP_COMMAND:
                    self._step_block(self.command)
                else:
                    self._step(None)
                now = time.monotonic()
            deadline = policy.next_deadline()
        else:
            for i in range(MAX_STEPS_PER_TICK):
                if not self.realtime_policy.poll(now):
                    break
                if i or self._efforts_seen() != self.efforts_at_tick:
                    self._dispatch_ready()  # a command may wait: it answers a newer state
                fresh = (
                    self.have_command
                    and self.guard.verdict.apply
                    and self.steps - self.command_step < self.timeout_steps
                )
                if not fresh:
                    self._set_holding(True, now)
                self._step(self.command if fresh else None)
                now = time.monotonic()
            deadline = self.realtime_policy.next_deadline()
            self.efforts_at_tick = self._efforts_seen()
        if now >= self.diag_next:
            self._publish_diagnostics(now)
        return max(0.0, min(deadline, self.diag_next, self.graph_next) - now)

    # ------------------------------------------------------------------ diagnostics

    def command_status(self, now: float) -> tuple[int, str]:
        """(level, message) of the effort command status."""
        verdict = self.guard.verdict
        if verdict.error:
            return DiagnosticStatus.ERROR, verdict.reason
        if self.holding:
            if self.lockstep:
                age = now - (
                    self.last_command_wall
                    if self.have_command
                    else self.hold_since_wall - self.command_timeout
                )
            else:
                age = (
                    (self.steps - self.command_step) * self.dt
                    if self.have_command
                    else self.steps * self.dt
                )
            return DiagnosticStatus.WARN, f'no effort command for {age:.2f} s: holding position'
        if self.lockstep:
            return DiagnosticStatus.OK, f'lockstep: {self.lockstep_policy.phase.value}'
        return DiagnosticStatus.OK, 'real-time: applying the latest effort command'

    def _publish_diagnostics(self, now: float) -> None:
        wall = now - self.diag_last_wall
        sim = (self.counters.steps_total - self.diag_last_steps) * self.dt
        rtf = sim / wall if wall > 0 else 0.0
        mean_step = self.diag_step_time / self.diag_steps if self.diag_steps else 0.0
        level, message = self.command_status(now)
        c = self.counters

        sim_status = DiagnosticStatus(
            level=DiagnosticStatus.OK,
            name=f'{NODE_NAME}: simulation',
            hardware_id='pybullet',
            message=f'{"lockstep" if self.lockstep else "real-time"}, '
            f't = {self.steps * self.dt:.3f} s',
            values=[
                KeyValue(key='mode', value='lockstep' if self.lockstep else 'realtime'),
                KeyValue(key='scenario', value=self.scenario_name),
                KeyValue(key='sim_time', value=f'{self.steps * self.dt:.6f}'),
                KeyValue(key='steps', value=str(self.steps)),
                KeyValue(key='real_time_factor', value=f'{rtf:.3f}'),
                KeyValue(key='step_time_mean_ms', value=f'{mean_step * 1e3:.4f}'),
                KeyValue(key='step_time_max_ms', value=f'{self.diag_step_max * 1e3:.4f}'),
            ],
        )
        cmd_status = DiagnosticStatus(
            level=level,
            name=f'{NODE_NAME}: effort commands',
            hardware_id='pybullet',
            message=message,
            values=[
                KeyValue(key='holding', value=str(self.holding).lower()),
                KeyValue(key='commands_received', value=str(c.commands)),
                KeyValue(
                    key='commands_rejected', value=str(c.rejected_length + c.rejected_nonfinite)
                ),
                KeyValue(key='rejected_wrong_length', value=str(c.rejected_length)),
                KeyValue(key='rejected_non_finite', value=str(c.rejected_nonfinite)),
                KeyValue(key='commands_over_effort_limit', value=str(c.saturated)),
                KeyValue(key='hold_steps', value=str(c.hold_steps)),
                KeyValue(key='command_steps', value=str(c.steps_total - c.hold_steps)),
                KeyValue(key='commanders', value=','.join(self.guard.publishers)),
                KeyValue(key='expected_commander', value=self.guard.expected),
                KeyValue(key='commands_refused_commander', value=str(c.refused_commander)),
                KeyValue(key='command_timeout', value=f'{self.command_timeout:g}'),
            ],
        )
        msg = DiagnosticArray(status=[sim_status, cmd_status])
        msg.header.stamp = Time(sec=self.stamp.sec, nanosec=self.stamp.nanosec)
        self.pub_diagnostics.publish(msg)
        self.last_status = (level, message)
        self.diag_last_wall = now
        self.diag_last_steps = c.steps_total
        self.diag_step_time = 0.0
        self.diag_step_max = 0.0
        self.diag_steps = 0
        self.diag_next = now + self.diagnostics_period

    def close(self) -> None:
        try:
            self.world.close()
        finally:
            self.node.destroy_node()


# --------------------------------------------------------------------------- entry point


def _help_text() -> str:
    return (
        'parameters (-p NAME:=VALUE after --ros-args, or --params-file config/sim_bridge.yaml):\n'
        + SimNodeParams.help_text()
        + '\n  use_sim_time must stay false: this node is the source of /clock'
    )


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog='sim_bridge_node',
        description='Simulated Baxter right arm with wrist F/T sensor (PyBullet), '
        "node 'sim_bridge'. "
        'Publishes /clock, /wrist_ft, /sim/contact_wrench, /sim/surface_normal, '
        '/joint_states and /diagnostics; subscribes /effort_commands; serves /sim/reset.',
        epilog=_help_text()
        + '\n\nexample: sim_bridge_node --ros-args -p scenario:=ball_align -p lockstep:=false',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser.parse_args(list(argv))


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    parse_args(remove_ros_args(argv)[1:])  # --help, and refuses unknown non-ROS arguments
    return run_node(lambda context: SimBridge(context), argv, program='sim_bridge_node')


if __name__ == '__main__':
    sys.exit(main())
