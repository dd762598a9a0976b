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
``phri demo --foxglove``: the running graph in Foxglove, live, without tf2_msgs.

A Foxglove WebSocket server (foxglove-sdk) with one channel per topic the shipped layout
(``config/foxglove/phri_layout.json``) shows: each ROS topic's wire bytes are forwarded as they
arrive (schema encoding ``ros2msg`` with the full definition, message encoding ``cdr``, as a bag
stores them), and ``/tf``, ``/tf_static`` are derived from ``/joint_states`` and
``/robot_description`` as the recorder derives them (:class:`~phri_controller.recording.tf.
DerivedTf`). Open Foxglove, connect to ``ws://HOST:PORT`` and import the layout: the same
panels work on the live graph and on the bag.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
import json
import time
from typing import Any

from phri_controller.description import topics
from phri_controller.description.files import config_dir
from phri_controller.recording.msgdefs import message_definition_text, normalize_type
from phri_controller.recording.recorder_node import message_class
from phri_controller.recording.tf import DerivedTf, TF_MESSAGE

LAYOUT = 'phri_layout.json'
DEFAULT_PORT = 8765
TF_PERIOD = 0.01  # s of joint-state time between /tf messages: 100 Hz is plenty for a view


def layout_topics(layout: dict[str, Any]) -> list[str]:
    """Return the topics a Foxglove layout reads: its plots' and state panels' paths, 3D topics."""
    out: list[str] = []
    for key, config in layout.get('configById', {}).items():
        if key.startswith(('Plot!', 'StateTransitions!')):
            found = [p['value'].split('.')[0] for p in config.get('paths', [])]
        elif key.startswith('3D!'):
            found = list(config.get('topics', {}))
        else:
            found = []
        out += [t for t in found if t not in out]
    return out


def shipped_layout_topics() -> list[str]:
    """Return :func:`layout_topics` of the shipped layout."""
    return layout_topics(json.loads((config_dir() / 'foxglove' / LAYOUT).read_text()))


class _ChannelSink:
    """The :class:`~phri_controller.recording.tf.TfSink` of the live view: two channels."""

    def __init__(self, view: LiveView) -> None:
        self.view = view

    def declare(self) -> None:
        for topic in (topics.TF, topics.TF_STATIC):
            self.view.add_channel(topic, TF_MESSAGE)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        self.view.channels[topic].log(data, log_time=log_time_ns)


class LiveView:
    """
    A Foxglove WebSocket server fed by raw subscriptions of an rclpy node.

    ``forwarded``: (topic, type) pairs to forward; ``/joint_states`` and ``/robot_description``
    among them also give ``/tf`` and ``/tf_static``. ``port=0`` picks a free port
    (:attr:`port`). The node must be spun by its owner; :meth:`close` stops the server.
    """

    def __init__(
        self,
        node: Any,
        forwarded: Iterable[tuple[str, str]],
        *,
        host: str = '127.0.0.1',
        port: int = DEFAULT_PORT,
    ) -> None:
        import foxglove
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self._foxglove = foxglove
        self.server = foxglove.start_server(name='phri_controller', host=host, port=port)
        self.port: int = self.server.port
        self.channels: dict[str, Any] = {}
        self.tf = DerivedTf(
            _ChannelSink(self),
            TF_PERIOD,
            joint_states=node.resolve_topic_name(topics.JOINT_STATES),
            robot_description=node.resolve_topic_name(topics.ROBOT_DESCRIPTION),
        )
        self._subscriptions = []
        latched = QoSProfile(
            depth=1,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
        stream = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        latched_topics = {node.resolve_topic_name(t) for t in LATCHED}
        for name, msg_type in forwarded:
            topic = node.resolve_topic_name(name)
            self.add_channel(topic, msg_type)
            qos = latched if topic in latched_topics else stream
            self._subscriptions.append(
                node.create_subscription(
                    message_class(msg_type), topic, self.callback(topic), qos, raw=True
                )
            )

    def add_channel(self, topic: str, msg_type: str) -> None:
        """Advertise ``topic`` with its ros2msg schema (once)."""
        if topic in self.channels:
            return
        full = normalize_type(msg_type)
        schema = self._foxglove.Schema(
            name=full, encoding='ros2msg', data=message_definition_text(full).encode()
        )
        self.channels[topic] = self._foxglove.Channel(
            topic, schema=schema, message_encoding='cdr'
        )

    def callback(self, topic: str) -> Any:
        """Return the subscription callback: forward the bytes, derive TF where it applies."""
        channel = self.channels[topic]
        derive = self.tf.callback_for(topic)

        def on_message(data: bytes) -> None:
            now = time.time_ns()
            channel.log(data, log_time=now)
            if derive is not None:
                try:
                    derive(data, now)
                except ValueError:  # not a usable URDF or joint state: the view goes without TF
                    pass

        return on_message

    def close(self) -> None:
        """Stop the server."""
        self.server.stop()


LATCHED = (topics.ROBOT_DESCRIPTION, topics.SURFACE_MARKERS)  # transient local publishers


def graph_topics(node: Any, wanted: Sequence[str]) -> list[tuple[str, str]]:
    """Return (topic, type) of the ``wanted`` topics the graph has now (one type each)."""
    types = dict(node.get_topic_names_and_types())
    return [(t, types[t][0]) for t in wanted if len(types.get(t, ())) == 1]
