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
The honest plant: the skin's stick-slip friction and the plant's mismatch against the model.

The friction law on its own (sim_bridge.contact.stick_slip_friction) and in the world, where a
tool pushed along the plane by a known force is judged from where it really went (Pinocchio's
kinematics of the joint states); the mismatch from the plant PyBullet really simulates. No ROS.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
from phri_controller.description.robot import load_robot, TOOL_BODY, TOOL_FRAME, write_urdf
from phri_controller.description.scenario import merged
import pinocchio as pin
import pytest
from sim_bridge.config import SimConfig
from sim_bridge.contact import stick_slip_friction
from sim_bridge.world import SimWorld
import yaml

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
BAXTER = load_robot('baxter')
N = np.array([0.0, 0.0, 1.0])
NO_MISMATCH = {'com_offset': 0.0, 'tool_r_off': 0.0, 'tool_r_R': 0.0}


def section(name: str = 'plane_friction', **changes: dict) -> dict:
    """Return a scenario's sim_bridge section over Baxter's, with sub-sections updated."""
    d = merged(
        BAXTER.sim,
        copy.deepcopy(yaml.safe_load((SCENARIOS / f'{name}.yaml').read_text())['sim_bridge']),
    )
    for key, value in changes.items():
        if key in ('placement', 'contact'):
            d['surface'][key] = {**d['surface'].get(key, {}), **value}
        else:
            d[key] = value
    return d


def world(seed: int = 0, **changes: dict) -> SimWorld:
    return SimWorld(SimConfig.from_dict(section(**changes), BAXTER), BAXTER, seed=seed)


# --- the friction law ------------------------------------------------------------------------


def drive(
    velocities: np.ndarray, f_n: np.ndarray, mu: float = 0.5, mu_s: float = 0.8, k_t: float = 5e3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return force, deflection, slipping and contact point per step of a tangential path."""
    s, slipping, p = np.zeros(3), False, np.zeros(3)
    out = []
    for v, fn in zip(velocities, f_n):
        p = p + v * 1e-3
        f, s, slipping = stick_slip_friction(s, N, v, 1e-3, fn, mu, mu_s, k_t, slipping)
        out.append((f, s, slipping, p))
    f, s, sl, p = (np.array(x) for x in zip(*out))
    return f, s, sl, p


def test_the_contact_sticks_below_mu_s_f_n_and_slips_above_it() -> None:
    """Pulled at 1.03 cm/s: a spring k_t s up to mu_s f_n, then mu f_n against the pull."""
    steps = 400
    f, s, slipping, p = drive(np.tile([0.0103, 0.0, 0.0], (steps, 1)), np.full(steps, 10.0))
    stuck = ~slipping
    first_slip = int(np.argmax(slipping))
    assert 0 < first_slip < steps - 1 and np.all(slipping[first_slip:])  # breaks away once
    # while stuck the anchor holds: the force is the spring to the start point, below mu_s f_n
    np.testing.assert_allclose(f[stuck], -5e3 * p[stuck], atol=1e-12)
    assert np.linalg.norm(f[stuck], axis=1).max() <= 0.8 * 10.0 + 1e-12
    # it breaks away where the spring would pass mu_s f_n, not before
    assert 5e3 * 0.0103e-3 * (first_slip + 1) > 8.0 >= 5e3 * 0.0103e-3 * first_slip
    # slipping: mu f_n against the sliding, less than what held it
    np.testing.assert_allclose(f[slipping], np.tile([-5.0, 0.0, 0.0], (slipping.sum(), 1)))


def test_a_push_between_mu_f_n_and_mu_s_f_n_keeps_a_slip_going_but_cannot_start_one() -> None:
    """Hysteresis: stuck, 6.5 N < mu_s f_n never breaks away; sliding, 6.5 N > mu f_n slides."""
    k_t, limit = 5e3, 6.5
    s, slipping = np.array([limit / k_t, 0.0, 0.0]), False  # the spring already at 6.5 N
    f, s, slipping = stick_slip_friction(s, N, np.zeros(3), 1e-3, 10.0, 0.5, 0.8, k_t, slipping)
    assert not slipping and np.linalg.norm(f) == pytest.approx(limit)
    f, s, slipping = stick_slip_friction(s, N, np.zeros(3), 1e-3, 10.0, 0.5, 0.8, k_t, True)
    assert slipping and np.linalg.norm(f) == pytest.approx(5.0)


def test_while_slipping_the_anchor_follows_the_contact_point() -> None:
    """A 3 cm slide along a curve: the anchor trails the point by mu f_n / k_t, behind it."""
    t = np.arange(3000) * 1e-3
    v = 0.01 * np.column_stack([np.cos(0.3 * t), np.sin(0.3 * t), np.zeros_like(t)])
    f, s, slipping, p = drive(v, np.full(t.size, 10.0))
    anchor = p - s
    slip = slipping & (t > 0.5)
    assert slip.sum() > 2000
    np.testing.assert_allclose(np.linalg.norm(s[slip], axis=1), 5.0 / 5e3, rtol=1e-9)
    # behind the point along its path: the deflection points along the velocity
    along = np.einsum('ij,ij->i', s[slip], v[slip]) / (5.0 / 5e3 * 0.01)
    assert along.min() > 0.999
    i, j = np.flatnonzero(slip)[[0, -1]]
    assert np.linalg.norm(anchor[j] - anchor[i]) > 0.02  # it went along over the surface
    np.testing.assert_allclose(anchor[:, 2], 0.0)  # in the tangent plane


@pytest.mark.parametrize('normal_force', ['constant', 'rising'])
def test_friction_never_does_positive_work_on_the_tool_in_a_slip(normal_force: str) -> None:
    """Random tangential velocities (seeded), reversals included: f . v <= 0 at every slip."""
    rng = np.random.default_rng(3)
    steps = 20000
    v = np.cumsum(rng.normal(0.0, 0.002, (steps, 3)), axis=0)
    v[:, 2] = 0.0
    v = 0.05 * np.tanh(v / 0.05)  # within 5 cm/s
    f_n = np.full(steps, 10.0) if normal_force == 'constant' else np.linspace(2.0, 20.0, steps)
    f, _, slipping, _ = drive(v, f_n)
    power = np.einsum('ij,ij->i', f, v)
    assert slipping.sum() > 1000 and (~slipping).sum() > 100  # both regimes were visited
    assert power[slipping].max() <= 1e-15
    assert power[~slipping].max() > 0.0  # (the stuck spring does give back what it stored)


def test_no_pressing_no_friction() -> None:
    f, s, slipping = stick_slip_friction(
        np.array([1e-3, 0, 0]), N, np.array([0.01, 0, 0]), 1e-3, 0.0, 0.5, 0.8, 5e3, True
    )
    assert not slipping and not np.any(f) and not np.any(s)


# --- in the world: a tool pushed along the skin ----------------------------------------------


class Push:
    """Hold the tool pressed with 10 N and push it along the plane's x with a given force."""

    def __init__(self, w: SimWorld) -> None:
        self.w = w
        self.model = pin.buildModelFromUrdf(str(write_urdf(BAXTER, w.tool)))
        self.data = self.model.createData()
        self.tip = self.model.getFrameId(TOOL_FRAME)
        self.n = w.surface_pose.rotation[:, 2]
        self.t1 = w.surface_pose.rotation[:, 0]
        self.r0 = self.pose()[1]

    def pose(self, truth: bool = False) -> tuple[np.ndarray, np.ndarray, pin.Motion, np.ndarray]:
        """Tip position, orientation, velocity, Jacobian: measured, or the plant's exact ones."""
        q, qd, _ = self.w.true_joint_state() if truth else self.w.joint_state()
        pin.forwardKinematics(self.model, self.data, q, qd)
        pin.updateFramePlacements(self.model, self.data)
        m = self.data.oMf[self.tip]
        v = pin.getFrameVelocity(self.model, self.data, self.tip, pin.LOCAL_WORLD_ALIGNED)
        j = pin.computeFrameJacobian(self.model, self.data, q, self.tip, pin.LOCAL_WORLD_ALIGNED)
        return m.translation.copy(), m.rotation.copy(), v, j

    def step(self, push: float) -> np.ndarray:
        """Step once; return the tool tip afterwards, from the exact joint state (ground truth)."""
        _, rot, v, jac = self.pose()
        force = -10.0 * self.n + push * self.t1 - 200.0 * (v.linear @ self.n) * self.n
        moment = -20.0 * pin.log3(rot @ self.r0.T) - 2.0 * v.angular
        qd = self.w.joint_state()[1]
        tau = self.w.gravity_torque() + jac.T @ np.concatenate([force, moment]) - 0.3 * qd
        self.w.step(tau)
        return self.pose(truth=True)[0]


PUSH_CONTACT = {'k_e': 506.0, 'b_e': 100.0, 'mu': 0.5, 'mu_s': 0.8, 'k_t': 5000.0}


@pytest.fixture(scope='module')
def pressed() -> SimWorld:
    """Return the frictional plane square to the tool, pressed in ~2 cm (10 N at k_e 506)."""
    with world(
        placement={'tilt_deg': 0.0, 'depth': 10.0 / 506.0},
        contact=PUSH_CONTACT,
        joint_friction={'enabled': False},
        sensor={'noise': False},
        model_mismatch=NO_MISMATCH,
    ) as w:
        yield w


def test_in_the_world_a_push_below_mu_s_f_n_only_stretches_the_skin(pressed: SimWorld) -> None:
    """6 N < mu_s f_n = 8 N for 1 s: the tool stays within the stick spring's stretch."""
    w = pressed
    w.reset()
    push = Push(w)
    start = push.pose()[0]
    for _ in range(300):  # settle the press
        push.step(0.0)
    stuck = []
    for _ in range(1000):
        tip = push.step(6.0)
        stuck.append(not w.contact().slipping)
    travel = (tip - start) @ push.t1
    f_n = w.contact().force @ push.n
    assert f_n == pytest.approx(10.0, rel=0.05)
    assert all(stuck)
    assert abs(travel) < 1.2 * 6.0 / 5000.0  # the stick spring's 1.2 mm, no sliding
    assert travel > 0.5 * 6.0 / 5000.0  # (but it did stretch it)


def test_in_the_world_a_push_above_mu_s_f_n_slides_against_mu_f_n(pressed: SimWorld) -> None:
    """9 N > 8 N: the tool breaks away, slides at (9 - mu f_n) / b_e, friction never feeds it."""
    w = pressed
    w.reset()
    push = Push(w)
    for _ in range(300):
        push.step(0.0)
    start, power, anchors, tips = push.pose()[0], [], [], []
    for _ in range(1000):
        tips.append(push.step(9.0))
        c = w.contact()
        if c.slipping:
            power.append(float(c.friction @ c.velocity))
            anchors.append(c.anchor)
    speed = (tips[-1] - tips[-200]) @ push.t1 / 0.199
    assert len(power) > 900  # it broke away early and kept sliding
    assert max(power) <= 1e-12
    assert (tips[-1] - start) @ push.t1 > 0.02
    f_n = w.contact().force @ push.n
    assert np.linalg.norm(w.contact().friction) == pytest.approx(0.5 * f_n, rel=1e-6)
    assert speed == pytest.approx((9.0 - 0.5 * f_n) / 100.0, rel=0.1)
    # the anchor followed the tool over the surface
    assert (anchors[-1] - anchors[0]) @ push.t1 > 0.015


def test_a_reset_releases_the_stuck_skin(pressed: SimWorld) -> None:
    w = pressed
    w.reset()
    push = Push(w)
    for _ in range(200):
        push.step(6.0)
    assert np.linalg.norm(w.contact().friction) > 1.0
    w.reset()
    assert not np.any(w.contact().friction)


# --- model mismatch ---------------------------------------------------------------------------


def dynamics_com(w: SimWorld) -> dict[str, np.ndarray]:
    """Return each link's centre of mass in its frame, as PyBullet simulates it."""
    c = w._client
    out = {}
    for j in range(c.getNumJoints(w.robot)):
        name = c.getJointInfo(w.robot, j)[12].decode()
        out[name] = np.array(c.getDynamicsInfo(w.robot, j)[3])
    return out


def test_the_plant_has_the_mismatch_it_was_given_and_publishes_the_nominal_robot() -> None:
    mismatch = {
        'com_offset': 0.004,
        'seed': 7,
        'links': {'right_lower_forearm': [0.0, 0.002, -0.001]},
        'tool_r_off': 0.003,
        'tool_r_R': -0.001,
    }
    with world(model_mismatch=NO_MISMATCH) as nominal, world(model_mismatch=mismatch) as plant:
        offsets = plant.com_offsets
        a, b = dynamics_com(nominal), dynamics_com(plant)
        moving = [k for k in b if k in offsets]
        assert len(moving) >= 7 and set(moving) == set(offsets)
        assert 'head' not in offsets and 'left_lower_forearm' not in offsets  # the arm's only
        for link in moving:  # PyBullet's inertial frames moved by exactly the offsets
            np.testing.assert_allclose(b[link] - a[link], offsets[link], atol=1e-9)
        np.testing.assert_allclose(offsets['right_lower_forearm'], [0.0, 0.002, -0.001])
        drawn = [np.linalg.norm(v) for k, v in offsets.items() if k != 'right_lower_forearm']
        np.testing.assert_allclose(drawn, 0.004, rtol=1e-12)
        assert TOOL_BODY not in offsets
        # the dynamics changed with them: gravity torques differ at the start posture
        assert np.abs(plant.gravity_torque() - nominal.gravity_torque()).max() > 1e-3
        # the tool: the tip sits (r_R - r_off) beyond the sensor, the plant's, not the profile's
        tip, _ = plant.frame_pose(TOOL_FRAME)
        sensor, _ = plant.frame_pose('ft_sensor')
        tip_offset = np.linalg.norm(tip - sensor)
        assert tip_offset == pytest.approx(BAXTER.tool.tip_offset - 0.004, abs=1e-6)
        assert plant.nominal_tool == BAXTER.tool
        # ... while the description the sim publishes is the nominal robot
        assert plant.urdf_path == nominal.urdf_path
        assert plant.plant_urdf_path != plant.urdf_path
    with world(model_mismatch={**mismatch, 'seed': 8}) as other:
        link = 'right_upper_shoulder'
        assert not np.allclose(other.com_offsets[link], offsets[link])  # seeded, not fixed


def test_the_contact_uses_the_plants_tool() -> None:
    """The press at start depth is measured with the plant's sphere: its k_e * depth holds."""
    with world(
        model_mismatch={**NO_MISMATCH, 'tool_r_R': 0.002},
        placement={'tilt_deg': 0.0, 'depth': 0.01},
    ) as w:
        c = w.contact()
        assert c.penetration == pytest.approx(0.01, abs=1e-6)
        centre = w.frame_pose('ft_sensor')[0] - w.tool.r_off * w.surface_pose.rotation[:, 2] * -1
        assert w.tool.r_R == pytest.approx(BAXTER.tool.r_R + 0.002)
        assert np.linalg.norm(c.point - centre) == pytest.approx(w.tool.r_R, abs=1e-6)


# --- bad configuration ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ('changes', 'key'),
    [
        ({'contact': {'mu': 0.5, 'mu_s': 0.4}}, 'sim_bridge.surface.contact.mu_s'),
        ({'contact': {'mu': -0.1}}, 'sim_bridge.surface.contact.mu'),
        ({'contact': {'k_t': 0.0}}, 'sim_bridge.surface.contact.k_t'),
        ({'contact': {'mu_v_eps': 0.001}}, 'sim_bridge.surface.contact.mu_v_eps'),
        ({'model_mismatch': {'com_offset': -0.001}}, 'sim_bridge.model_mismatch.com_offset'),
        ({'model_mismatch': {'com_offset': 0.2}}, 'sim_bridge.model_mismatch.com_offset'),
        ({'model_mismatch': {'seed': 1.5}}, 'sim_bridge.model_mismatch.seed'),
        ({'model_mismatch': {'tool_r_R': 0.05}}, 'sim_bridge.model_mismatch.tool_r_R'),
        ({'model_mismatch': {'links': {'x': [0, 0]}}}, 'sim_bridge.model_mismatch.links.x'),
        ({'model_mismatch': {'colour': 1}}, 'sim_bridge.model_mismatch.colour'),
    ],
)
def test_bad_friction_or_mismatch_config_is_rejected_by_name(changes: dict, key: str) -> None:
    with pytest.raises(ValueError, match=f'^{key.replace(".", "[.]")}:'):
        SimConfig.from_dict(section(**changes), BAXTER)


def test_a_mismatch_link_the_urdf_lacks_and_an_impossible_tool_are_refused_by_name() -> None:
    bad_link = {'links': {'no_such_link': [0.0, 0.0, 0.001]}}
    with pytest.raises(ValueError, match=r'^sim_bridge[.]model_mismatch[.]links[.]no_such_link:'):
        world(model_mismatch=bad_link)
    # r_off + 0.02 > r_R - 0.02 is no tool: 0 < r_off < r_R fails
    with pytest.raises(ValueError, match=r'^sim_bridge[.]model_mismatch[.]tool_r_off'):
        world(model_mismatch={'tool_r_off': 0.02, 'tool_r_R': -0.02})


def test_plain_coulomb_friction_needs_no_mu_s() -> None:
    c = SimConfig.from_dict(section('plane_frictionless', contact={'mu': 0.3}), BAXTER)
    c = c.surface.contact
    assert (c.mu, c.mu_s) == (0.3, 0.3)
