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
What a 3D view shows of the touched surface: its shapes in the surface frame, and that frame.

:func:`surface_shapes` gives the plane as a box, the ball as a sphere, the mannequin's back and
the human body as triangle lists (the mannequin re-meshed at :data:`VIEW_RESOLUTION` at most, so a
bag stays small), each in the surface's own frame; :func:`surface_transform` is where that frame
sits in the robot's base frame. ``sim_bridge.markers`` makes ``visualization_msgs`` of them.
No ROS, no PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from phri_controller.description.frames import SURFACE_FRAME, Transform, transform_from_matrix
from sim_bridge.config import BallSize, HumanSize, MannequinSize, PlaneSize, SurfaceConfig
from sim_bridge.human import HumanBody
from sim_bridge.surfaces import mannequin_mesh, SurfacePose

VIEW_RESOLUTION = 0.01  # m: the coarsest mesh spacing the view uses for the mannequin's back
SKIN = (0.93, 0.78, 0.68, 1.0)  # the colours the PyBullet GUI uses
PLANE = (0.55, 0.7, 0.85, 1.0)
BALL = (0.35, 0.6, 0.95, 1.0)
TABLE = (0.6, 0.45, 0.3, 1.0)


@dataclass(frozen=True)
class Shape:
    """
    One visual piece of the surface, in the surface frame.

    ``kind``: ``box`` (centre, full ``size`` along x, y, z), ``sphere`` (centre, diameter in
    ``size``) or ``triangles`` (``triangles``: (K, 3, 3) vertices, m). ``rgba`` in [0, 1].
    """

    name: str
    kind: str
    centre: np.ndarray
    size: np.ndarray
    rgba: tuple[float, float, float, float]
    triangles: np.ndarray | None = None


def _triangles(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return np.asarray(vertices, dtype=float)[np.asarray(faces, dtype=int)]


def surface_shapes(surface: SurfaceConfig, human: HumanBody | None = None) -> list[Shape]:
    """Return the surface's shapes in its frame (``human``: the posed body of a human surface)."""
    s = surface.size
    zero, one = np.zeros(3), np.ones(3)
    if isinstance(s, PlaneSize):  # the top face is z = 0
        return [
            Shape(
                'plane',
                'box',
                np.array([0.0, 0.0, -0.5 * s.thickness]),
                np.array([s.length, s.width, s.thickness]),
                PLANE,
            )
        ]
    if isinstance(s, BallSize):
        return [Shape('ball', 'sphere', zero, np.full(3, 2.0 * s.radius), BALL)]
    if isinstance(s, MannequinSize):
        coarse = replace(s, resolution=max(s.resolution, VIEW_RESOLUTION))
        triangles = _triangles(*mannequin_mesh(coarse))
        return [Shape('mannequin', 'triangles', zero, one, SKIN, triangles)]
    if isinstance(s, HumanSize):
        if human is None:
            raise ValueError('surface_shapes: a human surface needs its HumanBody')
        shapes = [
            Shape(
                'human',
                'triangles',
                zero,
                one,
                SKIN,
                np.concatenate([_triangles(m.vertices, m.triangles) for m in human.meshes]),
            )
        ]
        if s.table is not None:
            centre, half = human.table_box(s.table)
            shapes.append(Shape('table', 'box', centre, 2.0 * half, TABLE))
        return shapes
    raise TypeError(f'unknown surface size {s!r}')


def surface_transform(base_frame: str, pose: SurfacePose) -> Transform:
    """Return the surface frame in the base frame (the sim's world is the robot's base)."""
    return transform_from_matrix(base_frame, SURFACE_FRAME, pose.rotation, pose.position)
