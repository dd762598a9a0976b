"""``controller_node`` (node name ``phri_controller``): the thin ROS adapter around the core.

One control step per received ``/joint_states`` (the sim publishes ``/wrist_ft`` first, so the
matching wrench is already here), answered by exactly one ``/effort_commands`` message: in
the sim's lockstep mode the loop runs at the sim's 1 kHz and never falls behind. Telemetry
goes out every ``telemetry_decimation`` steps on standard, stamped types (topics.py).
Parameters are the fields of :class:`phri_controller.control.params.ControllerParams` (validated
there, once), seeded from the scenario's ``phri_controller`` section, overridable with ``-p``,
and changeable at run time (a bad value is refused with the reason; the old value stays).

Safety (docs/safety.md): every input is validated by the pure functions of
:mod:`phri_controller.control.safety` (the same ones the property-based tests exercise); an
:class:`~phri_controller.control.safety.InputWatchdog` judges ``/joint_states`` and ``/wrist_ft`` on sim
time and on the wall clock (checked in the main loop, so a frozen ``/clock`` is seen too) and
faults the core into its passive safe state; ``/diagnostics`` runs on the steady wall clock
(ERROR with the reason while a fault is latched or an input is stale) and is also published
at once when a fault is latched.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from phri_controller.control import safety

from phri_controller.description import topics
from phri_controller.control.controller import HybridController
from phri_controller.control.params import ControllerParams
from phri_controller.ros.messages import TELEMETRY_TYPES, TelemetryMessages
from phri_controller.description.robot import JOINT_NAMES, SENSOR_FRAME, TOOL_FRAME
from phri_controller.ros.messages import fill_float64_array, stamp_to_sec, twist_to_array, wrench_to_array
from phri_controller.ros.parameters import ParameterError
from phri_controller.ros.process import ThrottledLog, run_node
from phri_controller.description.scenario import load_scenario, tool_geometry

STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
ACCEPTED_VELOCITY_FRAMES = (TOOL_FRAME, "")  # "" is read as the tool frame (convenient for topic pub)
NODE_PARAMS = ("scenario", "telemetry_decimation", "diagnostics_period")


class ControllerApp:
    def __init__(self, context: Context) -> None:
        node = Node(topics.CONTROLLER_NODE, context=context)
        self.node = node
        self.log = ThrottledLog(node.get_logger(), period=2.0)
        scenario_name = node.declare_parameter(
            "scenario", "", ParameterDescriptor(description="scenario name or YAML path ('' = package defaults)")).value
        scenario = load_scenario(scenario_name) if scenario_name else None
        self.tool = tool_geometry(scenario) if scenario else tool_geometry({})
        params = self._declare_controller_params(scenario["phri_controller"] if scenario else {})
        self.decimation = int(node.declare_parameter(
            "telemetry_decimation", 5, ParameterDescriptor(description="publish telemetry every N control steps")).value)
        if self.decimation < 1:
            raise ParameterError("telemetry_decimation", f"must be >= 1, got {self.decimation}")
        self.ctl = HybridController(params, self.tool)
        self.reader = safety.JointStateValidator(JOINT_NAMES)  # the core works in the model's order
        self.watchdog = safety.InputWatchdog(params.input_timeout, params.input_wall_timeout)
        self.input_problem: str | None = None  # a stale input right now (not latched)
        self.use_sim_time = bool(node.get_parameter("use_sim_time").value)
        self.wrench = np.zeros(6)
        self.have_wrench = False
        self.steps = 0
        self.rejected: dict[str, int] = {}
        self._faults_published = 0
        period = float(node.declare_parameter(
            "diagnostics_period", 1.0, ParameterDescriptor(description="period of /diagnostics, s")).value)
        if not period > 0:
            raise ParameterError("diagnostics_period", f"must be > 0, got {period}")
        node.add_on_set_parameters_callback(self._on_set_parameters)

        self.pub_effort = node.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, STATE_QOS)
        self.effort_msg = Float64MultiArray()
        self._make_telemetry()
        node.create_subscription(WrenchStamped, topics.WRIST_FT, self._on_wrench, STATE_QOS)
        node.create_subscription(JointState, topics.JOINT_STATES, self._on_joint_state, STATE_QOS)
        node.create_subscription(Float64, topics.DESIRED_FORCE, self._on_desired_force, 10)
        node.create_subscription(TwistStamped, topics.DESIRED_VELOCITY, self._on_desired_velocity, 10)
        node.create_service(SetBool, topics.ENGAGE, self._on_engage)
        node.create_service(Trigger, topics.ZERO_FT, self._on_zero_ft)
        self.pub_diag = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        # on the steady wall clock: a frozen /clock must not silence the diagnostics
        node.create_timer(period, self._publish_diagnostics, clock=Clock(clock_type=ClockType.STEADY_TIME))
        node.get_logger().info(
            f"ready: attitude_law={params.attitude_law}, scenario={scenario_name or '(defaults)'}; "
            f"call {topics.ENGAGE} to start contact control")

    # ------------------------------------------------------------------ parameters
    def _declare_controller_params(self, overrides: dict[str, Any]) -> ControllerParams:
        defaults = ControllerParams.from_dict(overrides)  # the scenario's values, validated
        values = {}
        for f in dataclasses.fields(ControllerParams):
            default = getattr(defaults, f.name)
            if isinstance(default, tuple):
                default = list(default)
            param = self.node.declare_parameter(f.name, default, ParameterDescriptor(description=f.metadata["description"]))
            values[f.name] = param.value
        try:
            return ControllerParams.from_dict(values)
        except ValueError as err:
            raise ParameterError(str(err).split(":")[0], str(err)) from err

    def _on_set_parameters(self, params: list) -> SetParametersResult:
        for p in params:
            if p.name == "use_sim_time":
                self.use_sim_time = bool(p.value)
        changes = {p.name: p.value for p in params if p.name not in NODE_PARAMS and p.name != "use_sim_time"}
        if any(p.name in NODE_PARAMS for p in params):
            return SetParametersResult(successful=False, reason="scenario/telemetry_decimation/diagnostics_period are fixed at start")
        if not changes:
            return SetParametersResult(successful=True)
        if "joints" in changes:
            return SetParametersResult(successful=False, reason="joints is fixed at start")
        try:
            new = self.ctl.params.replace(**changes)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.ctl.set_params(new)
        self.watchdog.timeout, self.watchdog.wall_timeout = new.input_timeout, new.input_wall_timeout
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _reject(self, key: str, message: str) -> None:
        self.rejected[key] = self.rejected.get(key, 0) + 1
        self.log.warn(key, message)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        w = wrench_to_array(msg)
        problem = safety.wrench_rejection(w, msg.header.frame_id, SENSOR_FRAME)
        if problem is not None:
            self._reject(problem[0], f"rejected {topics.WRIST_FT}: {problem[1]}")
            return
        self.wrench[:] = w
        self.have_wrench = True
        self.watchdog.note_wrench(stamp_to_sec(msg.header.stamp), time.monotonic())

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q, qdot = self.reader.read(msg.name, msg.position, msg.velocity)
        except ValueError as err:
            self._reject("joint_state", f"rejected {topics.JOINT_STATES}: {err}")
            return
        t = stamp_to_sec(msg.header.stamp)
        wall = time.monotonic()
        self.watchdog.note_joint_state(t, wall)
        stale = self.watchdog.wrench_stale(t, wall)
        self.input_problem = stale
        if stale is not None and self.ctl.engaged:
            self.ctl.fault(stale)
        effort = self.ctl.update(t, q, qdot, self.wrench)
        fill_float64_array(self.effort_msg, effort)
        self.pub_effort.publish(self.effort_msg)
        self.steps += 1
        if self.steps % self.decimation == 0:
            self._publish_telemetry(msg.header.stamp)
        if self.ctl.fault_count != self._faults_published:
            self._on_new_fault()

    def _on_new_fault(self) -> None:
        self._faults_published = self.ctl.fault_count
        self.node.get_logger().error(f"fault: {self.ctl.telemetry.fault}; passive safe state until {topics.ENGAGE} true")
        self._publish_diagnostics()

    def _on_desired_force(self, msg: Float64) -> None:
        try:
            self.ctl.set_desired_force(msg.data)
        except ValueError as err:
            self._reject("desired_force", f"rejected {topics.DESIRED_FORCE}: {err}")

    def _on_desired_velocity(self, msg: TwistStamped) -> None:
        twist = twist_to_array(msg)
        problem = safety.desired_velocity_rejection(twist, msg.header.frame_id, ACCEPTED_VELOCITY_FRAMES,
                                                    self.ctl.params.max_tangential_speed)
        if problem is not None:
            self._reject(problem[0], f"rejected {topics.DESIRED_VELOCITY}: {problem[1]}")
            return
        try:
            self.ctl.set_desired_velocity(float(twist[0]), float(twist[1]))
        except ValueError as err:
            self._reject("desired_velocity", f"rejected {topics.DESIRED_VELOCITY}: {err}")

    def _check_inputs(self) -> str | None:
        """The joint-state watchdog, on sim time (/clock) and the wall clock; faults the core."""
        sim_now = self.node.get_clock().now().nanoseconds * 1e-9 if self.use_sim_time else None
        stale = self.watchdog.joint_state_stale(sim_now, time.monotonic())
        if stale is not None:
            self.input_problem = stale
            if self.ctl.engaged:
                self.ctl.fault(stale)
                self._on_new_fault()
        return stale

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if request.data and not self.have_wrench:
            response.success = False
            response.message = f"no {topics.WRIST_FT} received yet: cannot engage contact control"
            return response
        if request.data and self.ctl.telemetry.retracting:
            response.success = False
            response.message = "refused: retracting after max_contact_force was exceeded; engage once it has ended"
            return response
        if request.data:
            stale = self._check_inputs() or self.watchdog.wrench_stale(self.watchdog.joint_state_stamp, time.monotonic())
            if self.steps == 0 or stale:
                response.success = False
                response.message = f"cannot engage contact control: {stale or 'no ' + topics.JOINT_STATES + ' received yet'}"
                return response
        self.ctl.engage(request.data)
        response.success = True
        response.message = "contact control engaged" if request.data else "disengaged: passive hold"
        self.node.get_logger().info(response.message)
        return response

    def _on_zero_ft(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if self.ctl.telemetry.in_contact and self.ctl.engaged:
            response.success = False
            response.message = "refused: zero the F/T sensor out of contact (it would cancel the contact force)"
            return response
        self.ctl.zero_ft()
        response.success = True
        response.message = "F/T bias taken"
        return response

    # ------------------------------------------------------------------ outputs
    def _make_telemetry(self) -> None:
        self.telemetry_msgs = TelemetryMessages(self.ctl.params.joints)
        self.telemetry_pubs = [(self.node.create_publisher(TELEMETRY_TYPES[topic], topic, 10), msg)
                               for topic, msg in self.telemetry_msgs.items]

    def _publish_telemetry(self, stamp) -> None:
        self.telemetry_msgs.fill(self.ctl.telemetry, stamp, self.ctl.command_order)
        for publisher, msg in self.telemetry_pubs:
            publisher.publish(msg)

    def _publish_diagnostics(self) -> None:
        tm = self.ctl.telemetry
        status = DiagnosticStatus(name="phri_controller", hardware_id="phri_controller")
        status.level = DiagnosticStatus.OK
        if not self.have_wrench or self.steps == 0:
            status.level = DiagnosticStatus.WARN
            status.message = "waiting for /joint_states and /wrist_ft"
        else:
            state = "retracting" if tm.retracting else "engaged" if tm.engaged else "disengaged: passive hold"
            status.message = state + (", in contact" if tm.in_contact else "")
        if tm.fault:
            status.level = DiagnosticStatus.ERROR
            status.message = f"FAULT: {tm.fault}; " + status.message + f" (call {topics.ENGAGE} true to resume)"
        if self.input_problem:
            status.level = DiagnosticStatus.ERROR
            status.message += f"; {self.input_problem}"
        elif tm.tank_scale < 1.0 and tm.engaged:
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f"; energy tank low ({tm.tank:.3f} J): injected commands scaled by {tm.tank_scale:.2f}"
        if any(self.rejected.values()):
            status.level = max(status.level, DiagnosticStatus.WARN)
            status.message += f"; rejected inputs: {dict(self.rejected)}"
        pressing = -float(tm.wrench[2])
        status.values = [
            KeyValue(key="engaged", value=str(tm.engaged)),
            KeyValue(key="in_contact", value=str(tm.in_contact)),
            KeyValue(key="sim_time", value=f"{tm.t:.3f}"),
            KeyValue(key="control_steps", value=str(self.steps)),
            KeyValue(key="pressing_force", value=f"{pressing:.3f}"),
            KeyValue(key="desired_force", value=f"{-tm.wrench_reference[2]:.3f}"),
            KeyValue(key="attitude_law", value=self.ctl.params.attitude_law),
            KeyValue(key="fault", value=tm.fault),
            KeyValue(key="faults", value=str(self.ctl.fault_count)),
            KeyValue(key="input_problem", value=self.input_problem or ""),
            KeyValue(key="retracting", value=str(tm.retracting)),
            KeyValue(key="energy_tank", value=f"{tm.tank:.4f}"),
            KeyValue(key="energy_tank_scale", value=f"{tm.tank_scale:.3f}"),
            KeyValue(key="excess_work", value=f"{tm.excess_work:.4f}"),
        ] + [KeyValue(key=f"rejected_{k}", value=str(v)) for k, v in self.rejected.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [status]
        self.pub_diag.publish(msg)

    def loop_tick(self) -> float:
        """Runs after every dispatched callback and at least every ~50 ms: the joint-state watchdog."""
        if self._check_inputs() is None and self.input_problem and self.input_problem.startswith("/joint_states"):
            self.input_problem = None
        return min(0.05, 0.25 * self.ctl.params.input_wall_timeout)

    def close(self) -> None:
        self.node.destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if "--help" in argv or "-h" in argv:
        print(__doc__)
        print("usage: controller_node [--ros-args -p scenario:=NAME -p use_sim_time:=true -p PARAM:=VALUE ...]\n")
        print("parameters:")
        for f in dataclasses.fields(ControllerParams):
            print(f"  {f.name:22s} {f.metadata['description']} (default {getattr(ControllerParams(), f.name)})")
        return 0
    return run_node(ControllerApp, argv, program="controller_node")


if __name__ == "__main__":
    sys.exit(main())
