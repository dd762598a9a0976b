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
The single-node ROS parts of ``phri bench``: the sim node's lockstep floor and the recorder alone.

``sim_lockstep_floor``: ``sim_bridge.node`` in lockstep against a client that answers every
/joint_states with one /effort_commands (the effort the sim applied in the step before, a
hold-like command): round trips per wall second, the real-time factor, the sim's mean physics
step (its /diagnostics). The floor of the lockstep graph's real-time factor: DDS and the sim
node with no controller.

``recorder_throughput``: ``recorder_node`` recording seven topics that this process publishes at
1 kHz of wall time each, with realistic contents: the share of messages recorded, the recorder's
CPU share (of one core) and the bag bytes per second of recorded time.
"""

from __future__ import annotations

import array
from pathlib import Path
import random
import shutil
import tempfile
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from phri_controller.apps.bench.common import graph_environment
from phri_controller.apps.demo import Graph, node_command, STARTUP_TIMEOUT
from phri_controller.description import topics
from phri_controller.description.robot import load_robot
from phri_controller.recording.reader import read_mcap
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

ECHO_NODE = 'bench_echo'
WARMUP_STATES = 50  # states answered before the measured window (start-up, resync)
RATE_HZ = 1000  # the recorder's topics: one message each per ms of wall time
RECORDED = (
    topics.JOINT_STATES,
    topics.WRIST_FT,
    topics.CLOCK,
    topics.of_node(topics.WRENCH_FILTERED),
    topics.of_node(topics.TOOL_POSE),
    topics.of_node(topics.TOOL_TWIST),
    topics.EFFORT_COMMANDS,
)
DRAIN_SECONDS = 1.0  # wall time the recorder gets to write its queues before it is stopped


def _stamp_seconds(msg: Any) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def sim_lockstep_floor(robot: str, scenario: str, seconds: float) -> dict[str, Any]:
    """
    Return the lockstep round-trip rate of the sim node alone over ``seconds`` of sim time.

    The window starts after WARMUP_STATES answered states and ends at the first state stamped
    ``seconds`` later; RuntimeError if the sim does not get there in time.
    """
    tmp = Path(tempfile.mkdtemp(prefix='phri_bench_'))
    env = graph_environment(tmp / 'log')
    sim_args = ['-p', f'robot:={robot}', '-p', f'scenario:={scenario}', '-p', 'lockstep:=true']
    sim_args += ['-p', 'command_timeout:=5.0', '-p', f'expected_commander:={ECHO_NODE}']
    sim_args += ['-p', 'diagnostics_rate:=1.0']
    graph = Graph({'sim': node_command('sim_bridge.node', sim_args)}, env, tmp / 'log')
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(ECHO_NODE, context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    pub = node.create_publisher(Float64MultiArray, topics.EFFORT_COMMANDS, QoSProfile(depth=100))
    command = Float64MultiArray()
    answered = 0
    start: tuple[float, float] | None = None  # (wall, sim) at the window's start
    end: tuple[float, float] | None = None
    step_ms: list[float] = []

    def on_state(msg: JointState) -> None:
        nonlocal answered, start, end
        answered += 1
        if answered == WARMUP_STATES:
            start = (time.perf_counter(), _stamp_seconds(msg))
        elif start is not None and end is None and _stamp_seconds(msg) - start[1] >= seconds:
            end = (time.perf_counter(), _stamp_seconds(msg))
        command.data = array.array('d', msg.effort)
        pub.publish(command)

    def on_diagnostics(msg: DiagnosticArray) -> None:
        if start is None or end is not None:
            return
        step_ms.extend(
            float(kv.value)
            for status in msg.status
            for kv in status.values
            if kv.key == 'step_time_mean_ms'
        )

    node.create_subscription(JointState, topics.JOINT_STATES, on_state, QoSProfile(depth=100))
    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, on_diagnostics, 10)
    deadline = time.monotonic() + STARTUP_TIMEOUT + 5 * seconds
    try:
        while end is None and time.monotonic() < deadline:
            graph.check_alive()
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        graph.stop()
        shutil.rmtree(tmp, ignore_errors=True)
    if start is None or end is None:
        raise RuntimeError(f'sim node alone: {answered} states answered, window not finished')
    wall, sim = end[0] - start[0], end[1] - start[1]
    round_trips = answered - WARMUP_STATES
    out: dict[str, Any] = {
        'round_trips': round_trips,
        'sim_seconds': sim,
        'wall_seconds': wall,
        'round_trip_hz': round_trips / wall,
        'rtf': sim / wall,
    }
    if step_ms:  # the sim's diagnostics come once a wall second
        out['sim_step_mean_ms'] = sum(step_ms) / len(step_ms)
        out['diagnostics_samples'] = len(step_ms)
    return out


def recorder_throughput(robot: str, seconds: float, executor: str | None) -> dict[str, Any]:
    """
    Publish RECORDED at RATE_HZ for ``seconds`` of wall time to a recorder_node; measure it.

    ``executor``: the recorder's ``executor`` parameter (None: its default). RuntimeError if the
    recorder does not subscribe to every topic within STARTUP_TIMEOUT or exits with an error.
    """
    joints = load_robot(robot).joints
    tmp = Path(tempfile.mkdtemp(prefix='phri_bench_'))
    env = graph_environment(tmp / 'log')
    output = tmp / 'bench'
    args = ['-p', f'output:={output}', '-p', 'topics:=[' + ','.join(RECORDED) + ']']
    args += ['-p', 'min_free_mb:=1']
    if executor is not None:
        args += ['-p', f'executor:={executor}']
    graph = Graph(
        {'recorder': node_command('phri_controller.recording.recorder_node', args)},
        env,
        tmp / 'log',
    )
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node('bench_publisher', context=context)
        qos = QoSProfile(depth=100)
        msgs = _messages(joints)
        pubs = [node.create_publisher(type(m), name, qos) for m, name in zip(msgs, RECORDED)]
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while not all(p.get_subscription_count() for p in pubs):
            graph.check_alive()
            if time.monotonic() > deadline:
                raise RuntimeError('recorder_node did not subscribe to every topic')
            time.sleep(0.05)
        sent, steps, cpu, wall = _publish(pubs, msgs, seconds, graph)
        time.sleep(DRAIN_SECONDS)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        codes = graph.stop()
    try:
        if codes['recorder'] != 0:
            raise RuntimeError(f'recorder_node exited with code {codes["recorder"]}')
        contents = read_mcap(output, with_data=False)
        size = contents.path.stat().st_size
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    recorded = len(contents.messages)
    sim_seconds = steps / RATE_HZ
    return {
        'topics': len(RECORDED),
        'executor': executor or 'default',
        'wall_seconds': wall,
        'sent': sent,
        'recorded': recorded,
        'recorded_fraction': recorded / sent,
        'cpu_share': cpu / wall,
        'bag_bytes': size,
        'bag_bytes_per_sim_second': size / sim_seconds,
        'bytes_per_message': size / max(recorded, 1),
    }


def _messages(joints: tuple[str, ...]) -> tuple[Any, ...]:
    """Return one message for each of RECORDED, in its order (the wrench twice, as both)."""
    n = len(joints)
    js = JointState(name=list(joints), position=[0.0] * n, velocity=[0.0] * n, effort=[0.0] * n)
    js.header.frame_id = 'base'
    ft = WrenchStamped()
    ft.header.frame_id = 'ft_sensor'
    pose = PoseStamped()
    pose.header.frame_id = 'base'
    twist = TwistStamped()
    twist.header.frame_id = 'tool'
    cmd = Float64MultiArray(data=[0.0] * n)
    return js, ft, Clock(), ft, pose, twist, cmd


def _publish(
    pubs: list[Any], msgs: tuple[Any, ...], seconds: float, graph: Graph
) -> tuple[int, int, float, float]:
    """
    Publish ``msgs`` on ``pubs``, one each per ms of wall time, for ``seconds``.

    Return the messages sent, the 1 ms steps, the recorder's CPU seconds and the wall seconds.
    """
    js, ft, clock, _, pose, twist, cmd = msgs
    n = len(js.name)
    rng = random.Random(0)
    sent = 0
    step = 0
    start_wall = time.monotonic()
    start_cpu = graph.cpu_seconds()['recorder']
    while True:
        now = time.monotonic() - start_wall
        if now >= seconds:
            break
        while step <= now * RATE_HZ:
            sec, nsec = step // RATE_HZ, (step % RATE_HZ) * (1_000_000_000 // RATE_HZ)
            for msg in (js, ft, pose, twist):
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            clock.clock.sec, clock.clock.nanosec = sec, nsec
            js.position = [rng.uniform(-2, 2) for _ in range(n)]
            js.velocity = [rng.uniform(-1, 1) for _ in range(n)]
            js.effort = [rng.uniform(-40, 40) for _ in range(n)]
            ft.wrench.force.z = -10 + rng.gauss(0, 0.5)
            cmd.data = js.effort
            for pub, msg in zip(pubs, msgs):
                pub.publish(msg)
                sent += 1
            step += 1
        time.sleep(0.0005)
    cpu = graph.cpu_seconds()['recorder'] - start_cpu
    return sent, step, cpu, time.monotonic() - start_wall
