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
Lockstep round-trip benchmark of sim_bridge_node (not a pytest file; run by hand).

    .venv/bin/python -m sim_bridge.tools.bench_lockstep [--steps 3000] [--scenario plane_friction]

Starts ``sim_bridge_node`` (lockstep) in its own ROS domain, answers every /joint_states with
one /effort_commands (the effort the sim applied in the step before, i.e. a hold-like command),
and prints the round trips per wall second and the sim's mean physics step time (from
/diagnostics). Uses the same fixtures-free plumbing as the tests: a subprocess + an rclpy client.
"""

from __future__ import annotations

import argparse
import array
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.strip(), formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--scenario', default='plane_friction')
    parser.add_argument('--domain', type=int, default=os.getpid() % 200 + 1)
    args = parser.parse_args()
    log_dir = tempfile.mkdtemp(prefix='bench_sim_')
    os.environ.update(
        ROS_DOMAIN_ID=str(args.domain),
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_LOG_DIR=log_dir,
    )

    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    sim = subprocess.Popen(
        [
            str(Path(sys.executable).parent / 'sim_bridge_node'),
            '--ros-args',
            '-p',
            f'scenario:={args.scenario}',
            '-p',
            'command_timeout:=5.0',
            '-p',
            'expected_commander:=bench_echo',
            '-p',
            'diagnostics_rate:=1.0',
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(Path(log_dir) / 'sim.stderr', 'wb'),
        start_new_session=True,
    )
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_echo', context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    pub = node.create_publisher(Float64MultiArray, '/effort_commands', QoSProfile(depth=100))
    command = Float64MultiArray()
    state = {'n': 0, 't0': None, 't1': None, 'stamp0': None, 'stamp1': None, 'step_ms': []}

    def on_state(msg: JointState) -> None:
        state['n'] += 1
        if state['n'] == 50:  # after warm-up/resync
            state['t0'], state['stamp0'] = (
                time.perf_counter(),
                msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
            )
        if state['n'] == 50 + args.steps:
            state['t1'], state['stamp1'] = (
                time.perf_counter(),
                msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
            )
        command.data = array.array('d', msg.effort)
        pub.publish(command)

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            for kv in status.values:
                if (
                    kv.key == 'step_time_mean_ms'
                    and state['t0'] is not None
                    and state['t1'] is None
                ):
                    state['step_ms'].append(float(kv.value))

    node.create_subscription(JointState, '/joint_states', on_state, QoSProfile(depth=100))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    deadline = time.monotonic() + 60 + args.steps / 200
    try:
        while state['t1'] is None and time.monotonic() < deadline and sim.poll() is None:
            executor.spin_once(timeout_sec=0.05)
    finally:
        sim.send_signal(signal.SIGINT)
        sim.wait(timeout=10)
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    if state['t1'] is None:
        print(
            f'benchmark did not finish (sim exit code {sim.returncode}); see {log_dir}',
            file=sys.stderr,
        )
        return 1
    wall = state['t1'] - state['t0']
    sim_time = state['stamp1'] - state['stamp0']
    step = sum(state['step_ms']) / len(state['step_ms']) if state['step_ms'] else float('nan')
    print(
        f'{args.steps} lockstep round trips in {wall:.3f} s wall: {args.steps / wall:.0f} Hz, '
        f'real-time factor {sim_time / wall:.2f} (sim {sim_time:.3f} s); '
        f'sim physics step {step:.3f} ms mean ({len(state["step_ms"])} diagnostics samples)'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
