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
The robot's frame tree as TF carries it: every URDF link, parent to child, from joint positions.

What ``robot_state_publisher`` computes, without ROS: :class:`FrameTree` reads a URDF (the text on
``/robot_description``, with the ``ft_sensor`` and ``tool`` frames that
:func:`~phri_controller.description.robot.build_urdf` adds), and gives

* :meth:`FrameTree.static_transforms`: one parent -> child transform per fixed joint (what
  ``/tf_static`` carries, once), and
* :meth:`FrameTree.moving_transforms`: one per movable joint, for joint positions by name (what
  ``/tf`` carries at every joint state).

The poses come from Pinocchio's forward kinematics of the same URDF the controller and the sim
load, so a TF reader that composes base -> tool gets the controller's tool pose. A transform is
the pose of the child frame in the parent frame: translation in m, rotation as a unit quaternion
(x, y, z, w) with w >= 0. No ROS here; the recorder and the nodes turn these into messages.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

SURFACE_FRAME = 'surface'  # the touched surface's own frame (outward side along its +z)


@dataclass(frozen=True)
class Transform:
    """The pose of ``child`` in ``parent``: translation (3,), m; quaternion xyzw (4,), w >= 0."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray

    def matrix(self) -> np.ndarray:
        """Return the 4x4 homogeneous matrix parent_T_child."""
        out = np.eye(4)
        out[:3, :3] = pin.Quaternion(*np.roll(self.rotation, 1)).toRotationMatrix()
        out[:3, 3] = self.translation
        return out


def transform_from_matrix(
    parent: str, child: str, rotation: np.ndarray, translation: np.ndarray
) -> Transform:
    """Return the transform of a rotation matrix and translation (the quaternion with w >= 0)."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs()  # x, y, z, w
    q = np.array(q, dtype=float)
    return Transform(parent, child, np.array(translation, dtype=float), q if q[3] >= 0.0 else -q)


@dataclass(frozen=True)
class _Edge:
    joint: str
    parent: str
    child: str
    fixed: bool


class FrameTree:
    """
    The URDF's links as a tree of frames, and their transforms for given joint positions.

    ValueError if the text is no URDF with at least one link. Joints that Pinocchio moves
    (revolute, prismatic; ``build_urdf`` leaves only the profile's joints movable) are the
    moving edges; every other joint is a static edge.
    """

    def __init__(self, urdf_text: str) -> None:
        try:
            root = ET.fromstring(urdf_text)
        except ET.ParseError as err:
            raise ValueError(f'robot description is not XML: {err}') from None
        links = [str(link.get('name')) for link in root.findall('link')]
        if root.tag != 'robot' or not links:
            raise ValueError('robot description is no URDF (a <robot> with <link>s)')
        try:
            self.model = pin.buildModelFromXML(urdf_text)
        except (RuntimeError, ValueError) as err:
            raise ValueError(f'robot description: Pinocchio cannot read it: {err}') from None
        self.data = self.model.createData()
        movable = tuple(self.model.names[1:])  # Pinocchio's order: base to tip
        self.edges: list[_Edge] = []
        for joint in root.findall('joint'):
            parent, child = joint.find('parent'), joint.find('child')
            if parent is None or child is None:
                raise ValueError(f'URDF joint {joint.get("name")!r} lacks a parent or child')
            name = str(joint.get('name'))
            self.edges.append(
                _Edge(name, str(parent.get('link')), str(child.get('link')), name not in movable)
            )
        children = {e.child for e in self.edges}
        self.links = tuple(links)
        self.root = next(name for name in links if name not in children)
        self._frame_ids = {
            name: self.model.getFrameId(name, pin.BODY)
            for name in links
            if self.model.existFrame(name, pin.BODY)
        }
        self._q_index = {
            name: self.model.joints[self.model.getJointId(name)].idx_q for name in movable
        }
        self._q = pin.neutral(self.model)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Return the movable joints (the ones ``/joint_states`` must give)."""
        return tuple(self._q_index)

    def _placements(self, positions: Mapping[str, float] | None) -> None:
        if positions is not None:
            missing = [j for j in self._q_index if j not in positions]
            if missing:
                raise ValueError(f'joint positions lack {missing}')
            for name, index in self._q_index.items():
                self._q[index] = float(positions[name])
        pin.framesForwardKinematics(self.model, self.data, self._q)

    def _edge_transform(self, edge: _Edge) -> Transform:
        parent = self.data.oMf[self._frame_ids[edge.parent]]
        child = self.data.oMf[self._frame_ids[edge.child]]
        relative = parent.actInv(child)
        return transform_from_matrix(
            edge.parent, edge.child, relative.rotation, relative.translation
        )

    def static_transforms(self) -> list[Transform]:
        """Return the transform across every fixed joint (they do not depend on the joints)."""
        self._placements(None)
        return [self._edge_transform(e) for e in self.edges if e.fixed]

    def moving_transforms(self, positions: Mapping[str, float]) -> list[Transform]:
        """Return the transform across every movable joint at ``positions`` (rad or m, by name)."""
        self._placements(positions)
        return [self._edge_transform(e) for e in self.edges if not e.fixed]


def positions_by_name(names: Sequence[str], positions: Sequence[float]) -> dict[str, float]:
    """Return a JointState's ``name`` and ``position`` as a mapping; ValueError if they differ."""
    if len(names) != len(positions):
        raise ValueError(f'{len(names)} joint names but {len(positions)} positions')
    return {str(n): float(p) for n, p in zip(names, positions)}


def compose(transforms: Sequence[Transform], parent: str, child: str) -> np.ndarray:
    """
    Return parent_T_child (4x4) by walking the child's chain of transforms up to ``parent``.

    What a TF reader does; ValueError if ``child`` does not chain to ``parent``.
    """
    by_child = {t.child: t for t in transforms}
    out = np.eye(4)
    frame = child
    while frame != parent:
        if frame not in by_child:
            raise ValueError(f'frame {frame!r} does not chain to {parent!r}')
        edge = by_child[frame]
        out = edge.matrix() @ out
        frame = edge.parent
    return out
