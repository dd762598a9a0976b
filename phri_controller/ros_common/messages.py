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
Message conversion shared by the package's nodes (message types only; no rclpy node, no math).

* Stamps: :func:`stamp_to_sec`, :func:`fill_stamp`.
* numpy <-> message: the ``fill_*`` functions write into an existing message, so a 1 kHz loop
  allocates nothing; :class:`JointStateBuffer` keeps numpy views on a JointState's arrays.
"""

from __future__ import annotations

import array
from collections.abc import Iterable, Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import (
    PoseStamped,
    TwistStamped,
    Vector3Stamped,
    WrenchStamped,
)
import numpy as np
from phri_controller.description import labels
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

NS_PER_S = 1_000_000_000

# --------------------------------------------------------------------------- time stamps


def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def fill_stamp(stamp: Time, ns: int) -> Time:
    """Write ``ns`` (>= 0) into ``stamp`` in place and return it."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nanosec
    return stamp


# --------------------------------------------------------------------------- converters


def fill_float64_array(
    msg: Float64MultiArray, values: Sequence[float] | np.ndarray
) -> Float64MultiArray:
    msg.data = array.array('d', np.asarray(values, dtype=np.float64).tobytes())
    return msg


class JointStateBuffer:
    """
    One reusable JointState with fixed joint names and numpy views on its arrays.

    ``position``, ``velocity`` and ``effort`` are writable numpy views on the message's own
    ``array('d')`` storage: writing into them updates the message without allocating.
    """

    def __init__(self, names: Iterable[str], frame_id: str = '') -> None:
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        n = len(self.msg.name)
        if n == 0:
            raise ValueError('JointStateBuffer: names must not be empty')
        self.msg.position = array.array('d', bytes(8 * n))
        self.msg.velocity = array.array('d', bytes(8 * n))
        self.msg.effort = array.array('d', bytes(8 * n))
        self.position = np.frombuffer(self.msg.position, dtype=np.float64)
        self.velocity = np.frombuffer(self.msg.velocity, dtype=np.float64)
        self.effort = np.frombuffer(self.msg.effort, dtype=np.float64)

    def fill(self, q: np.ndarray, qdot: np.ndarray, effort: np.ndarray) -> JointState:
        self.position[:] = q
        self.velocity[:] = qdot
        self.effort[:] = effort
        return self.msg


class LabelledArray:
    """
    One reusable ``Float64MultiArray`` of named values, stamped (the type has no header).

    ``data`` is ``[stamp, v_1, ..., v_n]``: the stamp in s, then the values; ``layout.dim[0]``
    has ``size`` and ``stride`` n + 1 and the label ``stamp,<name_1>,...,<name_n>`` (labels.py's
    ``ARRAY_STAMP`` and ``ARRAY_LABEL_SEPARATOR``), so a reader needs nothing but the message.
    """

    def __init__(self, names: Iterable[str]) -> None:
        names = list(names)
        if not names or any(labels.ARRAY_LABEL_SEPARATOR in n or not n for n in names):
            raise ValueError(f'LabelledArray: names must be non-empty and comma-free: {names}')
        size = len(names) + 1
        self.msg = Float64MultiArray()
        self.msg.layout.dim = [
            MultiArrayDimension(
                label=labels.ARRAY_LABEL_SEPARATOR.join([labels.ARRAY_STAMP, *names]),
                size=size,
                stride=size,
            )
        ]
        self.msg.data = array.array('d', bytes(8 * size))
        self._data = np.frombuffer(self.msg.data, dtype=np.float64)

    def fill(self, stamp: Time, values: Sequence[float] | np.ndarray) -> Float64MultiArray:
        self._data[0] = stamp_to_sec(stamp)
        self._data[1:] = values
        return self.msg


def wrench_to_array(msg: WrenchStamped) -> np.ndarray:
    """(fx, fy, fz, tx, ty, tz)."""
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def fill_wrench(msg: WrenchStamped, wrench: np.ndarray) -> WrenchStamped:
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z = float(wrench[0]), float(wrench[1]), float(wrench[2])
    t.x, t.y, t.z = float(wrench[3]), float(wrench[4]), float(wrench[5])
    return msg


def fill_vector3(msg: Vector3Stamped, vector: np.ndarray) -> Vector3Stamped:
    v = msg.vector
    v.x, v.y, v.z = float(vector[0]), float(vector[1]), float(vector[2])
    return msg


def twist_to_array(msg: TwistStamped) -> np.ndarray:
    """(vx, vy, vz, wx, wy, wz)."""
    v, w = msg.twist.linear, msg.twist.angular
    return np.array([v.x, v.y, v.z, w.x, w.y, w.z])


def fill_twist(msg: TwistStamped, twist: np.ndarray) -> TwistStamped:
    v, w = msg.twist.linear, msg.twist.angular
    v.x, v.y, v.z = float(twist[0]), float(twist[1]), float(twist[2])
    w.x, w.y, w.z = float(twist[3]), float(twist[4]), float(twist[5])
    return msg


def fill_pose(msg: PoseStamped, position: np.ndarray, quat_xyzw: np.ndarray) -> PoseStamped:
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = float(position[0]), float(position[1]), float(position[2])
    q.x, q.y, q.z, q.w = (
        float(quat_xyzw[0]),
        float(quat_xyzw[1]),
        float(quat_xyzw[2]),
        float(quat_xyzw[3]),
    )
    return msg
