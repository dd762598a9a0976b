"""Edge cases of the report's metric functions and of the claim evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from phri_controller.analysis import metrics as mx
from phri_controller.analysis import claims as paper_results


def test_time_to_settle_needs_the_rest_of_the_window_below() -> None:
    t = np.arange(10) * 0.1
    x = np.array([5, 1, 1, 3, 1, 1, 1, 1, 1, 1], dtype=float)
    assert mx.time_to_settle(t, x, 2.0) == pytest.approx(0.4)  # the dip at 0.1 s does not count
    assert mx.time_to_settle(t, np.r_[x[:-1], 9.0], 2.0) is None  # above at the end: never settled
    assert mx.time_to_settle(t, np.r_[x[:5], np.nan, x[6:]], 2.0) == pytest.approx(0.6)  # NaN = unknown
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
    normals = np.stack([np.sin(angles), np.zeros_like(angles), -np.cos(angles)], axis=1) * 3.0  # not unit
    np.testing.assert_allclose(mx.misalignment_angle_deg(normals), np.degrees(angles), rtol=1e-12, atol=1e-12)
    assert np.isnan(mx.misalignment_angle_deg(np.zeros((1, 3)))[0])


def test_hold_and_log_time_mapping() -> None:
    t_ref = np.array([0.0, 1.0, 2.0])
    v_ref = np.array([10.0, 20.0, 30.0])
    np.testing.assert_array_equal(mx.hold_at(t_ref, v_ref, np.array([-0.5, 0.0, 0.99, 1.0, 5.0])),
                                  [np.nan, 10.0, 10.0, 20.0, 30.0])
    sim = mx.log_to_sim_time(np.array([105, 250, 50]), np.array([200, 100]), np.array([2.0, 1.0]))
    np.testing.assert_array_equal(sim, [1.0, 2.0, np.nan])


def test_path_displacement_rotates_into_the_tool_frame() -> None:
    # tool rotated +90 deg about base z: moving along base +y is moving along tool +x
    q = np.tile([0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)], (3, 1))
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.03, 0.0]])
    np.testing.assert_allclose(mx.path_displacement_in_tool_frame(p, q)[-1], [0.03, 0.0, 0.0], atol=1e-15)


def test_phases_from_timeline_carry_over_and_validation() -> None:
    runner = {"duration": 9, "timeline": [{"t": 0, "force": 10, "velocity": [0, 0], "phase": "a"},
                                          {"t": 4, "velocity": [0.01, 0]}]}
    phases = mx.phases_from_timeline(runner, data_end=20.0)
    assert [(p.name, p.start, p.end, p.velocity, p.force) for p in phases] == [
        ("a", 0.0, 4.0, (0.0, 0.0), 10.0), ("phase1", 4.0, 9.0, (0.01, 0.0), 10.0)]
    assert phases[1].moving and not phases[0].moving
    with pytest.raises(ValueError, match=r"runner.timeline\[0\].velocity"):
        mx.phases_from_timeline({"timeline": [{"t": 0, "velocity": [1, 2, 3]}]}, 1.0)
    with pytest.raises(ValueError, match="runner.timeline"):
        mx.phases_from_timeline({"timeline": []}, 1.0)


def test_phases_inferred_from_velocity_ignore_blips() -> None:
    t = np.arange(0, 10, 0.01)
    v = np.zeros((t.size, 2))
    v[(t >= 3) & (t < 6), 1] = 0.015
    v[(t >= 4.5) & (t < 4.52), 1] = 0.0  # a 20 ms blip (e.g. a deadman) is not a phase
    phases = mx.phases_from_velocity(t, v)
    assert [round(p.start, 6) for p in phases] == [0.0, 3.0, 6.0]
    assert phases[1].velocity == (0.0, 0.015)


def test_claims_pass_only_within_the_papers_bound() -> None:
    claim = next(c for c in paper_results.CLAIMS if c.scenario == "plane_friction" and c.figure == "Fig. 12")
    assert claim.paper_value == 0.2 and claim.unit == "cm"
    assert paper_results.evaluate(claim, {"after_alignment": {"position_error": {"max_abs": 0.0019}}}) == (
        pytest.approx(0.19), True)
    assert paper_results.evaluate(claim, {"after_alignment": {"position_error": {"max_abs": 0.0021}}})[1] is False
    assert paper_results.evaluate(claim, {"after_alignment": None}) == (None, None)
    conv = next(c for c in paper_results.CLAIMS if c.relation == "->0" and c.figure == "Fig. 13")
    assert paper_results.evaluate(conv, {"phases": [{"misalignment_deg": {"steady": 1.5}}]})[1] is False
    assert paper_results.evaluate(conv, {"phases": [{}, {"misalignment_deg": {"steady": 0.5}}]})[1] is True
    assert paper_results.paper_scenario("plane_frictionless") == "plane_frictionless"
    assert paper_results.paper_scenario("plane_friction_short") == "plane_friction"
    assert paper_results.paper_scenario("planet") is None
    for name in paper_results.SCENARIOS:
        assert paper_results.claims_for(name), name
