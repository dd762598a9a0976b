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
The controller's rigid-body model of the arm (Pinocchio), Sec. III-A.

One :class:`RobotModel` evaluates, for a joint state (q, qdot), everything the law needs in
one pass: the inertia matrix M (eq. 1), the nonlinear effects C(q, qdot) qdot + G(q), the
gravity vector G, the 6 x n Jacobian J of the sensor frame (n = the robot's joints), the
product Jdot qdot, and the sensor frame's pose R, p. Twists and Jacobians are *base-aligned at
the sensor origin* (Pinocchio's LOCAL_WORLD_ALIGNED), i.e. xdot = [v_b; w_b] of eq. (2)-(6).

The best-guess model of Sec. V-C (M^, G^, U^) is the same URDF with configurable errors,
kept separate as the paper states them: the inertia matrix (M^, and the Coriolis terms that
come with it) from a model whose last three links have their mass and inertia scaled (20 %
in the paper), the gravity vector G^ from the true masses, scaled (3 %).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
from phri_controller.control.arrays import Matrix, Vector
from phri_controller.description.robot import (
    build_urdf,
    load_robot,
    RobotProfile,
    SENSOR_FRAME,
    TOOL_FRAME,
    ToolGeometry,
)
import pinocchio as pin  # type: ignore[import-untyped]  # no stubs, no py.typed


@dataclass(frozen=True)
class ModelErrors:
    """
    Deliberate model errors of the controller's estimate (Sec. V-C).

    ``gravity_scale``: G^ = gravity_scale * G (0.97 = the paper's 3 % error).
    ``inertia_scale_last3``: mass and rotational inertia of the links moved by the last three
    joints (Baxter's w0, w1, w2; the tool included) scaled by this factor (1.2 = the paper's 20 %).
    """

    gravity_scale: float = 1.0
    inertia_scale_last3: float = 1.0

    def __post_init__(self) -> None:
        for name in ('gravity_scale', 'inertia_scale_last3'):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.1 <= value <= 10.0):
                raise ValueError(f'model error {name} must be in [0.1, 10], got {value}')


@dataclass
class Kinematics:
    """What the law needs from the model at one joint state (arrays reused between calls)."""

    M: Matrix  # (n, n)
    nle: Vector  # (n,) C qdot + G
    G: Vector  # (n,)
    J: Matrix  # (6, n) sensor frame, base-aligned
    Jdot_qdot: Vector = field(default_factory=lambda: np.zeros(6))
    R: Matrix = field(default_factory=lambda: np.eye(3))  # sensor (= tool) axes in base
    p_sensor: Vector = field(default_factory=lambda: np.zeros(3))
    p_tool: Vector = field(default_factory=lambda: np.zeros(3))

    @classmethod
    def of_size(cls, n: int) -> Kinematics:
        return cls(np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros((6, n)))


class RobotModel:
    """
    Pinocchio model of a robot profile's arm with the paper's tool, optionally with errors.

    ``urdf_text`` replaces the profile's URDF (the string on /robot_description). The model's
    joints are the profile's, base to tip; ValueError (naming what is wrong) if the URDF does
    not give the arm :func:`check_model` wants.
    """

    def __init__(
        self,
        robot: RobotProfile | None = None,
        tool: ToolGeometry | None = None,
        errors: ModelErrors = ModelErrors(),
        *,
        urdf_text: str | None = None,
    ) -> None:
        self.robot = load_robot() if robot is None else robot
        self.tool = self.robot.tool if tool is None else tool
        self.errors = errors
        model = pin.buildModelFromXML(build_urdf(self.robot, self.tool, urdf_text=urdf_text))
        check_model(self.robot, model)
        self.model = model
        self.gravity: Vector = np.array(model.gravity.linear, dtype=float)  # base frame, m/s^2
        # gravity G^ from the true masses (scaled); M^ and C^ from the inertia-scaled copy
        self._gravity_model = pin.Model(model)
        self._gravity_model.gravity.linear = model.gravity.linear * errors.gravity_scale
        self._gravity_data = self._gravity_model.createData()
        _scale_last_three_inertias(model, self.robot.joints[-3], errors.inertia_scale_last3)
        model.gravity.linear = np.zeros(3)
        self.data = model.createData()
        self.sensor_id = model.getFrameId(SENSOR_FRAME)
        self.tool_id = model.getFrameId(TOOL_FRAME)
        self.effort_limits = np.array(model.effortLimit, dtype=float)
        self.position_lower = np.array(model.lowerPositionLimit, dtype=float)
        self.position_upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limits = np.array(model.velocityLimit, dtype=float)
        self._zero = np.zeros(model.nv)
        lower = np.tril_indices(model.nv, -1)  # crba fills the upper triangle only: mirror it
        self._lower_flat = np.ravel_multi_index(lower, (model.nv, model.nv))
        self._upper_flat = np.ravel_multi_index((lower[1], lower[0]), (model.nv, model.nv))
        self.out = Kinematics.of_size(model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.robot.joints

    @property
    def n(self) -> int:
        """Return the number of joints."""
        return int(self.model.nv)

    def evaluate(self, q: Vector, qdot: Vector) -> Kinematics:
        """Fill and return :attr:`out` for the joint state (q, qdot)."""
        model, data, out = self.model, self.data, self.out
        pin.forwardKinematics(model, data, q, qdot, self._zero)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        out.J[:] = pin.getFrameJacobian(model, data, self.sensor_id, pin.LOCAL_WORLD_ALIGNED)
        acc = pin.getFrameClassicalAcceleration(
            model, data, self.sensor_id, pin.LOCAL_WORLD_ALIGNED
        )
        out.Jdot_qdot[:3] = acc.linear
        out.Jdot_qdot[3:] = acc.angular
        pin.crba(model, data, q)
        np.copyto(out.M, data.M)
        flat = out.M.reshape(-1)  # a view: out.M is C-contiguous
        flat[self._lower_flat] = flat[self._upper_flat]
        out.G[:] = pin.computeGeneralizedGravity(self._gravity_model, self._gravity_data, q)
        out.nle[:] = pin.nonLinearEffects(
            model, data, q, qdot
        )  # C qdot (the model has no gravity)
        out.nle += out.G
        placement = data.oMf[self.sensor_id]
        out.R[:] = placement.rotation
        out.p_sensor[:] = placement.translation
        out.p_tool[:] = data.oMf[self.tool_id].translation
        return out

    def forward_dynamics(self, q: Vector, qdot: Vector, tau: Vector) -> Vector:
        """Return qddot = M^-1 (tau - C qdot - G), eq. (1) with no environment or friction."""
        kin = self.evaluate(q, qdot)
        # numpy's stubs type solve() as floating[Any]: it is float64 for float64 inputs
        return cast(Vector, np.linalg.solve(kin.M, tau - kin.nle))


def _scale_last_three_inertias(model: pin.Model, first_joint: str, scale: float) -> None:
    if scale == 1.0:
        return
    first = model.getJointId(first_joint)
    for joint_id in range(first, model.njoints):
        inertia = model.inertias[joint_id]
        model.inertias[joint_id] = pin.Inertia(
            inertia.mass * scale, inertia.lever.copy(), inertia.inertia * scale
        )


def check_model(robot: RobotProfile, model: pin.Model) -> None:
    """
    Check at start that a URDF gives the arm the controller needs; ValueError naming the fault.

    The movable joints are exactly the profile's, base to tip, one degree of freedom each; the
    sensor and tool frames exist; every moving link has a positive mass and inertia; the
    effort and velocity limits are positive and each position range is not empty.
    """
    names = tuple(model.names[i] for i in range(1, model.njoints))
    if names != robot.joints:
        raise ValueError(
            f'robot {robot.name!r}: the movable joints of the URDF are {list(names)}, '
            f'the profile lists '
            f'{list(robot.joints)} (list the controlled joints from base to tip)'
        )
    if model.nq != model.nv:
        raise ValueError(f'robot {robot.name!r}: a joint has more than one degree of freedom')
    for frame in (SENSOR_FRAME, TOOL_FRAME):
        if not model.existFrame(frame):
            raise ValueError(f'robot {robot.name!r}: the model has no frame {frame!r}')
    for i, name in enumerate(names, start=1):
        inertia = model.inertias[i]
        subtree_mass = sum(model.inertias[j].mass for j in model.subtrees[i])
        if not subtree_mass > 0.0 or not np.all(np.linalg.eigvalsh(inertia.inertia) >= 0.0):
            raise ValueError(
                f'robot {robot.name!r}: the links moved by joint {name!r} have no mass '
                'or a bad inertia'
            )
    for label, limits in (('effort', model.effortLimit), ('velocity', model.velocityLimit)):
        bad = [n for n, v in zip(names, limits) if not (np.isfinite(v) and v > 0.0)]
        if bad:
            raise ValueError(
                f'robot {robot.name!r}: joint(s) {bad} have no positive {label} limit in the URDF '
                f'(set limits.{label} in the profile)'
            )
    empty = [
        n
        for n, lo, hi in zip(names, model.lowerPositionLimit, model.upperPositionLimit)
        if not lo < hi
    ]
    if empty:
        raise ValueError(
            f'robot {robot.name!r}: joint(s) {empty} have an empty position range in the URDF'
        )
