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
The energy tank: a passivity guard beyond the paper (pure, numpy-free arithmetic).

After Ferraguti, Secchi & Fantuzzi, "A tank-based approach to impedance control with
variable stiffness" (ICRA 2013): a virtual store of energy that must pay for every joule the
controller puts into the environment beyond what Theorem 9 calls essential, and that is
refilled by the energy the controller dissipates. Here the tank's power balance is the
integrand of Theorem 9 with the opposite sign,

    dT/dt = -(F_env^T [v_e; w_e] - v_d^T B_e v_d) = -P_excess,

so the tank *drains* while the robot injects energy beyond the essential dissipation (pressing
into an elastic surface, rotating it, pushing while sliding faster than commanded) and *fills*
while the controller's target damping absorbs energy from the environment (the surface pushing
the tool back, a person pushing the arm). The level is capped at ``maximum``, so no more than
``maximum`` joules can be stored for a later burst. Starting full (``initial``) at engage,

    T(t) = initial - (W(t) - int v_d^T B_e v_d) - (energy discarded at the cap)  =>
    W(t) - int_0^t v_d^T B_e v_d <= initial - T(t),

so keeping T >= 0 keeps Theorem 9's excess work below the configured bound ``initial``, and
any excess over an interval [s, t] below ``maximum``. The controller keeps T >= 0 by scaling
what it injects (the desired force and the desired tangential velocity) with
:func:`injection_scale`, which falls linearly from 1 at ``low`` to 0 at an empty tank.
"""

from __future__ import annotations

from dataclasses import dataclass


def tank_step(level: float, excess_power: float, dt: float, maximum: float) -> float:
    """One explicit step of dT/dt = -P_excess, capped at ``maximum`` (J)."""
    return min(level - excess_power * dt, maximum)


def injection_scale(level: float, low: float) -> float:
    """
    Return the scale in [0, 1] on the injected commands.

    1 while the tank holds at least ``low`` J, falling linearly to 0 when it is empty.

    ``low = 0`` switches the scaling off.
    """
    if low <= 0.0 or level >= low:
        return 1.0
    if level <= 0.0:
        return 0.0
    return level / low


@dataclass
class EnergyTank:
    """
    The tank's state between control steps.

    ``initial`` (J) is the bound on W - int v_d^T B_e v_d per engagement, ``maximum`` (J) the cap
    on the stored energy, ``low`` (J) the level below which injections are scaled down.
    """

    initial: float
    maximum: float
    low: float
    level: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 < self.initial <= self.maximum):
            raise ValueError(
                f'energy tank: need 0 < tank_initial <= tank_max, got {self.initial}, '
                f'{self.maximum}'
            )
        if not (0.0 <= self.low <= self.maximum):
            raise ValueError(
                f'energy tank: need 0 <= tank_low <= tank_max, got {self.low}, {self.maximum}'
            )
        self.level = self.initial

    def reset(self) -> None:
        self.level = self.initial

    def update(self, excess_power: float, dt: float) -> float:
        """Account for one step of excess power (W) and return the new level (J)."""
        self.level = tank_step(self.level, excess_power, dt, self.maximum)
        return self.level

    @property
    def scale(self) -> float:
        return injection_scale(self.level, self.low)
