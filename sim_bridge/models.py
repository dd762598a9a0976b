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
The simulator's force models as small pure functions (numpy only, no PyBullet, no ROS).

* :func:`joint_friction_torque`: eq. (68), the joint friction of Sec. V-C.
* :func:`contact_force`: eq. (12), the environment's spring-damper, plus optional normal damping
  and smoothed Coulomb friction.
* :func:`wrench_in_frame`: a force at a point, moved to a frame's origin and axes (eq. 13).
* :func:`tool_load_wrench`: what the tool's own weight and inertia add to the F/T reading.
* :func:`first_order_alpha`: the discrete gain of the sensor's first-order low-pass.
"""

from __future__ import annotations

import numpy as np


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


def contact_force(
    penetration: float,
    normal: np.ndarray,
    velocity: np.ndarray,
    k_e: float,
    b_e: float,
    d_n: float = 0.0,
    mu: float = 0.0,
    mu_v_eps: float = 1e-3,
) -> np.ndarray:
    """
    Force of the environment on the tool, eq. (12), in the frame of ``normal``/``velocity``.

    ``penetration`` > 0 m inside the surface, ``normal`` the unit outward surface normal,
    ``velocity`` the tool's contact-point velocity relative to the surface. The normal part is
    the spring ``k_e * penetration`` (minus optional damping ``d_n * v_n``, never pulling);
    the tangential part is the viscous ``-b_e * v_t`` of Table I's B_e = diag(b_e, b_e, 0)
    (written ``+B_e v_o`` in eq. 12 with the opposite sign convention for v_o; here it opposes
    the sliding, i.e. it dissipates as Theorem 9 assumes) plus an optional Coulomb
    ``-mu f_n v_t / sqrt(|v_t|^2 + mu_v_eps^2)``. No penetration gives zero force.
    """
    if penetration <= 0.0:
        return np.zeros(3)
    n = np.asarray(normal, dtype=float)
    v = np.asarray(velocity, dtype=float)
    v_n = float(n @ v)
    v_t = v - v_n * n
    f_n = max(0.0, k_e * penetration - d_n * v_n)
    f = f_n * n - b_e * v_t
    if mu > 0.0:
        f = f - mu * f_n * v_t / np.sqrt(v_t @ v_t + mu_v_eps**2)
    return f


def wrench_in_frame(
    force: np.ndarray, point: np.ndarray, origin: np.ndarray, rotation: np.ndarray
) -> np.ndarray:
    """
    Return [f; tau] of a force acting at ``point`` (all in the world) in a given frame.

    The frame has ``origin`` and ``rotation`` (world_R_frame); torque about the frame origin: tau =
    r x f with r from the origin to the point (eq. 13).
    """
    f_w = np.asarray(force, dtype=float)
    tau_w = np.cross(np.asarray(point, dtype=float) - np.asarray(origin, dtype=float), f_w)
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
    tau = np.cross(np.asarray(com, dtype=float), f) - inertia * (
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
