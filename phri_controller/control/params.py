"""The controller's parameters: declared, defaulted (Table I) and validated in this one place.

:class:`ControllerParams` is a frozen dataclass; each field's metadata carries its
description, which the ROS node turns into a ParameterDescriptor. ``ControllerParams.from_dict``
and ``replace`` validate and raise ``ValueError`` naming the offending parameter, so a bad
value is refused with a reason both at start and on a runtime change.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from phri_controller.description.robot import JOINT_NAMES

ATTITUDE_LAWS = ("frictionless", "frictional", "experimental")


def _p(default: Any, description: str, *, vector: int | None = None, positive: bool = False,
       nonnegative: bool = False, minimum: float | None = None, maximum: float | None = None,
       choices: tuple[str, ...] | None = None, integer: bool = False) -> Any:
    meta = dict(description=description, vector=vector, positive=positive, nonnegative=nonnegative,
                minimum=minimum, maximum=maximum, choices=choices, integer=integer)
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda d=tuple(default): d, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class ControllerParams:
    # --- law variant -------------------------------------------------------------------
    attitude_law: str = _p("frictional", "attitude law: 'frictionless' (eqs. 25-36), 'frictional' "
                           "(eqs. 54-61 with the bound r_m, eqs. 69-70) or 'experimental' (eq. 72)",
                           choices=ATTITUDE_LAWS)
    joints: tuple = _p(JOINT_NAMES, "joint names, in the order of /effort_commands")
    # --- target dynamics, Table I --------------------------------------------------------
    M_d: tuple = _p((1.0, 1.0, 10.0), "desired mass diag(m_xy, m_xy, m_z), kg (eq. 23)", vector=3, positive=True)
    B_d: tuple = _p((10.0, 10.0, 70.0), "desired damping diag(b_xy, b_xy, b_z), N*s/m (eq. 23)", vector=3, positive=True)
    K_d: tuple = _p((30.0, 30.0, 0.0), "desired tangential stiffness diag(k_xy, k_xy, 0), N/m (eq. 23)", vector=3, nonnegative=True)
    I_d: tuple = _p((0.3, 0.3, 0.3), "desired rotational inertia, kg*m^2 (eqs. 30, 59, 72)", vector=3, positive=True)
    K1: tuple = _p((10.0, 10.0, 10.0), "quaternion gain K_1 of r = w + K_1 q (eq. 31)", vector=3, positive=True)
    P: tuple = _p((4.0, 4.0, 4.0), "gain P-bar of eqs. (33)-(36)", vector=3, positive=True)
    B_dw: tuple = _p((0.4, 0.4, 0.4), "rotational damping of the experimental law (72), N*m*s/rad", vector=3, positive=True)
    # --- inner loop ------------------------------------------------------------------------
    Q: tuple = _p((24.0, 48.0, 48.0, 60.0, 72.0, 72.0, 84.0), "sliding-mode gain Q (eqs. 16-17), rad/s^2", vector=7, positive=True)
    K: tuple = _p((0.0,) * 7, "linear sliding-surface gain K of eq. (71), 1/s (0 = simulation law 16)", vector=7, nonnegative=True)
    smc_boundary: float = _p(1.0, "tanh(S / boundary) replaces sign(S) (Sec. V-C), rad/s", positive=True)
    nullspace_stiffness: float = _p(10.0, "null-space posture stiffness (the b of eq. 2), 1/s^2", nonnegative=True)
    nullspace_damping: float = _p(5.0, "null-space posture damping, 1/s", nonnegative=True)
    pinv_sigma_min: float = _p(0.02, "smallest singular value of J below which J+ is damped", positive=True)
    pinv_damping_max: float = _p(0.05, "damping of J+ at a singularity", nonnegative=True)
    # --- model errors (Sec. V-C) -------------------------------------------------------------
    gravity_scale: float = _p(1.0, "G^ = gravity_scale * G (0.97 = the paper's 3 % error)", minimum=0.1, maximum=10.0)
    inertia_scale_last3: float = _p(1.0, "inertia of the last three links scaled (1.2 = the paper's 20 %)", minimum=0.1, maximum=10.0)
    # --- sensor side and commands ------------------------------------------------------------------
    ft_filter_window: int = _p(45, "moving-average window of the F/T signal, samples (Sec. VI: 45 at 1 kHz)", integer=True, minimum=1, maximum=10000)
    contact_force_min: float = _p(0.5, "|f| below this is no contact: no rotation command, N", positive=True)
    force_ramp_rate: float = _p(0.2, "desired force follows commands as f_d (1 - exp(-rate t)), 1/s (Sec. VI: 0.2)", positive=True)
    max_tangential_accel: float = _p(2.0, "rate limit on the desired tangential velocity (keeps d(v_d)/dt of eq. 14 finite), m/s^2", positive=True)
    max_desired_force: float = _p(40.0, "largest accepted desired pressing force, N", positive=True)
    max_tangential_speed: float = _p(0.05, "largest accepted desired tangential speed, m/s", positive=True)
    velocity_timeout: float = _p(0.5, "desired velocity not refreshed for this long goes to zero (deadman), s; 0 = off", nonnegative=True)
    environment_damping: float = _p(100.0, "b_e assumed for the essential dissipation of Theorem 9, N*s/m", nonnegative=True)
    joint_damping: tuple = _p((4.0, 4.0, 4.0, 4.0, 1.0, 1.0, 1.0), "joint damping of the passive hold when disengaged, N*m*s/rad", vector=7, nonnegative=True)
    # --- safety (issue 5, docs/safety.md) ---------------------------------------------------------
    input_timeout: float = _p(0.01, "/joint_states or /wrist_ft older than this (sim time: the wrench behind the joint state, "
                              "the joint state behind /clock) is a fault -> passive safe state, s", positive=True)
    input_wall_timeout: float = _p(0.25, "no /joint_states or /wrist_ft for this long on the wall clock (a frozen /clock, a "
                                   "stopped sim) is a fault -> passive safe state, s", positive=True)
    max_contact_force: float = _p(50.0, "|f| above this -> drop the desired force to 0, retract along the tool axis, then the "
                                  "passive safe state, N (face-safe: ISO/TS 15066 quasi-static face 65, chest 140, back 210 N)",
                                  positive=True)
    retract_speed: float = _p(0.05, "speed of the retract after max_contact_force was exceeded, m/s", positive=True)
    retract_distance: float = _p(0.02, "distance of that retract along the tool axis before the passive safe state, m", positive=True)
    max_approach_speed: float = _p(0.05, "the tool never approaches along its axis faster than this, m/s", positive=True)
    max_approach_travel: float = _p(0.15, "travel along the tool axis without contact after which the controller gives up "
                                    "(contact lost, surface removed) -> passive safe state, m", positive=True)
    joint_position_margin: float = _p(0.05, "a joint closer than this to a URDF position limit while engaged -> passive safe state, rad",
                                      nonnegative=True)
    joint_velocity_fraction: float = _p(0.5, "a joint faster than this fraction of its URDF velocity limit while engaged -> "
                                        "passive safe state", positive=True, maximum=1.0)
    max_effort_rate: float = _p(0.0, "largest change of a joint torque per second, N*m/s (0 = no torque-rate limit)", nonnegative=True)
    tank_initial: float = _p(1.0, "energy tank level at engage = the bound on W - int v_d^T B_e v_d (Thm 9) per engagement, J",
                             positive=True)
    tank_max: float = _p(1.0, "energy tank capacity: the most energy stored for a later burst, J", positive=True)
    tank_low: float = _p(0.25, "below this tank level the desired force and velocity are scaled down linearly to 0 at empty, J "
                         "(0 = no scaling)", nonnegative=True)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            _validate(f, getattr(self, f.name))
        if len(set(self.joints)) != 7 or set(self.joints) != set(JOINT_NAMES):
            raise ValueError(f"joints: must be a permutation of {list(JOINT_NAMES)}, got {list(self.joints)}")
        if not self.max_contact_force > self.max_desired_force:
            raise ValueError(f"max_contact_force: must exceed max_desired_force ({self.max_desired_force:g} N), "
                             f"got {self.max_contact_force:g}")
        if not self.tank_initial <= self.tank_max:
            raise ValueError(f"tank_initial: must be <= tank_max ({self.tank_max:g} J), got {self.tank_initial:g}")
        if not self.tank_low <= self.tank_max:
            raise ValueError(f"tank_low: must be <= tank_max ({self.tank_max:g} J), got {self.tank_low:g}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "ControllerParams":
        """Build from a flat mapping (YAML section or ROS parameters); unknown keys are refused."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown controller parameter(s) {sorted(unknown)}")
        return cls(**{k: _coerce(cls, k, v) for k, v in values.items()})

    def replace(self, **changes: Any) -> "ControllerParams":
        return self.from_dict({**self.as_dict(), **changes})

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def vec(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name), dtype=float)


def _field(cls: type, name: str) -> dataclasses.Field:
    return next(f for f in dataclasses.fields(cls) if f.name == name)


def _coerce(cls: type, name: str, value: Any) -> Any:
    f = _field(cls, name)
    if f.metadata.get("vector") or name == "joints":
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
            raise ValueError(f"{name}: expected a list, got {value!r}")
        return tuple(str(v) for v in value) if name == "joints" else tuple(_number(name, v) for v in value)
    if f.metadata.get("choices"):
        return str(value)
    if f.metadata.get("integer"):
        if isinstance(value, bool) or not float(value).is_integer():
            raise ValueError(f"{name}: expected an integer, got {value!r}")
        return int(value)
    return _number(name, value)


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None


def _validate(f: dataclasses.Field, value: Any) -> None:
    meta, name = f.metadata, f.name
    if meta.get("choices") is not None:
        if value not in meta["choices"]:
            raise ValueError(f"{name}: must be one of {list(meta['choices'])}, got {value!r}")
        return
    if name == "joints":
        return
    values = value if meta.get("vector") else (value,)
    if meta.get("vector") and len(values) != meta["vector"]:
        raise ValueError(f"{name}: expected {meta['vector']} values, got {len(values)}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{name}: expected finite numbers, got {value!r}")
        if meta.get("positive") and not v > 0:
            raise ValueError(f"{name}: must be > 0, got {value!r}")
        if meta.get("nonnegative") and not v >= 0:
            raise ValueError(f"{name}: must be >= 0, got {value!r}")
        if meta.get("minimum") is not None and v < meta["minimum"]:
            raise ValueError(f"{name}: must be >= {meta['minimum']}, got {value!r}")
        if meta.get("maximum") is not None and v > meta["maximum"]:
            raise ValueError(f"{name}: must be <= {meta['maximum']}, got {value!r}")


def ros_parameters_yaml(node_name: str = "phri_controller") -> str:
    """``config/phri_controller.yaml``: every parameter with its default, as a ROS params file
    (``controller_node --ros-args --params-file config/phri_controller.yaml``). Generated from
    this module (``python -m phri_controller.control.params > config/phri_controller.yaml``); a test
    keeps the committed file equal to it."""
    defaults = ControllerParams()
    lines = [
        "# Defaults of controller_node (node name phri_controller): Table I of the paper where it",
        "# gives a value. Generated by `python -m phri_controller.control.params`; do not edit by hand.",
        "# Values from a params file are ROS overrides, like -p NAME:=VALUE: they win over the",
        "# scenario's phri_controller section (-p scenario:=NAME), so pass only what you change.",
        f"{node_name}:",
        "  ros__parameters:",
    ]
    for f in dataclasses.fields(ControllerParams):
        value = getattr(defaults, f.name)
        if isinstance(value, tuple):
            text = "[" + ", ".join(str(v) if isinstance(v, str) else repr(float(v)) for v in value) + "]"
        elif isinstance(value, str):
            text = value
        else:
            text = repr(value)
        lines.append(f"    # {f.metadata['description']}")
        lines.append(f"    {f.name}: {text}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(ros_parameters_yaml(), end="")
