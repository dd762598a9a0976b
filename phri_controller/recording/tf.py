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
``/tf`` and ``/tf_static`` in a bag, as ``tf2_msgs/msg/TFMessage``, without the tf2_msgs package.

The PyPI ROS wheels have no tf2_msgs, so rclpy cannot make a TFMessage here; a bag can still
carry one: its definition is in :data:`~phri_controller.recording.msgdefs.BUILTIN_DEFINITIONS`
and :func:`encode_tf_message` writes its CDR (little endian, XCDR1 as Fast DDS sends it).
:class:`TfSource` turns a robot description and joint states into those messages with the pure
:class:`~phri_controller.description.frames.FrameTree`, so a bag recorded from the sim's
``/joint_states`` and ``/robot_description`` shows the arm in Foxglove or RViz.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
import struct
from typing import Any, Callable, Protocol

from phri_controller.description import topics
from phri_controller.description.frames import FrameTree, positions_by_name, Transform
from phri_controller.recording.msgdefs import header_stamp_ns, QosProfileDescription
from phri_controller.recording.writer import BagWriter

TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
# what tf2_ros's broadcasters offer: /tf reliable, /tf_static latched (transient local)
TF_QOS = QosProfileDescription(depth=100)
TF_STATIC_QOS = QosProfileDescription(depth=1, durability='transient_local')
CDR_LE = b'\x00\x01\x00\x00'  # encapsulation: CDR, little endian


class _Cdr:
    """A little-endian CDR buffer; alignment counts from the end of the encapsulation header."""

    def __init__(self) -> None:
        self.body = bytearray()

    def align(self, size: int) -> None:
        self.body += b'\x00' * (-len(self.body) % size)

    def uint32(self, value: int) -> None:
        self.align(4)
        self.body += struct.pack('<I', value)

    def int32(self, value: int) -> None:
        self.align(4)
        self.body += struct.pack('<i', value)

    def string(self, value: str) -> None:
        data = value.encode() + b'\x00'
        self.uint32(len(data))
        self.body += data

    def float64s(self, values: Iterable[float]) -> None:
        self.align(8)
        for v in values:
            self.body += struct.pack('<d', float(v))


def encode_tf_message(transforms: Iterable[Transform], stamp_ns: int) -> bytes:
    """
    Return the CDR bytes of a ``tf2_msgs/msg/TFMessage``: each transform stamped ``stamp_ns``.

    ``header.frame_id`` is the parent, ``child_frame_id`` the child (tf2's convention: the
    transform maps child coordinates into the parent's). ValueError on a negative stamp.
    """
    if stamp_ns < 0:
        raise ValueError(f'TF stamp must be >= 0 ns, got {stamp_ns}')
    items = list(transforms)
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    cdr = _Cdr()
    cdr.uint32(len(items))
    for t in items:
        cdr.int32(sec)
        cdr.uint32(nanosec)
        cdr.string(t.parent)
        cdr.string(t.child)
        cdr.float64s(t.translation)
        cdr.float64s(t.rotation)
    return CDR_LE + bytes(cdr.body)


def add_tf_topics(writer: BagWriter) -> None:
    """Declare ``/tf`` and ``/tf_static`` (TFMessage, with the tf2_ros broadcasters' QoS)."""
    writer.add_topic(topics.TF, TF_MESSAGE, TF_QOS)
    writer.add_topic(topics.TF_STATIC, TF_MESSAGE, TF_STATIC_QOS)


class TfSource:
    """
    The TF messages of one robot description: the static tree once, the joints at each state.

    ``extra_static``: transforms that are not the robot's (the surface in the base frame).
    """

    def __init__(self, urdf_text: str, extra_static: Iterable[Transform] = ()) -> None:
        self.tree = FrameTree(urdf_text)
        self.extra_static = list(extra_static)

    def static_message(self, stamp_ns: int) -> bytes:
        """Return the ``/tf_static`` message: every fixed joint, and the extra transforms."""
        return encode_tf_message(self.tree.static_transforms() + self.extra_static, stamp_ns)

    def message(self, positions: Mapping[str, float], stamp_ns: int) -> bytes:
        """Return the ``/tf`` message of one joint state (positions by joint name)."""
        return encode_tf_message(self.tree.moving_transforms(positions), stamp_ns)


class TfSink(Protocol):
    """Where derived TF goes: a bag (:class:`BagSink`) or a live view's channels."""

    def declare(self) -> None:
        """Make ``/tf`` and ``/tf_static`` ready to be written (called before the first)."""

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Write one CDR-serialized TFMessage."""


class BagSink:
    """A :class:`TfSink` that writes to a bag."""

    def __init__(self, writer: BagWriter) -> None:
        self.writer = writer

    def declare(self) -> None:
        add_tf_topics(self.writer)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        self.writer.write(topic, data, log_time_ns)


class DerivedTf:
    """
    ``/tf`` and ``/tf_static`` from raw ``/robot_description`` and ``/joint_states`` messages.

    ``joint_states`` and ``robot_description`` are the resolved names of those two topics (by
    default the root namespace's; the recorder passes its own namespace's).

    Feed each raw (CDR) message to :meth:`callback_for` its topic's callback. ``/tf`` is written
    for the first joint state of every ``period_s`` of joint-state stamps (0: every one), stamped
    as that state. Joint states before the description give no TF (there is no tree yet), a new
    description rebuilds the tree and writes ``/tf_static`` again, and a joint state that lacks
    one of the tree's joints (another robot's) is passed over.
    """

    def __init__(
        self,
        sink: TfSink,
        period_s: float,
        *,
        joint_states: str = topics.resolve(topics.JOINT_STATES),
        robot_description: str = topics.resolve(topics.ROBOT_DESCRIPTION),
    ) -> None:
        if period_s < 0:
            raise ValueError(f'TF period must be >= 0 s, got {period_s}')
        self.sink = sink
        self.topics = {robot_description: self.on_description, joint_states: self.on_joint_state}
        self.period_ns = int(round(period_s * 1e9))
        self.source: TfSource | None = None
        self.last_slot: int | None = None
        self.declared = False
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        self._deserialize = deserialize_message
        self._joint_state, self._string = JointState, String

    def callback_for(self, topic: str) -> Callable[[bytes, int], None] | None:
        """Return the callback (raw bytes, receive time ns) that derives TF from ``topic``."""
        return self.topics.get(topic)

    def on_description(self, data: bytes, now: int) -> None:
        """Take a new robot description (ValueError if it is no usable URDF: no TF until one)."""
        self.source = None
        text: Any = self._deserialize(data, self._string).data
        source = TfSource(text)
        if not self.declared:
            self.sink.declare()
            self.declared = True
        self.source = source
        self.sink.write(topics.TF_STATIC, source.static_message(now), now)

    def on_joint_state(self, data: bytes, now: int) -> None:
        """Write ``/tf`` for this joint state if it opens a new period."""
        if self.source is None:
            return
        stamp = header_stamp_ns(data)
        slot = stamp // self.period_ns if self.period_ns else stamp
        if slot == self.last_slot:
            return
        msg = self._deserialize(data, self._joint_state)
        positions = positions_by_name(msg.name, msg.position)
        if not all(j in positions for j in self.source.tree.joint_names):
            return
        self.last_slot = slot
        self.sink.write(topics.TF, self.source.message(positions, stamp), now)
