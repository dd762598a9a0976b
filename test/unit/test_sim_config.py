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

"""SimConfig validation and the five scenario files (no ROS)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
from phri_controller.description.robot import JOINT_NAMES, write_urdf
from phri_controller.description.scenario import load_scenario, tool_geometry
import pinocchio as pin
import pytest
from sim_bridge.config import SimConfig, TABLE_I_F_C, TABLE_I_F_S, TABLE_I_F_V, TABLE_I_V_S
from sim_bridge.world import SimWorld
import yaml

SCENARIOS = Path(__file__).resolve().parents[2] / 'config' / 'scenarios'
NAMES = ('plane_frictionless', 'plane_friction', 'ball_align', 'ball_move', 'mannequin')
EXPECTED_TILT = {
    'plane_frictionless': 15.0,
    'plane_friction': 15.0,
    'ball_align': 25.0,
    'ball_move': 25.0,
    'mannequin': 10.0,
}


def section(name: str = 'plane_friction') -> dict:
    return copy.deepcopy(load_scenario(str(SCENARIOS / f'{name}.yaml'))['sim_bridge'])


def test_scenario_files_have_only_the_sim_owned_sections_or_more() -> None:
    for name in NAMES:
        data = yaml.safe_load((SCENARIOS / f'{name}.yaml').read_text())
        assert data['name'] == name
        assert {'description', 'tool', 'sim_bridge'} <= set(data)


def test_frictional_and_frictionless_scenarios_differ_as_the_paper_says() -> None:
    free = SimConfig.from_dict(section('plane_frictionless'))
    assert (
        free.surface.contact.b_e == 0.0
        and not free.joint_friction.enabled
        and not free.sensor.noise
    )
    for name in NAMES[1:]:
        cfg = SimConfig.from_dict(section(name))
        assert cfg.surface.contact.k_e == 506.0 and cfg.surface.contact.b_e == 100.0
        assert cfg.joint_friction.enabled and cfg.sensor.noise
        assert (
            cfg.joint_friction.F_c,
            cfg.joint_friction.F_s,
            cfg.joint_friction.F_v,
            cfg.joint_friction.v_s,
        ) == (
            TABLE_I_F_C,
            TABLE_I_F_S,
            TABLE_I_F_V,
            TABLE_I_V_S,
        )
        assert (cfg.sensor.noise_mean, cfg.sensor.noise_sigma) == (-0.0001, 0.0315)


@pytest.mark.parametrize(
    ('mutate', 'key'),
    [
        (lambda d: d.update(colour='red'), 'sim_bridge.colour'),
        (lambda d: d['surface'].update(kind='plane'), 'sim_bridge.surface.kind'),
        (lambda d: d['surface']['contact'].update(k_e=-1.0), 'sim_bridge.surface.contact.k_e'),
        (lambda d: d['surface']['contact'].update(b_e='lots'), 'sim_bridge.surface.contact.b_e'),
        (
            lambda d: d['surface']['contact'].update(stiffness=1.0),
            'sim_bridge.surface.contact.stiffness',
        ),
        (lambda d: d['surface'].update(type='sofa'), 'sim_bridge.surface.type'),
        (
            lambda d: d['surface']['placement'].update(tilt_deg=float('nan')),
            'sim_bridge.surface.placement.tilt_deg',
        ),
        (
            lambda d: d['surface']['placement'].update(tilt_axis=[0.0, 0.0, 1.0]),
            'sim_bridge.surface.placement.tilt_axis',
        ),
        (lambda d: d['surface']['size'].update(radius=0.3), 'sim_bridge.surface.size.radius'),
        (lambda d: d['start_joints'].pop('right_e1'), 'sim_bridge.start_joints.right_e1'),
        (lambda d: d['start_joints'].update(right_e9=0.0), 'sim_bridge.start_joints.right_e9'),
        (lambda d: d['start_joints'].update(right_w0=True), 'sim_bridge.start_joints.right_w0'),
        (lambda d: d['joint_friction'].update(F_c=[0.1] * 6), 'sim_bridge.joint_friction.F_c'),
        (lambda d: d['joint_friction'].update(v_s=[0.0] * 7), 'sim_bridge.joint_friction.v_s[0]'),
        (lambda d: d['joint_friction'].update(enabled='yes'), 'sim_bridge.joint_friction.enabled'),
        (lambda d: d['sensor'].update(noise_sigma=-0.1), 'sim_bridge.sensor.noise_sigma'),
        (lambda d: d['sensor'].update(bias=[0.0] * 5), 'sim_bridge.sensor.bias'),
        (lambda d: d.update(hold={'kp': [1.0] * 7, 'ki': [0.0] * 7}), 'sim_bridge.hold.ki'),
        (lambda d: d.pop('surface'), 'sim_bridge.surface'),
    ],
)
def test_bad_or_unknown_keys_are_rejected_by_name(mutate, key: str) -> None:
    d = section()
    mutate(d)
    with pytest.raises(ValueError) as err:
        SimConfig.from_dict(d)
    assert key in str(err.value)


def test_ball_has_no_anchor_and_mannequin_anchor_must_be_on_the_back() -> None:
    d = section('ball_align')
    d['surface']['placement']['anchor'] = [0.0, 0.0]
    with pytest.raises(ValueError, match=r'sim_bridge\.surface\.placement\.anchor'):
        SimConfig.from_dict(d)
    d = section('mannequin')
    d['surface']['placement']['anchor'] = [5.0, 0.0]
    with pytest.raises(ValueError, match=r'sim_bridge\.surface\.placement\.anchor'):
        SimWorld(SimConfig.from_dict(d), tool_geometry({'tool': {}}))


@pytest.fixture(scope='module')
def pin_model():
    model = pin.buildModelFromUrdf(str(write_urdf(tool_geometry({'tool': {}}))))
    return model, model.createData()


@pytest.mark.parametrize('name', NAMES)
def test_each_scenario_starts_in_contact_misaligned_with_gravity_margin_and_steps(
    name: str, pin_model
) -> None:
    scenario = load_scenario(str(SCENARIOS / f'{name}.yaml'))
    config = SimConfig.from_dict(scenario['sim_bridge'])
    model, data = pin_model
    q0 = np.array(config.start_joints)
    assert np.all(q0 > model.lowerPositionLimit + 0.1) and np.all(
        q0 < model.upperPositionLimit - 0.1
    )
    assert np.max(np.abs(pin.computeGeneralizedGravity(model, data, q0)) / model.effortLimit) < 0.5
    with SimWorld(config, tool_geometry(scenario), seed=1) as w:
        assert w.joint_names == JOINT_NAMES and w.dt == 0.001
        assert 0.0005 < w.contact().penetration < 0.002
        assert abs(w.misalignment_deg() - EXPECTED_TILT[name]) < 0.1
        for _ in range(100):
            w.step(None)
        q, qd, effort = w.joint_state()
        assert w.time == pytest.approx(0.1)
        for value in (q, qd, effort, w.measured_wrench(), w.contact_wrench()):
            assert np.all(np.isfinite(value))
        assert -0.002 < w.contact().penetration < 0.003
        normal = w.surface_normal()
        assert normal is not None and abs(np.linalg.norm(normal) - 1.0) < 1e-9
        # pressing reads negative f_z on the sensor (environment on tool, z towards the surface)
        assert w.contact_wrench()[2] < 0.0
