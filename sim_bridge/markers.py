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
``/sim/surface_markers``: the surface's shapes (:mod:`sim_bridge.scene`) as a MarkerArray.

The markers are in the robot's base frame (the sim's world), each placed by the surface's pose,
so a viewer draws them without any TF; the sim latches them, the headless runner writes them.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
import numpy as np
from sim_bridge.scene import Shape
from sim_bridge.surfaces import quaternion_from_matrix, SurfacePose
from visualization_msgs.msg import Marker, MarkerArray

_KINDS = {'box': Marker.CUBE, 'sphere': Marker.SPHERE, 'triangles': Marker.TRIANGLE_LIST}


def surface_markers(
    shapes: list[Shape], pose: SurfacePose, base_frame: str, stamp: Time | None = None
) -> MarkerArray:
    """Return one marker per shape (namespace ``surface``, ids 0, 1, ...) in ``base_frame``."""
    out = MarkerArray()
    quat = quaternion_from_matrix(pose.rotation)  # x, y, z, w
    for i, shape in enumerate(shapes):
        m = Marker()
        m.header.frame_id = base_frame
        if stamp is not None:
            m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = 'surface', i, _KINDS[shape.kind], Marker.ADD
        centre = pose.position + pose.rotation @ shape.centre
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in centre)
        o = m.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.size)
        m.color.r, m.color.g, m.color.b, m.color.a = shape.rgba
        if shape.triangles is not None:
            flat = np.asarray(shape.triangles - shape.centre, dtype=float).reshape(-1, 3)
            m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in flat]
        out.markers.append(m)
    return out
