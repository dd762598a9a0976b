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
When the simulated robot steps, and with what: the sim node's stepping policies.

Pure logic (no ROS, no physics); times are wall seconds. :class:`LockstepPolicy` is the
lockstep mode with its position-hold fallback and resync, :class:`RealtimePolicy` the
wall-clock pacing of ``lockstep:=false`` (docs/sim_node.md); :func:`reject_reason` says why an
effort command must not reach the physics.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import math

import numpy as np

MAX_LAG = 0.05  # s: further behind than this, the pacing drops the backlog instead of racing


class Phase(Enum):
    WAIT = 'waiting for the effort command answering the latest state'
    RESYNC = 'resynchronising with the effort command stream'
    HOLD = 'holding position'


class Action(Enum):
    NONE = 0
    STEP_COMMAND = 1  # step with the latest valid command
    STEP_HOLD = 2  # step with the position hold (no command)


@dataclass
class LockstepPolicy:
    """Lockstep with a position-hold fallback; see the module docstring and docs/sim_node.md."""

    command_timeout: float
    resync_window: float
    hold_period: float  # wall s per hold step (dt / realtime_factor)
    phase: Phase = Phase.WAIT
    sync_needed: bool = True
    wait_since: float = 0.0
    resync_since: float = 0.0
    last_command: float = -math.inf
    next_hold_step: float = 0.0

    def start(self, now: float) -> None:
        """After start or reset: the next command first resynchronises."""
        self.phase = Phase.WAIT
        self.sync_needed = True
        self.wait_since = now

    def hold(self, now: float) -> None:
        """Hold position from ``now`` on, as after ``command_timeout`` (no commander to trust)."""
        if self.phase is not Phase.HOLD:
            self.phase = Phase.HOLD
            self.next_hold_step = now
        self.sync_needed = True

    def on_command(self, now: float) -> Action:
        """Take a valid command that arrived: STEP_COMMAND to step with it now, else NONE."""
        self.last_command = now
        if self.phase is Phase.WAIT and not self.sync_needed:
            self.wait_since = now
            return Action.STEP_COMMAND
        if self.phase is not Phase.RESYNC:
            self.phase = Phase.RESYNC
            self.resync_since = now
        return Action.NONE

    def poll(self, now: float) -> Action:
        """Return what is due at ``now``; call again after a step until it returns NONE."""
        if self.phase is Phase.WAIT and now - self.wait_since >= self.command_timeout:
            self.phase = Phase.HOLD
            self.next_hold_step = now
        if self.phase is Phase.RESYNC and (
            now - self.last_command >= self.resync_window
            or now - self.resync_since >= self.command_timeout
        ):
            self.phase = Phase.WAIT
            self.sync_needed = False
            self.wait_since = now
            return Action.STEP_COMMAND
        if self.phase is Phase.HOLD and now >= self.next_hold_step:
            self.next_hold_step = max(self.next_hold_step + self.hold_period, now - MAX_LAG)
            return Action.STEP_HOLD
        return Action.NONE

    def next_deadline(self) -> float:
        """Wall time of the next thing :meth:`poll` may do by itself."""
        if self.phase is Phase.WAIT:
            return self.wait_since + self.command_timeout
        if self.phase is Phase.RESYNC:
            return min(
                self.last_command + self.resync_window, self.resync_since + self.command_timeout
            )
        return self.next_hold_step

    def holding(self) -> bool:
        return self.phase is Phase.HOLD


@dataclass
class RealtimePolicy:
    """Steps on the wall clock every ``period`` s; the node decides command vs hold by sim age."""

    period: float
    next_step: float = 0.0

    def start(self, now: float) -> None:
        self.next_step = now

    def poll(self, now: float) -> bool:
        """Return True when a step is due (call again after stepping)."""
        if now < self.next_step:
            return False
        self.next_step = max(self.next_step + self.period, now - MAX_LAG)
        return True

    def next_deadline(self) -> float:
        return self.next_step


def reject_reason(values: np.ndarray, n: int) -> str | None:
    """Why an effort command must not reach the physics, or None when it is fine."""
    if values.shape != (n,):
        return 'length'
    if not np.isfinite(values).all():
        return 'nonfinite'
    return None
