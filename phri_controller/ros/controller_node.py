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
``controller_node`` (node name ``phri_controller``): the thin ROS adapter around the controller.

One control step per received ``/joint_states``, answered by one ``/effort_commands`` message,
with the newest wrench (the sim publishes ``/wrist_ft`` first). Only the newest state is
answered: when states queued up behind the one being handled (the process was descheduled, or
the sim stepped on its own while holding), the callback takes them and answers the newest one
alone (a rejected newest one gets no answer, as a lone one would), so a command never answers a
state that a newer one has replaced; in the sim's lockstep
a reply to each queued state would step the sim once per stale command and leave the loop that
many steps behind for good (a control delay of as many ms). The skipped states are counted on
``/diagnostics`` (``joint_states_superseded``). Telemetry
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

One commander: every ``graph_period`` s (and before engaging) the node reads the graph. Another
publisher on ``/effort_commands`` faults the controller to the passive safe state and refuses
``engage`` while it exists, naming it. Two publishers of the desired force or velocity sending
different values within 0.5 s is a WARN naming both; with ``command_sources`` set, messages on a
user topic are refused while a node not in the list publishes it.
"""

from __future__ import annotations

from dataclasses import dataclass
import sys
import time
from typing import Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from phri_controller.control.controller import HybridController
from phri_controller.control.faults import fault_text
from phri_controller.control.params import ControllerParams
from phri_controller.control.supervisor import InputSupervisor, Level, Status
from phri_controller.description import topics
from phri_controller.description.parameters import param, Parameters
from phri_controller.description.robot import (
    DEFAULT_ROBOT,
    load_robot,
    robot_problem,
    URDF_FROM_TOPIC,
)
from phri_controller.description.scenario import (
    controller_section,
    load_scenario,
    optional_scenario_problem,
)
from phri_controller.ros.loop_stats import LoopStats
from phri_controller.ros.telemetry import TELEMETRY_TYPES, TelemetryMessages
from phri_controller.ros_common.commanders import (
    other_publishers,
    publisher_nodes,
    SourceWatch,
)
from phri_controller.ros_common.messages import (
    fill_float64_array,
    stamp_to_sec,
    twist_to_array,
    wrench_to_array,
)
from phri_controller.ros_common.parameters import declare, on_set
from phri_controller.ros_common.process import run_node, take_queued, ThrottledLog
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

# /joint_states is read reliably: in lockstep each state is answered once, and a state lost
# before a best-effort reader has matched (at start-up) leaves a one-in-flight publisher waiting
# for its answer. /wrist_ft is read best effort: the loop only wants the newest wrench, and a
# reliable reader that lost one (a full shared-memory port while the process was descheduled)
# gets nothing newer until the writer repairs the gap, in order, from its deep history
# (topics.RECORDED_HISTORY, kept for the recorder), which can hold the wrench stale for long.
# The recorder reads everything reliably.
STATE_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)  # /joint_states
WRENCH_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)  # /wrist_ft
OUTPUT_QOS = QoSProfile(depth=topics.RECORDED_HISTORY, reliability=ReliabilityPolicy.RELIABLE)
MAX_TAKE = STATE_QOS.depth  # one callback takes at most the whole queue
LEVELS = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)


@dataclass(frozen=True)
class ControllerNodeParams(Parameters):
    """The node's own parameters (the control law's are :class:`ControllerParams`)."""

    robot: str = param(
        DEFAULT_ROBOT,
        'robot profile: a name (config/robots/NAME.yaml) or the path of a profile YAML file; its '
        'phri_controller section seeds the parameters, and a profile with urdf: topic takes the '
        'model from /robot_description',
        read_only=True,
        check=robot_problem,
    )
    scenario: str = param(
        '',
        'scenario name (config/scenarios/NAME.yaml) or YAML path whose phri_controller section '
        "seeds the parameters over the robot's ('' = none)",
        read_only=True,
        check=optional_scenario_problem,
    )
    telemetry_decimation: int = param(
        5, 'publish telemetry every N control steps', minimum=1, read_only=True
    )
    diagnostics_period: float = param(
        1.0, 'period of /diagnostics on the steady wall clock, s', positive=True, read_only=True
    )
    graph_period: float = param(
        0.1,
        'period of the check for other publishers of /effort_commands and of the user command '
        'topics, on the steady wall clock, s',
        positive=True,
        maximum=1.0,
        read_only=True,
    )
    command_sources: tuple[str, ...] = param(
        (),
        'nodes whose desired force and velocity are taken (bare names or /namespace/name; '
        '[] = any); while another node publishes one of those topics, its messages are refused',
        read_only=True,
        kind='str[]',
    )


class ControllerApp:
    """The ``controller_node`` process: its node, parameters, controller, topics and services."""

    def __init__(self, context: Context) -> None:
        node = Node(topics.CONTROLLER_NODE, context=context)
        self.node = node
        self.log = ThrottledLog(node.get_logger(), period=2.0)
        self.node_params = declare(node, ControllerNodeParams)
        self.robot = load_robot(self.node_params.robot)
        scenario = load_scenario(self.node_params.scenario) if self.node_params.scenario else None
        params = declare(node, ControllerParams, controller_section(scenario, self.robot))
        self.decimation = self.node_params.telemetry_decimation
        self.ctl: HybridController | None = None
        self.sup: InputSupervisor | None = None
        self.use_sim_time = bool(node.get_parameter('use_sim_time').value)
        self._faults_published = 0
        self.loop_stats = LoopStats()  # answered states and latency, on /diagnostics (bench)
        on_set(node, [(self._current_params, self._set_params)], extra=self._on_other_parameter)
        self._params = params
        if self.robot.urdf == URDF_FROM_TOPIC:
            latched = QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            )
            node.create_subscription(
                String, topics.ROBOT_DESCRIPTION, self._on_robot_description, latched
            )
        else:
            self._build(None)

        self.pub_effort = node.create_publisher(
            Float64MultiArray, topics.EFFORT_COMMANDS, OUTPUT_QOS
        )
        self.effort_msg = Float64MultiArray()
        self.telemetry_msgs = TelemetryMessages(
            params.command_joints(self.robot.joints), self.robot.base_frame
        )
        self.telemetry_pubs = [
            (node.create_publisher(TELEMETRY_TYPES[topic], topic, OUTPUT_QOS), msg)
            for topic, msg in self.telemetry_msgs.items
        ]
        self.sub_wrench = node.create_subscription(
            WrenchStamped, topics.WRIST_FT, self._on_wrench, WRENCH_QOS
        )
        self.sub_joint_states = node.create_subscription(
            JointState, topics.JOINT_STATES, self._on_joint_state, STATE_QOS
        )
        sources = self.node_params.command_sources
        self.user_watch = {
            topics.DESIRED_FORCE: SourceWatch(topics.DESIRED_FORCE, sources),
            topics.DESIRED_VELOCITY: SourceWatch(topics.DESIRED_VELOCITY, sources),
        }
        node.create_subscription(Float64, topics.DESIRED_FORCE, self._on_desired_force, 10)
        node.create_subscription(
            TwistStamped, topics.DESIRED_VELOCITY, self._on_desired_velocity, 10
        )
        node.create_service(SetBool, topics.ENGAGE, self._on_engage)
        node.create_service(Trigger, topics.ZERO_FT, self._on_zero_ft)
        node.create_service(Trigger, topics.PAYLOAD_SAMPLE, self._on_payload_sample)
        node.create_service(Trigger, topics.PAYLOAD_IDENTIFY, self._on_payload_identify)
        self.pub_diag = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        node.create_timer(
            self.node_params.graph_period,
            self._check_graph,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        # on the steady wall clock: a frozen /clock must not silence the diagnostics
        node.create_timer(
            self.node_params.diagnostics_period,
            self._publish_diagnostics,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        node.get_logger().info(
            f'ready: robot={self.robot.name}, attitude_law={params.attitude_law}, '
            f'scenario={self.node_params.scenario or "(none)"}; '
            + (
                f'waiting for {topics.ROBOT_DESCRIPTION}'
                if self.sup is None
                else f'call {topics.ENGAGE} to start contact control'
            )
        )

    def _build(self, urdf_text: str | None) -> None:
        """Make the controller (from the profile's URDF file, or the robot description's text)."""
        self.ctl = HybridController(self._params, self.robot, urdf_text=urdf_text)
        self.sup = InputSupervisor(self.ctl, on_reject=self.log.warn)

    def _on_robot_description(self, msg: String) -> None:
        if self.sup is not None:
            return  # the model is made once; a new description needs a restart
        try:
            self._build(msg.data)
        except ValueError as err:
            self.log.error(
                'robot_description', f'cannot control the {topics.ROBOT_DESCRIPTION} robot: {err}'
            )
            return
        self.node.get_logger().info(
            f'model from {topics.ROBOT_DESCRIPTION}: {self.ctl.model.n} joints; '
            f'call {topics.ENGAGE} to start contact control'
        )

    # ------------------------------------------------------------------ parameters
    def _current_params(self) -> ControllerParams:
        return self._params

    def _set_params(self, params: ControllerParams) -> None:
        """Adopt runtime changes (ParamValueError, changing nothing, if they misfit the robot)."""
        if self.sup is not None:
            self.sup.set_params(params)
        self._params = params

    def _on_other_parameter(self, p: Parameter) -> str | None:
        if p.name == 'use_sim_time':
            self.use_sim_time = bool(p.value)
        return None

    # ------------------------------------------------------------------ inputs
    def _sim_now(self) -> float | None:
        return self.node.get_clock().now().nanoseconds * 1e-9 if self.use_sim_time else None

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if self.sup is None:
            return  # no model yet
        for m in (msg, *take_queued(self.sub_wrench, MAX_TAKE)):  # the newest one stays
            self._take_wrench(m)

    def _take_wrench(self, msg: WrenchStamped) -> None:
        assert self.sup is not None
        self.sup.on_wrench(
            wrench_to_array(msg),
            msg.header.frame_id,
            stamp_to_sec(msg.header.stamp),
            time.monotonic(),
        )

    def _on_joint_state(self, msg: JointState) -> None:
        start = time.perf_counter()
        if self.sup is None:
            self.loop_stats.note(False, 0.0)
            return  # no model yet: nothing to answer with
        for w in take_queued(self.sub_wrench, MAX_TAKE):  # a wrench queued behind this state
            self._take_wrench(w)
        # the states queued behind this one are newer: the supervisor answers the newest
        queue = [msg, *take_queued(self.sub_joint_states, MAX_TAKE)]
        effort, answered, superseded = self.sup.on_joint_states(
            [(m.name, m.position, m.velocity, stamp_to_sec(m.header.stamp)) for m in queue],
            time.monotonic(),
        )
        if effort is None:
            self.loop_stats.note(False, 0.0, len(queue), superseded)
            return
        fill_float64_array(self.effort_msg, effort)
        self.pub_effort.publish(self.effort_msg)
        self.loop_stats.note(True, time.perf_counter() - start, len(queue), superseded)
        if self.sup.steps % self.decimation == 0:
            self._publish_telemetry(queue[answered].header.stamp)
        self._report_new_fault()

    def _report_new_fault(self) -> None:
        if self.ctl is None or self.ctl.fault_count == self._faults_published:
            return
        self._faults_published = self.ctl.fault_count
        self.node.get_logger().error(
            f'fault: {fault_text(self.ctl.telemetry.fault)}; passive safe state until '
            f'{topics.ENGAGE} true'
        )
        self._publish_diagnostics()

    # ------------------------------------------------------------------ one commander
    def _check_graph(self) -> None:
        """Read who else publishes our command topic and the user topics (every graph_period)."""
        for topic, watch in self.user_watch.items():
            watch.on_graph(publisher_nodes(self.node, topic))
        if self.sup is None:
            return
        was = self.sup.other_commanders
        self.sup.on_command_publishers(other_publishers(self.node, topics.EFFORT_COMMANDS))
        if self.sup.other_commanders != was:
            if self.sup.other_commanders:
                self.node.get_logger().error(self.sup.sharing())
            else:
                self.node.get_logger().info(
                    f'{topics.EFFORT_COMMANDS} has no other publisher any more; call '
                    f'{topics.ENGAGE} true to resume contact control'
                )
            self._report_new_fault()
            self._publish_diagnostics()

    def _user_input_refused(self, topic: str) -> bool:
        refusal = self.user_watch[topic].refusal()
        if refusal is None:
            return False
        if self.sup is not None:
            self.sup.reject(topic.rsplit('/', 1)[-1], f'rejected {topic}: {refusal}')
        return True

    def _note_user_value(self, topic: str, value: Sequence[float]) -> None:
        warning = self.user_watch[topic].on_value(value, time.monotonic())
        if warning:
            self.log.warn('ambiguous' + topic, warning)

    def _on_desired_force(self, msg: Float64) -> None:
        if self.sup is None or self._user_input_refused(topics.DESIRED_FORCE):
            return
        if self.sup.on_desired_force(msg.data):
            self._note_user_value(topics.DESIRED_FORCE, (msg.data,))

    def _on_desired_velocity(self, msg: TwistStamped) -> None:
        if self.sup is None or self._user_input_refused(topics.DESIRED_VELOCITY):
            return
        twist = twist_to_array(msg)
        stamp = stamp_to_sec(msg.header.stamp)  # a near-future stamp: takes effect then
        if self.sup.on_desired_velocity(twist, msg.header.frame_id, stamp):
            self._note_user_value(topics.DESIRED_VELOCITY, twist[:2])

    def _on_engage(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if self.sup is None:
            response.success = False
            response.message = f'no robot model yet: waiting for {topics.ROBOT_DESCRIPTION}'
            return response
        if request.data:
            self._check_graph()  # now, not at the next graph_period
        response.success, response.message = self.sup.engage(
            bool(request.data), self._sim_now(), time.monotonic()
        )
        self._report_new_fault()  # a stale input found while checking faults the controller
        if response.success:  # (rclpy's logger refuses one call site with two severities)
            self.node.get_logger().info(response.message)
        else:
            self.node.get_logger().warning(response.message)
        return response

    def _no_model(self, response: Trigger.Response) -> bool:
        """Refuse a Trigger service while there is no robot model yet (True if refused)."""
        if self.sup is not None:
            return False
        response.success = False
        response.message = f'no robot model yet: waiting for {topics.ROBOT_DESCRIPTION}'
        return True

    def _on_zero_ft(
        self, _request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        if not self._no_model(response):
            response.success, response.message = self.sup.zero_ft()
        return response

    def _on_payload_sample(
        self, _request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        if not self._no_model(response):
            response.success, response.message = self.sup.payload_sample()
        return response

    def _on_payload_identify(
        self, _request: Trigger.Request, response: Trigger.Response
    ) -> Trigger.Response:
        if self._no_model(response):
            return response
        response.success, response.message = self.sup.payload_identify()
        if response.success:  # the adopted values become the node's parameters too
            adopted = self.ctl.params
            results = self.node.set_parameters(
                [
                    Parameter('payload_compensation', value=True),
                    Parameter('payload_mass', value=float(adopted.payload_mass)),
                    Parameter('payload_com', value=[float(c) for c in adopted.payload_com]),
                ]
            )
            failed = [r.reason for r in results if not r.successful]
            if failed:
                response.message += f' (parameters not updated: {"; ".join(failed)})'
            self.node.get_logger().info(response.message)
        else:
            self.node.get_logger().warning(response.message)
        return response

    # ------------------------------------------------------------------ outputs
    def _publish_telemetry(self, stamp: Time) -> None:
        self.telemetry_msgs.fill(self.ctl.telemetry, stamp, self.ctl.command_order)
        for publisher, msg in self.telemetry_pubs:
            publisher.publish(msg)

    def _publish_diagnostics(self) -> None:
        if self.sup is None:
            status = Status(
                Level.WARN, f'waiting for {topics.ROBOT_DESCRIPTION} (robot {self.robot.name})', ()
            )
        else:
            status = self.sup.status()
        ambiguous = [w.warning for w in self.user_watch.values() if w.warning]
        if ambiguous:
            status = Status(
                max(status.level, Level.WARN),
                '; '.join([status.message, *ambiguous]),
                status.values + (('ambiguous_commands', '; '.join(ambiguous)),),
            )
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [
            DiagnosticStatus(
                level=LEVELS[status.level],
                name=topics.CONTROLLER_NODE,
                hardware_id=topics.CONTROLLER_NODE,
                message=status.message,
                values=[
                    KeyValue(key=k, value=v)
                    for k, v in (*status.values, *self.loop_stats.values())
                ],
            )
        ]
        self.pub_diag.publish(msg)

    def loop_tick(self) -> float:
        """
        Run the joint-state watchdog.

        Called after every dispatched callback and at least every ~50 ms.
        """
        if self.sup is not None:
            self.sup.check_inputs(self._sim_now(), time.monotonic())
            self._report_new_fault()
        return min(0.05, 0.25 * self._params.input_wall_timeout)

    def close(self) -> None:
        self.node.destroy_node()


def main(args: Sequence[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    if '--help' in argv or '-h' in argv:
        print(__doc__.strip())
        print(
            'usage: controller_node [--ros-args -p scenario:=NAME -p use_sim_time:=true -p '
            'PARAM:=VALUE ...]\n'
        )
        print('parameters of the node:')
        print(ControllerNodeParams.help_text())
        print('parameters of the control law (changeable at run time unless read-only):')
        print(ControllerParams.help_text())
        return 0
    return run_node(ControllerApp, argv, program='controller_node')


if __name__ == '__main__':
    sys.exit(main())
