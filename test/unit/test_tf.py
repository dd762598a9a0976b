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
The 3D view: TF of the arm, the surface markers, portable mesh URIs and the Foxglove layout.

Judged by independent readers: PyBullet's forward kinematics for the frame tree, rosbags and
mcap_ros2 (Foxglove's decoder) for the bag's TFMessage, the controller's own tool pose for the
composed base -> tool chain, and the shipped layout against the topics of a headless bag.
"""

from __future__ import annotations

import json
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
from phri_controller.apps.headless import run_scenario
from phri_controller.description.files import config_dir, example_robot_data_dir
from phri_controller.description.frames import compose, FrameTree, SURFACE_FRAME, Transform
from phri_controller.description.robot import (
    load_robot,
    robot_description,
    SENSOR_FRAME,
    TOOL_FRAME,
    write_urdf,
)
from phri_controller.description.scenario import load_scenario, merged
from phri_controller.recording.tf import encode_tf_message, TfSource
import pinocchio as pin
import pytest
from sim_bridge.world import world_for

LAYOUT = config_dir() / 'foxglove' / 'phri_layout.json'
# what Foxglove's 3D panel reads from each topic it shows
THREE_D_TYPES = {
    '/robot_description': 'std_msgs/msg/String',
    '/sim/surface_markers': 'visualization_msgs/msg/MarkerArray',
    '/phri_controller/tool_pose': 'geometry_msgs/msg/PoseStamped',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/tf_static': 'tf2_msgs/msg/TFMessage',
}


def _transform(msg) -> Transform:
    t, r = msg.transform.translation, msg.transform.rotation
    return Transform(
        msg.header.frame_id,
        msg.child_frame_id,
        np.array([t.x, t.y, t.z]),
        np.array([r.x, r.y, r.z, r.w]),
    )


def _stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _angle_deg(r1: np.ndarray, r2: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(pin.log3(r1.T @ r2))))


@pytest.mark.parametrize('robot', ['baxter', 'panda', 'jaco2'])
def test_every_link_chains_to_the_base_where_pybullet_puts_it(robot):
    """The TF tree (Pinocchio) against PyBullet's forward kinematics of the plant, 3 postures."""
    profile = load_robot(robot)
    scenario = load_scenario('plane_friction')  # the plant's tool as the description's
    scenario['sim_bridge'] = merged(
        scenario['sim_bridge'], {'model_mismatch': {'tool_r_off': 0.0, 'tool_r_R': 0.0}}
    )
    world = world_for(scenario, profile)
    try:
        tree = FrameTree(world.description)
        assert tree.joint_names == profile.joints
        assert tree.root == profile.base_frame
        static = tree.static_transforms()
        rng = np.random.default_rng(3)
        start = np.array(next(iter(profile.postures.values())))
        for q in (start, start + rng.uniform(-0.3, 0.3, profile.n), start - 0.2):
            world.set_joint_state(q)
            frames = static + tree.moving_transforms(dict(zip(profile.joints, q)))
            for link in tree.links:  # every link of the URDF, the sensor and the tool included
                chain = compose(frames, profile.base_frame, link)
                if link == profile.base_frame:
                    continue  # PyBullet's world: no link state
                position, quat = world.frame_pose(link)
                rotation = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
                assert np.linalg.norm(chain[:3, 3] - position) < 1e-6, link
                assert _angle_deg(chain[:3, :3], rotation) < 1e-4, link
        assert {SENSOR_FRAME, TOOL_FRAME} <= set(tree.links)
    finally:
        world.close()


def test_the_sims_tf_message_carries_the_transform():
    """The sim's TransformStamped (published where tf2_msgs exists) holds the transform."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import TransformStamped
    from sim_bridge.publishing import fill_transform

    t = Transform('base', 'tool', np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.6, 0.0, 0.8]))
    msg = fill_transform(TransformStamped(), t, Time(sec=3, nanosec=5))
    assert (msg.header.frame_id, msg.child_frame_id) == ('base', 'tool')
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 5)
    r, p = msg.transform.rotation, msg.transform.translation
    assert [p.x, p.y, p.z, r.x, r.y, r.z, r.w] == [0.1, -0.2, 0.3, 0.0, 0.6, 0.0, 0.8]


def test_a_frame_off_the_tree_is_refused():
    profile = load_robot('panda')
    tree = FrameTree(robot_description(profile))
    frames = tree.static_transforms()  # no moving transforms: the arm's chain is cut
    with pytest.raises(ValueError, match='does not chain'):
        compose(frames, profile.base_frame, TOOL_FRAME)
    with pytest.raises(ValueError, match='lack'):
        tree.moving_transforms({'panda_joint1': 0.0})
    with pytest.raises(ValueError, match='not XML'):
        FrameTree('<robot')
    with pytest.raises(ValueError, match='no URDF'):
        FrameTree('<robot name="empty"/>')


def test_the_tf_message_is_the_cdr_rosbags_writes():
    from rosbags.typesys import get_typestore, Stores

    profile = load_robot('baxter')
    source = TfSource(robot_description(profile))
    q = profile.posture('down')
    data = source.message(dict(zip(profile.joints, q)), 12_345_678_901)
    store = get_typestore(Stores.ROS2_JAZZY)
    msg = store.deserialize_cdr(data, 'tf2_msgs/msg/TFMessage')
    assert store.serialize_cdr(msg, 'tf2_msgs/msg/TFMessage') == data
    expected = source.tree.moving_transforms(dict(zip(profile.joints, q)))
    assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [
        (t.parent, t.child) for t in expected
    ]
    assert all(_stamp_ns(t.header) == 12_345_678_901 for t in msg.transforms)
    got = _transform(msg.transforms[3])
    assert np.allclose(got.translation, expected[3].translation)
    assert np.allclose(got.rotation, expected[3].rotation)
    with pytest.raises(ValueError):
        encode_tf_message(expected, -1)


def test_robot_description_names_meshes_by_uri_and_pybullet_gets_paths():
    profile = load_robot('baxter')
    description = ET.fromstring(robot_description(profile))
    meshes = [m.get('filename', '') for m in description.iter('mesh')]
    assert meshes and all(m.startswith(('package://', 'file://')) for m in meshes)
    share = example_robot_data_dir()
    for uri in meshes:  # each resolves on this machine the way a viewer resolves it
        if uri.startswith('package://example-robot-data/'):
            assert (share / uri.removeprefix('package://example-robot-data/')).is_file(), uri
        else:
            assert Path(uri.removeprefix('file://')).is_file(), uri
    plain = [m.get('filename', '') for m in ET.parse(write_urdf(profile)).iter('mesh')]
    assert plain and all(Path(m).is_file() for m in plain)


@pytest.fixture(scope='module')
def headless_bag(tmp_path_factory) -> Path:
    """Return a 1 s headless run's bag (the same topics a ROS run records)."""
    return run_scenario(
        'plane_friction', duration=1.0, bag_dir=tmp_path_factory.mktemp('tf') / 'bag'
    ).bag


def _decoded(bag: Path, topics: list[str]) -> dict[str, list]:
    """Return each topic's messages as Foxglove's own decoder (mcap_ros2) reads them."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list] = {t: [] for t in topics}
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=topics):
            out[channel.topic].append(msg)
    return out


def test_the_bags_tf_gives_the_controllers_tool_pose(headless_bag):
    """
    /tf + /tf_static composed base -> tool, as a viewer does, against /phri_controller/tool_pose.

    Decoded with mcap_ros2 (Foxglove's decoder); the same stamps, < 1 mm and < 0.1 deg.
    """
    msgs = _decoded(headless_bag, ['/tf', '/tf_static', '/phri_controller/tool_pose'])
    assert len(msgs['/tf_static']) == 1
    static = [_transform(t) for t in msgs['/tf_static'][0].transforms]
    assert SURFACE_FRAME in {t.child for t in static}
    moving = {_stamp_ns(m.transforms[0].header): [_transform(t) for t in m.transforms]
              for m in msgs['/tf']}
    errors = []
    for pose in msgs['/phri_controller/tool_pose']:
        stamp = _stamp_ns(pose.header)
        if stamp not in moving:
            continue
        chain = compose(static + moving[stamp], pose.header.frame_id, TOOL_FRAME)
        p, o = pose.pose.position, pose.pose.orientation
        rotation = pin.Quaternion(o.w, o.x, o.y, o.z).toRotationMatrix()
        errors.append(
            (np.linalg.norm(chain[:3, 3] - [p.x, p.y, p.z]), _angle_deg(chain[:3, :3], rotation))
        )
    assert len(errors) >= 150, f'only {len(errors)} tool poses share a stamp with /tf'
    worst = np.max(errors, axis=0)
    assert worst[0] < 1e-3 and worst[1] < 0.1, f'max {worst[0]:.3g} m, {worst[1]:.3g} deg'


def test_rosbags_reads_the_bags_tf(headless_bag):
    from rosbags.highlevel import AnyReader

    with AnyReader([headless_bag]) as reader:
        conns = [c for c in reader.connections if c.topic in ('/tf', '/tf_static')]
        assert {c.msgtype for c in conns} == {'tf2_msgs/msg/TFMessage'}
        children = set()
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            children |= {t.child_frame_id for t in msg.transforms}
    profile = load_robot('baxter')
    tree = FrameTree(robot_description(profile))
    assert children == set(tree.links) - {tree.root} | {SURFACE_FRAME}


def _resolve(msg, path: list[str]):
    for name in path:
        msg = getattr(msg, name)
    return msg


def test_every_topic_of_the_layout_is_in_the_bag_with_the_type_it_needs(headless_bag):
    from rosbags.rosbag2 import Reader

    layout = json.loads(LAYOUT.read_text())
    panels = layout['configById']
    plots = [
        p['value'] for key, c in panels.items() if key.startswith('Plot!') for p in c['paths']
    ]
    states = [
        p['value']
        for key, c in panels.items()
        if key.startswith('StateTransitions!')
        for p in c['paths']
    ]
    three_d = [t for key, c in panels.items() if key.startswith('3D!') for t in c['topics']]
    assert plots and states and three_d
    assert set(three_d) | {'/tf', '/tf_static'} <= set(THREE_D_TYPES)
    with Reader(headless_bag) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    for topic in set(three_d) | {'/tf', '/tf_static'}:
        assert types.get(topic) == THREE_D_TYPES[topic], topic
    plotted = sorted({v.split('.')[0] for v in plots + states})
    msgs = _decoded(headless_bag, plotted)
    for value in plots:  # every plotted field is a number in the bag's messages
        topic, *field = value.split('.')
        assert msgs[topic], f'{topic} has no messages'
        assert isinstance(_resolve(msgs[topic][-1], field), float), value
    for value in states:  # every state panel's field is a string (the mode)
        topic, *field = value.split('.')
        assert msgs[topic], f'{topic} has no messages'
        assert isinstance(_resolve(msgs[topic][-1], field), str), value
    markers = _decoded(headless_bag, ['/sim/surface_markers'])['/sim/surface_markers']
    assert len(markers) == 1 and markers[0].markers[0].header.frame_id == 'base'


class _ListSink:
    """A TfSink that keeps what it is given."""

    def __init__(self) -> None:
        self.declared, self.written = 0, []

    def declare(self) -> None:
        self.declared += 1

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        self.written.append((topic, data, log_time_ns))


def test_derived_tf_waits_for_the_description_and_writes_one_tf_per_period():
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from phri_controller.recording.tf import DerivedTf

    profile = load_robot('panda')
    sink = _ListSink()
    tf = DerivedTf(sink, 0.005)
    on_state = tf.callback_for('/joint_states')
    state = JointState(name=list(profile.joints), position=[0.1] * profile.n)
    state.velocity = state.effort = [0.0] * profile.n

    def send(ms: int) -> None:
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(ms * 1_000_000, 10**9)
        on_state(serialize_message(state), ms)

    send(0)  # before the description: no tree, no TF
    assert sink.written == []
    tf.callback_for('/robot_description')(
        serialize_message(String(data=robot_description(profile))), 1
    )
    assert sink.declared == 1 and [w[0] for w in sink.written] == ['/tf_static']
    for ms in range(1, 21):  # 1 kHz for 20 ms: one /tf per 5 ms slot (5, 10, 15, 20 and 1)
        send(ms)
    stamps = [w[1] for w in sink.written if w[0] == '/tf']
    assert len(stamps) == 5
    other = JointState(name=['elbow'], position=[0.0])
    other.header.stamp.sec = 9  # another robot's state in a new slot: passed over
    on_state(serialize_message(other), 9)
    assert len([w for w in sink.written if w[0] == '/tf']) == 5
    assert tf.callback_for('/wrist_ft') is None
