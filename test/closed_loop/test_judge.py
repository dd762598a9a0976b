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
The judge gives the same numbers from a headless trace and from the bag of the same run.

One short headless run, engaged 5 mm above the surface (so the engage flow, the contact onset
and the impact window are judged), recorded to a bag; the bag read as ``phri report`` reads it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from phri_controller.analysis import metrics as mx
from phri_controller.analysis.decode import read_bag
from phri_controller.analysis.judge import judge, JudgeSettings, RunSignals
from phri_controller.analysis.run_info import judge_settings, run_description, timeline_origin
from phri_controller.analysis.signals import last_stamp
from phri_controller.apps.headless import run_scenario
from phri_controller.control.params import ControllerParams
from phri_controller.description.robot import load_robot
from phri_controller.description.scenario import controller_section, load_scenario
from phri_controller.description.timeline import Timeline
import pytest

SCENARIO = 'plane_frictionless'
DURATION = 2.5  # s: the approach, the impact and a second of pressing
GAP = {'surface': {'placement': {'depth': -0.005}}}  # 5 mm: engaged in free space


def test_the_judge_gives_the_same_numbers_from_the_trace_and_from_the_bag(tmp_path: Path) -> None:
    result = run_scenario(
        SCENARIO, duration=DURATION, bag_dir=tmp_path / 'bag', sample_every=1, sim_overrides=GAP
    )
    profile = load_robot('baxter')
    params = ControllerParams.from_dict(controller_section(load_scenario(SCENARIO), profile))
    timeline = Timeline.from_dict(load_scenario(SCENARIO)['runner'])
    phases = mx.phases_from_timeline(json.loads(timeline.to_json()), DURATION)
    trace_signals = RunSignals.from_trace(result.trace)
    from_trace = judge(
        trace_signals,
        phases,
        JudgeSettings(
            params.force_ramp_rate,
            timeline.engage_at,
            profile.tool,
            approach_force=params.approach_force,
        ),
        data_end=DURATION,
        duration=DURATION,
    )

    bag = read_bag(result.bag)
    _, runner, _ = run_description(bag)
    t0 = timeline_origin(bag, runner)
    settings = judge_settings(bag)
    assert settings.notes == ()  # the run record carries everything the judge needs
    bag_signals = RunSignals.from_bag(bag, t0)
    from_bag = judge(
        bag_signals,
        mx.phases_from_timeline(runner, last_stamp(bag, t0)),
        settings,
        data_end=last_stamp(bag, t0),
        duration=DURATION,
    )

    assert from_trace.free_space_start and from_bag.free_space_start
    assert from_bag.onset == pytest.approx(from_trace.onset, abs=1e-9)
    assert from_bag.start == pytest.approx(from_trace.start, abs=1e-9)
    assert from_bag.start_force == from_trace.start_force == params.approach_force
    assert from_bag.phases == from_trace.phases
    for name in ('misalignment_deg', 'tool_velocity'):  # the alignment and tracking inputs
        t_bag, v_bag = getattr(bag_signals, name)
        t_trace, v_trace = getattr(trace_signals, name)
        np.testing.assert_allclose(t_bag, t_trace, rtol=0.0, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(v_bag, v_trace, rtol=0.0, atol=1e-9, err_msg=name)
    trace, recorded = from_trace.truth, from_bag.truth
    assert trace is not None and recorded is not None
    np.testing.assert_allclose(recorded.t, trace.t, rtol=0.0, atol=1e-9)
    for name in (
        'pressing_force',
        'force_reference',
        'force_error',
        'torque_error',
        'torque_xy',
        'lever',
        'quaternion_error',
    ):
        np.testing.assert_allclose(
            getattr(recorded, name), getattr(trace, name), rtol=0.0, atol=1e-9, err_msg=name
        )
    assert from_bag.impact_excess == pytest.approx(from_trace.impact_excess, abs=1e-9)
    assert from_trace.impact(trace.t).any()  # the impact window was judged
    tracked, moved = from_trace.tracking, from_bag.tracking
    assert tracked is not None and moved is not None
    np.testing.assert_allclose(
        moved.position_error_commanded, tracked.position_error_commanded, rtol=0.0, atol=1e-9
    )
    np.testing.assert_allclose(moved.velocity, tracked.velocity, rtol=0.0, atol=1e-9)
    for phase in phases:
        assert np.array_equal(
            from_bag.phase_mask(recorded.t, phase.name), from_trace.phase_mask(trace.t, phase.name)
        )
