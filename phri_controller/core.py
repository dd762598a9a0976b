"""The hybrid force/velocity/attitude controller as one stateful object, free of ROS.

:meth:`HybridController.update` maps one joint state and one raw F/T sample to joint torques;
the same object runs inside ``controller_node``, in the headless loop, in benchmarks and tests.
The equations live in :mod:`phri_controller.law`; this class holds the state between steps
(filters, integrals of eqs. 18 and 23, ramps, passivity energies) and the engaged/disengaged
logic. Nothing here allocates per step beyond small numpy temporaries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from phri_controller import law
from phri_controller.filters import MovingAverage, first_order_step, rate_limited_step
from phri_controller.model import ModelErrors, RobotModel
from phri_controller.params import ControllerParams
from phri_controller.robot_description import JOINT_NAMES, ToolGeometry

NOMINAL_DT = 1e-3  # the sim's and Baxter's 1 kHz
MAX_DT = 0.02  # a longer gap between samples is not integrated over (stale input is a fault)


@dataclass
class Telemetry:
    """The controller's view after one update (arrays reused; copy what you keep)."""

    t: float = 0.0
    engaged: bool = False
    in_contact: bool = False
    wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))  # filtered, bias-free, sensor frame
    wrench_reference: np.ndarray = field(default_factory=lambda: np.zeros(6))  # [0, 0, -f_d(t), tau_d]
    tool_position: np.ndarray = field(default_factory=lambda: np.zeros(3))  # base
    tool_orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))  # xyzw, base
    v_e: np.ndarray = field(default_factory=lambda: np.zeros(3))  # tool frame
    w_e: np.ndarray = field(default_factory=lambda: np.zeros(3))  # tool frame
    v_d: np.ndarray = field(default_factory=lambda: np.zeros(3))  # tool frame, after rate limit/deadman
    misalignment: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # (w, x, y, z): q or e
    S: np.ndarray = field(default_factory=lambda: np.zeros(7))
    work: float = 0.0  # W of Theorem 5 since engage, J
    excess_work: float = 0.0  # W - int v_d^T B_e v_d of Theorem 9, J
    tank: float = 0.0
    effort: np.ndarray = field(default_factory=lambda: np.zeros(7))


class HybridController:
    """Eqs. (14)-(36) (frictionless), (54)-(61), (69)-(70) (frictional) and (71)-(72) (experimental)."""

    def __init__(self, params: ControllerParams, tool: ToolGeometry = ToolGeometry()) -> None:
        self.tool = tool
        self.telemetry = Telemetry()
        self._model: RobotModel | None = None
        self.params = params
        self.set_params(params)
        self._bias = np.zeros(6)
        self._f_command = 0.0
        self._v_command = np.zeros(3)
        self._v_command_time = -math.inf
        self._t_prev: float | None = None
        self._engage_pending = False
        self._reset_integrators(np.zeros(7), np.zeros(7), 0.0)

    # ---------------------------------------------------------------- configuration
    def set_params(self, params: ControllerParams) -> None:
        """Adopt new (already validated) parameters; the model is rebuilt only if its errors changed."""
        errors = ModelErrors(params.gravity_scale, params.inertia_scale_last3)
        if self._model is None or self._model.errors != errors:
            self._model = RobotModel(self.tool, errors)
        old = getattr(self, "_filter", None)
        if old is None or old.window != params.ft_filter_window:
            self._filter = MovingAverage(params.ft_filter_window, 6)
        self.params = params
        p = params
        self._M_d, self._B_d, self._K_d = p.vec("M_d"), p.vec("B_d"), p.vec("K_d")
        self._I_d, self._K1, self._P, self._B_dw = p.vec("I_d"), p.vec("K1"), p.vec("P"), p.vec("B_dw")
        self._Q, self._K = p.vec("Q"), p.vec("K")
        self._joint_damping = p.vec("joint_damping")
        self._lever_bound = self.tool.lever_bound
        # order of /effort_commands relative to the model's joint order
        self._command_order = np.array([JOINT_NAMES.index(n) for n in p.joints])

    @property
    def model(self) -> RobotModel:
        assert self._model is not None
        return self._model

    @property
    def command_order(self) -> np.ndarray:
        """Index array: model-order vector[command_order] is in the order of ``params.joints``."""
        return self._command_order

    @property
    def effort_limits(self) -> np.ndarray:
        return self.model.effort_limits

    # ---------------------------------------------------------------- commands
    @property
    def engaged(self) -> bool:
        return self.telemetry.engaged

    def engage(self, on: bool) -> None:
        """Start (or stop) contact control. Integrators restart so S = 0 at the switch and the
        desired force ramps from the force pressed now: engaging never jerks the arm."""
        if on and not self.telemetry.engaged:
            self._engage_pending = True
        if not on:
            self.telemetry.engaged = False
            self._engage_pending = False

    def zero_ft(self) -> None:
        """Take the current (averaged) raw reading as the sensor bias. Call it out of contact."""
        self._bias = self._filter.value.copy()

    def set_desired_force(self, force: float) -> None:
        if not (math.isfinite(force) and 0.0 <= force <= self.params.max_desired_force):
            raise ValueError(f"desired force must be in [0, {self.params.max_desired_force}] N, got {force}")
        self._f_command = float(force)

    def set_desired_velocity(self, vx: float, vy: float) -> None:
        if not (math.isfinite(vx) and math.isfinite(vy)):
            raise ValueError(f"desired velocity must be finite, got ({vx}, {vy})")
        speed = math.hypot(vx, vy)
        if speed > self.params.max_tangential_speed:
            raise ValueError(f"desired tangential speed {speed:.4f} m/s exceeds max_tangential_speed {self.params.max_tangential_speed}")
        self._v_command[:] = (vx, vy, 0.0)
        self._v_command_time = self._t_prev if self._t_prev is not None else 0.0

    # ---------------------------------------------------------------- the loop
    def update(self, t: float, q: np.ndarray, qdot: np.ndarray, wrench_raw: np.ndarray) -> np.ndarray:
        """One control step at time ``t`` (s): joint torques in the order of ``params.joints``."""
        dt = NOMINAL_DT if self._t_prev is None else min(max(t - self._t_prev, 0.0), MAX_DT)
        self._t_prev = t
        tm = self.telemetry
        tm.t = t
        wrench = self._filter.update(wrench_raw) - self._bias
        tm.wrench[:] = wrench
        kin = self.model.evaluate(q, qdot)
        R = kin.R
        xdot = kin.J @ qdot
        v_b, w_b = xdot[:3], xdot[3:]
        tm.v_e[:] = R.T @ v_b
        tm.w_e[:] = R.T @ w_b
        tm.tool_position[:] = kin.p_tool
        tm.tool_orientation[:] = pin.Quaternion(R).coeffs()
        f, tau = wrench[:3], wrench[3:]
        tm.in_contact = float(np.linalg.norm(f)) >= self.params.contact_force_min

        if self._engage_pending:
            self._engage_pending = False
            self._reset_integrators(q, qdot, max(0.0, -float(f[2])))
            tm.engaged = True

        if not tm.engaged:
            effort = kin.G - self._joint_damping * qdot
        else:
            effort = self._contact_control(dt, q, qdot, kin, v_b, w_b, f, tau, wrench)
        np.clip(effort, -self.effort_limits, self.effort_limits, out=effort)
        tm.effort[:] = effort
        return effort[self._command_order]

    def _contact_control(self, dt, q, qdot, kin, v_b, w_b, f, tau, wrench) -> np.ndarray:
        p, tm = self.params, self.telemetry
        R = kin.R
        # commands: ramped force (Sec. VI), rate-limited velocity with a deadman
        self._f_ramped = first_order_step(self._f_ramped, self._f_command, p.force_ramp_rate, dt)
        stale = p.velocity_timeout > 0.0 and (tm.t - self._v_command_time) > p.velocity_timeout
        target = np.zeros(3) if stale else self._v_command
        v_d_new = rate_limited_step(tm.v_d, target, p.max_tangential_accel, dt)
        vd_dot = (v_d_new - tm.v_d) / dt if dt > 0.0 else np.zeros(3)
        tm.v_d[:] = v_d_new

        # translational target dynamics, eqs. (23)-(24)
        e_v = tm.v_e - tm.v_d
        self._e_v_integral += e_v * dt
        e_f = law.force_error(float(f[2]), self._f_ramped)
        a_v = law.translational_acceleration(e_v, self._e_v_integral, e_f, self._M_d, self._B_d, self._K_d)

        # attitude
        f_min = p.contact_force_min
        tip = self.tool.tip_offset
        tau_d = law.desired_torque(f, tip) if tm.in_contact else np.zeros(3)
        if p.attitude_law == "frictionless":
            q0, qv = law.misalignment_quaternion(f, tau, self.tool.r_off, f_min)
            a_w = law.rotational_acceleration(q0, qv, tm.w_e, self._I_d, self._K1, self._P)
        else:
            qc0, qc = law.misalignment_quaternion(f, tau, self._lever_bound, f_min)
            qd0, qd = law.desired_quaternion(f, tip, self._lever_bound, f_min)
            q0, qv = law.quaternion_error(qd0, qd, qc0, qc)
            if p.attitude_law == "frictional":
                a_w = law.rotational_acceleration(q0, qv, tm.w_e, self._I_d, self._K1, self._P)
            else:
                tau_e = tau if tm.in_contact else np.zeros(3)
                a_w = law.rotational_acceleration_experimental(tau_e, tau_d, tm.w_e, self._I_d, self._B_dw)
        tm.misalignment[0] = q0
        tm.misalignment[1:] = qv
        tm.wrench_reference[:3] = (0.0, 0.0, -self._f_ramped)
        tm.wrench_reference[3:] = tau_d

        # inner loop: sliding surface (18)-(19), SMC (16)/(71), computed torque (14)
        a_x = np.concatenate((R @ a_v, R @ a_w))
        J = kin.J
        J_pinv = law.right_pseudoinverse(J, law.singularity_damping(J, p.pinv_sigma_min, p.pinv_damping_max))
        qdd_ref = law.joint_acceleration_reference(J_pinv, a_x, R @ vd_dot, v_b, w_b, kin.Jdot_qdot)
        qdd_ref += law.nullspace_acceleration(J, J_pinv, q, qdot, self._q_rest, p.nullspace_stiffness, p.nullspace_damping)
        S = qdot - self._s_integral
        tm.S[:] = S
        a_j = law.smc_acceleration(qdd_ref, S, self._Q, self._K, p.smc_boundary)
        effort = law.computed_torque(kin.M, a_j, kin.nle, J, law.wrench_to_base(R, wrench))
        self._s_integral += qdd_ref * dt

        # passivity bookkeeping (Theorems 5 and 9), from measured quantities
        power = law.interaction_power(wrench, tm.v_e, tm.w_e)
        tm.work += power * dt
        tm.excess_work += (power - law.essential_dissipation_power(tm.v_d, p.environment_damping)) * dt
        return effort

    def _reset_integrators(self, q: np.ndarray, qdot: np.ndarray, f_start: float) -> None:
        self._s_integral = np.array(qdot, dtype=float)  # S = qdot - integral = 0 at engage
        self._e_v_integral = np.zeros(3)
        self._q_rest = np.array(q, dtype=float)
        self._f_ramped = f_start
        self.telemetry.v_d[:] = 0.0
        self.telemetry.work = 0.0
        self.telemetry.excess_work = 0.0
        self.telemetry.S[:] = 0.0
        self.telemetry.misalignment[:] = (1.0, 0.0, 0.0, 0.0)
