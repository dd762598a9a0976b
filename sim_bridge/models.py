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
The world's and the sensors' force and signal models as small pure functions (no PyBullet).

* :func:`joint_friction_torque`: eq. (68), the joint friction of Sec. V-C.
* :func:`wrench_in_frame`: a force at a point, moved to a frame's origin and axes (eq. 13).
* :func:`tool_load_wrench`: what the tool's own weight and inertia add to the F/T reading.
* :func:`first_order_alpha`: the discrete gain of the sensor's first-order low-pass.
* :func:`lag_alpha`: the same gain for a lag given by its time constant (the actuator's).
* :func:`quantize`: positions as an encoder of a given resolution reports them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def joint_friction_torque(
    qd: np.ndarray,
    F_c: np.ndarray,
    F_s: np.ndarray,
    F_v: np.ndarray,
    v_s: np.ndarray,
    sign_eps: float = 0.0,
) -> np.ndarray:
    """
    Eq. (68): tau_f = F_c sgn(qd) (1 - exp(-qd^2/v_s)) + F_s sgn(qd) exp(-qd^2/v_s) + F_v qd.

    The paper prints ``sng(q_i)`` in the Coulomb term; that is a typo for sgn(qd_i) (friction
    depends on the direction of motion, not on the position). ``sign_eps > 0`` replaces sgn by
    tanh(qd/sign_eps). The result opposes motion: the simulator applies ``-tau_f``.
    """
    qd = np.asarray(qd, dtype=float)
    s = np.tanh(qd / sign_eps) if sign_eps > 0.0 else np.sign(qd)
    stribeck = np.exp(-(qd**2) / np.asarray(v_s, dtype=float))
    return (
        np.asarray(F_c) * s * (1.0 - stribeck)
        + np.asarray(F_s) * s * stribeck
        + np.asarray(F_v) * qd
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """
    Return a x b of two 3-vectors, as Pinocchio's [a]x b.

    np.cross handles any shape, which costs about ten times this on 3-vectors, and the world
    calls it several times a step. (The controller has its own in control/law.py: the plant
    shares no code with the controller it is the ground truth for.)
    """
    out: np.ndarray = pin.skew(a) @ b
    return out


def wrench_in_frame(
    force: np.ndarray, point: np.ndarray, origin: np.ndarray, rotation: np.ndarray
) -> np.ndarray:
    """
    Return [f; tau] of a force acting at ``point`` (all in the world) in a given frame.

    The frame has ``origin`` and ``rotation`` (world_R_frame); torque about the frame origin: tau =
    r x f with r from the origin to the point (eq. 13).
    """
    f_w = np.asarray(force, dtype=float)
    tau_w = cross(np.asarray(point, dtype=float) - np.asarray(origin, dtype=float), f_w)
    rt = np.asarray(rotation, dtype=float).T
    return np.concatenate([rt @ f_w, rt @ tau_w])


def tool_load_wrench(
    rotation: np.ndarray,
    gravity: np.ndarray,
    mass: float,
    com: np.ndarray,
    inertia: float,
    com_acceleration: np.ndarray,
    angular_acceleration: np.ndarray,
) -> np.ndarray:
    """
    Return the tool's own contribution to the F/T reading, [f; tau] in the sensor frame.

    The sensor sits between wrist and tool and reads the wrench the tool puts on it, in the
    convention of the contact wrench (what acts on the tool from outside it). Newton-Euler for
    the tool body (mass ``mass``, centre of mass ``com`` in the sensor frame, isotropic rotational
    inertia ``inertia`` about it, so w x I w = 0): the sensor carries what contact does not,
    i.e. it reads contact + m (g - a_c) for the force and, about its origin, contact + c x m (g -
    a_c) - I alpha for the torque. ``rotation`` is world_R_sensor; ``gravity``, the centre of
    mass acceleration ``com_acceleration`` and ``angular_acceleration`` are in the world frame.
    """
    rt = np.asarray(rotation, dtype=float).T
    f = mass * (rt @ (np.asarray(gravity, dtype=float) - np.asarray(com_acceleration)))
    tau = cross(np.asarray(com, dtype=float), f) - inertia * (
        rt @ np.asarray(angular_acceleration, dtype=float)
    )
    return np.concatenate([f, tau])


def first_order_alpha(bandwidth: float, dt: float) -> float:
    """
    Return the gain a of y += a (x - y), a first-order low-pass of cut-off ``bandwidth`` Hz.

    Exact for a signal held over each step of ``dt`` s (zero-order hold): a = 1 - exp(-2 pi f_c
    dt). ``bandwidth`` 0 means no filter (a = 1).
    """
    if bandwidth <= 0.0:
        return 1.0
    return float(1.0 - np.exp(-2.0 * np.pi * bandwidth * dt))


def lag_alpha(time_constant: float, dt: float) -> float:
    """
    Return the gain a of y += a (x - y), a first-order lag of ``time_constant`` s.

    Exact for an input held over each step of ``dt`` s: a = 1 - exp(-dt / T); the step response
    reaches 1 - 1/e after T. ``time_constant`` 0 means no lag (a = 1).
    """
    if time_constant <= 0.0:
        return 1.0
    return float(1.0 - np.exp(-dt / time_constant))


def quantize(x: np.ndarray, resolution: float) -> np.ndarray:
    """
    Return ``x`` rounded to the nearest multiple of ``resolution`` (an encoder's count).

    A calibrated encoder: the error is within +/- resolution/2, with no offset. ``resolution`` 0
    returns ``x`` unchanged (a copy).
    """
    x = np.asarray(x, dtype=float)
    if resolution <= 0.0:
        return x.copy()
    return resolution * np.round(x / resolution)
