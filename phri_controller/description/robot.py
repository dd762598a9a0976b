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
The physical robot, stated once: Baxter's right arm, its wrist F/T sensor and the end tool.

Both the simulator (PyBullet) and the controller's model (Pinocchio) load the URDF that
:func:`build_urdf` writes, so the two see the same links, masses and frames. Starting from
``example-robot-data``'s Baxter, the function

* keeps the right arm's seven revolute joints and turns every other movable joint (head,
  left arm, grippers) into a fixed joint;
* replaces the right electric gripper by the paper's end tool (Fig. 2): a rigid partial
  sphere of radius ``r_R`` whose centre sits ``r_off`` behind the F/T sensor on the tool axis;
* adds two frames, ``ft_sensor`` (at the wrist sensor, same axes as ``right_hand_link``) and
  ``tool`` (the tool tip, ``r_R - r_off`` beyond the sensor on the same axis).

Frames (REP-103). ``base`` is Baxter's base link. The sensor and tool frames share their
axes; their z axis is the approach axis and points out of the wrist, through the tool tip,
towards the surface being touched. A wrench is always the one the environment exerts on the
tool, so pressing on a surface in front of the tool reads a *negative* ``f_z``.

This module does no ROS and no physics; it only states facts and writes XML.
"""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
import importlib.metadata
import os
from pathlib import Path
import tempfile
import xml.etree.ElementTree as ET

import numpy as np

JOINT_NAMES: tuple[str, ...] = (
    'right_s0',
    'right_s1',
    'right_e0',
    'right_e1',
    'right_w0',
    'right_w1',
    'right_w2',
)
BASE_FRAME = 'base'
HAND_LINK = 'right_hand_link'
SENSOR_FRAME = 'ft_sensor'
TOOL_FRAME = 'tool'

_GRIPPER_ROOT = 'right_gripper_base_link'
_PACKAGE_PREFIX = 'package://example-robot-data/robots/baxter_description/'


@dataclass(frozen=True)
class ToolGeometry:
    """
    The end tool of Fig. 2: a rigid partial sphere behind/after the wrist F/T sensor.

    ``r_off``: distance from the sphere centre to the sensor origin (the centre lies on the
    tool axis, behind the sensor), m. ``r_R``: sphere radius, m, larger than ``r_off`` so the
    sphere protrudes ``r_R - r_off`` beyond the sensor. ``mass``: kg (sensor + tool).
    The paper gives no dimensions; these were chosen so that the F/T noise of Sec. V-C
    (sigma 0.0315 N*m) moves the torque-derived attitude estimate by less than its 0.01 claim.
    """

    r_off: float = 0.05
    r_R: float = 0.08
    mass: float = 0.3

    def __post_init__(self) -> None:
        if not (self.r_off > 0.0 and self.r_R > self.r_off):
            raise ValueError(
                f'tool geometry needs 0 < r_off < r_R, got r_off={self.r_off}, r_R={self.r_R}'
            )
        if not self.mass > 0.0:
            raise ValueError(f'tool mass must be > 0, got {self.mass}')

    @property
    def tip_offset(self) -> float:
        """Distance from the sensor origin to the tool tip on the tool axis (|r_d|, eq. 54ff)."""
        return self.r_R - self.r_off

    @property
    def lever_bound(self) -> float:
        """Return a known bound r_m on |r_e| for misalignments up to 90 deg (eqs. 69, 70)."""
        return float((self.r_off**2 + self.r_R**2) ** 0.5)


def misalignment_angle_deg(normal_tool: np.ndarray) -> np.ndarray:
    """
    Angle between the tool's approach axis (+z) and the inward surface normal, degrees.

    ``normal_tool`` is the unit outward surface normal in the tool frame, shape (3,) or (N, 3);
    aligned means the tool z axis points straight into the surface, n = (0, 0, -1). The angle
    is arccos(-n_z / |n|), computed as atan2(|n_xy|, -n_z), the same angle but accurate near 0.
    A zero normal (no contact) gives NaN.
    """
    n = np.asarray(normal_tool, dtype=float)
    angle = np.degrees(np.arctan2(np.hypot(n[..., 0], n[..., 1]), -n[..., 2]))
    return np.where(np.linalg.norm(n, axis=-1) > 0, angle, np.nan)


def baxter_description_dir() -> Path:
    """
    Return the ``baxter_description`` folder of example-robot-data.

    The env ``PHRI_BAXTER_DESCRIPTION`` wins.
    """
    override = os.environ.get('PHRI_BAXTER_DESCRIPTION')
    if override:
        return Path(override)
    dist = importlib.metadata.distribution('example-robot-data')
    path = Path(
        str(dist.locate_file('cmeel.prefix/share/example-robot-data/robots/baxter_description'))
    )
    if not (path / 'urdf' / 'baxter.urdf').is_file():
        raise FileNotFoundError(f'Baxter URDF not found under {path}; install example-robot-data')
    return path


def _descendants(root: ET.Element, link: str) -> set[str]:
    children: dict[str, list[str]] = {}
    for joint in root.findall('joint'):
        children.setdefault(joint.find('parent').get('link'), []).append(
            joint.find('child').get('link')
        )
    out, todo = set(), [link]
    while todo:
        name = todo.pop()
        out.add(name)
        todo.extend(children.get(name, []))
    return out


def _fixed_joint(
    name: str, parent: str, child: str, xyz: tuple[float, float, float]
) -> ET.Element:
    joint = ET.Element('joint', name=name, type='fixed')
    ET.SubElement(joint, 'origin', xyz=' '.join(f'{v:.9g}' for v in xyz), rpy='0 0 0')
    ET.SubElement(joint, 'parent', link=parent)
    ET.SubElement(joint, 'child', link=child)
    return joint


def _frame_link(name: str) -> ET.Element:
    """
    Return a link that only names a frame.

    PyBullet gives a link without <inertial> 1 kg, so it gets a negligible explicit one (both
    simulators then agree on the arm's inertia).
    """
    link = ET.Element('link', name=name)
    inertial = ET.SubElement(link, 'inertial')
    ET.SubElement(inertial, 'origin', xyz='0 0 0', rpy='0 0 0')
    ET.SubElement(inertial, 'mass', value='1e-6')
    ET.SubElement(
        inertial, 'inertia', ixx='1e-12', iyy='1e-12', izz='1e-12', ixy='0', ixz='0', iyz='0'
    )
    return link


def _tool_link(tool: ToolGeometry) -> ET.Element:
    """Return the tool body, with its origin at the sensor and its sphere centre at -r_off on z."""
    link = ET.Element('link', name='phri_tool_body')
    inertial = ET.SubElement(link, 'inertial')
    # The mass is lumped at the tool's centroid, taken at the sphere centre (a solid ball).
    ET.SubElement(inertial, 'origin', xyz=f'0 0 {-tool.r_off:.9g}', rpy='0 0 0')
    ET.SubElement(inertial, 'mass', value=f'{tool.mass:.9g}')
    i = 0.4 * tool.mass * tool.r_R**2
    ET.SubElement(
        inertial,
        'inertia',
        ixx=f'{i:.9g}',
        iyy=f'{i:.9g}',
        izz=f'{i:.9g}',
        ixy='0',
        ixz='0',
        iyz='0',
    )
    for tag in ('visual', 'collision'):
        shape = ET.SubElement(link, tag)
        ET.SubElement(shape, 'origin', xyz=f'0 0 {-tool.r_off:.9g}', rpy='0 0 0')
        geometry = ET.SubElement(shape, 'geometry')
        ET.SubElement(geometry, 'sphere', radius=f'{tool.r_R:.9g}')
        if tag == 'visual':
            material = ET.SubElement(shape, 'material', name='phri_tool_rubber')
            ET.SubElement(material, 'color', rgba='0.9 0.55 0.2 1')
    return link


def build_urdf(tool: ToolGeometry = ToolGeometry(), *, arm_collisions: bool = False) -> str:
    """
    Return the URDF text of Baxter with only the right arm movable and the paper's tool mounted.

    ``arm_collisions=False`` drops every link's collision geometry except the tool's (the
    simulator needs only the tool to touch the surfaces; the dynamics do not change).
    Mesh paths are made absolute so PyBullet finds them without a ROS package path.
    """
    desc = baxter_description_dir()
    root = ET.fromstring((desc / 'urdf' / 'baxter.urdf').read_text())

    gripper = _descendants(root, _GRIPPER_ROOT)
    for link in list(root.findall('link')):
        if link.get('name') in gripper:
            root.remove(link)
    for element in list(root):
        if element.tag == 'joint' and element.find('child').get('link') in gripper:
            root.remove(element)
        elif element.tag in ('gazebo', 'transmission'):
            root.remove(element)

    for joint in root.findall('joint'):
        if joint.get('type') != 'fixed' and joint.get('name') not in JOINT_NAMES:
            joint.set('type', 'fixed')
            for tag in ('limit', 'mimic', 'dynamics', 'axis', 'safety_controller'):
                for child in joint.findall(tag):
                    joint.remove(child)
        if joint.get('name') in JOINT_NAMES:
            # Friction is simulated explicitly (eq. 68); URDF damping/friction would be a
            # second, hidden friction model, so it is taken out.
            for child in joint.findall('dynamics'):
                joint.remove(child)

    for link in root.findall('link'):
        if not arm_collisions:
            for collision in link.findall('collision'):
                link.remove(collision)
        for mesh in link.iter('mesh'):
            name = mesh.get('filename', '')
            if name.startswith(_PACKAGE_PREFIX):
                mesh.set('filename', str(desc / name.removeprefix(_PACKAGE_PREFIX)))

    root.append(_frame_link(SENSOR_FRAME))
    root.append(_fixed_joint('ft_sensor_joint', HAND_LINK, SENSOR_FRAME, (0.0, 0.0, 0.0)))
    root.append(_tool_link(tool))
    root.append(
        _fixed_joint('phri_tool_body_joint', SENSOR_FRAME, 'phri_tool_body', (0.0, 0.0, 0.0))
    )
    root.append(_frame_link(TOOL_FRAME))
    root.append(
        _fixed_joint('tool_tip_joint', SENSOR_FRAME, TOOL_FRAME, (0.0, 0.0, tool.tip_offset))
    )
    return ET.tostring(root, encoding='unicode')


def write_urdf(tool: ToolGeometry = ToolGeometry(), *, arm_collisions: bool = False) -> Path:
    """Write :func:`build_urdf` to a cache file (named by content) and return its path."""
    text = build_urdf(tool, arm_collisions=arm_collisions)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    folder = Path(
        os.environ.get('PHRI_CACHE_DIR', Path(tempfile.gettempdir()) / 'phri_controller')
    )
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f'baxter_phri_{digest}.urdf'
    if not path.exists():
        tmp = path.with_suffix(f'.{os.getpid()}.tmp')
        tmp.write_text(text)
        tmp.replace(path)
    return path
