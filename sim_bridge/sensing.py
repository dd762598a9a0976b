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
What the simulated robot measures: the wrist F/T sensor and the joint-state sensing.

:class:`FtSensor` turns the contact wrench and the tool's own load into the F/T reading
(docs/sim.md, "Sensor"); :class:`JointSensing` turns the exact joint state into the published
one (docs/sim.md, "Joint sensing"). Each owns its filter, delay line and noise streams; the world
restarts and updates them. No PyBullet, no ROS.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np
from phri_controller.description.robot import ToolGeometry
from sim_bridge.config import DT, JointSensingConfig, SensorConfig
from sim_bridge.models import first_order_alpha, quantize, tool_load_wrench

# the tool body's linear (centre of mass) and angular velocity, world frame
ToolVelocity = Callable[[], tuple[np.ndarray, np.ndarray]]


class FtSensor:
    """
    The F/T sensor between wrist and tool, read in its own frame about its origin.

    It feels the contact wrench + the tool's gravity and inertial wrench + bias + a seeded
    random-walk drift, through a first-order low-pass and a transport delay, plus seeded white
    Gaussian noise; each part is switchable in the scenario's ``sim_bridge.sensor``.
    """

    def __init__(
        self,
        config: SensorConfig,
        tool: ToolGeometry,
        gravity: np.ndarray,
        tool_velocity: ToolVelocity,
    ) -> None:
        """``tool_velocity()`` reads the tool body's present velocity (for its inertial load)."""
        self.config = config
        self._gravity = np.array(gravity, dtype=float)
        self._tool_mass = tool.mass
        self._tool_inertia = 0.4 * tool.mass * tool.r_R**2  # the URDF's (write_urdf)
        self._tool_com = np.array(tool.centre_of_mass, dtype=float)
        self._tool_velocity = tool_velocity
        self._bias = np.array(config.bias, dtype=float)
        self._alpha = first_order_alpha(config.bandwidth, DT)
        self._drift_step = np.repeat(np.array(config.drift, dtype=float), 3) * np.sqrt(DT)

    def reset(self, seed: int) -> None:
        """Restart the noise and drift streams from ``seed`` and the sensor at rest, no drift."""
        self._rng = np.random.default_rng(seed)
        self._drift_rng = np.random.default_rng([seed, 1])
        self.restart(keep_drift=False)

    def restart(self, *, keep_drift: bool) -> None:
        """Start at rest on the present state: no filter or delay transient (drift kept or 0)."""
        self._tool_vel = self._tool_velocity()
        if not keep_drift:
            self._drift = np.zeros(6)
        self._filtered: np.ndarray | None = None
        self._line: deque[np.ndarray] = deque(maxlen=self.config.delay_steps + 1)

    def update(self, contact_wrench: np.ndarray, rotation: np.ndarray, advance: bool) -> None:
        """
        Take this step's sample of ``contact_wrench`` (``rotation``: world_R_sensor).

        What the sensor body feels (contact + the tool's load + bias + drift), through the
        first-order low-pass, then the transport delay, then white noise. ``advance`` False (a
        teleport, no time passes): the low-pass and the delay line keep their state, so the
        jump reaches the reading at the next steps like a step input; no acceleration is felt.
        """
        sensor = self.config
        felt = contact_wrench + self._bias + self._drift
        if sensor.tool_load:
            v, w = self._tool_velocity()
            (v0, w0), self._tool_vel = self._tool_vel, (v, w)
            if not advance:
                v0, w0 = v, w
            felt = felt + tool_load_wrench(
                rotation,
                self._gravity,
                self._tool_mass,
                self._tool_com,
                self._tool_inertia,
                (v - v0) / DT,
                (w - w0) / DT,
            )
        self._load = felt - contact_wrench
        line = self._line
        if self._filtered is None:  # after a restart: start at rest on the present reading
            self._filtered = felt.copy()
            line.extend([felt.copy()] * (line.maxlen or 1))
        elif advance:
            self._filtered += self._alpha * (felt - self._filtered)
            line.append(self._filtered.copy())
        self._noise = (
            self._rng.normal(sensor.noise_mean, sensor.noise_sigma, 6)
            if sensor.noise
            else np.zeros(6)
        )
        if advance:
            # the drift's random walk for the next step, from its own stream (noise's unchanged)
            self._drift += self._drift_step * self._drift_rng.standard_normal(6)

    def reading(self) -> np.ndarray:
        """Return what the sensor reads now: the delayed, low-passed wrench + this step's noise."""
        return self._line[0] + self._noise

    def load(self) -> np.ndarray:
        """Return what the sensor adds to the contact wrench this step (before low-pass, delay)."""
        return self._load.copy()


class JointSensing:
    """
    The joint states the robot publishes, from the exact ones.

    Encoder-quantized positions; their backward difference through a first-order low-pass as
    the velocity (+ seeded white noise); the applied torque; the whole sample through a transport
    delay line (``sim_bridge.joint_sensing``).
    """

    def __init__(self, config: JointSensingConfig, n: int) -> None:
        self.config = config
        self.n = n
        self._velocity_alpha = first_order_alpha(config.velocity_bandwidth, DT)

    def reset(self, seed: int) -> None:
        """Restart the velocity noise stream from ``seed`` and the pipeline at rest."""
        self._rng = np.random.default_rng([seed, 2])
        self.restart()

    def restart(self) -> None:
        """Start the pipeline at rest on the next state it takes (no delay transient)."""
        self._qd_filtered: np.ndarray | None = None
        self._line: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque(
            maxlen=self.config.delay_steps + 1
        )

    def update(self, q: np.ndarray, qd: np.ndarray, effort: np.ndarray, advance: bool) -> None:
        """
        Take this step's sample of the exact ``q``, ``qd`` and the applied ``effort``.

        After a (re)start the line is filled with the present state and the filter starts at the
        true velocity; otherwise nothing happens unless ``advance`` (a step passed).
        """
        js = self.config
        q_m = quantize(q, js.resolution)
        line = self._line
        if self._qd_filtered is None:
            self._qd_filtered = qd.copy()
            qd_m = qd.copy()
        elif advance:
            raw = (q_m - self._q_counted) / DT
            self._qd_filtered += self._velocity_alpha * (raw - self._qd_filtered)
            qd_m = self._qd_filtered.copy()
        else:
            return
        self._q_counted = q_m
        if js.velocity_noise > 0.0:
            qd_m = qd_m + js.velocity_noise * self._rng.standard_normal(self.n)
        sample = (q_m, qd_m, effort.copy())
        if not line:
            line.extend([sample] * (line.maxlen or 1))
        else:
            line.append(sample)

    def reading(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the published q (rad), qdot (rad/s) and effort (N*m): the delay line's oldest."""
        q, qd, effort = self._line[0]
        return q.copy(), qd.copy(), effort.copy()
