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
``phri demo``: a full ROS run of a scenario, as a launch file would start it.

Starts ``recorder_node``, ``controller_node`` and ``sim_bridge_node`` as separate processes
(:func:`phri_controller.description.graph.sim_graph`, the graph ``launch/sim.launch.py``
starts on a real ROS install), then plays the
scenario's command timeline as a user would: it publishes ``~/desired_force`` and
``~/desired_velocity`` (re-sent at 10 Hz, so the controller's deadman stays satisfied) and
calls ``~/zero_ft`` / ``~/engage``. Progress (sim time, live force error) is printed while it
runs. At the end everything is stopped with SIGINT (the recorder finalizes the bag), and the
report is written beside the bag.

The timeline starts when the whole graph is up: its t = 0 is the sim time at that moment,
published (transient local) on ``phri/run`` (``/phri/run`` without a namespace) as JSON
``{scenario, timeline, time_offset}`` and thus recorded in the bag, where the report reads it.
``run_ros(namespace=...)`` puts every node of the run (and the runner) into one namespace with
its own clock (topics.namespace_arguments).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any, Sequence

from phri_controller.apps.lifecycle import LifecycleClient
from phri_controller.control.params import ControllerParams
from phri_controller.description import topics
from phri_controller.description.graph import (
    DEFAULT_SCENARIO,
    namespace_of,
    RECORDED_TOPICS,
    run_directory,
    sim_graph,
)
from phri_controller.description.robot import (
    DEFAULT_ROBOT,
    load_robot,
    robot_names,
    RobotProfile,
    TOOL_FRAME,
)
from phri_controller.description.scenario import (
    controller_section,
    load_scenario,
    scenario_names,
)
from phri_controller.description.timeline import (
    run_announcement,
    Timeline,
    TimelinePlayer,
)
from phri_controller.ros_common.environment import adopt_ros_environment, ros_environment

STARTUP_TIMEOUT = 60.0  # s of wall time for the graph to come up
STOP_TIMEOUT = 20.0  # s of wall time for a node to finish after SIGINT
RECORDER_SETTLE = 0.1  # s of sim time between the recorder's subscriptions appearing and t = 0
# s of sim time a refused engage is retried for, as a user would: the controller can be a few
# states behind /clock for a moment (its inputs then read as stale) on a loaded machine
ENGAGE_RETRY = 1.0


def command_lead(params: ControllerParams) -> float:
    """
    Return how far ahead of its knot the timeline's velocity is sent, s of sim time.

    Half the controller's ``input_timeout``, the most a stamp may lead (``desired_velocity``
    in docs/architecture.md): the other half covers the controller being a control step or
    two behind the runner's /clock. The message arrives within the lead on a loaded machine
    (a few ms of sim time in lockstep), so the controller applies it at the knot's sim time.
    """
    return 0.5 * params.input_timeout


def node_command(module: str, ros_args: Sequence[str]) -> list[str]:
    """Return the command line of one of the package's nodes, run with this interpreter."""
    return [sys.executable, '-m', module, '--ros-args', *ros_args]


def graph_commands(
    scenario: str,
    bag: Path,
    *,
    robot: str = DEFAULT_ROBOT,
    realtime: bool = False,
    namespace: str = '',
    params_file: str = '',
    autostart: bool = False,
) -> dict[str, list[str]]:
    """
    Return what `phri demo` starts, in start order: :func:`.graph.sim_graph`'s nodes.

    The controller waits for its lifecycle transitions (``autostart`` false), which the runner
    drives (:meth:`Runner.bring_up`); the launch files start the same graph with autostart.
    """
    nodes = sim_graph(
        scenario,
        robot,
        bag,
        namespace=namespace,
        params_file=params_file,
        lockstep=not realtime,
        autostart=autostart,
    )
    return {role: spec.command(sys.executable) for role, spec in nodes.items()}


class Graph:
    """The node processes of one run; stopped in reverse start order with SIGINT."""

    def __init__(self, commands: dict[str, list[str]], env: dict[str, str], log_dir: Path) -> None:
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Any] = {}
        log_dir.mkdir(parents=True, exist_ok=True)
        for name, cmd in commands.items():
            self.logs[name] = open(log_dir / f'{name}.log', 'w')
            self.procs[name] = subprocess.Popen(
                cmd,
                env=env,
                stdout=self.logs[name],
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        self.log_dir = log_dir

    def check_alive(self) -> None:
        for name, proc in self.procs.items():
            code = proc.poll()
            if code is not None:
                tail = (self.log_dir / f'{name}.log').read_text()[-2000:]
                raise RuntimeError(f'{name} exited early with code {code}; its log ends:\n{tail}')

    def cpu_seconds(self) -> dict[str, float]:
        """User + system CPU time of each running node so far (Linux /proc; empty elsewhere)."""
        out: dict[str, float] = {}
        ticks = os.sysconf('SC_CLK_TCK') if hasattr(os, 'sysconf') else 100
        for name, proc in self.procs.items():
            try:
                fields = Path(f'/proc/{proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / ticks
            except (OSError, IndexError, ValueError):
                pass
        return out

    def stop(self) -> dict[str, int]:
        """Stop every process, in reverse start order (the sim first, the recorder last)."""
        codes: dict[str, int] = {}
        for name, proc in reversed(self.procs.items()):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=STOP_TIMEOUT)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            codes[name] = proc.returncode
        for f in self.logs.values():
            f.close()
        return codes


class Runner:
    """The user's side of the run: an rclpy node on sim time that plays the timeline."""

    def __init__(
        self,
        env: dict[str, str],
        scenario: str,
        timeline: Timeline,
        force_ramp_rate: float | None = None,
        robot: RobotProfile | None = None,
        approach_force: float | None = None,
        namespace: str = '',
        command_lead: float = 0.0,
    ) -> None:
        adopt_ros_environment(env)
        from geometry_msgs.msg import TwistStamped, WrenchStamped
        from phri_controller.ros_common.messages import fill_stamp, stamp_to_sec
        from phri_controller.ros_common.process import init_context, SpinLoop
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64, String
        from std_srvs.srv import SetBool, Trigger

        self._rclpy = rclpy
        self._stamp_to_sec = stamp_to_sec
        self._fill_stamp = fill_stamp
        self.context = init_context([])
        self.node = rclpy.create_node(
            'phri_runner',
            context=self.context,
            # the graph's namespace and the pair's clock (graph.sim_graph)
            cli_args=['--ros-args', *topics.namespace_arguments(namespace or '/')],
            parameter_overrides=[Parameter('use_sim_time', Parameter.Type.BOOL, True)],
        )
        self.loop = SpinLoop(self.context, max_wait=0.05)
        self.loop.add_node(self.node)
        self.scenario, self.timeline = scenario, timeline
        self.command_lead = command_lead  # s a velocity knot is sent ahead, stamped for the knot
        # announced on phri/run for the report
        self.force_ramp_rate, self.robot = force_ramp_rate, robot
        self.approach_force = approach_force
        self.sim_time: float | None = None
        self.wrench_z: float | None = None
        self.reference_z: float | None = None
        n = self.node
        n.create_subscription(Clock, topics.CLOCK, self._on_clock, 10)
        # the controller's own names, reached from this node of the same namespace
        ctl = topics.of_node
        n.create_subscription(WrenchStamped, ctl(topics.WRENCH_FILTERED), self._on_wrench, 10)
        n.create_subscription(WrenchStamped, ctl(topics.WRENCH_REFERENCE), self._on_reference, 10)
        self.pub_force = n.create_publisher(Float64, ctl(topics.DESIRED_FORCE), 10)
        self.pub_velocity = n.create_publisher(TwistStamped, ctl(topics.DESIRED_VELOCITY), 10)
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        self.pub_run = n.create_publisher(String, topics.RUN, latched)
        self.engage_client = n.create_client(SetBool, ctl(topics.ENGAGE))
        self.engage_request = SetBool.Request(data=True)
        self.zero_client = n.create_client(Trigger, ctl(topics.ZERO_FT))
        self.lifecycle = LifecycleClient(n, self.loop, topics.resolve('~', namespace or '/'))
        self._msgs = (Float64, TwistStamped, String, SetBool, Trigger)

    def _on_clock(self, msg) -> None:
        self.sim_time = self._stamp_to_sec(msg.clock)

    def _on_wrench(self, msg) -> None:
        self.wrench_z = msg.wrench.force.z

    def _on_reference(self, msg) -> None:
        self.reference_z = msg.wrench.force.z

    def wait(self, predicate, timeout: float, what: str, graph: Graph | None = None) -> None:
        """
        Spin until ``predicate()``.

        TimeoutError after ``timeout`` s, RuntimeError if a node died.
        """

        def ready() -> bool:
            if graph is not None:
                graph.check_alive()
            return bool(predicate())

        if not self.loop.spin_until(ready, timeout):
            raise TimeoutError(f'timed out after {timeout:.0f} s waiting for {what}')

    def call(self, client, request, timeout: float = 10.0):
        future = client.call_async(request)
        self.wait(future.done, timeout, f'the {client.srv_name} service')
        return future.result()

    def engage(self) -> None:
        """
        Engage contact control; a refusal is retried for ENGAGE_RETRY s of sim time.

        RuntimeError with the controller's last refusal after that (another commander, say).
        """
        start = float(self.sim_time)
        while True:
            result = self.call(self.engage_client, self.engage_request)
            if result.success:
                return
            if float(self.sim_time) - start >= ENGAGE_RETRY:
                raise RuntimeError(f'engage refused: {result.message}')
            now = float(self.sim_time)
            self.wait(
                lambda: float(self.sim_time) - now >= 0.01, STARTUP_TIMEOUT, 'sim time to run'
            )

    def recorder_subscribed(self) -> bool:
        """
        Return whether the recorder has subscribed to every topic.

        The recorder subscribes a topic only once it has seen its publisher (it needs the type).
        """
        return all(
            any(
                info.node_name == 'recorder'
                for info in self.node.get_subscriptions_info_by_topic(topic)
            )
            for topic in RECORDED_TOPICS  # resolved in this node's namespace, as the recorder's
        )

    def bring_up(self, graph: Graph) -> None:
        """
        Configure and activate the controller (started with ``autostart:=false``).

        RuntimeError with the controller's reason if a transition fails.
        """
        for transition in ('configure', 'activate'):
            graph.check_alive()
            ok, reason = self.lifecycle.change(transition, STARTUP_TIMEOUT)
            if not ok:
                raise RuntimeError(f'the controller refused {transition}: {reason}')

    def wait_ready(self, graph: Graph) -> None:
        self.bring_up(graph)
        self.wait(
            lambda: self.engage_client.service_is_ready(),
            STARTUP_TIMEOUT,
            self.engage_client.srv_name,
            graph,
        )
        self.wait(
            lambda: self.sim_time is not None and self.wrench_z is not None,
            STARTUP_TIMEOUT,
            "the sim's /clock and the controller's telemetry",
            graph,
        )
        self.wait(
            self.recorder_subscribed,
            STARTUP_TIMEOUT,
            'the recorder to subscribe every topic',
            graph,
        )
        settled = float(self.sim_time) + RECORDER_SETTLE
        self.wait(lambda: self.sim_time >= settled, STARTUP_TIMEOUT, 'the sim to run', graph)

    def play(self, graph: Graph, show_progress: bool = True) -> float:
        """
        Play the timeline (:class:`TimelinePlayer`); return its time offset.

        The offset is the sim time of the timeline's t = 0.
        """
        Float64, TwistStamped, String, SetBool, Trigger = self._msgs
        t0 = float(self.sim_time)
        self.pub_run.publish(
            String(
                data=run_announcement(
                    self.scenario,
                    self.timeline,
                    t0,
                    force_ramp_rate=self.force_ramp_rate,
                    tool=None if self.robot is None else self.robot.tool,
                    robot=None if self.robot is None else self.robot.name,
                    approach_force=self.approach_force,
                )
            )
        )
        player = TimelinePlayer(self.timeline, lead=self.command_lead)
        last_print = -math.inf
        velocity = TwistStamped()
        velocity.header.frame_id = TOOL_FRAME
        tty = sys.stdout.isatty()
        while True:
            graph.check_alive()
            self.loop.spin_once(0.01)
            t = float(self.sim_time) - t0
            if t >= self.timeline.duration:
                break
            segment, commands = player.due(t)
            for command in commands:
                if command.kind == 'zero_ft':
                    self.call(self.zero_client, Trigger.Request())
                elif command.kind == 'force':
                    self.pub_force.publish(Float64(data=command.value))
                elif command.kind == 'velocity':
                    if command.at is None:
                        velocity.header.stamp = self.node.get_clock().now().to_msg()
                    else:  # sent ahead: the controller applies it at the knot's sim time
                        self._fill_stamp(velocity.header.stamp, round((t0 + command.at) * 1e9))
                    velocity.twist.linear.x, velocity.twist.linear.y = command.value
                    self.pub_velocity.publish(velocity)
                else:
                    self.engage()
            if show_progress and t - last_print >= 1.0:
                last_print = t
                press = -self.wrench_z if self.wrench_z is not None else float('nan')
                desired = -self.reference_z if self.reference_z is not None else float('nan')
                line = (
                    f'  sim t = {t:6.1f} / {self.timeline.duration:.0f} s  [{segment.phase:>8s}]  '
                    f'force {press:6.2f} N (desired {desired:5.2f}, error {press - desired:+6.2f})'
                )
                print(f'\r{line}' if tty else line, end='' if tty else '\n', flush=True)
        if show_progress and tty:
            print()
        self.call(self.engage_client, SetBool.Request(data=False))
        return t0

    def close(self) -> None:
        self.loop.shutdown()
        self.node.destroy_node()
        if self.context.ok():
            self._rclpy.shutdown(context=self.context)


def run_ros(
    scenario: str,
    out: Path,
    *,
    robot: str = DEFAULT_ROBOT,
    duration: float | None = None,
    show_progress: bool = True,
    namespace: str = '',
    params_file: str = '',
    foxglove_port: int | None = None,
) -> Path:
    """
    Run ``scenario`` with ``robot`` over ROS; returns the bag directory.

    ``foxglove_port``: also serve the graph to Foxglove on that port (:mod:`.live_view`).
    """
    sc = load_scenario(scenario)
    profile = load_robot(robot)
    runner_section = dict(sc['runner'])
    if duration is not None:
        runner_section['duration'] = duration
    timeline = Timeline.from_dict(runner_section)
    log_dir = out.parent / '.logs' / out.name
    env = ros_environment(log_dir)
    commands = graph_commands(
        scenario, out, robot=robot, namespace=namespace, params_file=params_file
    )
    graph = Graph(commands, env, log_dir)
    runner = None
    view = None
    try:
        params = ControllerParams.from_dict(controller_section(sc, profile))
        runner = Runner(
            env,
            sc['name'],
            timeline,
            params.force_ramp_rate,
            profile,
            params.approach_force,
            namespace=namespace_of(namespace),
            command_lead=command_lead(params),
        )
        runner.wait_ready(graph)
        if foxglove_port is not None:
            view = open_live_view(runner.node, foxglove_port)
        cpu_start, wall_start = graph.cpu_seconds(), time.monotonic()
        runner.play(graph, show_progress)
        cpu_end, wall = graph.cpu_seconds(), time.monotonic() - wall_start
        shares = ', '.join(
            f'{name} {100 * (cpu_end[name] - cpu_start.get(name, 0.0)) / wall:.0f} %'
            for name in cpu_end
        )
        print(
            f'phri demo: {timeline.duration:g} s of sim time in {wall:.1f} s of wall time '
            f'(real-time factor {timeline.duration / wall:.2f}); '
            f'CPU per node (of one core): {shares}',
            flush=True,
        )
    finally:
        if view is not None:
            view.close()
        if runner is not None:
            runner.close()
        codes = graph.stop()
    bad = {k: v for k, v in codes.items() if v not in (0, -signal.SIGINT)}
    if bad:
        raise RuntimeError(f'nodes exited with errors {bad}; logs in {log_dir}')
    return out


def open_live_view(node: Any, port: int) -> Any:
    """Serve the shipped layout's topics (and TF) of the graph on a Foxglove server."""
    from phri_controller.apps.live_view import graph_topics, LiveView, shipped_layout_topics

    own = [node.resolve_topic_name(t) for t in (topics.JOINT_STATES, topics.ROBOT_DESCRIPTION)]
    wanted = [*own, *shipped_layout_topics()]
    view = LiveView(node, graph_topics(node, list(dict.fromkeys(wanted))), port=port)
    print(
        f'phri demo: Foxglove live view on ws://127.0.0.1:{view.port} (open the layout '
        'config/foxglove/phri_layout.json)',
        flush=True,
    )
    return view


def default_run_dir(scenario: str, robot: str = DEFAULT_ROBOT, root: Path = Path('runs')) -> Path:
    return run_directory(scenario, robot, root)


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    for name, helptext in (
        ('demo', 'full ROS run of a scenario (sim, controller, recorder), then its report'),
    ):
        p = subparsers.add_parser(name, help=helptext)
        p.add_argument(
            '--scenario',
            default=DEFAULT_SCENARIO,
            help=f'one of {scenario_names()} or a YAML path',
        )
        p.add_argument(
            '--robot', default=DEFAULT_ROBOT, help=f'one of {robot_names()} or a profile YAML path'
        )
        p.add_argument(
            '--duration', type=float, default=None, help="s of sim time (default: the scenario's)"
        )
        p.add_argument(
            '--out', type=Path, default=None, help='bag directory (default runs/<scenario>_<time>)'
        )
        p.add_argument(
            '--headless',
            action='store_true',
            help='no ROS graph: sim and controller in one process',
        )
        p.add_argument(
            '--namespace', default='', help="the nodes' namespace (default: the root)"
        )
        p.add_argument(
            '--params-file', default='', help='a ROS params file of yours, for every node'
        )
        p.add_argument(
            '--foxglove',
            type=int,
            nargs='?',
            const=8765,
            default=None,
            metavar='PORT',
            help='serve the running graph to Foxglove (WebSocket, default port 8765)',
        )
        p.add_argument('--no-report', action='store_true')
        p.add_argument('--quiet', action='store_true', help='no progress line')
        p.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    if args.headless and (args.namespace or args.params_file):
        raise SystemExit('phri demo: --namespace and --params-file need the ROS graph')
    out = args.out or default_run_dir(args.scenario, args.robot)
    print(
        f'phri demo: scenario {args.scenario}, robot {args.robot} -> {out} '
        f'({"headless" if args.headless else "ROS graph"})',
        flush=True,
    )
    started = time.monotonic()
    if args.headless and args.foxglove is not None:
        print('phri demo: --foxglove serves a ROS graph; not with --headless', file=sys.stderr)
        return 2
    if args.headless:
        from phri_controller.apps.headless import run_scenario

        result = run_scenario(args.scenario, robot=args.robot, duration=args.duration, bag_dir=out)
        bag = result.bag
    else:
        try:
            bag = run_ros(
                args.scenario,
                out,
                robot=args.robot,
                duration=args.duration,
                show_progress=not args.quiet,
                namespace=args.namespace,
                params_file=args.params_file,
                foxglove_port=args.foxglove,
            )
        except (RuntimeError, TimeoutError) as err:  # a refused transition, a dead node...
            print(f'phri demo: error: {err}', file=sys.stderr, flush=True)
            return 1
    print(f'phri demo: bag written in {time.monotonic() - started:.0f} s: {bag}', flush=True)
    if not args.no_report:
        from phri_controller.analysis.report import make_report

        report = make_report(bag)
        print(f'phri demo: bag:    {bag}')
        print(f'phri demo: report: {report}')
        headline(Path(report).parent / 'metrics.json')
    return 0


def headline(metrics_path: Path) -> None:
    """Print the numbers a user wants first (the same lines as `phri report`)."""
    from phri_controller.analysis.report import summary_lines

    if metrics_path.is_file():
        print('\n'.join(summary_lines(json.loads(metrics_path.read_text()))))
