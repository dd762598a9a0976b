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
A small truth plant for controller tests, independent of PyBullet and of the controller's model.

The robot's URDF (the one the simulator loads) in Pinocchio, pressing on an analytic
spring-damper plane (eq. 12): forward dynamics by ABA with the contact force as an external
force on the link it acts on, semi-implicit Euler at 1 kHz. The plant places the F/T sensor
itself, from the profile's mount on its parent link, and computes velocities from the joint's
spatial velocity: it shares no code with ``phri_controller.control.model``, so a frame or
Jacobian error there shows up as a tracking error here instead of cancelling.

Its F/T sensor is the sim's realistic one without drift and the inertial part (docs/sim.md,
"Sensor"): contact + the tool's weight + the default bias, through the default first-order
low-pass and transport delay. ``realistic_sensor=False`` reads the contact wrench only.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from phri_controller.description.robot import load_robot, RobotProfile, ToolGeometry, write_urdf
import pinocchio as pin
from sim_bridge.config import DEFAULT_FT_BANDWIDTH, DEFAULT_FT_BIAS, DEFAULT_FT_DELAY
from sim_bridge.models import first_order_alpha, tool_load_wrench

START_Q = np.array([-0.155, 0.318, 0.466, 1.907, 0.638, -0.799, 1.567])  # tool z pointing down


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    return pin.exp3(np.asarray(axis, float) / np.linalg.norm(axis) * angle)


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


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
        profile = robot or load_robot('baxter')
        self.tool = tool
        self.realistic_sensor = realistic_sensor
        self._alpha = first_order_alpha(DEFAULT_FT_BANDWIDTH, dt)
        self._line: deque[np.ndarray] = deque(maxlen=int(round(DEFAULT_FT_DELAY / dt)) + 1)
        self._filtered: np.ndarray | None = None
        self.model = pin.buildModelFromUrdf(str(write_urdf(profile, tool)))
        self.data = self.model.createData()
        self.effort_limits = np.array(self.model.effortLimit, dtype=float)
        self.velocity_limits = np.array(self.model.velocityLimit, dtype=float)
        # the sensor sits where the profile mounts it on its parent link, which rides on a joint
        link = self.model.frames[self.model.getFrameId(profile.sensor_parent)]
        self._joint = link.parentJoint
        mount = pin.SE3(pin.rpy.rpyToMatrix(*profile.sensor_rpy), np.array(profile.sensor_xyz))
        self._sensor_on_joint = link.placement * mount
        self._fext = [pin.Force.Zero() for _ in range(self.model.njoints)]
        self.dt = dt
        self.q = q0.copy()
        self.qdot = np.zeros(self.model.nv)
        self.t = 0.0
        self.k_e, self.b_e = k_e, b_e
        R, p_sensor = self._sensor_pose()
        z = R[:, 2]
        # the plane's outward normal is -z tilted by tilt_deg about the tool x axis
        self.normal = rotation_about(R[:, 0], np.radians(tilt_deg)) @ (-z)
        p_tip = p_sensor + tool.tip_offset * z
        self.point = p_tip + depth * self.normal  # depth > 0: the tip starts that far inside
        self.contact_wrench = np.zeros(6)

    def _sensor_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the sensor's axes R and origin p in the base frame, at (q, qdot)."""
        pin.forwardKinematics(self.model, self.data, self.q, self.qdot)
        placement = self.data.oMi[self._joint] * self._sensor_on_joint
        return placement.rotation.copy(), placement.translation.copy()

    def _point_velocity(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the base-frame velocity of a point fixed to the sensor's link, and its rate."""
        twist = self.data.oMi[self._joint].act(self.data.v[self._joint])  # at the base origin
        return twist.linear + np.cross(twist.angular, point), twist.angular.copy()

    def tool_twist(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the sensor origin's linear and angular velocity in the sensor (= tool) axes."""
        R, p_sensor = self._sensor_pose()
        v, w = self._point_velocity(p_sensor)
        return R.T @ v, R.T @ w

    def jacobian(self) -> np.ndarray:
        """Return the 6 x n Jacobian of the sensor origin's velocity and rate, base axes."""
        _, p_sensor = self._sensor_pose()
        pin.computeJointJacobians(self.model, self.data, self.q)
        spatial = pin.getJointJacobian(self.model, self.data, self._joint, pin.WORLD)
        return np.vstack([spatial[:3] - skew(p_sensor) @ spatial[3:], spatial[3:]])

    def misalignment_deg(self) -> float:
        R, _ = self._sensor_pose()
        return float(np.degrees(np.arccos(np.clip(-R[:, 2] @ self.normal, -1, 1))))

    def _contact(self) -> np.ndarray:
        """Return the contact wrench on the tool (sensor axes, about its origin); set ABA's."""
        R, p_sensor = self._sensor_pose()
        self._fext[self._joint] = pin.Force.Zero()
        c = p_sensor - self.tool.r_off * R[:, 2]
        depth = self.tool.r_R - (c - self.point) @ self.normal
        if depth <= 0.0:
            return np.zeros(6)
        pc = c - self.tool.r_R * self.normal
        v_c, _ = self._point_velocity(pc)
        v_t = v_c - (v_c @ self.normal) * self.normal
        f = self.k_e * depth * self.normal - self.b_e * v_t
        # the force acting at pc, as ABA's external force on the joint's body, in its frame
        self._fext[self._joint] = self.data.oMi[self._joint].actInv(pin.Force(f, np.cross(pc, f)))
        torque = np.cross(pc - p_sensor, f)
        return np.concatenate([R.T @ f, R.T @ torque])

    def sense(self) -> np.ndarray:
        self.contact_wrench = self._contact()
        if not self.realistic_sensor:
            return self.contact_wrench.copy()
        R, _ = self._sensor_pose()
        felt = self.contact_wrench + np.array(DEFAULT_FT_BIAS)
        felt += tool_load_wrench(
            R,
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
        qdd = pin.aba(self.model, self.data, self.q, self.qdot, tau, self._fext)
        self.qdot = self.qdot + qdd * self.dt
        self.q = self.q + self.qdot * self.dt
        self.t += self.dt
