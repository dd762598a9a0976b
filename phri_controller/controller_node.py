"""``controller_node`` (node name ``phri_controller``): the thin ROS adapter around the core.

One control step per received ``/joint_states`` (the sim publishes ``/wrist_ft`` first, so the
matching wrench is already here), answered by exactly one ``/effort_commands`` message: in
the sim's lockstep mode the loop runs at the sim's 1 kHz and never falls behind. Telemetry
goes out every ``telemetry_decimation`` steps on standard, stamped types (topics.py).
Parameters are the fields of :class:`phri_controller.params.ControllerParams` (validated
there, once), seeded from the scenario's ``phri_controller`` section, overridable with ``-p``,
and changeable at run time (a bad value is refused with the reason; the old value stays).
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any, Sequence

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from phri_controller import topics
from phri_controller.core import HybridController
from phri_controller.params import ControllerParams
from phri_controller.messages import TELEMETRY_TYPES, TelemetryMessages
from phri_controller.robot_description import JOINT_NAMES, SENSOR_FRAME, TOOL_FRAME
from phri_controller.ros_common import (
    JointStateReader,
    ParameterError,
    ThrottledLog,
    fill_float64_array,
    run_node,
    stamp_to_sec,
    twist_to_array,
    wrench_to_array,
)
from phri_controller.scenario import load_scenario, tool_geometry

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
        self.reader = JointStateReader(JOINT_NAMES)  # the core works in the model's order
        self.wrench = np.zeros(6)
        self.have_wrench = False
        self.steps = 0
        self.rejected: dict[str, int] = {}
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
        node.create_timer(period, self._publish_diagnostics)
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
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ inputs
    def _reject(self, key: str, message: str) -> None:
        self.rejected[key] = self.rejected.get(key, 0) + 1
        self.log.warn(key, message)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        w = wrench_to_array(msg)
        if not np.all(np.isfinite(w)):
            self._reject("wrench_nonfinite", f"rejected {topics.WRIST_FT}: non-finite value in wrench {w.tolist()}")
            return
        if msg.header.frame_id != SENSOR_FRAME:
            self._reject("wrench_frame", f"rejected {topics.WRIST_FT}: frame_id '{msg.header.frame_id}', expected '{SENSOR_FRAME}'")
            return
        self.wrench[:] = w
        self.have_wrench = True

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q, qdot, _ = self.reader.read(msg)
        except ValueError as err:
            self._reject("joint_state", f"rejected {topics.JOINT_STATES}: {err}")
            return
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qdot))):
            self._reject("joint_state_nonfinite", f"rejected {topics.JOINT_STATES}: non-finite position or velocity")
            return
        t = stamp_to_sec(msg.header.stamp)
        effort = self.ctl.update(t, q, qdot, self.wrench)
        fill_float64_array(self.effort_msg, effort)
        self.pub_effort.publish(self.effort_msg)
        self.steps += 1
        if self.steps % self.decimation == 0:
            self._publish_telemetry(msg.header.stamp)

    def _on_desired_force(self, msg: Float64) -> None:
        try:
            self.ctl.set_desired_force(msg.data)
        except ValueError as err:
            self._reject("desired_force", f"rejected {topics.DESIRED_FORCE}: {err}")

    def _on_desired_velocity(self, msg: TwistStamped) -> None:
        twist = twist_to_array(msg)
        if msg.header.frame_id not in ACCEPTED_VELOCITY_FRAMES:
            self._reject("desired_velocity_frame", f"rejected {topics.DESIRED_VELOCITY}: frame_id '{msg.header.frame_id}', expected '{TOOL_FRAME}'")
            return
        if not np.all(np.isfinite(twist)):
            self._reject("desired_velocity", f"rejected {topics.DESIRED_VELOCITY}: non-finite value")
            return
        if np.any(twist[2:] != 0.0):
            self._reject("desired_velocity_axes", f"rejected {topics.DESIRED_VELOCITY}: linear.z and angular must be 0 "
                         "(the normal direction is force-controlled, the attitude follows the surface)")
            return
        try:
            self.ctl.set_desired_velocity(float(twist[0]), float(twist[1]))
        except ValueError as err:
            self._reject("desired_velocity", f"rejected {topics.DESIRED_VELOCITY}: {err}")

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if request.data and not self.have_wrench:
            response.success = False
            response.message = f"no {topics.WRIST_FT} received yet: cannot engage contact control"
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
            status.message = ("engaged" if tm.engaged else "disengaged: passive hold") + (", in contact" if tm.in_contact else "")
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
        ] + [KeyValue(key=f"rejected_{k}", value=str(v)) for k, v in self.rejected.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [status]
        self.pub_diag.publish(msg)

    def loop_tick(self) -> float:
        return 0.1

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
