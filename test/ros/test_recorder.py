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
recorder_node over real DDS (separate process).

Bytes, counts, QoS, SIGINT/SIGKILL, bad output.
"""

from __future__ import annotations

from pathlib import Path
import signal
import subprocess
import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
from phri_controller.recording import msgdefs
from phri_controller.recording.reader import mcap_file, read_mcap
from phri_controller.recording.repair import repair_bag
from phri_controller.recording.writer import BagWriter
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
import yaml

pytestmark = pytest.mark.ros

JOINTS = ['right_s0', 'right_s1', 'right_e0', 'right_e1', 'right_w0', 'right_w1', 'right_w2']
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def joint_state(i: int) -> JointState:
    msg = JointState(
        name=list(JOINTS),
        position=[0.001 * i + k for k in range(7)],
        velocity=[0.0] * 7,
        effort=[float(i)] * 7,
    )
    msg.header.stamp.sec, msg.header.stamp.nanosec = 50 + i // 1000, (i % 1000) * 1_000_000
    msg.header.frame_id = 'base'
    return msg


def wrench(i: int) -> WrenchStamped:
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 50 + i // 1000, (i % 1000) * 1_000_000
    msg.header.frame_id = 'ft_sensor'
    msg.wrench.force.z = -0.01 * i
    return msg


def clock(i: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 50 + i // 1000, (i % 1000) * 1_000_000
    return msg


TOPICS = {  # topic -> (type, constructor, publisher QoS)
    '/rt/joint_states': (JointState, joint_state, RELIABLE),
    '/rt/wrist_ft': (WrenchStamped, wrench, RELIABLE),
    '/rt/clock': (Clock, clock, RELIABLE),
    '/rt/effort_commands': (
        Float64MultiArray,
        lambda i: Float64MultiArray(data=[float(i)] * 7),
        RELIABLE,
    ),
}


def metadata_counts(directory: Path) -> dict[str, int]:
    path = directory / 'metadata.yaml'
    if not path.exists():
        return {}
    info = yaml.safe_load(path.read_text())['rosbag2_bagfile_information']
    return {
        t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']
    }


class Publishers:
    """Test-side publishers plus raw subscriptions that capture the bytes on the wire."""

    def __init__(self, client, topics: dict) -> None:
        self.client = client
        self.pubs = {
            t: client.node.create_publisher(cls, t, qos) for t, (cls, _, qos) in topics.items()
        }
        self.make = {t: make for t, (_, make, _) in topics.items()}
        self.wire: dict[str, list[bytes]] = {t: [] for t in topics}
        for topic, (cls, _, qos) in topics.items():
            client.node.create_subscription(cls, topic, self.wire[topic].append, qos, raw=True)
        self.sent = dict.fromkeys(topics, 0)

    def wait_matched(self, subscribers: int, timeout: float = 30.0) -> bool:
        return self.client.spin_until(
            lambda: all(p.get_subscription_count() >= subscribers for p in self.pubs.values()),
            timeout,
        )

    def publish_round(self) -> None:
        for topic, pub in self.pubs.items():
            pub.publish(self.make[topic](self.sent[topic]))
            self.sent[topic] += 1


def start_recorder(ros_process, output: Path, topics: list[str], *extra: str):
    return ros_process(
        'recorder_node',
        '-p',
        f'output:={output}',
        '-p',
        'topics:=[' + ','.join(topics) + ']',
        '-p',
        'max_chunk_interval:=0.2',
        '-p',
        'min_free_mb:=1',
        *extra,
    )


def test_recorded_bytes_equal_published(ros_process, ros_client, tmp_path):
    from rosbags.rosbag2 import Reader

    output = tmp_path / 'rec'
    best_effort = {
        '/rt/be': (WrenchStamped, wrench, BEST_EFFORT),
        '/rt/latched': (Clock, clock, LATCHED),
    }
    pubs = Publishers(ros_client, {**TOPICS, **best_effort})
    pubs.pubs['/rt/latched'].publish(clock(7))  # published before the recorder exists
    recorder = start_recorder(ros_process, output, list(TOPICS) + list(best_effort))
    assert pubs.wait_matched(2), recorder.failure_report()
    n = 300
    for _ in range(n):
        for topic, pub in pubs.pubs.items():
            if topic != '/rt/latched':
                pub.publish(pubs.make[topic](pubs.sent[topic]))
                pubs.sent[topic] += 1
        ros_client.executor.spin_once(timeout_sec=0)
    pubs.pubs['/rt/latched'].publish(clock(8))
    expected = {t: n for t in TOPICS} | {'/rt/latched': 2}
    assert ros_client.spin_until(
        lambda: all(len(pubs.wire[t]) == k for t, k in expected.items()), 30.0
    )
    # best effort may drop in a burst (the recorder's copy need not equal the test's):
    # >= 1 received
    assert ros_client.spin_until(
        lambda: (
            {t: c for t, c in metadata_counts(output).items() if t != '/rt/be'} == expected
            and metadata_counts(output).get('/rt/be', 0) >= 1
        ),
        30.0,
    ), (metadata_counts(output), expected, recorder.failure_report())
    recorder.proc.send_signal(signal.SIGINT)
    assert recorder.wait_exit(20) == 0, recorder.failure_report()

    recorded = {t: [] for t in pubs.pubs}
    with Reader(output) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        for conn, _, raw in reader.messages():
            recorded[conn.topic].append(bytes(raw))
    for topic in TOPICS:
        assert recorded[topic] == pubs.wire[topic], topic  # exact bytes, same order
    sent_be = [
        bytes(pubs.wire['/rt/be'][0][:4])
    ]  # same encapsulation; then: a subsequence of what was sent
    stamps = [msgdefs.header_stamp_ns(b) for b in recorded['/rt/be']]
    assert stamps == sorted(set(stamps)) and all(b[:4] == sent_be[0] for b in recorded['/rt/be'])
    assert [msgdefs.header_stamp_ns(b) for b in recorded['/rt/wrist_ft']] == [
        (50 + i // 1000) * 10**9 + (i % 1000) * 10**6 for i in range(n)
    ]
    # the latched message published before the recorder started was recorded too
    assert (
        recorded['/rt/latched'] == pubs.wire['/rt/latched'] and len(recorded['/rt/latched']) == 2
    )
    assert qos['/rt/be'][0].reliability.name == 'BEST_EFFORT'
    assert qos['/rt/latched'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/rt/joint_states'][0].reliability.name == 'RELIABLE'
    # a headless run's write_msg gives the same CDR as the wire, up to padding bytes (which rclpy
    # leaves uninitialised): same length, same message
    from rclpy.serialization import deserialize_message

    with BagWriter(tmp_path / 'headless', min_free_bytes=0) as writer:
        writer.add_topic('/rt/joint_states', 'sensor_msgs/msg/JointState')
        for i in range(n):
            writer.write_msg('/rt/joint_states', joint_state(i), i + 1)
    encoded = [m.data for m in read_mcap(tmp_path / 'headless').messages]
    assert [len(b) for b in encoded] == [len(b) for b in pubs.wire['/rt/joint_states']]
    assert [deserialize_message(b, JointState) for b in encoded] == [
        deserialize_message(b, JointState) for b in pubs.wire['/rt/joint_states']
    ]
    contents = read_mcap(output, with_data=False)
    assert contents.finalized and contents.complete
    for topic in pubs.pubs:  # log time = receive time: monotonic per topic
        times = [m.log_time_ns for m in contents.messages if m.topic == topic]
        assert times == sorted(times)
        pub_times = [m.publish_time_ns for m in contents.messages if m.topic == topic]
        if topic == '/rt/wrist_ft':
            assert pub_times[0] == 50 * 10**9
        if topic == '/rt/clock':
            assert pub_times == times


def chunk_log_times(path: Path) -> list[list[int]]:
    """
    Return the log times of each chunk's messages.

    Read with mcap's StreamReader (the file as it is).
    """
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk, StreamReader

    with open(path, 'rb') as stream:
        return [
            [r.log_time for r in breakup_chunk(chunk) if isinstance(r, Message)]
            for chunk in StreamReader(stream, emit_chunks=True).records
            if isinstance(chunk, Chunk)
        ]


def test_sigkill_loses_at_most_the_last_chunk(ros_process, ros_client, tmp_path):
    """
    After a SIGKILL the bag opens as it is and lost only the chunk in memory.

    That chunk holds at most max_chunk_interval (0.2 s here) of messages; repair finalizes it.
    """
    from rosbags.rosbag2 import Reader

    output = tmp_path / 'killed'
    topics = {t: TOPICS[t] for t in ('/rt/joint_states', '/rt/wrist_ft')}
    pubs = Publishers(ros_client, topics)
    recorder = start_recorder(ros_process, output, list(topics))
    assert pubs.wait_matched(2), recorder.failure_report()

    def flushed_enough() -> bool:
        pubs.publish_round()
        return sum(metadata_counts(output).values()) >= 600

    assert ros_client.spin_until(flushed_enough, 60.0), recorder.failure_report()
    last_seen = metadata_counts(output)  # counts of chunks already finalized on disk
    recorder.proc.send_signal(signal.SIGKILL)
    recorder.proc.wait(10)
    recorder.killed = True
    assert ros_client.spin_until(
        lambda: all(len(pubs.wire[t]) == pubs.sent[t] for t in topics), 30.0
    )
    # the bag opens as it is, without repair (the file always ends with a valid trailer)
    with Reader(output) as reader:
        got = {t: [] for t in topics}
        for conn, _, raw in reader.messages():
            got[conn.topic].append(bytes(raw))
    for topic in topics:
        assert len(got[topic]) >= last_seen[topic]  # no finalized chunk is lost
        assert (
            got[topic] == pubs.wire[topic][: len(got[topic])]
        )  # an exact prefix of what was sent
    # a chunk is written at the first message 0.2 s after it was opened: every message but its last
    # is within 0.2 s (+ scheduling slack) of its first, so the chunk lost in memory held no more
    chunks = chunk_log_times(mcap_file(output))
    assert len(chunks) >= 2 and sum(map(len, chunks)) == sum(map(len, got.values()))
    assert max(c[-2] - c[0] for c in chunks if len(c) > 1) < 0.2e9 + 0.1e9
    result = repair_bag(output)
    assert result.messages == sum(len(v) for v in got.values()) and not result.was_finalized
    contents = read_mcap(output)
    assert contents.finalized and contents.complete
    assert sorted(m.data for m in contents.messages) == sorted(b for v in got.values() for b in v)
    assert metadata_counts(output) == {t: len(v) for t, v in got.items()}


def test_records_every_topic_and_new_ones_on_the_fly(ros_process, ros_client, tmp_path):
    output = tmp_path / 'all'
    first = {'/rt/joint_states': TOPICS['/rt/joint_states']}
    pubs = Publishers(ros_client, first)
    recorder = ros_process(
        'recorder_node',
        '-p',
        f'output:={output}',
        '-p',
        'max_chunk_interval:=0.2',
        '-p',
        'poll_period:=0.2',
        '-p',
        'min_free_mb:=1',
    )
    assert pubs.wait_matched(2), recorder.failure_report()
    late = Publishers(ros_client, {'/rt/late': (Clock, clock, RELIABLE)})
    assert late.wait_matched(2), recorder.failure_report()
    for _ in range(50):
        pubs.publish_round()
        late.publish_round()
    assert ros_client.spin_until(
        lambda: (
            metadata_counts(output).get('/rt/joint_states') == 50
            and metadata_counts(output).get('/rt/late') == 50
        ),
        30.0,
    ), (metadata_counts(output), recorder.failure_report())
    recorder.proc.send_signal(signal.SIGTERM)  # SIGTERM finalizes like SIGINT
    assert recorder.wait_exit(20) == 0, recorder.failure_report()
    assert read_mcap(output, with_data=False).finalized
    assert {'/rt/joint_states', '/rt/late', '/rosout'} <= set(metadata_counts(output))


@pytest.mark.parametrize('where', ['file_parent', 'existing_bag'])
def test_unwritable_output_is_a_clear_error(ros_process, tmp_path, where):
    if where == 'file_parent':
        (tmp_path / 'plain_file').write_text('')
        output = tmp_path / 'plain_file' / 'bag'
        expected = 'not a directory'
    else:
        output = tmp_path / 'bag'
        output.mkdir()
        (output / 'metadata.yaml').write_text('')
        expected = 'already exists'
    recorder = ros_process('recorder_node', '-p', f'output:={output}')
    assert recorder.wait_exit(30) == 2, recorder.failure_report()
    assert expected in recorder.stderr() and 'Traceback' not in recorder.stderr()


def test_phri_record_rejects_bad_output(ros_env, tmp_path):
    (tmp_path / 'f').write_text('')
    proc = subprocess.run(
        [
            str(Path(__import__('sys').executable).parent / 'phri'),
            'record',
            '-o',
            str(tmp_path / 'f' / 'x'),
            '/a',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and 'not a directory' in proc.stderr


def test_a_stalled_recorder_loses_no_sim_state(ros_process, ros_client, tmp_path):
    """
    A recorder stopped for 1500 states (a loaded machine, a slow disk) loses none of the sim's.

    The sim holds its position and publishes /joint_states at 1 kHz on its own (no commander);
    the recorder is SIGSTOPped while the test sees 1500 states go out, then resumed. Reliable
    delivery needs the publisher to keep what the stalled reader has not acknowledged, and the
    reader to queue what arrives when it wakes: the bag must hold one state per 1 ms step, from
    before the stall to after it.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores

    output = tmp_path / 'stalled'
    sim = ros_process('sim_bridge_node', '-p', 'scenario:=plane_friction')
    seen: list[int] = []  # stamps, ns; the predicates below stay cheap so the test keeps up
    ros_client.node.create_subscription(
        JointState,
        '/joint_states',
        lambda m: seen.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec),
        RELIABLE,
    )
    recorder = start_recorder(ros_process, output, ['/joint_states'])
    node = ros_client.node
    assert ros_client.spin_until(lambda: node.count_subscribers('/joint_states') >= 2, 60.0), (
        recorder.failure_report()
    )
    count = len(seen)
    assert ros_client.spin_until(lambda: len(seen) >= count + 300, 60.0), sim.failure_report()
    recorder.proc.send_signal(signal.SIGSTOP)
    stopped = seen[-1]
    count = len(seen)
    assert ros_client.spin_until(lambda: len(seen) >= count + 1500, 60.0), sim.failure_report()
    recorder.proc.send_signal(signal.SIGCONT)
    resumed = seen[-1]
    polled = [0.0]

    def recorded_past_the_stall() -> bool:  # read the live bag (its chunks) ten times a second
        if time.monotonic() - polled[0] < 0.1:
            return False
        polled[0] = time.monotonic()
        contents = read_mcap(output, ['/joint_states'])
        return any(msgdefs.header_stamp_ns(m.data) > resumed for m in contents.messages)

    assert ros_client.spin_until(recorded_past_the_stall, 60.0), recorder.failure_report()
    recorder.proc.send_signal(signal.SIGINT)
    assert recorder.wait_exit(20) == 0, recorder.failure_report()

    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(output) as reader:
        stamps = [
            (lambda m: m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)(
                store.deserialize_cdr(raw, conn.msgtype)
            )
            for conn, _, raw in reader.messages()
            if conn.topic == '/joint_states'
        ]
    steps = np.diff(stamps)
    assert np.all(steps == 1_000_000), f'gaps of {sorted(set(steps.tolist()) - {1_000_000})} ns'
    assert stamps[0] <= stopped and stamps[-1] >= resumed, (
        stamps[0],
        stamps[-1],
        stopped,
        resumed,
    )
