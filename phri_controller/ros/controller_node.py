"""``controller_node`` (node name ``phri_controller``): the thin ROS adapter around the controller.

One control step per received ``/joint_states`` (the sim publishes ``/wrist_ft`` first, so the
matching wrench is already here), answered by exactly one ``/effort_commands`` message: in
the sim's lockstep mode the loop runs at the sim's 1 kHz and never falls behind. Telemetry
goes out every ``telemetry_decimation`` steps on standard, stamped types (topics.py).
Parameters are the fields of :class:`phri_controller.control.params.ControllerParams` (validated
there, once), seeded from the scenario's ``phri_controller`` section, overridable with ``-p``,
and changeable at run time (a bad value is refused with the reason; the old value stays).

Everything between the messages and the control law (validation, the watchdog on sim time and
the wall clock, fault latching, engage refusals, the diagnostic status) is the
:class:`~phri_controller.control.supervisor.InputSupervisor`, the same object the headless runner
and the fault-injection suite use; this node only converts messages and calls it. The joint-state
watchdog runs in the main loop, so a frozen ``/clock`` is seen too; ``/diagnostics`` runs on the
steady wall clock and is also published at once when a fault is latched (docs/safety.md).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from typing import Any, Sequence

from builtin_interfaces.msg import Time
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

from phri_controller.control.controller import HybridController
from phri_controller.control.params import ControllerParams
from phri_controller.control.supervisor import InputSupervisor
from phri_controller.description import topics
from phri_controller.description.scenario import load_scenario, tool_geometry
from phri_controller.ros.messages import (TELEMETRY_TYPES, TelemetryMessages, fill_float64_array, stamp_to_sec,
                                          twist_to_array, wrench_to_array)
from phri_controller.ros.parameters import ParameterError
from phri_controller.ros.process import ThrottledLog, run_node

STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
NODE_PARAMS = ("scenario", "telemetry_decimation", "diagnostics_period")
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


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
        self.sup = InputSupervisor(self.ctl, on_reject=self.log.warn)
        self.use_sim_time = bool(node.get_parameter("use_sim_time").value)
        self._faults_published = 0
        period = float(node.declare_parameter(
            "diagnostics_period", 1.0, ParameterDescriptor(description="period of /diagnostics, s")).value)
        if not period > 0:
            raise ParameterError("diagnostics_period", f"must be > 0, got {period}")
        node.add_on_set_parameters_callback(self._on_set_parameters)

        self.pub_effort = node.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, STATE_QOS)
        self.effort_msg = Float64MultiArray()
        self.telemetry_msgs = TelemetryMessages(params.joints)
        self.telemetry_pubs = [(node.create_publisher(TELEMETRY_TYPES[topic], topic, 10), msg)
                               for topic, msg in self.telemetry_msgs.items]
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
        self.sup.set_params(new)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _sim_now(self) -> float | None:
        return self.node.get_clock().now().nanoseconds * 1e-9 if self.use_sim_time else None

    def _on_wrench(self, msg: WrenchStamped) -> None:
        self.sup.on_wrench(wrench_to_array(msg), msg.header.frame_id, stamp_to_sec(msg.header.stamp), time.monotonic())

    def _on_joint_state(self, msg: JointState) -> None:
        effort = self.sup.on_joint_state(msg.name, msg.position, msg.velocity, stamp_to_sec(msg.header.stamp),
                                         time.monotonic())
        if effort is None:
            return
        fill_float64_array(self.effort_msg, effort)
        self.pub_effort.publish(self.effort_msg)
        if self.sup.steps % self.decimation == 0:
            self._publish_telemetry(msg.header.stamp)
        self._report_new_fault()

    def _report_new_fault(self) -> None:
        if self.ctl.fault_count == self._faults_published:
            return
        self._faults_published = self.ctl.fault_count
        self.node.get_logger().error(f"fault: {self.ctl.telemetry.fault}; passive safe state until {topics.ENGAGE} true")
        self._publish_diagnostics()

    def _on_desired_force(self, msg: Float64) -> None:
        self.sup.on_desired_force(msg.data)

    def _on_desired_velocity(self, msg: TwistStamped) -> None:
        self.sup.on_desired_velocity(twist_to_array(msg), msg.header.frame_id)

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = self.sup.engage(bool(request.data), self._sim_now(), time.monotonic())
        self._report_new_fault()  # a stale input found while checking faults the controller
        (self.node.get_logger().info if response.success else self.node.get_logger().warning)(response.message)
        return response

    def _on_zero_ft(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.sup.zero_ft()
        return response

    # ------------------------------------------------------------------ outputs
    def _publish_telemetry(self, stamp: Time) -> None:
        self.telemetry_msgs.fill(self.ctl.telemetry, stamp, self.ctl.command_order)
        for publisher, msg in self.telemetry_pubs:
            publisher.publish(msg)

    def _publish_diagnostics(self) -> None:
        status = self.sup.status()
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [DiagnosticStatus(
            level=LEVELS[status.level], name=topics.CONTROLLER_NODE, hardware_id=topics.CONTROLLER_NODE,
            message=status.message, values=[KeyValue(key=k, value=v) for k, v in status.values])]
        self.pub_diag.publish(msg)

    def loop_tick(self) -> float:
        """Runs after every dispatched callback and at least every ~50 ms: the joint-state watchdog."""
        self.sup.check_inputs(self._sim_now(), time.monotonic())
        self._report_new_fault()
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
