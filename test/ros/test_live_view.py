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
``phri demo --foxglove``'s server: a Foxglove client sees the channels and gets the arm's TF.

The client is a minimal WebSocket client on the standard library (RFC 6455) speaking the Foxglove
WebSocket protocol: it reads the server's ``advertise`` messages, subscribes to ``/tf`` and
decodes what arrives with rosbags.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time

from phri_controller.apps.live_view import LiveView, shipped_layout_topics
from phri_controller.description import topics
from phri_controller.description.frames import FrameTree
from phri_controller.description.robot import load_robot, robot_description
import pytest

pytestmark = pytest.mark.ros


class FoxgloveClient:
    """A WebSocket client of a Foxglove server: text frames are JSON ops, binary are data."""

    def __init__(self, port: int) -> None:
        self.sock = socket.create_connection(('127.0.0.1', port), timeout=5.0)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                'GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n'
                f'Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n'
                'Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n'
            ).encode()
        )
        response = b''
        while b'\r\n\r\n' not in response:
            response += self.sock.recv(1)
        assert b' 101 ' in response.split(b'\r\n')[0], response
        self.sock.settimeout(0.05)
        self.buffer = b''

    def send_json(self, op: dict) -> None:
        payload, mask = json.dumps(op).encode(), os.urandom(4)
        assert len(payload) < 126
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.sock.sendall(bytes([0x81, 0x80 | len(payload)]) + mask + masked)

    def frames(self) -> list[tuple[int, bytes]]:
        """Return the complete frames received so far: (opcode, payload)."""
        try:
            while True:
                chunk = self.sock.recv(65536)
                if not chunk:
                    break
                self.buffer += chunk
        except (socket.timeout, BlockingIOError):
            pass
        out = []
        while len(self.buffer) >= 2:
            opcode, length = self.buffer[0] & 0x0F, self.buffer[1] & 0x7F
            head = 2
            if length == 126:
                length, head = struct.unpack('>H', self.buffer[2:4])[0], 4
            elif length == 127:
                length, head = struct.unpack('>Q', self.buffer[2:10])[0], 10
            if len(self.buffer) < head + length:
                break
            out.append((opcode, self.buffer[head:head + length]))
            self.buffer = self.buffer[head + length:]
        return out

    def close(self) -> None:
        self.sock.close()


def test_the_live_view_advertises_the_topics_and_serves_the_arms_tf(ros_client):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.typesys import get_typestore, Stores
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    profile = load_robot('baxter')
    node = ros_client.node
    latched = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    pub_description = node.create_publisher(String, topics.ROBOT_DESCRIPTION, latched)
    pub_joints = node.create_publisher(JointState, topics.JOINT_STATES, 10)
    forwarded = [
        (topics.ROBOT_DESCRIPTION, 'std_msgs/msg/String'),
        (topics.JOINT_STATES, 'sensor_msgs/msg/JointState'),
    ]
    view = LiveView(node, forwarded, port=0)
    client = FoxgloveClient(view.port)
    try:
        pub_description.publish(String(data=robot_description(profile)))
        state = JointState(name=list(profile.joints), position=list(profile.posture('down')))
        state.velocity = state.effort = [0.0] * profile.n
        channels: dict[str, dict] = {}
        tf_messages: list[bytes] = []
        subscribed = False
        deadline = time.monotonic() + 20.0
        stamp = 1
        while not tf_messages and time.monotonic() < deadline:
            state.header.stamp.sec = stamp  # a new 10 ms slot every time: a /tf each
            stamp += 1
            pub_joints.publish(state)
            ros_client.spin_until(lambda: False, 0.05)
            for opcode, payload in client.frames():
                if opcode == 1:
                    op = json.loads(payload)
                    if op.get('op') == 'advertise':
                        channels.update({c['topic']: c for c in op['channels']})
                elif opcode == 2 and payload[0] == 1:  # messageData: op, sub id, time, data
                    tf_messages.append(payload[1 + 4 + 8:])
            if topics.TF in channels and not subscribed:
                tf_id = channels[topics.TF]['id']
                client.send_json(
                    {'op': 'subscribe', 'subscriptions': [{'id': 7, 'channelId': tf_id}]}
                )
                subscribed = True
        own = {topics.resolve(topics.ROBOT_DESCRIPTION), topics.resolve(topics.JOINT_STATES)}
        assert own | {topics.TF, topics.TF_STATIC} <= set(channels), sorted(channels)
        assert channels[topics.TF]['schemaName'] == 'tf2_msgs/msg/TFMessage'
        assert channels[topics.TF]['encoding'] == 'cdr'
        assert 'geometry_msgs/TransformStamped[] transforms' in channels[topics.TF]['schema']
        assert tf_messages, 'no /tf message reached the client'
        store = get_typestore(Stores.ROS2_JAZZY)
        msg = store.deserialize_cdr(tf_messages[0], 'tf2_msgs/msg/TFMessage')
        tree = FrameTree(robot_description(profile))
        assert [t.child_frame_id for t in msg.transforms] == [
            t.child for t in tree.moving_transforms(dict(zip(profile.joints, state.position)))
        ]
    finally:
        client.close()
        view.close()


def test_the_live_view_serves_what_the_layout_plots():
    wanted = shipped_layout_topics()
    assert topics.resolve(topics.ROBOT_DESCRIPTION) in wanted
    assert topics.resolve(topics.SURFACE_MARKERS) in wanted
    assert '/phri_controller/wrench_filtered' in wanted
