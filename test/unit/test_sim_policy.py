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

"""The sim's stepping policy (sim_bridge.policy), its command check and publish decimation."""

from __future__ import annotations

import math

import numpy as np
from phri_controller.ros_common.parameters import ParameterError
import pytest
from sim_bridge.parameters import publish_decimation
from sim_bridge.policy import (
    Action,
    LockstepPolicy,
    MAX_LAG,
    Phase,
    RealtimePolicy,
    reject_reason,
)

DT = 0.001


def policy(**kw) -> LockstepPolicy:
    p = LockstepPolicy(
        command_timeout=kw.get('timeout', 0.2),
        resync_window=kw.get('resync', 0.02),
        hold_period=DT,
    )
    p.start(0.0)
    return p


# --------------------------------------------------------------------------- lockstep policy


def test_lockstep_waits_then_holds_at_real_time_pace():
    p = policy()
    assert p.poll(0.1) is Action.NONE and p.phase is Phase.WAIT
    assert p.next_deadline() == pytest.approx(0.2)
    assert p.poll(0.2) is Action.STEP_HOLD and p.holding()
    assert p.poll(0.2) is Action.NONE  # next hold step one period later
    assert p.poll(0.2 + DT) is Action.STEP_HOLD


def test_lockstep_first_command_resyncs_then_one_command_one_step():
    p = policy()
    assert p.on_command(0.01) is Action.NONE and p.phase is Phase.RESYNC
    assert p.on_command(0.015) is Action.NONE  # queued answers extend the quiet window
    assert p.poll(0.03) is Action.NONE
    assert p.poll(0.035) is Action.STEP_COMMAND and p.phase is Phase.WAIT
    for k in range(5):
        assert p.on_command(0.04 + k * 1e-4) is Action.STEP_COMMAND
    # no command for command_timeout after the last step -> hold
    assert p.poll(0.04 + 4e-4 + 0.19) is Action.NONE
    assert p.poll(0.04 + 4e-4 + 0.2) is Action.STEP_HOLD


def test_lockstep_resync_is_bounded_by_command_timeout_under_a_steady_stream():
    p = policy(resync=0.02)
    t = 0.3
    p.on_command(t)
    for k in range(1, 300):  # a command every 10 ms never leaves the stream quiet for 20 ms
        now = t + k * 0.01
        action = p.poll(now)
        if action is Action.STEP_COMMAND:
            break
        p.on_command(now)
    assert action is Action.STEP_COMMAND
    assert now - t == pytest.approx(0.2, abs=0.011)


def test_lockstep_hold_then_command_resumes_via_resync_and_reset_resyncs_again():
    p = policy()
    assert p.poll(0.25) is Action.STEP_HOLD
    assert p.on_command(0.26) is Action.NONE and p.phase is Phase.RESYNC and not p.holding()
    assert p.poll(0.28) is Action.STEP_COMMAND
    assert p.on_command(0.281) is Action.STEP_COMMAND
    p.start(0.3)  # reset
    assert p.on_command(0.301) is Action.NONE and p.phase is Phase.RESYNC


def test_hold_pacing_drops_a_backlog_instead_of_racing():
    p = policy()
    assert p.poll(0.2) is Action.STEP_HOLD
    steps = 0
    while p.poll(1.2) is Action.STEP_HOLD:  # 1 s late
        steps += 1
    assert steps <= MAX_LAG / DT + 2  # at most MAX_LAG of backlog is stepped, not the whole second


def test_realtime_policy_steps_every_period():
    p = RealtimePolicy(period=DT)
    p.start(1.0)
    assert p.poll(1.0) and not p.poll(1.0)
    assert p.poll(1.0 + DT)
    assert p.next_deadline() == pytest.approx(1.0 + 2 * DT)


# ------------------------------------------------------------------- command and parameter rules


@pytest.mark.parametrize(
    'values, reason',
    [
        (np.zeros(7), None),
        (np.zeros(6), 'length'),
        (np.zeros(8), 'length'),
        (np.zeros(0), 'length'),
        (np.array([0, 0, math.nan, 0, 0, 0, 0.0]), 'nonfinite'),
        (np.array([0, 0, 0, 0, 0, 0, -math.inf]), 'nonfinite'),
    ],
)
def test_reject_reason(values, reason):
    assert reject_reason(values, 7) == reason


def test_publish_decimation_divides_the_physics_rate():
    assert publish_decimation(1000.0, DT) == 1
    assert publish_decimation(500.0, DT) == 2
    assert publish_decimation(100.0, DT) == 10
    for bad in (300.0, 2000.0, 0.3):
        with pytest.raises(ParameterError, match='publish_rate'):
            publish_decimation(bad, DT)
