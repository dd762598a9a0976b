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
A robot that adds its own gravity (``effort_includes_gravity: false``), headless, closed loop.

The sim models such a robot (it adds the plant's G(q) to every command, as Franka's FCI does);
the controller must then leave its G^ out of every output. Judged from the sim's ground truth.
"""

from dataclasses import replace

import numpy as np
from phri_controller.apps.headless import run_scenario
from phri_controller.description.robot import load_robot, TOOL_FRAME
import pytest

PANDA = load_robot('panda')
ADDS_GRAVITY = replace(PANDA, effort_includes_gravity=False)
DURATION = 6.0  # s of sim time: engage, approach 1 cm, contact, the ramp to 10 N


def engage_and_press(controller_robot):
    """
    Run plane_frictionless's align phase: engage 1 cm above the plane, approach, press 10 N.

    Return the sim's tool velocity along the tool axis (m/s, + towards the plane) before
    contact, the pressed force (N) over the last 0.5 s, and the result.
    """
    result = run_scenario(
        'plane_frictionless',
        robot=ADDS_GRAVITY,
        controller_robot=controller_robot,
        duration=DURATION,
    )
    a = result.trace.arrays()
    force = -a['contact_wrench'][:, 2]
    approach = np.cumsum(force > 0.5) == 0  # before the first contact
    return a['tool_velocity'][approach, 2], force[a['t'] >= DURATION - 0.5], result


@pytest.mark.parametrize(
    'controller_robot,right', [(ADDS_GRAVITY, True), (PANDA, False)], ids=['right', 'wrong']
)
def test_engaging_approaches_and_presses_the_commanded_force(controller_robot, right):
    """
    Configured right, the engage approaches at approach_speed and presses 10 N.

    Configured wrong (the controller adds G^ that the robot adds as well), the engage throws the
    tool back from the plane (the SMC absorbs the doubled gravity only after that; by the end
    the force is right again, so the approach is what shows it).
    """
    v_z, force, result = engage_and_press(controller_robot)
    assert result.latched is None
    approached = v_z.min() > -0.005 and v_z.max() < 0.0105  # approach_speed 0.01 m/s
    assert approached == right, (v_z.min(), v_z.max())
    if right:
        assert np.all(np.abs(force - 10.0) < 0.2), (force.min(), force.max())


@pytest.mark.parametrize(
    'controller_robot,holds', [(ADDS_GRAVITY, True), (PANDA, False)], ids=['right', 'wrong']
)
def test_the_passive_safe_state_holds_the_arm_only_without_gravity_twice(controller_robot, holds):
    """Never engaged: the safe state's output plus the robot's own gravity holds the arm still."""
    positions = []
    run_scenario(
        'plane_frictionless',
        robot=ADDS_GRAVITY,
        controller_robot=controller_robot,
        duration=1.0,
        runner_overrides={'engage_at': 100.0},
        progress=lambda t, ctl, world: positions.append(world.frame_pose(TOOL_FRAME)[0]),
    )
    drift = float(np.linalg.norm(positions[-1] - positions[0]))  # the sim's tool tip, m
    assert (drift < 1e-3) == holds, drift
