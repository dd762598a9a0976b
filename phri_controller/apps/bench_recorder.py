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
Benchmark whether recorder_node keeps up with 7 topics at 1 kHz, at what CPU share and bag size.

Run: ``.venv/bin/python -m phri_controller.apps.bench_recorder [--seconds 10] [--executor
events|single]``. Publishes (in this process) /joint_states, /wrist_ft, /clock and four controller
telemetry topics (wrench_filtered, tool_pose, tool_twist, effort_commands), each at 1 kHz of wall
time with realistic contents, records them with a ``recorder_node`` subprocess, and prints the
recorder's CPU share (utime+stime / wall time, of one core), messages received vs sent, and bag
bytes per second of recorded (= simulated, at real-time factor 1) time.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time

from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from phri_controller.description import topics
from phri_controller.description.robot import load_robot
from phri_controller.recording.reader import read_mcap
import rclpy
from rclpy.context import Context
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

JOINTS = load_robot().joints


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--executor', default='events')
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix='bench_rec_'))
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(random.randint(150, 200)),
        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
        ROS_LOG_DIR=str(tmp / 'log'),
    )
    os.environ.update(env)
    names = [
        topics.JOINT_STATES,
        topics.WRIST_FT,
        topics.CLOCK,
        topics.WRENCH_FILTERED,
        topics.TOOL_POSE,
        topics.TOOL_TWIST,
        topics.EFFORT_COMMANDS,
    ]
    output = tmp / 'bench'
    recorder = subprocess.Popen(
        [
            str(Path(sys.executable).parent / 'recorder_node'),
            '--ros-args',
            '-p',
            f'output:={output}',
            '-p',
            'topics:=[' + ','.join(names) + ']',
            '-p',
            f'executor:={args.executor}',
            '-p',
            'min_free_mb:=1',
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / 'recorder.err', 'w'),
    )
    context = Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('bench_publisher', context=context)
    qos = QoSProfile(depth=100)
    types = [
        JointState,
        WrenchStamped,
        Clock,
        WrenchStamped,
        PoseStamped,
        TwistStamped,
        Float64MultiArray,
    ]
    pubs = [node.create_publisher(cls, name, qos) for cls, name in zip(types, names)]
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs):
        time.sleep(0.05)
    rng = random.Random(0)
    js = JointState(
        name=list(JOINTS),
        position=[0.0] * len(JOINTS),
        velocity=[0.0] * len(JOINTS),
        effort=[0.0] * len(JOINTS),
    )
    js.header.frame_id = 'base'
    ft = WrenchStamped()
    ft.header.frame_id = 'ft_sensor'
    pose = PoseStamped()
    pose.header.frame_id = 'base'
    twist = TwistStamped()
    twist.header.frame_id = 'tool'
    cmd = Float64MultiArray(data=[0.0] * 7)
    clock = Clock()
    sent = 0
    start_wall = time.monotonic()
    start_cpu = cpu_seconds(recorder.pid)
    step = 0
    while True:
        now = time.monotonic() - start_wall
        if now >= args.seconds:
            break
        while step <= now * 1000:
            sec, nsec = step // 1000, (step % 1000) * 1_000_000
            for msg in (js, ft, pose, twist):
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            clock.clock.sec, clock.clock.nanosec = sec, nsec
            js.position = [rng.uniform(-2, 2) for _ in range(7)]
            js.velocity = [rng.uniform(-1, 1) for _ in range(7)]
            js.effort = [rng.uniform(-40, 40) for _ in range(7)]
            ft.wrench.force.z = -10 + rng.gauss(0, 0.5)
            cmd.data = js.effort
            for pub, msg in zip(pubs, (js, ft, clock, ft, pose, twist, cmd)):
                pub.publish(msg)
                sent += 1
            step += 1
        time.sleep(0.0005)
    used = cpu_seconds(recorder.pid) - start_cpu
    wall = time.monotonic() - start_wall
    time.sleep(1.0)  # let the recorder drain its queues (bench only, not a test)
    recorder.send_signal(signal.SIGINT)
    code = recorder.wait(30)
    contents = read_mcap(output, with_data=False)
    size = contents.path.stat().st_size
    sim_seconds = step / 1000
    print(
        f'executor={args.executor} exit={code} wall={wall:.1f}s sent={sent} '
        f'recorded={len(contents.messages)} '
        f'({len(contents.messages) / sent:.1%}) recorder CPU={used / wall:.1%} of one core, '
        f'bag={size / 1e6:.2f} MB = {size / sim_seconds / 1e3:.1f} kB per simulated second '
        f'({size / max(len(contents.messages), 1):.1f} B/message)'
    )
    node.destroy_node()
    rclpy.shutdown(context=context)


if __name__ == '__main__':
    main()
