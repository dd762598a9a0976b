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

"""Unit tests of the control law's pure functions against independent computations."""

import numpy as np
from phri_controller.control import law
from phri_controller.control.model import RobotModel
from phri_controller.description.robot import ToolGeometry
import pinocchio as pin
import pytest

TOOL = ToolGeometry()
RNG = np.random.default_rng(7)


def _random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _frictionless_wrench(axis, angle, magnitude, tool=TOOL):
    """
    Return the wrench on a spherical tool whose axis z_e is rotated by `angle` about `axis`.

    Rotated away from the inward surface normal (built from the geometry of Fig. 2, not from the
    law).
    """
    inward = np.array([0.0, 0.0, 1.0])  # aligned: z_e == inward normal
    R_tool_from_aligned = pin.exp3(axis * angle)
    n_out_tool = R_tool_from_aligned.T @ (-inward)  # outward normal in the tilted tool frame
    f = magnitude * n_out_tool
    contact = -tool.r_off * inward - tool.r_R * n_out_tool  # from the sensor origin, tool frame
    return f, np.cross(contact, f)


@pytest.mark.parametrize('seed', range(5))
def test_frictionless_quaternion_recovers_the_built_misalignment(seed):
    rng = np.random.default_rng(seed)
    axis = _random_unit(rng)
    axis[2] = 0.0  # a tilt of the approach axis (rotation about z_e changes nothing)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0.02, 0.5)
    f, tau = _frictionless_wrench(axis, angle, rng.uniform(2, 20))
    q0, q = law.misalignment_quaternion(f, tau, TOOL.r_off, f_min=0.5)
    # q is the tool's attitude relative to the surface-aligned frame: rotation `angle` about `axis`
    assert q0 == pytest.approx(np.cos(angle / 2), abs=1e-9)
    np.testing.assert_allclose(q, np.sin(angle / 2) * axis, atol=1e-9)


def test_frictional_quaternion_error_vanishes_when_the_contact_is_at_the_tip():
    # aligned tool, frictional contact: f has a tangential part, contact at the tip (r_e = r_d)
    f = np.array([1.5, -2.0, -10.0])
    tau = np.cross(np.array([0, 0, TOOL.tip_offset]), f)
    qc0, qc = law.misalignment_quaternion(f, tau, TOOL.lever_bound, 0.5)
    qd0, qd = law.desired_quaternion(f, TOOL.tip_offset, TOOL.lever_bound, 0.5)
    e0, e = law.quaternion_error(qd0, qd, qc0, qc)
    assert np.linalg.norm(qc) > 0.01  # friction alone tilts f away from r_e
    assert e0 == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(e, 0.0, atol=1e-12)


def test_frictional_quaternion_angle_follows_eq_69():
    # a lever r_e of known direction and length, a force at a known angle to it
    r_e = 0.03 * np.array([np.sin(0.3), 0.0, np.cos(0.3)])
    f = -8.0 * np.array([0.0, 0.0, 1.0])
    tau = np.cross(r_e, f)
    q0, q = law.misalignment_quaternion(f, tau, TOOL.lever_bound, 0.5)
    theta_c = np.arcsin(np.linalg.norm(tau) / (np.linalg.norm(f) * np.linalg.norm(r_e)))
    expected = np.arcsin(
        np.sin(theta_c) * np.linalg.norm(r_e) / TOOL.lever_bound
    )  # k1 sin(theta_c)
    assert 2 * np.arccos(q0) == pytest.approx(expected, rel=1e-9)
    np.testing.assert_allclose(
        q / np.linalg.norm(q), -tau / np.linalg.norm(tau)
    )  # eq. (27)'s sign


def test_no_contact_and_out_of_range_give_defined_values():
    assert law.misalignment_quaternion(np.zeros(3), np.zeros(3), 0.03, 0.5) == (
        1.0,
        pytest.approx(np.zeros(3)),
    )
    q0, q = law.misalignment_quaternion(
        np.array([0, 0, -1.0]), np.array([5.0, 0, 0]), 0.03, 0.5
    )  # arcsin arg >> 1
    assert np.isfinite(q0) and np.all(np.isfinite(q))
    assert q0 == pytest.approx(np.cos(np.pi / 4))
    assert law.equivalent_lever(np.zeros(6), 0.5) == 0.0


@pytest.mark.parametrize('m,b,k', [(1.0, 10.0, 30.0), (1.0, 2.0, 30.0), (10.0, 70.0, 0.0)])
def test_translational_target_dynamics_have_the_eigenvalues_of_eq_41(m, b, k):
    # linearise the implemented law numerically: state (e_v, int e_v) -> (e_v', e_v)
    def deriv(x):
        a = law.translational_acceleration(
            np.array([x[0], 0, 0]),
            np.array([x[1], 0, 0]),
            np.zeros(3),
            np.array([m, 1, 1]),
            np.array([b, 1, 1]),
            np.array([k, 0, 0]),
        )
        return np.array([a[0], x[0]])

    A = np.column_stack([deriv(np.eye(2)[i]) for i in range(2)])
    expected = np.array(
        [(-b + s * np.sqrt(complex(b * b - 4 * k * m))) / (2 * m) for s in (1, -1)]
    )
    np.testing.assert_allclose(
        np.sort_complex(np.linalg.eigvals(A).astype(complex)), np.sort_complex(expected), atol=1e-9
    )
    np.testing.assert_allclose(
        np.sort_complex(law.translational_eigenvalues(m, b, k).astype(complex)),
        np.sort_complex(expected),
        atol=1e-9,
    )
    assert np.all(np.real(expected) <= 0)


def test_pseudoinverse_is_a_right_inverse_and_damping_keeps_it_bounded():
    model = RobotModel()
    for _ in range(10):
        q = RNG.uniform(model.position_lower, model.position_upper)
        J = model.evaluate(q, np.zeros(7)).J.copy()
        np.testing.assert_allclose(J @ law.right_pseudoinverse(J), np.eye(6), atol=1e-9)
    J_sing = np.zeros((6, 7))
    J_sing[:5, :5] = np.eye(5)  # rank 5
    damped = law.right_pseudoinverse(J_sing, law.singularity_damping(J_sing, 0.02, 0.05))
    assert np.all(np.isfinite(damped)) and np.abs(damped).max() < 1e3


def test_one_dimensional_force_loop_settles_at_the_commanded_pressing_force():
    """
    Sign convention check: the tool (z into the surface) on a spring surface.

    Driven by the target dynamics (23) with the force error of law.force_error, it settles at f_z =
    -f_d.
    """
    k_e, f_d, dt = 506.0, 10.0, 1e-3
    M_d, B_d, K_d = np.array([1, 1, 10.0]), np.array([10, 10, 70.0]), np.array([30, 30, 0.0])
    z, v, integral = -0.01, 0.0, np.zeros(3)  # starts 1 cm away from the surface (z = 0)
    for _ in range(20000):
        f_z = -k_e * max(0.0, z)  # environment pushes back on the tool (negative z)
        e_v = np.array([0.0, 0.0, v])
        integral += e_v * dt
        a = law.translational_acceleration(
            e_v, integral, law.force_error(f_z, f_d), M_d, B_d, K_d
        )[2]
        v += a * dt
        z += v * dt
    assert -k_e * z == pytest.approx(-f_d, abs=1e-3)
    assert z == pytest.approx(f_d / k_e, rel=1e-3)


def test_rotational_target_dynamics_rotate_towards_alignment():
    # q > 0 about x: the commanded angular acceleration is about -x (reduces the misalignment)
    a = law.rotational_acceleration(
        np.cos(0.1),
        np.array([np.sin(0.1), 0, 0]),
        np.zeros(3),
        np.full(3, 0.3),
        np.full(3, 10.0),
        np.full(3, 4.0),
    )
    assert a[0] < 0 and abs(a[1]) < 1e-12 and abs(a[2]) < 1e-12


def test_cross_is_the_cross_product():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.normal(size=3), rng.normal(size=3)
        np.testing.assert_allclose(law.cross(a, b), np.cross(a, b), atol=1e-15)


def test_model_inertia_matrix_is_pinocchios_symmetric_crba():
    model = RobotModel()
    q = RNG.uniform(model.position_lower, model.position_upper)
    M = model.evaluate(q, np.zeros(7)).M
    data = model.model.createData()
    full = pin.crba(model.model, data, q)
    np.testing.assert_allclose(M, np.triu(full) + np.triu(full, 1).T, atol=1e-12)
    np.testing.assert_allclose(M, M.T, atol=0)


def test_rotational_law_gives_the_filtered_error_dynamics_of_eq_34():
    """With r = w + K1 q and q' from eq. (29), the implemented w' must give I_d r' = -P r - q."""
    rng = np.random.default_rng(11)
    I_d, K1, P = np.array([0.3, 0.4, 0.5]), np.array([10.0, 8.0, 12.0]), np.array([4.0, 3.0, 5.0])
    for _ in range(10):
        axis = _random_unit(rng)
        angle = rng.uniform(0.0, 1.0)
        q0, q = np.cos(angle / 2), np.sin(angle / 2) * axis
        w = rng.normal(size=3)
        w_dot = law.rotational_acceleration(q0, q, w, I_d, K1, P)
        q_dot = 0.5 * (q0 * w + np.cross(q, w))  # eq. (29)
        r, r_dot = w + K1 * q, w_dot + K1 * q_dot
        np.testing.assert_allclose(I_d * r_dot, -P * r - q, atol=1e-12)


@pytest.mark.parametrize('radius, convex', [(0.325, True), (0.5, False), (0.08, True)])
def test_a_frame_sliding_aligned_over_a_sphere_turns_at_the_curvature_feedforward(radius, convex):
    """
    Slide a frame over a sphere, z on the normal into it: its turning is kappa (v_t x z).

    Built from geometry alone: a point on the sphere (centre 0) carried along its great circle
    for a short time, the frame carried with it by the same rotation, so that z stays on the
    normal (into the ball from outside, out of the bowl from inside); its angular velocity from
    the two orientations (pinocchio's log3) against curvature_feedforward with kappa = +1/radius
    (convex) or -1/radius (concave), and curvature_sample's fit of that motion giving kappa back.
    """
    rng = np.random.default_rng(3)
    p0 = radius * pin.exp3(rng.normal(0.0, 1.0, 3))[:, 0]  # a point on the sphere, base frame
    z0 = -p0 / radius if convex else p0 / radius
    x0 = np.cross(z0, rng.normal(0.0, 1.0, 3))
    x0 /= np.linalg.norm(x0)
    R0 = np.column_stack((x0, np.cross(z0, x0), z0))  # tool frame, z on the normal
    v_t = np.array([0.015, -0.006, 0.0])  # tool frame, tangential
    v_base = R0 @ v_t
    dt = 1e-4
    axis = np.cross(p0, v_base)  # the great circle through p0 along v
    turn = pin.exp3(axis / np.linalg.norm(axis) * (np.linalg.norm(v_base) * dt / radius))
    p1, R1 = turn @ p0, turn @ R0
    # the point moved at v (to first order in dt)
    assert np.linalg.norm(p1 - p0 - v_base * dt) < 1e-3 * np.linalg.norm(v_base) * dt
    assert R1[:, 2] @ (-p1 / radius if convex else p1 / radius) == pytest.approx(1.0)
    w_measured = pin.log3(R0.T @ R1) / dt  # tool frame
    kappa = 1.0 / radius if convex else -1.0 / radius
    w_ff, w_ff_dot = law.curvature_feedforward(kappa, v_t, np.array([0.0, 2.0, 0.0]))
    np.testing.assert_allclose(w_ff, w_measured, rtol=0.0, atol=1e-9)
    assert w_ff_dot == pytest.approx([2.0 * kappa, 0.0, 0.0])
    numerator, denominator = law.curvature_sample(w_measured, v_t)
    assert law.curvature_estimate(numerator, denominator, 100.0) == pytest.approx(kappa)
    assert law.curvature_estimate(numerator, denominator, 1.0) == pytest.approx(
        float(np.clip(kappa, -1.0, 1.0))
    )


def test_curvature_feedforward_is_zero_on_a_plane_and_before_any_slide():
    """Nothing fitted, a plane (no turning), or no curvature: no feed-forward."""
    assert law.curvature_estimate(0.3, 0.0, 20.0) == 0.0  # nothing fitted yet
    numerator, denominator = law.curvature_sample(np.zeros(3), np.array([0.015, 0.0, 0.0]))
    assert law.curvature_estimate(numerator, denominator, 20.0) == 0.0
    w_ff, w_ff_dot = law.curvature_feedforward(0.0, np.array([0.015, 0.01, 0.0]), np.ones(3))
    assert not w_ff.any() and not w_ff_dot.any()
    # turning about the tool axis (w_z) or a velocity along it does not enter the fit
    numerator, denominator = law.curvature_sample(
        np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 0.02])
    )
    assert (numerator, denominator) == (0.0, 0.0)


def test_position_correction_returns_the_travel_the_rate_limit_withholds():
    """A rate-limited step leaves |dv|^2 / (2 a) behind; v_d + k_p e_p travels it back."""
    from phri_controller.control.filters import rate_limited_step

    dt, a, gain, bound = 1e-3, 2.0, 20.0, 0.005 / 20.0
    command = np.array([0.0, 0.03, 0.0])
    for k_p in (0.0, gain):
        v_d, e_p, travel = np.zeros(3), np.zeros(3), 0.0
        for _ in range(1000):
            v_d = rate_limited_step(v_d, command, a, dt)
            e_p = law.position_error_step(e_p, command, v_d, k_p, dt, bound)
            v_ref = v_d + law.position_correction(e_p, k_p)
            travel += v_ref[1] * dt
        withheld = 1000 * dt * command[1] - travel
        if k_p == 0.0:
            # v^2 / (2 a), less the half step of the discrete ramp
            assert withheld == pytest.approx(0.03**2 / (2 * a) - 0.03 * dt / 2, rel=1e-6)
        else:
            assert abs(withheld) < 1e-6
    # z is force-controlled; each component is clamped
    e_p = law.position_error_step(
        np.zeros(3), np.array([1.0, -1.0, 1.0]), np.zeros(3), 0.0, 1.0, 0.1
    )
    assert e_p == pytest.approx([0.1, -0.1, 0.0])
