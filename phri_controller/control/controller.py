"""The hybrid force/velocity/attitude controller as one stateful object, free of ROS.

:meth:`HybridController.update` maps one joint state and one raw F/T sample to joint torques;
the same object runs inside ``controller_node``, in the headless loop, in benchmarks and tests.
The equations live in :mod:`phri_controller.control.law`; this class holds the state between steps
(filters, integrals of eqs. 18 and 23, ramps, passivity energies) and the engaged/disengaged
logic. Nothing here allocates per step beyond small numpy temporaries.

Safety (issue 5, docs/safety.md; the pure pieces are in :mod:`phri_controller.control.safety` and
:mod:`phri_controller.control.tank`): a *fault* (:meth:`HybridController.fault`, or one the core
detects itself: a non-finite effort or input, a joint near a position limit or too fast, no
contact found after ``max_approach_travel``, the end of the retract after ``max_contact_force``)
leaves contact control for the passive safe state (gravity compensation plus joint damping)
and is latched in ``Telemetry.fault`` until the next :meth:`engage`. While engaged, the
approach speed along the tool axis is capped, a lost contact restarts the force ramp, and
the energy tank scales the injected commands so that W - int v_d^T B_e v_d stays below
``tank_initial``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from phri_controller.control import law, safety
from phri_controller.control.filters import MovingAverage, first_order_step, rate_limited_step
from phri_controller.control.model import ModelErrors, RobotModel
from phri_controller.control.params import ControllerParams
from phri_controller.description.robot import JOINT_NAMES, ToolGeometry
from phri_controller.control.tank import EnergyTank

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
    tank: float = 0.0  # energy-tank level, J (tank.py)
    tank_scale: float = 1.0  # scale on the injected force and velocity commands, [0, 1]
    retracting: bool = False  # backing off after max_contact_force was exceeded
    fault: str = ""  # latched reason of the last fault ("" = none); cleared by engage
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
        self.fault_count = 0  # faults latched since construction (a cheap change detector)
        self._q_last = np.zeros(7)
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
        m = self.model
        self._velocity_limits = m.velocity_limits.copy()
        self._limits = safety.JointLimitWatch(JOINT_NAMES, m.position_lower, m.position_upper, m.velocity_limits,
                                              p.joint_position_margin, p.joint_velocity_fraction)
        old_tank = getattr(self, "_tank", None)
        self._tank = EnergyTank(p.tank_initial, p.tank_max, p.tank_low)
        if old_tank is not None:
            self._tank.level = min(old_tank.level, p.tank_max)
        self.telemetry.tank = self._tank.level
        self._retract_offset = safety.retract_force_offset(self._B_d[2], p.retract_speed)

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
        desired force ramps from the force pressed now: engaging never jerks the arm.
        Engaging clears a latched fault (and refills the energy tank); it is ignored while the
        retract after an excessive contact force is under way (that ends in the passive state)."""
        if on and self.telemetry.retracting:
            return
        if on:
            self.telemetry.fault = ""
        if on and not self.telemetry.engaged:
            self._engage_pending = True
        if not on:
            self.telemetry.engaged = False
            self.telemetry.retracting = False
            self._engage_pending = False

    @property
    def faulted(self) -> bool:
        return bool(self.telemetry.fault)

    def fault(self, reason: str) -> None:
        """Leave contact control for the passive safe state and latch ``reason`` (the first
        reason is kept until the next :meth:`engage`)."""
        tm = self.telemetry
        if not tm.fault:
            tm.fault = reason
            self.fault_count += 1
        tm.engaged = False
        tm.retracting = False
        self._engage_pending = False

    def _start_retract(self, force: float) -> None:
        """|f| above max_contact_force: desired force to zero, back off along the tool axis."""
        p, tm = self.params, self.telemetry
        self._f_command = 0.0
        self._f_ramped = 0.0
        self._v_command[:] = 0.0
        self._retract_left = p.retract_distance
        self._retract_time_left = 2.0 * p.retract_distance / p.retract_speed + 0.5
        tm.retracting = True
        if not tm.fault:
            tm.fault = (f"contact force {force:.1f} N above max_contact_force {p.max_contact_force:g} N: "
                        f"desired force set to 0, retracting {p.retract_distance:g} m along the tool axis")
            self.fault_count += 1

    def zero_ft(self) -> None:
        """Take the current (averaged) raw reading as the sensor bias. Call it out of contact."""
        self._bias = self._filter.value.copy()

    def set_desired_force(self, force: float) -> None:
        reason = safety.desired_force_rejection(force, self.params.max_desired_force)
        if reason:
            raise ValueError(reason)
        if self.telemetry.retracting:
            return  # the retract holds the desired force at zero until it ends
        self._f_command = float(force)

    def set_desired_velocity(self, vx: float, vy: float) -> None:
        if not (math.isfinite(vx) and math.isfinite(vy)):
            raise ValueError(f"desired velocity must be finite, got ({vx}, {vy})")
        speed = math.hypot(vx, vy)
        if speed > self.params.max_tangential_speed:
            raise ValueError(f"desired tangential speed {speed:.4f} m/s exceeds max_tangential_speed {self.params.max_tangential_speed}")
        if self.telemetry.retracting:
            return  # the retract stops the slide; the deadman time is not refreshed either
        self._v_command[:] = (vx, vy, 0.0)
        self._v_command_time = self._t_prev if self._t_prev is not None else 0.0

    # ---------------------------------------------------------------- the loop
    def update(self, t: float, q: np.ndarray, qdot: np.ndarray, wrench_raw: np.ndarray) -> np.ndarray:
        """One control step at time ``t`` (s): joint torques in the order of ``params.joints``."""
        dt = NOMINAL_DT if self._t_prev is None else min(max(t - self._t_prev, 0.0), MAX_DT)
        self._t_prev = t
        tm = self.telemetry
        tm.t = t
        if not (np.isfinite(q).all() and np.isfinite(qdot).all()):
            self.fault("non-finite joint state given to the controller: holding the last good position passively")
            q, qdot = self._q_last, np.zeros(7)
        else:
            self._q_last[:] = q
        if np.isfinite(wrench_raw).all():
            self._filter.update(wrench_raw)
            raw_force = wrench_raw[:3] - self._bias[:3]
        else:
            if tm.engaged:
                self.fault("non-finite F/T sample given to the controller")
            raw_force = tm.wrench[:3]
        wrench = self._filter.value - self._bias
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

        if tm.engaged:
            self._watch(dt, q, qdot, math.sqrt(float(raw_force @ raw_force)))
        if not tm.engaged:
            effort = safety.passive_effort(kin.G, qdot, self._joint_damping, self._velocity_limits)
        else:
            effort = self._contact_control(dt, q, qdot, kin, v_b, w_b, f, tau, wrench)
        if not np.isfinite(effort).all():  # the last line: never a NaN/inf torque
            if tm.engaged:
                self.fault("non-finite effort from the control law")
                effort = safety.passive_effort(kin.G, qdot, self._joint_damping, self._velocity_limits)
            if not np.isfinite(effort).all():
                self.fault("non-finite passive effort: commanding zero torque")
                effort = np.zeros(7)
        np.clip(effort, -self.effort_limits, self.effort_limits, out=effort)
        if self.params.max_effort_rate > 0.0 and self._have_effort:
            safety.rate_limited_effort(effort, tm.effort, self.params.max_effort_rate, max(dt, NOMINAL_DT))
        self._have_effort = True
        tm.effort[:] = effort
        return effort[self._command_order]

    def _watch(self, dt: float, q: np.ndarray, qdot: np.ndarray, raw_force: float) -> None:
        """The engaged-state watchdogs: joint limits, contact force, retract progress, contact loss."""
        p, tm = self.params, self.telemetry
        reason = self._limits.check(q, qdot)
        if reason:
            self.fault(reason)
            return
        v_z = float(tm.v_e[2])
        if tm.retracting:
            self._retract_left += v_z * dt  # v_z < 0 while backing off
            self._retract_time_left -= dt
            if self._retract_left <= 0.0 or self._retract_time_left <= 0.0:
                self.fault(tm.fault or "retract finished")
            return
        if raw_force > p.max_contact_force:
            self._start_retract(raw_force)
            return
        if tm.in_contact:
            self._approach_travel = 0.0
            self._was_in_contact = True
            return
        if self._was_in_contact:  # contact lost: the force ramps again from (about) zero
            self._was_in_contact = False
            self._f_ramped = min(self._f_ramped, max(0.0, -float(tm.wrench[2])))
        self._approach_travel += max(v_z, 0.0) * dt
        if self._approach_travel > p.max_approach_travel:
            self.fault(f"no contact after {self._approach_travel:.3f} m along the tool axis (max_approach_travel "
                       f"{p.max_approach_travel:g} m): contact lost or surface removed")

    def _contact_control(self, dt, q, qdot, kin, v_b, w_b, f, tau, wrench) -> np.ndarray:
        p, tm = self.params, self.telemetry
        R = kin.R
        # commands: ramped force (Sec. VI), rate-limited velocity with a deadman, both scaled
        # by the energy tank (tank.py) when it runs low
        scale = self._tank.scale
        tm.tank_scale = scale
        self._f_ramped = first_order_step(self._f_ramped, self._f_command, p.force_ramp_rate, dt)
        f_d = scale * self._f_ramped
        stale = p.velocity_timeout > 0.0 and (tm.t - self._v_command_time) > p.velocity_timeout
        target = np.zeros(3) if stale or tm.retracting else (self._v_command if scale == 1.0 else scale * self._v_command)
        v_d_new = rate_limited_step(tm.v_d, target, p.max_tangential_accel, dt)
        vd_dot = (v_d_new - tm.v_d) / dt if dt > 0.0 else np.zeros(3)
        tm.v_d[:] = v_d_new

        # translational target dynamics, eqs. (23)-(24)
        e_v = tm.v_e - tm.v_d
        self._e_v_integral += e_v * dt
        e_f = law.force_error(float(f[2]), f_d)
        if tm.retracting:
            e_f[2] += self._retract_offset
        a_v = law.translational_acceleration(e_v, self._e_v_integral, e_f, self._M_d, self._B_d, self._K_d)
        a_v[2] = safety.approach_limited_acceleration(float(a_v[2]), float(tm.v_e[2]), p.max_approach_speed,
                                                      self._B_d[2], self._M_d[2])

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
        tm.wrench_reference[:3] = (0.0, 0.0, -f_d)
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
        excess = power - law.essential_dissipation_power(tm.v_d, p.environment_damping)
        tm.work += power * dt
        tm.excess_work += excess * dt
        tm.tank = self._tank.update(excess, dt)
        return effort

    def _reset_integrators(self, q: np.ndarray, qdot: np.ndarray, f_start: float) -> None:
        self._s_integral = np.array(qdot, dtype=float)  # S = qdot - integral = 0 at engage
        self._e_v_integral = np.zeros(3)
        self._q_rest = np.array(q, dtype=float)
        self._f_ramped = f_start
        self._approach_travel = 0.0
        self._was_in_contact = False
        self._retract_left = 0.0
        self._retract_time_left = 0.0
        self._have_effort = getattr(self, "_have_effort", False)
        self._tank.reset()
        self.telemetry.tank = self._tank.level
        self.telemetry.tank_scale = 1.0
        self.telemetry.retracting = False
        self.telemetry.v_d[:] = 0.0
        self.telemetry.work = 0.0
        self.telemetry.excess_work = 0.0
        self.telemetry.S[:] = 0.0
        self.telemetry.misalignment[:] = (1.0, 0.0, 0.0, 0.0)
