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

"""Edge cases of the report's metric functions and of the claim evaluation."""

from __future__ import annotations

import numpy as np
from phri_controller.analysis import claims, decode, judge, run_info, signals
from phri_controller.analysis import metrics as mx
from phri_controller.description.robot import misalignment_angle_deg
import pytest


def test_time_to_settle_needs_the_rest_of_the_window_below() -> None:
    t = np.arange(10) * 0.1
    x = np.array([5, 1, 1, 3, 1, 1, 1, 1, 1, 1], dtype=float)
    assert mx.time_to_settle(t, x, 2.0) == pytest.approx(0.4)  # the dip at 0.1 s does not count
    assert mx.time_to_settle(t, np.r_[x[:-1], 9.0], 2.0) is None  # above at the end: never settled
    assert mx.time_to_settle(t, np.r_[x[:5], np.nan, x[6:]], 2.0) == pytest.approx(
        0.6
    )  # NaN = unknown
    assert mx.time_to_settle(t[:0], x[:0], 2.0) is None
    assert mx.time_to_settle(t, np.zeros(10), 2.0) == 0.0


def test_longest_excursion_counts_consecutive_samples() -> None:
    t = np.arange(100) * 0.01
    x = np.zeros(100)
    x[10:15] = 3.0  # 5 samples
    x[50:62] = 3.0  # 12 samples
    assert mx.longest_excursion(t, x, 2.0) == pytest.approx(0.12)
    assert mx.longest_excursion(t, x, 5.0) == 0.0


def test_lever_is_masked_below_the_contact_force() -> None:
    force = np.array([[0.0, 0.0, -0.5], [0.0, 0.0, -10.0], [0.0, 0.0, 4.0]])
    torque = np.array([[0.1, 0.0, 0.0], [0.003, 0.004, 9.0], [0.0, 0.02, 0.0]])
    lever = mx.equivalent_lever(torque, force, 1.0)
    assert np.isnan(lever[0])
    assert lever[1] == pytest.approx(0.005 / 10.0)  # tau_z does not count
    assert lever[2] == pytest.approx(0.02 / 4.0)


def test_misalignment_angle_of_known_normals() -> None:
    angles = np.radians([0.0, 0.001, 30.0, 90.0, 180.0])
    normals = (
        np.stack([np.sin(angles), np.zeros_like(angles), -np.cos(angles)], axis=1) * 3.0
    )  # not unit
    np.testing.assert_allclose(
        misalignment_angle_deg(normals), np.degrees(angles), rtol=1e-12, atol=1e-12
    )
    assert np.isnan(misalignment_angle_deg(np.zeros((1, 3)))[0])


def test_hold_and_log_time_mapping() -> None:
    t_ref = np.array([0.0, 1.0, 2.0])
    v_ref = np.array([10.0, 20.0, 30.0])
    np.testing.assert_array_equal(
        mx.hold_at(t_ref, v_ref, np.array([-0.5, 0.0, 0.99, 1.0, 5.0])),
        [np.nan, 10.0, 10.0, 20.0, 30.0],
    )
    sim = mx.log_to_sim_time(np.array([105, 250, 50]), np.array([200, 100]), np.array([2.0, 1.0]))
    np.testing.assert_array_equal(sim, [1.0, 2.0, np.nan])


def test_path_displacement_rotates_into_the_tool_frame() -> None:
    # tool rotated +90 deg about base z: moving along base +y is moving along tool +x
    q = np.tile([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)], (3, 1))
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.03, 0.0]])
    np.testing.assert_allclose(
        mx.path_displacement_in_tool_frame(p, q)[-1], [0.03, 0.0, 0.0], atol=1e-15
    )


def test_phases_from_timeline_carry_over_and_validation() -> None:
    runner = {
        'duration': 9,
        'timeline': [
            {'t': 0, 'force': 10, 'velocity': [0, 0], 'phase': 'a'},
            {'t': 4, 'velocity': [0.01, 0]},
        ],
    }
    phases = mx.phases_from_timeline(runner, data_end=20.0)
    assert [(p.name, p.start, p.end, p.velocity, p.force) for p in phases] == [
        ('a', 0.0, 4.0, (0.0, 0.0), 10.0),
        ('phase1', 4.0, 9.0, (0.01, 0.0), 10.0),
    ]
    assert phases[1].moving and not phases[0].moving
    with pytest.raises(ValueError, match=r'runner.timeline\[0\].velocity'):
        mx.phases_from_timeline({'timeline': [{'t': 0, 'velocity': [1, 2, 3]}]}, 1.0)
    with pytest.raises(ValueError, match='runner.timeline'):
        mx.phases_from_timeline({'timeline': []}, 1.0)


def test_phases_inferred_from_velocity_ignore_blips() -> None:
    t = np.arange(0, 10, 0.01)
    v = np.zeros((t.size, 2))
    v[(t >= 3) & (t < 6), 1] = 0.015
    v[(t >= 4.5) & (t < 4.52), 1] = 0.0  # a 20 ms blip (e.g. a deadman) is not a phase
    phases = mx.phases_from_velocity(t, v)
    assert [round(p.start, 6) for p in phases] == [0.0, 3.0, 6.0]
    assert phases[1].velocity == (0.0, 0.015)


def test_claims_pass_only_within_the_papers_bound() -> None:
    claim = next(
        c for c in claims.CLAIMS if c.scenario == 'plane_friction' and c.figure == 'Fig. 12'
    )
    assert claim.paper_value == 0.2 and claim.unit == 'cm'
    assert claims.evaluate(
        claim, {'after_alignment': {'position_error': {'max_abs': 0.0019}}}
    ) == (pytest.approx(0.19), True)
    assert (
        claims.evaluate(claim, {'after_alignment': {'position_error': {'max_abs': 0.0021}}})[1]
        is False
    )
    assert claims.evaluate(claim, {'after_alignment': None}) == (None, None)
    conv = next(c for c in claims.CLAIMS if c.relation == '->0' and c.figure == 'Fig. 13')
    assert claims.evaluate(conv, {'phases': [{'misalignment_deg': {'steady': 1.5}}]})[1] is False
    assert (
        claims.evaluate(conv, {'phases': [{}, {'misalignment_deg': {'steady': 0.5}}]})[1] is True
    )
    assert claims.paper_scenario('plane_frictionless') == 'plane_frictionless'
    assert claims.paper_scenario('plane_friction_short') == 'plane_friction'
    assert claims.paper_scenario('planet') is None
    for name in claims.SCENARIOS:
        assert claims.claims_for(name), name


# ----------------------------------------------------------------------------- the judge


def test_ramped_force_reference_is_the_papers_first_order_ramp_of_the_command() -> None:
    t = np.array([0.0, 1.0, 5.0, 10.0])
    np.testing.assert_allclose(
        mx.ramped_force_reference(t, [0.0], [10.0], 0.0, 0.2),
        10.0 * (1.0 - np.exp(-0.2 * t)),
        rtol=0,
        atol=1e-12,
    )  # Sec. VI: 10 (1 - e^-0.2t) N
    # a new command mid-ramp: the ramp continues from where it was, towards the new command
    f5 = 10.0 * (1.0 - np.exp(-1.0))
    got = mx.ramped_force_reference(np.array([4.0, 5.0, 7.0]), [0.0, 5.0], [10.0, 4.0], 0.0, 0.2)
    np.testing.assert_allclose(
        got, [10.0 * (1.0 - np.exp(-0.8)), f5, 4.0 + (f5 - 4.0) * np.exp(-0.4)], atol=1e-12
    )
    # nothing before engage; the ramp starts from 0 at engage, whatever was commanded before
    got = mx.ramped_force_reference(np.array([-1.0, 1.0, 2.0, 3.0]), [0.0], [10.0], 2.0, 2.0)
    np.testing.assert_allclose(got, [0.0, 0.0, 0.0, 10.0 * (1.0 - np.exp(-2.0))], atol=1e-12)
    # no command yet at engage: 0 until the first one
    got = mx.ramped_force_reference(np.array([0.0, 3.0, 4.0]), [3.0], [6.0], 0.0, 1.0)
    np.testing.assert_allclose(got, [0.0, 0.0, 6.0 * (1.0 - np.exp(-1.0))], atol=1e-12)


def _tilted_contact(theta: float, force: float, tool) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the frictionless wrench of the tool's sphere on a tilted surface.

    The sphere's centre is r_off behind the sensor, radius r_R; the surface's inward normal is
    tilted by ``theta`` from tool z, about tool x.
    """
    n = np.array([0.0, np.sin(theta), np.cos(theta)])
    r = np.array([0.0, 0.0, -tool.r_off]) + tool.r_R * n  # contact point, sensor frame
    f = -force * n
    return f[None], np.cross(r, f)[None]


def test_quaternion_error_norm_of_ground_truth_wrenches() -> None:
    from phri_controller.description.robot import ToolGeometry

    tool = ToolGeometry()
    r_m, tip = tool.lever_bound, tool.tip_offset
    for deg in (0.0, 0.5, 1.0, 3.0, 10.0):
        th = np.radians(deg)
        f, tau = _tilted_contact(th, 10.0, tool)
        # q' (eq. 69) and q_d (eq. 70) turn about opposite axes by asin(r_off sin th / r_m) and
        # asin(tip sin th / r_m): e turns by their sum
        expected = np.sin(
            0.5 * (np.arcsin(tool.r_off * np.sin(th) / r_m) + np.arcsin(tip * np.sin(th) / r_m))
        )
        assert mx.quaternion_error_norm(f, tau, tip, r_m, 0.5)[0] == pytest.approx(
            expected, rel=1e-9, abs=1e-15
        )
    # aligned, pressing through the tip, with friction: q' = q_d, so e = 0 although q' is not the
    # identity
    f = np.array([[1.5, -0.7, -10.0]])
    tau = np.cross(np.array([0.0, 0.0, tip]), f[0])[None]
    assert mx.quaternion_error_norm(f, tau, tip, r_m, 0.5)[0] == pytest.approx(0.0, abs=1e-15)
    assert (
        mx.quaternion_error_norm(f, tau, tip + 0.01, r_m, 0.5)[0] > 1e-3
    )  # another tool: not aligned
    # no contact: the law's identity
    f, tau = _tilted_contact(np.radians(10.0), 0.4, tool)
    assert mx.quaternion_error_norm(f, tau, tip, r_m, 0.5)[0] == 0.0


def test_tilting_torque_error_of_ground_truth_wrenches() -> None:
    from phri_controller.description.robot import ToolGeometry

    tool = ToolGeometry()
    th = np.radians(2.0)
    f, tau = _tilted_contact(th, 10.0, tool)
    # tau - r_d x f = F r_R (z x n): the whole sphere radius is the lever of a tilt
    assert mx.tilting_torque_error(f, tau, tool.tip_offset)[0] == pytest.approx(
        10.0 * tool.r_R * np.sin(th), rel=1e-12
    )
    f = np.array([[1.5, -0.7, -10.0]])  # aligned, with friction: the desired torque exactly
    tau = np.cross(np.array([0.0, 0.0, tool.tip_offset]), f[0])[None]
    assert mx.tilting_torque_error(f, tau, tool.tip_offset)[0] == pytest.approx(0.0, abs=1e-15)


def _bag_of(
    record: dict[str, str], wrenches: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
):
    """
    Return a decoded bag (no file) with a run record and wrench topics.

    Wrench topics as {topic: (stamp, force, torque)}.
    """
    from pathlib import Path

    series = {
        topic: {'stamp': t, 'force': f, 'torque': tau, 'log_ns': (t * 1e9).astype(np.int64)}
        for topic, (t, f, tau) in wrenches.items()
    }
    return decode.Bag(
        path=Path('synthetic'),
        files=[],
        series=series,
        counts={k: len(v[0]) for k, v in wrenches.items()},
        schemas={},
        metadata={decode.RUN_METADATA: record},
        problems=[],
    )


def test_report_judges_the_force_against_the_users_command_not_the_controllers_target() -> None:
    """
    The report sees a 10 % lower target that the controller tracks perfectly.

    A controller that lowered its own target (10 % below the command, e.g. a draining energy tank)
    and tracked that exactly looks perfect to itself; the report must see the 10 %.
    """
    import json

    from phri_controller.description import topics
    from phri_controller.description.robot import ToolGeometry
    from phri_controller.description.timeline import run_announcement, Timeline

    runner = {
        'duration': 6.0,
        'engage_at': 0.0,
        'timeline': [
            {'t': 0.0, 'phase': 'align', 'force': 10.0, 'velocity': [0.0, 0.0]},
            {'t': 3.0, 'phase': 'hold', 'velocity': [0.0, 0.0]},
        ],
    }
    tool = ToolGeometry(
        r_off=0.04, r_R=0.1
    )  # not the default tool: the report must use the recorded one
    run = json.loads(
        run_announcement(
            'unknown_scenario', Timeline.from_dict(runner), 0.0, force_ramp_rate=2.0, tool=tool
        )
    )
    record = {
        'scenario': run['scenario'],
        'timeline': json.dumps(run['timeline']),
        'force_ramp_rate': str(run['force_ramp_rate']),
        'tool': json.dumps(run['tool']),
    }
    t = np.arange(0.0, 6.0, 0.01)
    f_user = 10.0 * (1.0 - np.exp(-2.0 * t))
    press = 0.9 * f_user
    force = np.stack(
        [np.full(t.size, 1.5), np.full(t.size, -0.7), -press], axis=1
    )  # with friction
    torque = np.cross(
        np.array([0.0, 0.0, tool.tip_offset]), force
    )  # aligned: pressing through the tip
    zero = np.zeros((t.size, 3))
    reference = np.stack([np.zeros(t.size), np.zeros(t.size), -press], axis=1)
    bag = _bag_of(
        record,
        {
            topics.CONTACT_WRENCH: (t, force, torque),
            topics.WRENCH_FILTERED: (t, force, torque),
            topics.WRENCH_REFERENCE: (t, reference, zero),
        },
    )
    phases = mx.phases_from_timeline(runner, 6.0)
    s = signals.derive_signals(bag, 0.0, phases, judge.Thresholds())
    assert s.notes == []  # everything the judge needs came from the record
    np.testing.assert_allclose(s.get('force_error_truth')[1], -0.1 * f_user, atol=1e-12)
    np.testing.assert_allclose(s.get('force_desired')[1], f_user, atol=1e-12)
    np.testing.assert_allclose(
        s.get('force_error_controller')[1], 0.0, atol=1e-12
    )  # its own view: perfect
    # aligned with the recorded tool: no quaternion error, no tilting-torque error (the default
    # tool's tip offset would see both)
    assert np.max(s.get('quaternion_error_truth')[1]) < 1e-12
    assert np.max(s.get('torque_error_xy_truth')[1]) < 1e-12

    # an older record without the ramp rate and tool: still judged, with the defaults, noted
    old = _bag_of(
        {'scenario': 'unknown_scenario', 'timeline': record['timeline']},
        {topics.CONTACT_WRENCH: (t, force, torque)},
    )
    s = signals.derive_signals(old, 0.0, phases, judge.Thresholds())
    assert any('force ramp rate' in n for n in s.notes) and any(
        'tool geometry' in n for n in s.notes
    )
    np.testing.assert_allclose(
        s.get('force_desired')[1], 10.0 * (1.0 - np.exp(-0.2 * t)), atol=1e-12
    )
    assert (
        np.max(s.get('quaternion_error_truth')[1]) > 1e-3
    )  # the default tool: not the one that pressed


def test_older_bags_take_the_judge_from_the_installed_scenario() -> None:
    from phri_controller.description import topics

    t = np.arange(0.0, 1.0, 0.1)
    wrench = np.zeros((t.size, 3))
    bag = _bag_of(
        {'scenario': 'plane_friction', 'timeline': '{"timeline": [{"t": 0, "force": 10}]}'},
        {topics.CONTACT_WRENCH: (t, wrench, wrench)},
    )
    settings = run_info.judge_settings(bag)
    assert (
        settings.force_ramp_rate == 2.0 and settings.tool.r_R == 0.08
    )  # config/scenarios/plane_friction.yaml
    assert settings.notes == (
        'the run record lacks force_ramp_rate and tool: taken from the installed scenario '
        "file 'plane_friction' and robot 'baxter'",
    )
