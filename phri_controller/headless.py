"""A whole scenario in one process, without a ROS graph: SimWorld and HybridController in
lockstep at 1 kHz, the scenario's command timeline, and (optionally) a bag with the same
topics a ROS run records, so one analysis serves both.

Deterministic: same scenario and seed give the same trajectory and the same bag bytes.
Used by the closed-loop tests, by benchmarks and by ``phri run --headless``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from phri_controller import topics
from phri_controller.bag import BagWriter, write_run_metadata
from phri_controller.core import HybridController
from phri_controller.messages import TELEMETRY_TYPES, TelemetryMessages
from phri_controller.params import ControllerParams
from phri_controller.robot_description import JOINT_NAMES, SENSOR_FRAME, TOOL_FRAME
from phri_controller.ros_common import JointStateBuffer, fill_float64_array, fill_stamp, fill_vector3, fill_wrench
from phri_controller.scenario import load_scenario, tool_geometry
from phri_controller.timeline import Timeline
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

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in self.__dict__.items()}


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
) -> HeadlessResult:
    """Run ``scenario`` for its timeline's duration (or ``duration`` s of sim time)."""
    sc = load_scenario(scenario)
    tool = tool_geometry(sc)
    world = SimWorld(SimConfig.from_dict(sc["sim_bridge"]), tool, seed=seed)
    params = ControllerParams.from_dict({**sc["phri_controller"], **(controller_overrides or {})})
    ctl = HybridController(params, tool)
    timeline = Timeline.from_dict(sc["runner"])
    end = timeline.duration if duration is None else duration
    writer = _open_bag(bag_dir, sc["name"], timeline) if bag_dir is not None else None
    recorder = _BagTopics(writer, params.joints) if writer is not None else None
    trace = Trace()
    last_velocity_sent = -math.inf
    segment = None
    steps = int(round(end / world.dt))
    started = time.perf_counter()
    try:
        for k in range(steps + 1):
            t = k * world.dt
            # the user's commands (what `phri demo` publishes over ROS)
            current = timeline.at(t)
            if current is not segment:
                segment = current
                ctl.set_desired_force(current.force)
                ctl.set_desired_velocity(*current.velocity)
                last_velocity_sent = t
            elif t - last_velocity_sent >= VELOCITY_REFRESH - 1e-9:
                ctl.set_desired_velocity(*current.velocity)
                last_velocity_sent = t
            if timeline.zero_ft_at is not None and abs(t - timeline.zero_ft_at) < world.dt / 2:
                ctl.zero_ft()
            if abs(t - timeline.engage_at) < world.dt / 2:
                ctl.engage(True)

            q, qdot, applied = world.joint_state()
            wrench = world.measured_wrench()
            command = ctl.update(t, q, qdot, wrench)
            effort = np.empty(7)
            effort[ctl.command_order] = command  # back to model order for the sim
            if recorder is not None:
                recorder.write(k, world, q, qdot, applied, wrench, command, ctl)
            if k % sample_every == 0:
                _sample(trace, t, current.phase, world, ctl)
            if progress is not None and k % 1000 == 0:
                progress(t, ctl, world)
            if k < steps:
                world.step(effort)
    finally:
        if writer is not None:
            writer.close()
        world.close()
    return HeadlessResult(sc["name"], end, time.perf_counter() - started, trace, writer.directory if writer else None)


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
        self.decimation = 5  # like controller_node's default telemetry_decimation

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
