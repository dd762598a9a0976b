"""A whole scenario in one process, without a ROS graph: SimWorld and HybridController in
lockstep at 1 kHz, the scenario's command timeline, and (optionally) a bag with the same
topics a ROS run records, so one analysis serves both.

Deterministic: same scenario and seed give the same trajectory and the same bag bytes.
Used by the closed-loop tests, by benchmarks and by ``phri demo --headless``.

Fault injection (test/test_faults.py): ``inject(io)`` is called every step with the
:class:`StepInputs` the controller is about to receive; it may alter the joint state, the
wrench, their stamps, drop either message, or reach into the world (move the surface). The
runner applies what controller_node does to its inputs: the same validation and the same
:class:`~phri_controller.control.safety.InputWatchdog` on sim time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray, String

from phri_controller.control import safety

from phri_controller.description import topics
from phri_controller.recording.bag import BagWriter, QosProfileDescription, write_run_metadata
from phri_controller.control.controller import HybridController
from phri_controller.ros.messages import TELEMETRY_TYPES, TelemetryMessages
from phri_controller.control.params import ControllerParams
from phri_controller.description.robot import JOINT_NAMES, SENSOR_FRAME, TOOL_FRAME
from phri_controller.ros.messages import JointStateBuffer, fill_float64_array, fill_stamp, fill_vector3, fill_wrench
from phri_controller.description.scenario import load_scenario, tool_geometry
from phri_controller.description.timeline import Timeline, run_announcement
from sim_bridge.config import SimConfig
from sim_bridge.world import SimWorld

VELOCITY_REFRESH = 0.1  # s: the runner re-sends the desired velocity like a user's 10 Hz publisher


@dataclass
class Trace:
    """What a test wants to assert on, sampled every ``sample_every`` steps (ground truth
    from the sim next to the controller's view)."""

    t: list[float] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)
    desired_force: list[float] = field(default_factory=list)  # ramped f_d, N
    contact_wrench: list[np.ndarray] = field(default_factory=list)  # ground truth, sensor frame
    filtered_force_z: list[float] = field(default_factory=list)
    misalignment_deg: list[float] = field(default_factory=list)  # ground truth, NaN out of contact
    quaternion_error: list[float] = field(default_factory=list)  # |q| or |e| of the law
    v_e: list[np.ndarray] = field(default_factory=list)  # tool frame
    v_d: list[np.ndarray] = field(default_factory=list)
    tool_position: list[np.ndarray] = field(default_factory=list)  # base
    effort: list[np.ndarray] = field(default_factory=list)
    engaged: list[bool] = field(default_factory=list)
    faulted: list[bool] = field(default_factory=list)
    retracting: list[bool] = field(default_factory=list)
    tank: list[float] = field(default_factory=list)  # J
    excess_work: list[float] = field(default_factory=list)  # W - int v_d^T B_e v_d, J
    holding: list[bool] = field(default_factory=list)  # the sim's position hold (no command this step)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.__dict__.items()}


@dataclass
class StepInputs:
    """One step's inputs to the controller, as a fault injector sees (and may change) them.

    ``deliver_joint_state = False``: the joint state is lost; there is no control step and the
    sim, without a command, holds its position (its command_timeout behaviour).
    ``deliver_wrench = False``: the wrench is lost; the controller keeps the last one it got.
    The injector runs before the step's user commands and sees the world before the step.
    """

    k: int
    t: float
    world: SimWorld
    ctl: HybridController
    q: np.ndarray
    qdot: np.ndarray
    wrench: np.ndarray
    joint_state_time: float
    wrench_time: float
    deliver_joint_state: bool = True
    deliver_wrench: bool = True
    deliver_commands: bool = True  # False: the timeline's force/velocity/zero_ft/engage do not arrive


@dataclass
class HeadlessResult:
    scenario: str
    sim_seconds: float
    wall_seconds: float
    trace: Trace
    bag: Path | None


def run_scenario(
    scenario: str,
    *,
    duration: float | None = None,
    bag_dir: Path | None = None,
    seed: int = 0,
    sample_every: int = 10,
    controller_overrides: dict | None = None,
    progress: Callable[[float, HybridController, SimWorld], None] | None = None,
    inject: Callable[[StepInputs], None] | None = None,
) -> HeadlessResult:
    """Run ``scenario`` for its timeline's duration (or ``duration`` s of sim time).
    ``inject``: a fault injector called every step (see :class:`StepInputs`)."""
    sc = load_scenario(scenario)
    tool = tool_geometry(sc)
    world = SimWorld(SimConfig.from_dict(sc["sim_bridge"]), tool, seed=seed)
    params = ControllerParams.from_dict({**sc["phri_controller"], **(controller_overrides or {})})
    ctl = HybridController(params, tool)
    timeline = Timeline.from_dict(sc["runner"])
    end = timeline.duration if duration is None else duration
    writer = _open_bag(bag_dir, sc["name"], timeline) if bag_dir is not None else None
    recorder = _BagTopics(writer, params.joints) if writer is not None else None
    if recorder is not None:
        recorder.write_run(sc["name"], timeline)
    trace = Trace()
    watchdog = safety.InputWatchdog(params.input_timeout, params.input_wall_timeout)
    validator = safety.JointStateValidator(JOINT_NAMES)
    wrench_in = np.zeros(6)  # the last accepted wrench, as controller_node keeps it
    last_velocity_sent = -math.inf
    segment = None
    steps = int(round(end / world.dt))
    started = time.perf_counter()
    try:
        for k in range(steps + 1):
            t = k * world.dt
            q, qdot, applied = world.joint_state()
            wrench = world.measured_wrench()
            io = None
            if inject is not None:
                io = StepInputs(k, t, world, ctl, q, qdot, wrench, t, t)
                inject(io)
            # the user's commands (what `phri demo` publishes over ROS)
            current = timeline.at(t)
            if io is not None and not io.deliver_commands:
                segment = current  # the user's publisher is dead: nothing arrives
            elif current is not segment:
                segment = current
                ctl.set_desired_force(current.force)
                ctl.set_desired_velocity(*current.velocity)
                last_velocity_sent = t
                if recorder is not None:
                    recorder.write_commands(k, current.force, current.velocity)
            elif t - last_velocity_sent >= VELOCITY_REFRESH - 1e-9:
                ctl.set_desired_velocity(*current.velocity)
                last_velocity_sent = t
                if recorder is not None:
                    recorder.write_commands(k, None, current.velocity)
            commands = io is None or io.deliver_commands
            if commands and timeline.zero_ft_at is not None and abs(t - timeline.zero_ft_at) < world.dt / 2:
                ctl.zero_ft()
            if commands and abs(t - timeline.engage_at) < world.dt / 2:
                ctl.engage(True)

            effort: np.ndarray | None
            if io is None:
                wrench_in = wrench
                command = ctl.update(t, q, qdot, wrench)
                effort = np.empty(7)
                effort[ctl.command_order] = command  # back to model order for the sim
            else:
                effort, command = _faulty_step(io, ctl, watchdog, validator, wrench_in)
                q, qdot, wrench = io.q, io.qdot, io.wrench
            if recorder is not None:
                recorder.write(k, world, q, qdot, applied, wrench, command, ctl)
            if k % sample_every == 0:
                _sample(trace, t, current.phase, world, ctl)
                trace.holding.append(effort is None)
            if progress is not None and k % 1000 == 0:
                progress(t, ctl, world)
            if k < steps:
                world.step(effort)
    finally:
        if writer is not None:
            writer.close()
        world.close()
    return HeadlessResult(sc["name"], end, time.perf_counter() - started, trace, writer.directory if writer else None)


def _faulty_step(io: StepInputs, ctl: HybridController, watchdog: safety.InputWatchdog,
                 validator: safety.JointStateValidator, wrench_in: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """What controller_node does with one step's (possibly faulty) inputs: validate, watch the
    stamps, run the core; returns (effort in model order or None = no command, the command)."""
    if io.deliver_wrench and safety.wrench_rejection(io.wrench, SENSOR_FRAME, SENSOR_FRAME) is None:
        wrench_in[:] = io.wrench
        watchdog.note_wrench(io.wrench_time)
    io.wrench = wrench_in.copy()
    stale = watchdog.joint_state_stale(io.t, None)  # the main loop's check against /clock
    if stale is not None and ctl.engaged:
        ctl.fault(stale)
    if not io.deliver_joint_state:
        return None, ctl.telemetry.effort[ctl.command_order]
    try:
        q, qdot = validator.read(JOINT_NAMES, io.q, io.qdot)
    except ValueError:
        return None, ctl.telemetry.effort[ctl.command_order]
    watchdog.note_joint_state(io.joint_state_time)
    stale = watchdog.wrench_stale(io.joint_state_time)
    if stale is not None and ctl.engaged:
        ctl.fault(stale)
    command = ctl.update(io.t, q, qdot, wrench_in)
    effort = np.empty(7)
    effort[ctl.command_order] = command
    return effort, command


def _sample(trace: Trace, t: float, phase: str, world: SimWorld, ctl: HybridController) -> None:
    tm = ctl.telemetry
    trace.t.append(t)
    trace.phase.append(phase)
    trace.desired_force.append(-float(tm.wrench_reference[2]))
    trace.contact_wrench.append(world.contact_wrench())
    trace.filtered_force_z.append(float(tm.wrench[2]))
    mis = world.misalignment_deg()
    trace.misalignment_deg.append(float("nan") if mis is None else float(mis))
    trace.quaternion_error.append(float(np.linalg.norm(tm.misalignment[1:])))
    trace.v_e.append(tm.v_e.copy())
    trace.v_d.append(tm.v_d.copy())
    trace.tool_position.append(tm.tool_position.copy())
    trace.effort.append(tm.effort.copy())
    trace.engaged.append(tm.engaged)
    trace.faulted.append(bool(tm.fault))
    trace.retracting.append(tm.retracting)
    trace.tank.append(tm.tank)
    trace.excess_work.append(tm.excess_work)


def _open_bag(bag_dir: Path, scenario: str, timeline: Timeline) -> BagWriter:
    writer = BagWriter(Path(bag_dir))
    write_run_metadata(writer, scenario, _timeline_dict(timeline), mode="headless")
    return writer


def _timeline_dict(timeline: Timeline) -> dict:
    import json

    return json.loads(timeline.to_json())


class _BagTopics:
    """The topics a ROS run records, filled from the in-process sim and controller."""

    def __init__(self, writer: BagWriter, joints: tuple[str, ...]) -> None:
        self.writer = writer
        self.clock = Clock()
        self.joint_state = JointStateBuffer(JOINT_NAMES)
        self.wrist_ft, self.contact = WrenchStamped(), WrenchStamped()
        self.wrist_ft.header.frame_id = self.contact.header.frame_id = SENSOR_FRAME
        self.normal = Vector3Stamped()
        self.normal.header.frame_id = TOOL_FRAME
        self.effort = Float64MultiArray()
        self.telemetry = TelemetryMessages(joints)
        self.sim_topics = [
            (topics.CLOCK, "rosgraph_msgs/msg/Clock"),
            (topics.WRIST_FT, "geometry_msgs/msg/WrenchStamped"),
            (topics.CONTACT_WRENCH, "geometry_msgs/msg/WrenchStamped"),
            (topics.SURFACE_NORMAL, "geometry_msgs/msg/Vector3Stamped"),
            (topics.JOINT_STATES, "sensor_msgs/msg/JointState"),
            (topics.EFFORT_COMMANDS, "std_msgs/msg/Float64MultiArray"),
        ]
        for topic, msg_type in self.sim_topics:
            writer.add_topic(topic, msg_type)
        for topic, cls in TELEMETRY_TYPES.items():
            writer.add_topic(topic, _type_name(cls))
        # what the user's side publishes in a ROS run (bringup.Runner)
        self.desired_force, self.desired_velocity = Float64(), TwistStamped()
        self.desired_velocity.header.frame_id = TOOL_FRAME
        writer.add_topic(topics.DESIRED_FORCE, "std_msgs/msg/Float64")
        writer.add_topic(topics.DESIRED_VELOCITY, "geometry_msgs/msg/TwistStamped")
        writer.add_topic(topics.RUN, "std_msgs/msg/String", QosProfileDescription(durability="transient_local"))
        self.decimation = 5  # like controller_node's default telemetry_decimation

    def write_run(self, scenario: str, timeline: Timeline) -> None:
        self.writer.write_msg(topics.RUN, String(data=run_announcement(scenario, timeline, 0.0)), 0)

    def write_commands(self, k: int, force: float | None, velocity: tuple[float, float]) -> None:
        ns = k * 1_000_000
        if force is not None:
            self.desired_force.data = float(force)
            self.writer.write_msg(topics.DESIRED_FORCE, self.desired_force, ns)
        fill_stamp(self.desired_velocity.header.stamp, ns)
        self.desired_velocity.twist.linear.x, self.desired_velocity.twist.linear.y = (float(v) for v in velocity)
        self.writer.write_msg(topics.DESIRED_VELOCITY, self.desired_velocity, ns)

    def write(self, k: int, world: SimWorld, q, qdot, applied, wrench, command, ctl: HybridController) -> None:
        ns = k * 1_000_000
        w = self.writer
        fill_stamp(self.clock.clock, ns)
        w.write_msg(topics.CLOCK, self.clock, ns)
        for msg in (self.wrist_ft, self.contact, self.normal, self.joint_state.msg):
            fill_stamp(msg.header.stamp, ns)
        w.write_msg(topics.WRIST_FT, fill_wrench(self.wrist_ft, wrench), ns)
        w.write_msg(topics.CONTACT_WRENCH, fill_wrench(self.contact, world.contact_wrench()), ns)
        normal = world.surface_normal()  # like sim_bridge_node: the zero vector out of contact
        w.write_msg(topics.SURFACE_NORMAL, fill_vector3(self.normal, np.zeros(3) if normal is None else normal), ns)
        w.write_msg(topics.JOINT_STATES, self.joint_state.fill(q, qdot, applied), ns)
        w.write_msg(topics.EFFORT_COMMANDS, fill_float64_array(self.effort, command), ns)
        if (k + 1) % self.decimation == 0:
            for topic, msg in self.telemetry.fill(ctl.telemetry, self.clock.clock, ctl.command_order):
                w.write_msg(topic, msg, ns)


def _type_name(cls: type) -> str:
    module = cls.__module__.split(".")[0]
    return f"{module}/msg/{cls.__name__}"
