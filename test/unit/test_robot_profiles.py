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
Robot profiles (description/robot.py) and the start checks of the controller's model.

The URDF each profile makes, against the original URDF read with Pinocchio; a user's profile
with its mistakes refused by name. No ROS, no physics.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
from phri_controller.control.model import RobotModel
from phri_controller.description.robot import (
    build_urdf,
    load_robot,
    profile_from_dict,
    robot_names,
    SENSOR_FRAME,
    TOOL_BODY,
    TOOL_FRAME,
)
import pinocchio as pin
import pytest
import yaml


def profile_dict(name: str) -> dict:
    source = load_robot(name).source
    assert source is not None
    data = yaml.safe_load(source.read_text())
    data['urdf'] = str(load_robot(name).urdf_path())  # absolute: the copy lives elsewhere
    return data


def test_the_shipped_robots_are_baxter_panda_and_jaco2() -> None:
    assert {'baxter', 'panda', 'jaco2'} <= set(robot_names())


@pytest.mark.parametrize('name', ['baxter', 'panda', 'jaco2'])
def test_a_profile_keeps_its_joints_mounts_the_tool_and_drops_the_gripper(name: str) -> None:
    robot = load_robot(name)
    model = pin.buildModelFromXML(build_urdf(robot))
    assert tuple(model.names[1:]) == robot.joints  # only the controlled joints move
    original = pin.buildModelFromUrdf(str(robot.urdf_path()))
    kept = [original.getJointId(j) for j in robot.joints]
    for i, j in enumerate(kept, start=1):  # the arm's limits are the URDF's, joint by joint
        lo = original.lowerPositionLimit[original.joints[j].idx_q]
        if np.isfinite(lo) and original.joints[j].nq == 1:
            assert model.lowerPositionLimit[i - 1] == pytest.approx(lo)
        assert model.effortLimit[i - 1] == pytest.approx(
            robot.effort_limits.get(
                robot.joints[i - 1], original.effortLimit[original.joints[j].idx_v]
            )
        )
    for frame in (SENSOR_FRAME, TOOL_FRAME, TOOL_BODY):
        assert model.existFrame(frame)
    for link in robot.remove:
        assert not model.existFrame(link)
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    sensor, tip = data.oMf[model.getFrameId(SENSOR_FRAME)], data.oMf[model.getFrameId(TOOL_FRAME)]
    np.testing.assert_allclose(sensor.rotation, tip.rotation, atol=1e-12)  # same axes
    np.testing.assert_allclose(
        sensor.actInv(tip.translation), [0.0, 0.0, robot.tool.tip_offset], atol=1e-12
    )  # the tip r_R - r_off along the approach axis z


def test_the_tool_mass_sits_at_its_centre_of_mass() -> None:
    data = profile_dict('panda')
    data['tool'] = {'r_off': 0.05, 'r_R': 0.08, 'mass': 0.5, 'com': [0.01, 0.0, -0.03]}
    robot = profile_from_dict(data)
    model = pin.buildModelFromXML(build_urdf(robot))
    frame = model.frames[model.getFrameId(TOOL_BODY)]
    inertia = model.inertias[frame.parentJoint]
    ref = pin.buildModelFromXML(build_urdf(load_robot('panda')))  # the 0.3 kg default tool
    added = inertia.mass - ref.inertias[frame.parentJoint].mass
    assert added == pytest.approx(0.2)
    # the joint's lumped first moment changes by the tool's: 0.5 kg at com, not 0.3 kg at -r_off
    moment = inertia.mass * inertia.lever - ref.inertias[frame.parentJoint].mass * (
        ref.inertias[frame.parentJoint].lever
    )
    at_com = frame.placement.act(np.array([0.01, 0.0, -0.03]))
    at_default = frame.placement.act(np.array([0.0, 0.0, -0.05]))
    np.testing.assert_allclose(moment, 0.5 * at_com - 0.3 * at_default, atol=1e-9)


@pytest.mark.parametrize(
    'change,message',
    [
        (
            lambda d: d['joints'].__setitem__(6, 'panda_joint9'),
            r"URDF has no joint\(s\) \['panda_joint9'\]",
        ),
        (lambda d: d['sensor'].update(parent='panda_wrist'), r"URDF has no link 'panda_wrist'"),
        (
            lambda d: d.update(joints=d['joints'][::-1]),
            r'movable joints of the URDF are .* base to tip',
        ),
        (
            lambda d: d.update(limits={'effort': {'panda_joint1': -1.0}}),
            r'limits.effort.panda_joint1',
        ),
        (lambda d: d.update(gains=1), r"unknown key\(s\) \['gains'\]"),
        (lambda d: d.update(effort_includes_gravity='no'), r'effort_includes_gravity: must be'),
        (lambda d: d['tool'].update(r_R=0.01), r'0 < r_off < r_R'),
        (lambda d: d['postures'].update(bad=[0.0] * 6), r'postures.bad'),
        (lambda d: d.update(remove=['panda_link8']), r"sensor link 'panda_link8' is removed"),
    ],
)
def test_a_bad_profile_is_refused_by_name(change, message: str) -> None:
    data = copy.deepcopy(profile_dict('panda'))
    change(data)
    with pytest.raises(ValueError, match=message):
        RobotModel(profile_from_dict(data))


def test_a_user_profile_file_loads_by_path(tmp_path: Path) -> None:
    data = profile_dict('jaco2')
    data['name'] = 'my_jaco'
    path = tmp_path / 'my_jaco.yaml'
    path.write_text(yaml.safe_dump(data))
    robot = load_robot(str(path))
    assert robot.name == 'my_jaco' and robot.n == 6 and robot.source == path
    assert RobotModel(robot).n == 6


def test_the_fr3_profile_models_an_fr3_description_and_refuses_a_panda_one(fr3_urdf):
    """``urdf: topic``: the model is the robot's description, by the fr3 joint names only."""
    from phri_controller.control.controller import HybridController
    from phri_controller.control.params import ControllerParams

    fr3 = load_robot('fr3')
    assert fr3.urdf == 'topic' and not fr3.effort_includes_gravity
    assert fr3.joints == tuple(f'fr3_joint{i}' for i in range(1, 8))
    ctl = HybridController(ControllerParams(), fr3, urdf_text=fr3_urdf)
    assert ctl.model.joint_names == fr3.joints
    panda = load_robot('panda').urdf_path().read_text()
    with pytest.raises(ValueError, match=r"robot 'fr3': URDF has no joint\(s\) \['fr3_joint1'"):
        HybridController(ControllerParams(), fr3, urdf_text=panda)
