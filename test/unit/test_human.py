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
The human body to touch (sim_bridge.human) and its scenes, against brute-force geometry.

The body's meshes come from example-robot-data; the reference for the contact is the exact
closest point over every triangle of the touched link, computed here with numpy (not coal).
No ROS.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
from phri_controller.description.robot import load_robot, SENSOR_FRAME
from phri_controller.description.scenario import load_scenario, sim_section
import pinocchio as pin
import pytest
from sim_bridge.config import HumanSize, SensorConfig, SimConfig, SkinAnchor
from sim_bridge.human import HumanBody
from sim_bridge.world import SimWorld

HUMAN_SCENARIOS = ('human_forearm', 'human_back')
R_R = load_robot('baxter').tool.r_R


def size_of(scenario: str) -> HumanSize:
    return HumanSize.from_dict(
        load_scenario(scenario)['sim_bridge']['surface']['size'], 'sim_bridge.surface.size'
    )


@pytest.fixture(scope='module')
def forearm() -> HumanBody:
    return HumanBody(size_of('human_forearm'))


def closest_on_triangles(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """
    Return the closest point to ``p`` on each triangle ``tri`` (m, 3, 3).

    Brute force: the projection on the plane when it falls inside, else the closest point on
    the three edges.
    """
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    proj = p - ((p - a) * n).sum(1, keepdims=True) * n
    inside = np.ones(len(tri), bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, proj - u) * n).sum(1) >= 0.0
    best = np.where(inside[:, None], proj, np.nan)
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip(((p - u) * (v - u)).sum(1) / ((v - u) ** 2).sum(1), 0.0, 1.0)
        on_edge = u + t[:, None] * (v - u)
        closer = ~inside & (
            np.isnan(best[:, 0])
            | (np.linalg.norm(on_edge - p, axis=1) < np.linalg.norm(best - p, axis=1))
        )
        best[closer] = on_edge[closer]
    return best


def brute_force_nearest(body: HumanBody, p: np.ndarray) -> tuple[float, np.ndarray]:
    tri = np.concatenate([m.vertices[m.triangles] for m in body.meshes if m.link in body.touch])
    points = closest_on_triangles(p, tri)
    d = np.linalg.norm(points - p, axis=1)
    i = int(np.argmin(d))
    return float(d[i]), points[i]


def test_nearest_skin_point_matches_a_brute_force_search(forearm: HumanBody) -> None:
    rng = np.random.default_rng(3)
    mid = forearm.segment_point('left_lowerarm', 0.5)
    for _ in range(20):
        p = mid + rng.uniform([-0.12, -0.1, 0.04], [0.12, 0.1, 0.15])
        d, point, normal = forearm.nearest(p)
        d_ref, point_ref = brute_force_nearest(forearm, p)
        assert d == pytest.approx(d_ref, abs=1e-7)
        np.testing.assert_allclose(point, point_ref, atol=1e-6)
        np.testing.assert_allclose(normal, (p - point_ref) / d_ref, atol=1e-5)


def forearm_anchor() -> SkinAnchor:
    placement = load_scenario('human_forearm')['sim_bridge']['surface']['placement']
    return SkinAnchor.from_dict(placement['anchor'], 'anchor')


def test_anchor_is_where_the_sphere_first_touches_from_its_side(forearm: HumanBody) -> None:
    skin = forearm.anchor(forearm_anchor(), R_R, 'anchor')
    d, point, normal = forearm.nearest(skin.centre)
    assert d == pytest.approx(R_R, abs=1e-7)  # touching, not pressing
    assert brute_force_nearest(forearm, skin.centre)[0] == pytest.approx(R_R, abs=1e-7)
    np.testing.assert_allclose(skin.point, point, atol=1e-9)
    assert normal @ np.array([0.0, 0.0, 1.0]) > np.cos(np.radians(30.0))  # the top of the arm
    # a centre 1 mm closer along the side already presses: the first touch, not a later one
    assert forearm.nearest(skin.centre - 0.001 * np.array([0.0, 0.0, 1.0]))[0] < R_R


def test_skin_normal_is_continuous_along_the_forearm(forearm: HumanBody) -> None:
    """Sliding the sphere centre 1 mm at a time, the normal turns smoothly, without facet jumps."""
    skin = forearm.anchor(forearm_anchor(), R_R, 'anchor')
    start = forearm.segment_point('left_lowerarm', 0.0)
    axis = forearm.segment_point('left_lowerarm', 1.0) - start
    axis /= np.linalg.norm(axis)
    normals = np.array(
        [forearm.nearest(skin.centre + s * axis)[2] for s in np.arange(-0.08, 0.08, 0.001)]
    )
    turn = np.degrees(np.arccos(np.clip(np.sum(normals[1:] * normals[:-1], axis=1), -1, 1)))
    assert turn.max() < 1.0  # deg per mm of travel
    assert np.degrees(np.arccos(np.clip(normals[0] @ normals[-1], -1, 1))) > 1.0  # it does turn


@pytest.mark.parametrize(
    'change,message',
    [
        (lambda s: s['posture'].update(left_knee_Z=-1.0), r'posture.left_knee_Z: -1.0 rad is out'),
        (lambda s: s['posture'].update(left_knee=1.0), r'posture.left_knee: not a joint'),
        (lambda s: s.update(touch=['left_forearm']), r"'left_forearm' is not a link with a mesh"),
        (lambda s: s.update(touch=[]), r'touch: must be a non-empty list'),
    ],
)
def test_a_bad_body_is_refused_by_name(change, message: str) -> None:
    size = copy.deepcopy(load_scenario('human_forearm')['sim_bridge']['surface']['size'])
    change(size)
    with pytest.raises(ValueError, match=message):
        HumanBody(HumanSize.from_dict(size, 'sim_bridge.surface.size'))


def test_a_human_placement_has_no_tilt_and_needs_an_anchor() -> None:
    profile = load_robot('panda')
    section = sim_section(load_scenario('human_forearm'), profile)
    tilted = copy.deepcopy(section)
    tilted['surface']['placement']['tilt_deg'] = 10.0
    with pytest.raises(ValueError, match=r'placement.tilt_deg: unknown key'):
        SimConfig.from_dict(tilted, profile)
    bare = copy.deepcopy(section)
    del bare['surface']['placement']['anchor']
    with pytest.raises(ValueError, match=r'placement.anchor: missing'):
        SimConfig.from_dict(bare, profile)


@pytest.mark.parametrize('robot', ['panda', 'jaco2'])
@pytest.mark.parametrize('scenario', HUMAN_SCENARIOS)
def test_the_body_sits_upright_and_the_tool_starts_on_its_anchor(
    scenario: str, robot: str
) -> None:
    """
    The start: pressing ``depth`` into the anchor, the body upright, the force k_e * depth.

    Judged against the brute-force nearest point of the body placed where the world put it.
    """
    profile = load_robot(robot)
    sc = load_scenario(scenario)
    config = dataclasses.replace(
        SimConfig.from_dict(sim_section(sc, profile), profile), sensor=SensorConfig(noise=False)
    )
    with SimWorld(config, profile) as w:
        rot, pos = w.surface_pose.rotation, w.surface_pose.position
        np.testing.assert_allclose(rot[:, 2], [0.0, 0.0, 1.0], atol=1e-12)  # upright
        assert w.human is not None
        sensor, quat = w.frame_pose(SENSOR_FRAME)
        rot_tool = pin.Quaternion(quat[3], *quat[:3]).toRotationMatrix()
        centre = sensor - profile.tool.r_off * rot_tool[:, 2]
        d, point = brute_force_nearest(w.human, rot.T @ (centre - pos))
        depth = config.surface.placement.depth
        assert profile.tool.r_R - d == pytest.approx(depth, abs=1e-7)
        f = w.contact_wrench()[:3]
        k_e = config.surface.contact.k_e
        assert np.linalg.norm(f) == pytest.approx(k_e * depth, rel=1e-5)
        normal = rot @ (rot.T @ (centre - pos) - point) / d
        assert (
            np.degrees(np.arccos(np.clip((rot_tool @ f) @ normal / np.linalg.norm(f), -1, 1)))
            < 0.01
        )
        assert 0.5 < w.misalignment_deg() < 25.0  # the skin's slope: the law has to align
        # the facing: body x along the horizontal part of the tool's facing direction
        facing = rot_tool @ np.array(config.surface.placement.facing)
        facing[2] = 0.0
        assert rot[:, 0] @ facing / np.linalg.norm(facing) == pytest.approx(1.0, abs=1e-9)
