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
A human body to touch: example-robot-data's ``human_description`` in a posture.

The body is that URDF's segment meshes, placed by Pinocchio's forward kinematics at a posture
(seated, leaning on a table, ...). Body frame (REP 103): x the way the person faces, y to the
person's left, z up, origin at the pelvis.

The tool touches the meshes of the links listed in ``touch``. Its contact geometry is the
distance from the tool sphere's centre to those meshes, from coal (the collision library that
Pinocchio loads the meshes into). The centre stays about r_R outside the skin, so the outward
normal, taken as the direction from the nearest skin point to the centre, is continuous across
the facets' edges (it turns while the nearest point lies on an edge or vertex) where a facet
normal would jump. No ROS, no PyBullet.
"""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
from typing import Any

import numpy as np
from phri_controller.description.files import example_robot_data_dir, write_cached
import pinocchio as pin
from sim_bridge.config import HumanSize, SkinAnchor, TableSize

try:  # coal, as the pin wheels ship it; older Pinocchio installs name it hppfcl
    import coal

    Transform = coal.Transform3s
except ImportError:  # pragma: no cover - only on a ROS install with an older Pinocchio
    import hppfcl as coal  # type: ignore[no-redef]

    Transform = coal.Transform3f

URDF = 'robots/human_description/robots/human.urdf'
# The URDF is y up with the person's right at +z: its x, y, z are the body's x, z, -y.
BODY_R_URDF = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
PROBE_RADIUS = 1e-6  # m: the sphere centre is queried as a (tiny) coal sphere
ANCHOR_REACH = 0.6  # m: how far out along ``side`` the anchor search starts
ANCHOR_STEP = 0.002  # m: the search's step towards the segment before the bisection


@dataclass(frozen=True)
class Mesh:
    """One segment mesh in the body frame."""

    link: str
    vertices: np.ndarray  # (n, 3), m
    triangles: np.ndarray  # (m, 3) vertex indices
    geometry: Any  # a coal BVH mesh in its own frame; ``placement`` puts it in the body frame
    placement: Any  # a coal transform


@dataclass(frozen=True)
class SkinPoint:
    """Where the tool sphere touches: its centre, the nearest skin point and the normal there."""

    centre: np.ndarray  # (3,), body frame
    point: np.ndarray  # (3,)
    normal: np.ndarray  # (3,) unit, outward


class HumanBody:
    """The posed body: its meshes, the distance to the touchable ones, and skin anchors."""

    def __init__(self, size: HumanSize, where: str = 'sim_bridge.surface.size') -> None:
        share = example_robot_data_dir()
        path = share / URDF
        model = pin.buildModelFromUrdf(str(path))
        geometry = pin.buildGeomFromUrdf(
            model, str(path), pin.GeometryType.VISUAL, package_dirs=[str(share.parent)]
        )
        q = posture_vector(model, dict(size.posture), f'{where}.posture')
        data = model.createData()
        geometry_data = pin.GeometryData(geometry)
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geometry, geometry_data, q)
        self.model, self.data = model, data
        self.meshes: list[Mesh] = []
        for i, obj in enumerate(geometry.geometryObjects):
            mesh = obj.geometry
            placement = geometry_data.oMg[i]
            rotation = BODY_R_URDF @ placement.rotation
            translation = BODY_R_URDF @ placement.translation
            vertices = np.array(mesh.vertices()) @ rotation.T + translation
            triangles = np.array(
                [[mesh.tri_indices(k)[j] for j in range(3)] for k in range(mesh.num_tris)]
            )
            self.meshes.append(
                Mesh(
                    model.frames[obj.parentFrame].name,
                    vertices,
                    triangles,
                    mesh,
                    Transform(rotation, translation),
                )
            )
        links = sorted({m.link for m in self.meshes})
        for link in size.touch + (size.table.under if size.table else ()):
            if link not in links:
                raise ValueError(f'{where}: {link!r} is not a link with a mesh; links: {links}')
        self.touch = tuple(size.touch)
        self._touched = [m for m in self.meshes if m.link in self.touch]
        self._probe = coal.Sphere(PROBE_RADIUS)
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()
        self.digest = hashlib.sha256(
            repr((sorted(size.posture), size.touch)).encode()
            + b''.join(m.vertices.tobytes() for m in self.meshes)
        ).hexdigest()[:16]

    # ---------------------------------------------------------------------------- geometry
    def nearest(self, centre: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """
        Return (distance, nearest skin point, outward unit normal) of a point (body frame).

        Over the touchable meshes; the normal points from the skin to ``centre``.
        """
        tf = Transform(np.eye(3), np.asarray(centre, dtype=float))
        best: tuple[float, np.ndarray] | None = None
        result = self._result
        for mesh in self._touched:
            result.clear()
            d = coal.distance(
                self._probe, tf, mesh.geometry, mesh.placement, self._request, result
            )
            if best is None or d < best[0]:
                best = (d + PROBE_RADIUS, np.array(result.getNearestPoint2()))
        assert best is not None  # touch is never empty (HumanSize)
        distance, point = best
        offset = np.asarray(centre) - point
        length = float(np.linalg.norm(offset))
        normal = offset / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
        return distance, point, normal

    def segment_point(self, link: str, at: float) -> np.ndarray:
        """
        Return the point a fraction ``at`` along a link's segment (body frame).

        From the link's joint to its farthest child joint (a last link: to twice its centre of
        mass), e.g. the forearm from the elbow to the wrist, the thorax up to the neck.
        """
        if not self.model.existFrame(link):
            raise ValueError(f'no link {link!r} in the human model')
        frame = self.model.frames[self.model.getFrameId(link)]
        joint = frame.parentJoint
        start = self.data.oMi[joint].translation
        children = [j for j in range(1, self.model.njoints) if self.model.parents[j] == joint]
        if children:
            end = max(
                (self.data.oMi[j].translation for j in children),
                key=lambda p: float(np.linalg.norm(p - start)),
            )
        else:
            end = self.data.oMi[joint].act(2.0 * self.model.inertias[joint].lever)
        return BODY_R_URDF @ (start + at * (end - start))

    def anchor(self, skin: SkinAnchor, r_R: float, where: str) -> SkinPoint:
        """
        Return where a sphere of radius ``r_R`` coming from ``skin.side`` first touches.

        The sphere's centre moves from ANCHOR_REACH out along ``side`` towards the segment point
        (:meth:`segment_point`) until it is r_R from the touchable skin.
        """
        if skin.link not in self.touch:
            raise ValueError(f'{where}.link: {skin.link!r} is not in touch {list(self.touch)}')
        target = self.segment_point(skin.link, skin.at)
        side = np.asarray(skin.side, dtype=float)
        side = side / np.linalg.norm(side)
        outside = ANCHOR_REACH
        if self.nearest(target + outside * side)[0] <= r_R:
            raise ValueError(f'{where}: the skin is farther than {ANCHOR_REACH} m along side')
        inside = None
        s = outside
        while s > 0.0:
            s -= ANCHOR_STEP
            if self.nearest(target + s * side)[0] <= r_R:
                inside = s
                break
            outside = s
        if inside is None:
            raise ValueError(f'{where}: no skin of {skin.link!r} seen from side {skin.side}')
        for _ in range(40):  # bisection to well below a micrometre
            mid = 0.5 * (inside + outside)
            if self.nearest(target + mid * side)[0] <= r_R:
                inside = mid
            else:
                outside = mid
        centre = target + outside * side
        _, point, normal = self.nearest(centre)
        return SkinPoint(centre, point, normal)

    def table_box(self, table: TableSize) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the table's centre and half extents (body frame, axis-aligned).

        Its top is at the lowest vertex of ``table.under``'s meshes, its near edge ``reach``
        behind their rearmost vertex (along x); centred across (y) on them.
        """
        vertices = np.concatenate([m.vertices for m in self.meshes if m.link in table.under])
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        half = np.array([0.5 * table.length, 0.5 * table.width, 0.5 * table.thickness])
        centre = np.array([lo[0] - table.reach + half[0], 0.5 * (lo[1] + hi[1]), lo[2] - half[2]])
        return centre, half

    def obj_text(self) -> str:
        """Return every mesh of the body as one Wavefront OBJ (body frame), for the viewer."""
        lines, base = ['# human_description, posed'], 1
        for mesh in self.meshes:
            lines += [f'v {x:.5f} {y:.5f} {z:.5f}' for x, y, z in mesh.vertices]
            lines += [f'f {a + base} {b + base} {c + base}' for a, b, c in mesh.triangles]
            base += len(mesh.vertices)
        return '\n'.join(lines) + '\n'

    def write_obj(self) -> str:
        """Write :meth:`obj_text` to the cache (once per posture) and return its path."""
        return str(write_cached(f'human_{self.digest}.obj', self.obj_text()))


def posture_vector(model: pin.Model, posture: dict[str, float], where: str) -> np.ndarray:
    """Return the human model's configuration: neutral, with ``posture``'s joints set (rad)."""
    q = pin.neutral(model)
    for name, value in posture.items():
        if not model.existJointName(name):
            known = [model.names[j] for j in range(1, model.njoints)]
            raise ValueError(f'{where}.{name}: not a joint of the human model; joints: {known}')
        j = model.getJointId(name)
        idx = model.joints[j].idx_q
        lower, upper = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
        if not lower - 1e-9 <= value <= upper + 1e-9:
            raise ValueError(
                f'{where}.{name}: {value} rad is outside its range [{lower:.4g}, {upper:.4g}]'
            )
        q[idx] = value
    return q
