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
The axes a sweep can vary: each maps an axis value to scenario, controller or command overrides.

Adding an axis is one entry in :data:`AXES`: a name, a unit, its default values and a function
from the axis value to an :class:`Overrides` (the scenario's ``sim_bridge`` section, the
controller's parameters, the cell's commands or its robot profile).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
import math
from typing import Any

from sim_bridge.config import SKIN_MU, SKIN_MU_S

Value = float | str


@dataclass
class Overrides:
    """What one cell changes: the sim section, controller parameters, commands, robot."""

    sim: dict[str, Any] = field(default_factory=dict)  # over the scenario's sim_bridge section
    controller: dict[str, Any] = field(default_factory=dict)  # ControllerParams fields
    command: dict[str, float] = field(default_factory=dict)  # 'force' (N), 'speed' (m/s)
    robot: str | None = None

    def add_sim(self, path: str, value: Any) -> None:
        """Set the dotted ``path`` (``surface.contact.k_e``) of the sim section to ``value``."""
        node = self.sim
        *parents, leaf = path.split('.')
        for key in parents:
            node = node.setdefault(key, {})
        node[leaf] = value


@dataclass(frozen=True)
class Axis:
    """One sweepable quantity: how to name it, its default values and what it overrides."""

    label: str  # for tables and plots
    unit: str
    apply: Callable[[Value, Overrides], None]
    default: tuple[Value, ...]  # the values of a default grid along this axis
    log: bool = False  # sampled log-uniformly, plotted on a log scale
    choices: tuple[str, ...] = ()  # a categorical axis (no range)

    def parse(self, text: str) -> Value:
        if self.choices:
            if text not in self.choices:
                raise ValueError(f'{self.label}: {text!r} is not one of {list(self.choices)}')
            return text
        return float(text)


def _sim(path: str, scale: float = 1.0) -> Callable[[Value, Overrides], None]:
    def apply(value: Value, o: Overrides) -> None:
        o.add_sim(path, scale * float(value))

    return apply


def _controller(name: str, of: Callable[[float], float]) -> Callable[[Value, Overrides], None]:
    def apply(value: Value, o: Overrides) -> None:
        o.controller[name] = of(float(value))

    return apply


def _command(name: str, scale: float = 1.0) -> Callable[[Value, Overrides], None]:
    def apply(value: Value, o: Overrides) -> None:
        o.command[name] = scale * float(value)

    return apply


def _noise(value: Value, o: Overrides) -> None:
    sigma = float(value)
    o.add_sim('sensor.noise', sigma > 0.0)
    if sigma > 0.0:
        o.add_sim('sensor.noise_sigma', sigma)


def _state_delay(value: Value, o: Overrides) -> None:
    """Set the joint states' transport delay: ms, rounded to the sim's whole 1 ms steps."""
    o.add_sim('joint_sensing.delay', 1e-3 * round(float(value)))


def _encoder_bits(value: Value, o: Overrides) -> None:
    """Set the encoder resolution from its bits per turn: 2 pi / 2^bits rad per count."""
    o.add_sim('joint_sensing.resolution', 2.0 * math.pi / 2.0 ** float(value))


def _robot(value: Value, o: Overrides) -> None:
    o.robot = str(value)


def _stiction(value: Value, o: Overrides) -> None:
    """Set the skin's static coefficient; the kinetic one keeps the defaults' ratio to it."""
    mu_s = float(value)
    o.add_sim('surface.contact.mu_s', mu_s)
    o.add_sim('surface.contact.mu', mu_s * SKIN_MU / SKIN_MU_S)


AXES: dict[str, Axis] = {
    # environment (eq. 12): the sim's spring-damper
    'stiffness': Axis(
        'surface stiffness k_e',
        'N/m',
        _sim('surface.contact.k_e'),
        (200.0, 506.0, 2000.0, 5000.0, 20000.0),
        log=True,
    ),
    'damping': Axis(
        'surface damping b_e', 'N*s/m', _sim('surface.contact.b_e'), (0.0, 100.0, 300.0)
    ),
    # where the arm starts: the tilt of the surface against the tool, the gap to it
    'misalignment': Axis(
        'start misalignment',
        'deg',
        _sim('surface.placement.tilt_deg'),
        (0.0, 10.0, 20.0, 30.0, 40.0),
    ),
    'gap': Axis('start gap', 'mm', _sim('surface.placement.depth', -1e-3), (-1.0, 5.0, 20.0)),
    # the wrist sensor: Gaussian noise per axis (Sec. V-C gives 0.0315)
    'noise': Axis('F/T noise sigma', 'N', _noise, (0.0, 0.0315, 0.3)),
    # model errors of the controller (gravity_scale, inertia_scale_last3)
    'gravity_error': Axis(
        'gravity model error',
        '%',
        _controller('gravity_scale', lambda pct: 1.0 - pct / 100.0),
        (0.0, 10.0, 20.0),
    ),
    'inertia_error': Axis(
        'inertia error (last 3 links)',
        '%',
        _controller('inertia_scale_last3', lambda pct: 1.0 + pct / 100.0),
        (-50.0, 0.0, 50.0),
    ),
    # the user's commands
    'force': Axis('commanded force', 'N', _command('force'), (5.0, 10.0, 20.0)),
    'speed': Axis('commanded speed', 'cm/s', _command('speed', 0.01), (0.5, 1.5, 4.0)),
    'robot': Axis(
        'robot profile',
        '',
        _robot,
        ('baxter', 'panda', 'jaco2'),
        choices=('baxter', 'panda', 'jaco2'),
    ),
    # the skin's Coulomb friction with stiction (mu = mu_s times the defaults' mu / mu_s)
    'stiction': Axis('skin static friction mu_s', '', _stiction, (0.0, 0.12, 0.3, 0.6)),
    # the plant against the controller's model: link centres of mass, the tool's geometry
    'com_error': Axis(
        'link centre-of-mass offset', 'mm', _sim('model_mismatch.com_offset', 1e-3), (0, 3, 10)
    ),
    'tool_error': Axis(
        "tool r_off error (plant - profile's)",
        'mm',
        _sim('model_mismatch.tool_r_off', 1e-3),
        (-3.0, 0.0, 3.0),
    ),
    # the plant's joints (docs/sim.md, "Joint sensing", "Actuator"). Profile defaults: lag
    # Baxter 8 ms, Panda 1 ms, JACO2 2 ms; delay 1 ms; exact counts (realistic: Baxter 14 bits,
    # JACO2 16, Panda 18; with counts set sim_bridge.joint_sensing.velocity_bandwidth too)
    'actuator_lag': Axis(
        'actuator torque lag', 'ms', _sim('actuator.time_constant', 1e-3), (0.0, 2.0, 8.0, 20.0)
    ),
    'state_delay': Axis('joint state delay', 'ms', _state_delay, (0.0, 1.0, 5.0, 10.0)),
    'encoder_bits': Axis('encoder bits per turn', 'bit', _encoder_bits, (12.0, 14.0, 16.0, 20.0)),
}

DEFAULT_GRID = ('stiffness', 'misalignment', 'gravity_error')


def fmt_value(v: Value) -> str:
    """Return an axis value as the CSV and the summary write it."""
    return v if isinstance(v, str) else f'{float(v):.6g}'


def overrides_of(values: Mapping[str, Value]) -> Overrides:
    o = Overrides()
    for name, value in values.items():
        AXES[name].apply(value, o)
    return o


def parse_axis(text: str) -> tuple[str, list[Value], bool]:
    """
    Return (name, values, is_range) of ``NAME=V1,V2,...`` or ``NAME=LO:HI``.

    ``NAME`` alone gives the axis's default values.
    """
    name, _, spec = text.partition('=')
    name = name.strip()
    if name not in AXES:
        raise ValueError(f'unknown axis {name!r}; axes: {sorted(AXES)}')
    axis = AXES[name]
    if not spec:
        return name, list(axis.default), False
    if ':' in spec and not axis.choices:
        lo, hi = (float(x) for x in spec.split(':', 1))
        return name, [lo, hi], True
    return name, [axis.parse(v.strip()) for v in spec.split(',') if v.strip()], False
