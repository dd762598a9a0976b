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
Suite-wide collection: the ROS tests run one at a time on one pytest-xdist worker.

``make test`` runs ``pytest -n auto --dist loadgroup``: the CPU-bound unit, closed-loop and
packaging tests spread over the workers, while every test marked ``ros`` (several processes over
DDS, with wall-clock watchdogs) joins the group ``ros`` and so never shares the machine with
another ROS test. Without xdist (plain ``pytest``) the marker is inert.
"""

from __future__ import annotations

from pathlib import Path
import xml.etree.ElementTree as ET

import pytest
import yaml


def fr3_like_urdf() -> str:
    """
    Return an FR3 as far as the controller can tell: the Panda's URDF, hand off, named fr3_*.

    The FR3's kinematics are the Panda's; its link and joint names are ``fr3_*``. The test
    stand-in for franka_ros2's /robot_description (which needs franka_description, not here).
    """
    from phri_controller.description.robot import load_robot

    root = ET.fromstring(load_robot('panda').urdf_path().read_text())
    children: dict[str, list[str]] = {}
    for joint in root.findall('joint'):
        children.setdefault(joint.find('parent').get('link'), []).append(
            joint.find('child').get('link')
        )
    hand, stack = set(), ['panda_hand']
    while stack:
        link = stack.pop()
        hand.add(link)
        stack += children.get(link, [])
    for element in list(root):
        child = element.find('child')
        if element.get('name') in hand or (child is not None and child.get('link') in hand):
            root.remove(element)
    for element in root.iter():
        for key in ('name', 'link'):
            value = element.get(key)
            if element.tag in ('link', 'joint', 'parent', 'child') and value:
                element.set(key, value.replace('panda_', 'fr3_'))
    return ET.tostring(root, encoding='unicode')


@pytest.fixture
def fr3_urdf() -> str:
    """Return :func:`fr3_like_urdf`."""
    return fr3_like_urdf()


@pytest.fixture
def fr3_sim_profile(tmp_path: Path) -> Path:
    """Return a profile for the sim of the shipped ``fr3``: the same, its URDF a file."""
    from phri_controller.description.robot import load_robot

    urdf = tmp_path / 'fr3_like.urdf'
    urdf.write_text(fr3_like_urdf())
    profile = yaml.safe_load(load_robot('fr3').source.read_text())
    profile['urdf'] = str(urdf)
    path = tmp_path / 'fr3_sim.yaml'
    path.write_text(yaml.safe_dump(profile))
    return path


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.get_closest_marker('ros') is not None:
            item.add_marker(pytest.mark.xdist_group('ros'))
