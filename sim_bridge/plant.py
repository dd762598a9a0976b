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
The plant the sim simulates: the robot's URDF with the model mismatch the controller does not know.

The controller gets the nominal description; PyBullet loads this one, with the plant's true tool
(``sim_bridge.model_mismatch``'s tool errors) and the links' centres of mass moved. No ROS.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np
from phri_controller.description.files import write_cached
from phri_controller.description.robot import (
    build_urdf,
    RobotProfile,
    TOOL_BODY,
    ToolGeometry,
    write_urdf,
)
from sim_bridge.config import ModelMismatchConfig


def com_offsets(
    urdf_text: str,
    joints: tuple[str, ...],
    mismatch: ModelMismatchConfig,
    path: str = 'sim_bridge.model_mismatch',
) -> dict[str, np.ndarray]:
    """
    Return the centre-of-mass offset of every link that ``joints`` move, m (link frame).

    Links with an inertial downstream of any of ``joints`` in ``urdf_text``, the tool body's
    left out (its error is the tool geometry's). Each offset is ``com_offset`` long in a
    direction drawn (in the URDF's link order) from the mismatch's ``seed``; ``links`` replaces
    those it names. ValueError naming ``path.links.NAME`` for a link not among them.
    """
    root = ET.fromstring(urdf_text)
    children: dict[str, list[str]] = {}
    moving = []
    for joint in root.findall('joint'):
        parent, child = joint.find('parent'), joint.find('child')
        if parent is None or child is None:
            continue
        children.setdefault(str(parent.get('link')), []).append(str(child.get('link')))
        if joint.get('name') in joints:
            moving.append(str(child.get('link')))
    while moving:
        link = moving.pop()
        if link not in children.setdefault('', []):
            children[''].append(link)
            moving.extend(children.get(link, []))
    moved = set(children[''])
    names = [
        str(link.get('name'))
        for link in root.findall('link')
        if link.find('inertial') is not None
        and link.get('name') in moved
        and link.get('name') != TOOL_BODY
    ]
    rng = np.random.default_rng([mismatch.seed, 2])
    out: dict[str, np.ndarray] = {}
    for name in names:
        d = rng.standard_normal(3)
        out[name] = mismatch.com_offset * d / np.linalg.norm(d)
    for name, offset in mismatch.links:
        if name not in out:
            raise ValueError(
                f'{path}.links.{name}: not a link the robot moves with an inertial; try one of '
                f'{sorted(out)}'
            )
        out[name] = np.array(offset, dtype=float)
    return out


def write_plant_urdf(
    robot: RobotProfile, tool: ToolGeometry, mismatch: ModelMismatchConfig
) -> tuple[dict[str, np.ndarray], Path]:
    """
    Write the plant's URDF: the profile's with the plant's ``tool`` and the links' CoM offsets.

    Return the offsets (:func:`com_offsets`) and the cached file's path.
    """
    text = build_urdf(robot, tool)
    offsets = com_offsets(text, robot.joints, mismatch)
    if not any(np.any(v != 0.0) for v in offsets.values()):
        return offsets, write_urdf(robot, tool)
    root = ET.fromstring(text)
    for link in root.findall('link'):
        offset = offsets.get(str(link.get('name')))
        inertial = link.find('inertial')
        if offset is None or inertial is None:
            continue
        origin = inertial.find('origin')
        if origin is None:
            origin = ET.SubElement(inertial, 'origin', {'xyz': '0 0 0', 'rpy': '0 0 0'})
        xyz = np.array([float(v) for v in origin.get('xyz', '0 0 0').split()]) + offset
        origin.set('xyz', ' '.join(f'{v:.9g}' for v in xyz))
    plant = ET.tostring(root, encoding='unicode')
    digest = hashlib.sha1(plant.encode()).hexdigest()[:12]
    return offsets, write_cached(f'{robot.name}_phri_plant_{digest}.urdf', plant)
