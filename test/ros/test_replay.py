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

"""``phri replay`` over real DDS: same bytes, same order, /clock following the bag."""

from __future__ import annotations

from pathlib import Path
import random

from geometry_msgs.msg import WrenchStamped
from phri_controller.recording import msgdefs
from phri_controller.recording.msgdefs import QosProfileDescription
from phri_controller.recording.reader import read_mcap
from phri_controller.recording.replay import clock_message_bytes, playback_schedule
from phri_controller.recording.writer import BagWriter
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

N = 200
T0 = 1_700_000_000 * 10**9


def write_bag(directory: Path, with_clock: bool) -> None:
    rng = random.Random(3)
    with BagWriter(directory, chunk_size=8 * 1024, min_free_bytes=0) as writer:
        writer.add_topic('/rp/joint_states', 'sensor_msgs/msg/JointState')
        writer.add_topic(
            '/rp/wrist_ft',
            'geometry_msgs/msg/WrenchStamped',
            QosProfileDescription(reliability='reliable', depth=1000),
        )
        if with_clock:
            writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        for i in range(N):
            t = T0 + i * 2_000_000  # 500 Hz of bag time
            if with_clock:
                writer.write_msg('/clock', Clock(clock=_time(i)), t)
            js = JointState(
                name=['a', 'b'],
                position=[rng.random(), rng.random()],
                velocity=[0.0, 0.0],
                effort=[rng.random(), 0.0],
            )
            js.header.stamp = _time(i)
            writer.write_msg('/rp/joint_states', js, t + 1)
            ft = WrenchStamped()
            ft.header.stamp, ft.header.frame_id = _time(i), 'ft_sensor'
            ft.wrench.force.z = -rng.random()
            writer.write_msg('/rp/wrist_ft', ft, t + 2)


def _time(i: int):
    from builtin_interfaces.msg import Time

    return Time(sec=10 + i // 500, nanosec=(i % 500) * 2_000_000)


def test_schedule_puts_clock_ticks_before_the_messages_they_precede(tmp_path):
    write_bag(tmp_path / 'b', with_clock=False)
    messages = read_mcap(tmp_path / 'b').messages
    schedule = playback_schedule(messages, generate_clock=True, clock_period_ns=10_000_000)
    times = [t for t, _ in schedule]
    assert times == sorted(times)
    ticks = [t for t, m in schedule if m is None]
    assert ticks[0] == T0 + 1 and all(b - a == 10_000_000 for a, b in zip(ticks, ticks[1:]))
    last_tick = None
    for t, m in schedule:
        if m is None:
            last_tick = t
        else:
            assert last_tick is not None and last_tick <= m.log_time_ns < last_tick + 10_000_000
    assert [m for _, m in schedule if m is not None] == sorted(
        messages, key=lambda m: m.log_time_ns
    )
    assert clock_message_bytes(T0 + 5) == b'\x00\x01\x00\x00' + (T0 // 10**9).to_bytes(
        4, 'little'
    ) + (5).to_bytes(4, 'little')


@pytest.mark.ros
@pytest.mark.parametrize('with_clock', [False, True], ids=['generated_clock', 'recorded_clock'])
def test_replay_republishes_same_bytes_in_order(ros_process, ros_client, tmp_path, with_clock):
    directory = tmp_path / 'bag'
    write_bag(directory, with_clock)
    recorded = {
        t: [m.data for m in read_mcap(directory, [t]).messages]
        for t in ('/rp/joint_states', '/rp/wrist_ft', '/clock')
    }
    got: dict[str, list[bytes]] = {t: [] for t in recorded}
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for topic, cls in (
        ('/rp/joint_states', JointState),
        ('/rp/wrist_ft', WrenchStamped),
        ('/clock', Clock),
    ):
        ros_client.node.create_subscription(cls, topic, got[topic].append, qos, raw=True)
    player = ros_process(
        'phri', args=['replay', str(directory), '--rate', '2', '--wait-subscribers', '20']
    )
    assert ros_client.spin_until(
        lambda: len(got['/rp/wrist_ft']) == N and len(got['/rp/joint_states']) == N, 60.0
    ), ({t: len(v) for t, v in got.items()}, player.failure_report())
    assert player.wait_exit(30) == 0, player.failure_report()
    ros_client.spin_until(lambda: False, 0.2)  # collect what is still in flight
    assert got['/rp/joint_states'] == recorded['/rp/joint_states']
    assert got['/rp/wrist_ft'] == recorded['/rp/wrist_ft']
    clocks = [msgdefs.header_stamp_ns(b) for b in got['/clock']]  # Clock's first field is a Time
    assert clocks == sorted(clocks)
    if with_clock:
        assert got['/clock'] == recorded['/clock']
    else:  # generated from the bag's log times, every 10 ms of bag time (--clock-rate 100)
        assert clocks[0] == T0 + 1
        assert all(b - a == 10_000_000 for a, b in zip(clocks, clocks[1:]))
        assert clocks[-1] > T0 + (N - 1) * 2_000_000 - 10_000_000


def test_replay_rejects_unknown_topics(ros_env, tmp_path):
    import subprocess
    import sys

    write_bag(tmp_path / 'b', with_clock=False)
    proc = subprocess.run(
        [
            str(Path(sys.executable).parent / 'phri'),
            'replay',
            str(tmp_path / 'b'),
            '--topics',
            '/nope',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and '/nope' in proc.stderr and 'Traceback' not in proc.stderr
