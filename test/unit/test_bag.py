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

"""BagWriter / reader / repair without a ROS graph: what rosbags, mcap and mcap_ros2 see."""

from __future__ import annotations

import json
from pathlib import Path
import random
import shutil

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, WrenchStamped
from phri_controller.recording import msgdefs
from phri_controller.recording.msgdefs import BagError, QosProfileDescription
from phri_controller.recording.reader import read_mcap
from phri_controller.recording.repair import bag_info, repair_bag
from phri_controller.recording.writer import BagWriter, PROVISIONAL_TRAILER, write_run_metadata
import pytest
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
import yaml

JOINTS = ['right_s0', 'right_s1', 'right_e0', 'right_e1', 'right_w0', 'right_w1', 'right_w2']
N = 400  # messages per topic: several chunks with the small chunk size below
TYPES = {
    '/joint_states': JointState,
    '/wrist_ft': WrenchStamped,
    '/clock': Clock,
    '/effort_commands': Float64MultiArray,
    '/phri_controller/tool_twist': TwistStamped,
    '/diagnostics': DiagnosticArray,
}


def stamp(i: int) -> Time:
    return Time(sec=100 + i // 1000, nanosec=(i % 1000) * 1_000_000)


def make_messages(rng: random.Random) -> dict[str, list]:
    out: dict[str, list] = {t: [] for t in TYPES}
    for i in range(N):
        js = JointState()
        js.header.stamp, js.header.frame_id = stamp(i), 'base'
        js.name = list(JOINTS)
        js.position = [rng.uniform(-2, 2) for _ in JOINTS]
        js.velocity = [rng.uniform(-1, 1) for _ in JOINTS]
        js.effort = [rng.uniform(-50, 50) for _ in JOINTS]
        out['/joint_states'].append(js)
        ft = WrenchStamped()
        ft.header.stamp, ft.header.frame_id = stamp(i), 'ft_sensor'
        ft.wrench.force.x, ft.wrench.force.z, ft.wrench.torque.y = (
            rng.gauss(0, 1),
            -10 + rng.gauss(0, 1),
            rng.gauss(0, 0.1),
        )
        out['/wrist_ft'].append(ft)
        out['/clock'].append(Clock(clock=stamp(i)))
        cmd = Float64MultiArray(data=[rng.uniform(-5, 5) for _ in JOINTS])
        cmd.layout.dim = [MultiArrayDimension(label='joints', size=7, stride=7)]
        out['/effort_commands'].append(cmd)
        tw = TwistStamped()
        tw.header.stamp, tw.header.frame_id = stamp(i), 'tool'
        tw.twist.linear.x = rng.uniform(-0.02, 0.02)
        out['/phri_controller/tool_twist'].append(tw)
        if i % 20 == 0:
            diag = DiagnosticArray()
            diag.header.stamp = stamp(i)
            diag.status = [
                DiagnosticStatus(
                    level=b'\x01',
                    name='phri_controller: controller',
                    message=f'tick {i}',
                    hardware_id='sim',
                    values=[KeyValue(key='state', value='contact')],
                )
            ]
            out['/diagnostics'].append(diag)
    return out


def type_name(cls: type) -> str:
    module = cls.__module__.split('.')[0]
    return f'{module}/msg/{cls.__name__}'


@pytest.fixture
def written(tmp_path: Path) -> tuple[Path, dict[str, list], dict[str, list[int]]]:
    rng = random.Random(4)
    msgs = make_messages(rng)
    directory = tmp_path / 'runs' / 'headless'
    log_times: dict[str, list[int]] = {t: [] for t in TYPES}
    qos = QosProfileDescription(reliability='best_effort', depth=5)
    with BagWriter(directory, chunk_size=16 * 1024, compression='zstd') as writer:
        for topic, cls in TYPES.items():
            writer.add_topic(topic, type_name(cls), qos if topic == '/wrist_ft' else None)
        write_run_metadata(writer, 'plane_friction', {'phases': [{'t': 0.0, 'force': 10.0}]})
        for i in range(N):
            for topic in TYPES:
                if topic == '/diagnostics' and i % 20:
                    continue
                t = 1_000_000_000 + i * 1_000_000 + list(TYPES).index(topic)
                writer.write_msg(topic, msgs[topic][len(log_times[topic])], t)
                log_times[topic].append(t)
    return directory, msgs, log_times


def test_layout_and_metadata_yaml(written):
    directory, msgs, log_times = written
    assert sorted(p.name for p in directory.iterdir()) == ['headless_0.mcap', 'metadata.yaml']
    info = yaml.safe_load((directory / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['headless_0.mcap']
    assert info['message_count'] == sum(len(v) for v in msgs.values())
    counts = {
        t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']
    }
    assert counts == {t: len(v) for t, v in msgs.items()}
    first = min(v[0] for v in log_times.values())
    last = max(v[-1] for v in log_times.values())
    assert info['starting_time']['nanoseconds_since_epoch'] == first
    assert info['duration']['nanoseconds'] == last - first
    ft = next(
        t for t in info['topics_with_message_count'] if t['topic_metadata']['name'] == '/wrist_ft'
    )
    assert ft['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert ft['topic_metadata']['type_description_hash'].startswith('RIHS01_')


def test_rosbags_reads_directory_and_lone_file(written):
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    directory, msgs, log_times = written
    for path in (directory, directory / 'headless_0.mcap'):
        with Reader(path) as reader:
            assert reader.message_count == sum(len(v) for v in msgs.values())
            assert {c.topic: c.msgcount for c in reader.connections} == {
                t: len(v) for t, v in msgs.items()
            }
            got: dict[str, list[tuple[int, bytes]]] = {}
            for conn, t, raw in reader.messages():
                got.setdefault(conn.topic, []).append((t, raw))
        for topic, cls in TYPES.items():
            assert [t for t, _ in got[topic]] == log_times[topic]
            assert [deserialize_message(raw, cls) for _, raw in got[topic]] == msgs[topic], topic
    with AnyReader([directory]) as reader:  # rosbags' own CDR decoder from the bag's schemas
        decoded = [
            reader.deserialize(raw, c.msgtype)
            for c, _, raw in reader.messages()
            if c.topic == '/joint_states'
        ]
    assert [list(m.name) for m in decoded] == [list(m.name) for m in msgs['/joint_states']]
    assert [list(m.position) for m in decoded] == [list(m.position) for m in msgs['/joint_states']]


def test_mcap_ros2_decoder_and_crcs(written):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    directory, msgs, log_times = written
    with open(directory / 'headless_0.mcap', 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == sum(
            len(v) for v in msgs.values()
        )
        assert summary.statistics.chunk_count > 3
        assert reader.get_header().profile == 'ros2'
        per_topic: dict[str, list] = {}
        for schema, channel, message, decoded in reader.iter_decoded_messages(
            log_time_order=False
        ):
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            per_topic.setdefault(channel.topic, []).append((message, decoded))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert json.loads(metadata['phri_run']['timeline']) == {'phases': [{'t': 0.0, 'force': 10.0}]}
    wrenches = per_topic['/wrist_ft']
    assert [d.wrench.force.z for _, d in wrenches] == [m.wrench.force.z for m in msgs['/wrist_ft']]
    # publish time = header stamp for stamped types, = log time otherwise
    assert [m.publish_time for m, _ in wrenches] == [
        s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for s in msgs['/wrist_ft']
    ]
    clocks = per_topic['/clock']
    assert [m.publish_time for m, _ in clocks] == [m.log_time for m, _ in clocks]
    for topic, items in per_topic.items():
        times = [m.log_time for m, _ in items]
        assert times == sorted(times) and times == log_times[topic]
    from mcap_ros2.reader import read_ros2_messages

    joint_states = [
        m.ros_msg
        for m in read_ros2_messages(str(directory / 'headless_0.mcap'), topics=['/joint_states'])
    ]
    assert [list(m.effort) for m in joint_states] == [
        list(m.effort) for m in msgs['/joint_states']
    ]


def test_every_mcap_record_comes_from_the_library(written):
    """
    The Header names mcap-python as the writer; the summary indexes every chunk.

    The summary the library wrote indexes every chunk and the metadata record (what an indexed
    reader such as Foxglove seeks by).
    """
    from mcap.reader import make_reader
    from mcap.writer import LIBRARY_IDENTIFIER

    directory, msgs, _ = written
    with open(directory / 'headless_0.mcap', 'rb') as fh:
        reader = make_reader(fh)
        library = reader.get_header().library
        assert library.startswith(LIBRARY_IDENTIFIER + ' ')
        summary = reader.get_summary()
        assert summary is not None
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count > 3
        assert all(index.message_index_offsets for index in summary.chunk_indexes)
        assert [i.name for i in summary.metadata_indexes] == ['phri_run']
        by_topic = {
            c.topic: n
            for c, n in (
                (summary.channels[cid], n)
                for cid, n in summary.statistics.channel_message_counts.items()
            )
        }
        assert by_topic == {t: len(v) for t, v in msgs.items()}
        # the message indexes point at the messages (read in log-time order through them)
        topics_in_order = [
            channel.topic for _, channel, _ in reader.iter_messages(topics=['/clock'])
        ]
        assert topics_in_order == ['/clock'] * N
    assert read_mcap(directory).library == library


def test_schema_text_is_rosbag2_full_definition(written):
    directory, _, _ = written
    contents = read_mcap(directory / 'headless_0.mcap', with_data=False)
    schemas = {c.msg_type: c.schema_text for c in contents.channels.values()}
    assert set(schemas) == {type_name(c) for c in TYPES.values()}
    js = schemas['sensor_msgs/msg/JointState']
    share = msgdefs.interface_file('sensor_msgs/msg/JointState').parent
    parts = js.split('\n' + '=' * 80 + '\n')
    assert parts[0] == (share / 'JointState.msg').read_text()
    assert [p.splitlines()[0] for p in parts[1:]] == [
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]
    assert parts[1].split('\n', 1)[1] == msgdefs.interface_file('std_msgs/msg/Header').read_text()
    diag = schemas['diagnostic_msgs/msg/DiagnosticArray']
    heads = [line for line in diag.splitlines() if line.startswith('MSG: ')]
    assert heads == [
        'MSG: diagnostic_msgs/DiagnosticStatus',
        'MSG: diagnostic_msgs/KeyValue',
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]


def test_one_reader_returns_what_rosbags_reads(written):
    from rosbags.rosbag2 import Reader

    directory, msgs, log_times = written
    contents = read_mcap(directory)
    assert contents.finalized and contents.complete and contents.problems == []
    run = contents.metadata_record('phri_run')
    assert run is not None and run['scenario'] == 'plane_friction'
    assert json.loads(run['timeline'])['phases'][0]['force'] == 10.0
    with Reader(directory) as reader:
        expected = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
    assert [(m.topic, m.log_time_ns, m.data) for m in contents.messages] == expected
    assert [m.sequence for m in contents.messages if m.topic == '/clock'] == list(range(N))
    only = read_mcap(directory, ['/joint_states'], with_data=False)
    assert [m.log_time_ns for m in only.messages] == log_times['/joint_states']
    assert {m.data for m in only.messages} == {b''} and len(only.channels) == len(TYPES)
    text = bag_info(directory)
    assert 'State:             finalized' in text
    assert '/joint_states | Type: sensor_msgs/msg/JointState | Count: 400' in text


def test_write_msg_refuses_what_serialize_message_gets_wrong(tmp_path):
    """
    write_msg refuses a message with an empty float64/int64/uint64 sequence.

    rclpy's serialize_message returns the right CDR followed by garbage bytes when such a sequence
    is empty (rosbags then rejects the message): write_msg refuses such a message with an error
    naming the field, at any depth, and writes the others.
    """
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterValue
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    no_effort = JointState(name=list(JOINTS), position=[0.1] * 7, velocity=[0.0] * 7, effort=[])
    with pytest.raises(Exception, match='size mismatch'):  # the trap, as rosbags sees it
        store.deserialize_cdr(serialize_message(no_effort), 'sensor_msgs/msg/JointState')
    event = ParameterEvent(
        node='/n',
        new_parameters=[Parameter(name='p', value=ParameterValue(type=3, double_value=1.0))],
    )
    full = JointState(name=list(JOINTS), position=[0.1] * 7, velocity=[0.0] * 7, effort=[1.0] * 7)
    full.header.frame_id = 'base'
    with BagWriter(tmp_path / 'b', min_free_bytes=0) as writer:
        writer.add_topic('/js', 'sensor_msgs/msg/JointState')
        writer.add_topic('/parameter_events', 'rcl_interfaces/msg/ParameterEvent')
        with pytest.raises(
            BagError, match="field 'effort' of the sensor_msgs/msg/JointState is an empty"
        ):
            writer.write_msg('/js', no_effort, 1)
        with pytest.raises(BagError, match=r"'new_parameters\[0\]\.value\.integer_array_value'"):
            writer.write_msg('/parameter_events', event, 2)
        writer.write_msg('/js', full, 3)
        writer.write_msg(
            '/parameter_events', ParameterEvent(node='/n'), 4
        )  # empty lists of messages are fine
        assert writer.message_count() == 2
    with Reader(tmp_path / 'b') as reader:
        got = {c.topic: store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()}
    assert list(got['/js'].effort) == [1.0] * 7 and got['/js'].header.frame_id == 'base'
    assert got['/parameter_events'].node == '/n'


def record_ends(data: bytes) -> list[tuple[str, int]]:
    """
    Return (record type, offset of its end) of each record of an MCAP file.

    Read by mcap's StreamReader.
    """
    import io

    from mcap.stream_reader import StreamReader

    stream = io.BytesIO(data)
    return [
        (type(record).__name__, stream.tell())
        for record in StreamReader(stream, emit_chunks=True).records
    ]


def snapshot_writes(tmp_path: Path) -> tuple[list[bytes], list[int], Path]:
    """
    Write a bag chunk by chunk and keep a copy of the file after each flush.

    That is what a SIGKILL between writes leaves on disk.

    Returns the snapshots and the message count in each.
    """
    directory = tmp_path / 'crash'
    snapshots, counts = [], []
    writer = BagWriter(directory, chunk_size=1 << 30, min_free_bytes=0, fsync=False)
    writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    writer.add_metadata('phri_run', {'scenario': 'x', 'timeline': '{}'})
    msgs = make_messages(random.Random(1))['/joint_states']
    for i, msg in enumerate(msgs):
        writer.write_msg('/joint_states', msg, 10**9 + i * 10**6)
        if i % 50 == 49:
            writer.flush()
            snapshots.append(writer.path.read_bytes())
            counts.append(i + 1)
    writer.write_msg('/joint_states', msgs[0], 10**9 + N * 10**6)  # in memory only when "killed"
    return snapshots, counts, writer.path


def test_file_is_valid_mcap_after_every_write(tmp_path, monkeypatch):
    """
    Each pwrite leaves a file that opens in rosbags, with every message written so far.

    A pwrite is the library's chunk, its message indexes or a metadata record; the file holds every
    message of the chunks written so far.
    """
    import os

    from rosbags.rosbag2 import Reader

    copies: list[bytes] = []
    real_pwrite = os.pwrite

    def pwrite_and_copy(fd: int, data: bytes, offset: int) -> int:
        written = real_pwrite(fd, data, offset)
        copies.append(os.pread(fd, 1 << 24, 0))
        return written

    monkeypatch.setattr(os, 'pwrite', pwrite_and_copy)
    snapshots, counts, path = snapshot_writes(tmp_path)
    monkeypatch.undo()
    assert len(copies) >= 2 * len(counts) + 2  # chunk and message indexes are separate writes
    seen = []
    for copy in copies[2:]:  # after the magic and the header
        path.write_bytes(copy)
        with Reader(path) as reader:
            seen.append(len(list(reader.messages())))
    assert seen == sorted(seen) and set(seen) == {0, *counts}


def test_killed_writer_leaves_an_openable_bag(tmp_path):
    from rosbags.rosbag2 import Reader

    snapshots, counts, path = snapshot_writes(tmp_path)
    directory = path.parent
    meta = yaml.safe_load((directory / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['message_count'] == counts[-1]  # metadata.yaml follows the last finalized chunk
    for snap, count in zip(snapshots, counts):
        path.write_bytes(snap)
        with Reader(path) as reader:  # no summary, still a valid MCAP file
            assert reader.message_count == count
            assert len(list(reader.messages())) == count
    with Reader(directory) as reader:
        assert reader.message_count == counts[-1]
    killed = read_mcap(directory)
    assert not killed.finalized and killed.complete and len(killed.messages) == counts[-1]
    result = repair_bag(directory)
    assert result.messages == counts[-1] and not result.was_finalized
    repaired = read_mcap(path)
    assert repaired.finalized and repaired.complete
    assert [m.data for m in repaired.messages] == [m.data for m in killed.messages]
    assert repaired.metadata_record('phri_run') == {'scenario': 'x', 'timeline': '{}'}
    info = yaml.safe_load((directory / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == counts[-1] and info['relative_file_paths'] == [path.name]


def test_repair_recovers_a_write_cut_in_the_middle(tmp_path):
    """
    A SIGKILL during a pwrite leaves a prefix of the new data over the old trailer.

    Repair keeps every complete chunk (loses at most the chunk being written).
    """
    from rosbags.rosbag2 import Reader

    snapshots, counts, path = snapshot_writes(tmp_path)
    previous_end = len(snapshots[-2]) - len(PROVISIONAL_TRAILER)
    chunk_end = [end for kind, end in record_ends(snapshots[-1]) if kind == 'Chunk'][-1]
    rng = random.Random(7)
    cuts = rng.sample(range(previous_end + 1, chunk_end), 3) + rng.sample(
        range(chunk_end, len(snapshots[-1]) - 1), 3
    )
    for cut in cuts:
        directory = tmp_path / f'cut{cut}'
        shutil.copytree(path.parent, directory)
        (directory / path.name).write_bytes(snapshots[-1][:cut])
        with pytest.raises(Exception):
            Reader(directory / path.name).open()  # no footer: only repair can open it
        result = repair_bag(directory)
        assert not result.was_complete and result.problems
        expected = (
            counts[-2] if cut < chunk_end else counts[-1]
        )  # cut in the chunk, or in its indexes after it
        assert result.messages == expected
        with Reader(directory) as reader:
            assert reader.message_count == expected
            assert len(list(reader.messages())) == expected


def test_damaged_chunk_is_skipped_not_fatal(tmp_path):
    snapshots, counts, path = snapshot_writes(tmp_path)
    data = bytearray(snapshots[-1])
    start = len(snapshots[0]) - len(PROVISIONAL_TRAILER)  # the second chunk record starts here
    assert data[start] == 0x06
    data[start + 200] ^= 0xFF  # flip a byte inside its compressed data
    path.write_bytes(bytes(data))
    result = repair_bag(path.parent)
    assert not result.was_complete and result.messages == counts[-1] - 50


def test_unwritable_and_existing_outputs_are_clear_errors(tmp_path):
    existing = tmp_path / 'taken'
    existing.mkdir()
    (existing / 'metadata.yaml').write_text('x')
    with pytest.raises(BagError, match='already exists'):
        BagWriter(existing)
    locked = tmp_path / 'locked'
    locked.mkdir()
    locked.chmod(0o500)
    try:
        import os

        if os.geteuid() != 0:  # root ignores permission bits
            with pytest.raises(BagError, match='no write permission'):
                BagWriter(locked / 'bag')
    finally:
        locked.chmod(0o700)
    with pytest.raises(BagError, match='not a directory'):
        (tmp_path / 'file').write_text('')
        BagWriter(tmp_path / 'file' / 'bag')
    with pytest.raises(BagError, match='MB free'):
        BagWriter(tmp_path / 'huge', min_free_bytes=1 << 62)
    with BagWriter(tmp_path / 'ok', min_free_bytes=0) as writer:
        with pytest.raises(BagError, match='add_topic'):
            writer.write('/nope', b'\x00\x01\x00\x00', 1)
        with pytest.raises(BagError, match='pkg/msg/Type'):
            writer.add_topic('/x', 'JointState')
        with pytest.raises(BagError, match='no .msg file'):
            writer.add_topic('/x', 'no_such_msgs/msg/Thing')


def test_qos_description_round_trip():
    profiles = [
        QosProfileDescription(),
        QosProfileDescription(
            reliability='best_effort',
            durability='transient_local',
            depth=1,
            deadline=(0, 5_000_000),
        ),
    ]
    text = msgdefs.offered_qos_yaml(profiles)
    assert text.startswith('- history: keep_last\n  depth: 10\n  reliability: reliable\n')
    assert msgdefs.parse_offered_qos(text) == profiles
    # metadata version <= 8 stored enum numbers
    assert msgdefs.parse_offered_qos(
        '- history: 1\n  depth: 3\n  reliability: 2\n  durability: 1\n  liveliness: 1\n'
    ) == [QosProfileDescription(depth=3, reliability='best_effort', durability='transient_local')]


def test_lz4_and_uncompressed(tmp_path):
    from rosbags.rosbag2 import Reader

    for compression in ('lz4', 'none'):
        with BagWriter(
            tmp_path / compression, compression=compression, chunk_size=2048, min_free_bytes=0
        ) as writer:
            writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
            for i in range(300):
                writer.write_msg('/clock', Clock(clock=stamp(i)), 10**9 + i)
        with Reader(tmp_path / compression) as reader:
            assert len([deserialize_message(raw, Clock) for _, _, raw in reader.messages()]) == 300


def test_disk_full_mid_run_raises_and_keeps_finalized_chunks(tmp_path, monkeypatch):
    """
    A failing write (ENOSPC) is an OSError to the caller.

    Chunks written before stay readable.
    """
    import errno
    import os

    from rosbags.rosbag2 import Reader

    writer = BagWriter(tmp_path / 'full', chunk_size=1 << 30, min_free_bytes=0, fsync=False)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    for i in range(100):
        writer.write_msg('/clock', Clock(clock=stamp(i)), 10**9 + i)
    writer.flush()
    for i in range(100, 150):
        writer.write_msg('/clock', Clock(clock=stamp(i)), 10**9 + i)

    def no_space(*_args):
        raise OSError(errno.ENOSPC, 'No space left on device')

    monkeypatch.setattr(os, 'pwrite', no_space)
    with pytest.raises(OSError, match='No space'):
        writer.flush()
    with pytest.raises(OSError):
        writer.close()
    monkeypatch.undo()
    with Reader(tmp_path / 'full') as reader:
        assert reader.message_count == 100


def test_garbage_header_stamp_falls_back_to_log_time(tmp_path):
    with BagWriter(tmp_path / 'g', min_free_bytes=0) as writer:
        writer.add_topic('/ft', 'geometry_msgs/msg/WrenchStamped')
        ft = WrenchStamped()
        ft.header.stamp.sec = -5
        writer.write_msg('/ft', ft, 1234)
        writer.write('/ft', b'\x00\x01\x00\x00', 1235)  # too short for a header: still recorded
    assert [
        (m.log_time_ns, m.publish_time_ns) for m in read_mcap(tmp_path / 'g').messages
    ] == [(1234, 1234), (1235, 1235)]
