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
A small truth plant for controller tests, independent of PyBullet.

The same URDF in Pinocchio (forward dynamics by ABA, semi-implicit Euler at 1 kHz) pressing on an
analytic spring-damper plane (eq. 12).

Used where a test needs a closed loop in milliseconds.

Its F/T sensor is the sim's realistic one without drift and the inertial part (docs/sim.md,
"Sensor"): contact + the tool's weight + the default bias, through the default first-order
low-pass and transport delay. ``realistic_sensor=False`` reads the contact wrench only.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from phri_controller.control.model import RobotModel
from phri_controller.description.robot import load_robot, RobotProfile, ToolGeometry
import pinocchio as pin
from sim_bridge.config import DEFAULT_FT_BANDWIDTH, DEFAULT_FT_BIAS, DEFAULT_FT_DELAY
from sim_bridge.models import first_order_alpha, tool_load_wrench

START_Q = np.array([-0.155, 0.318, 0.466, 1.907, 0.638, -0.799, 1.567])  # tool z pointing down


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return pin.exp3(np.asarray(axis, float) / np.linalg.norm(axis) * angle)


class PlanePlant:
    def __init__(
        self,
        tool: ToolGeometry = ToolGeometry(),
        *,
        tilt_deg: float = 10.0,
        k_e: float = 506.0,
        b_e: float = 0.0,
        depth: float = 0.0,
        q0: np.ndarray = START_Q,
        dt: float = 1e-3,
        robot: RobotProfile | None = None,
        realistic_sensor: bool = True,
    ) -> None:
        self.tool = tool
        self.realistic_sensor = realistic_sensor
        self._alpha = first_order_alpha(DEFAULT_FT_BANDWIDTH, dt)
        self._line: deque[np.ndarray] = deque(maxlen=int(round(DEFAULT_FT_DELAY / dt)) + 1)
        self._filtered: np.ndarray | None = None
        self.robot = RobotModel(robot or load_robot('baxter'), tool)
        self.dt = dt
        self.q = q0.copy()
        self.qdot = np.zeros(self.robot.n)
        self.t = 0.0
        self.k_e, self.b_e = k_e, b_e
        kin = self.robot.evaluate(self.q, self.qdot)
        z = kin.R[:, 2]
        # the plane's outward normal is -z tilted by tilt_deg about the tool x axis
        self.normal = rotation_about(kin.R[:, 0], np.radians(tilt_deg)) @ (-z)
        self.point = kin.p_tool + depth * self.normal  # depth > 0: the tip starts that far inside
        self.contact_wrench = np.zeros(6)

    def misalignment_deg(self) -> float:
        kin = self.robot.evaluate(self.q, self.qdot)
        return float(np.degrees(np.arccos(np.clip(-kin.R[:, 2] @ self.normal, -1, 1))))

    def _contact(self, kin, qdot):
        c = kin.p_sensor - self.tool.r_off * kin.R[:, 2]
        depth = self.tool.r_R - (c - self.point) @ self.normal
        if depth <= 0.0:
            return np.zeros(6), np.zeros(self.robot.n)
        pc = c - self.tool.r_R * self.normal
        xdot = kin.J @ qdot
        v_c = xdot[:3] + np.cross(xdot[3:], pc - kin.p_sensor)
        v_t = v_c - (v_c @ self.normal) * self.normal
        f = self.k_e * depth * self.normal - self.b_e * v_t
        torque = np.cross(pc - kin.p_sensor, f)
        tau_env = kin.J.T @ np.concatenate([f, torque])
        R = kin.R
        return np.concatenate([R.T @ f, R.T @ torque]), tau_env

    def sense(self) -> np.ndarray:
        kin = self.robot.evaluate(self.q, self.qdot)
        self.contact_wrench, self._tau_env = self._contact(kin, self.qdot)
        if not self.realistic_sensor:
            return self.contact_wrench.copy()
        felt = self.contact_wrench + np.array(DEFAULT_FT_BIAS)
        felt += tool_load_wrench(
            kin.R,
            np.array([0.0, 0.0, -9.81]),
            self.tool.mass,
            np.array(self.tool.centre_of_mass),
            0.0,
            np.zeros(3),
            np.zeros(3),
        )
        if self._filtered is None:
            self._filtered = felt
            self._line.extend([felt] * (self._line.maxlen or 1))
        else:
            self._filtered = self._filtered + self._alpha * (felt - self._filtered)
            self._line.append(self._filtered)
        return self._line[0].copy()

    def step(self, tau: np.ndarray) -> None:
        qdd = self.robot.forward_dynamics(self.q, self.qdot, tau + self._tau_env)
        self.qdot = self.qdot + qdd * self.dt
        self.q = self.q + self.qdot * self.dt
        self.t += self.dt
