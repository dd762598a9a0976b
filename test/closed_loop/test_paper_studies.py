"""The paper's studies, closed loop on the simulated Baxter (headless, deterministic, lockstep).

Sec. IV-C (frictionless plane) and Sec. V-C (frictional plane with joint friction, F/T noise
and model errors), with Table I's gains and the paper's timeline: 0-5 s align, 5-20 s +1.5
cm/s along tool y, 20-35 s -1.5 cm/s, 35-40 s stop. Bounds are the paper's claims; the
numbers we reach are printed (pytest -s) and tabulated in the README.
"""

import numpy as np
import pytest

from phri_controller.control import law
from phri_controller.apps.headless import run_scenario
from phri_controller.description.scenario import load_scenario
from phri_controller.description.timeline import Timeline

ALIGN_END = 5.0


def _after(scenario: str):
    result = run_scenario(scenario, sample_every=1)
    a = result.trace.arrays()
    after = a["t"] >= ALIGN_END
    wrench = a["contact_wrench"]
    force_error = -wrench[:, 2] - a["desired_force"]  # pressing force minus desired (ramped) force
    lever = np.array([law.equivalent_lever(w, 1.0) for w in wrench])
    # the paper's position tracking: integral of the *commanded* velocity (the timeline's steps,
    # not the controller's rate-limited reference) minus integral of the tool's, from t = 0
    timeline = Timeline.from_dict(load_scenario(scenario)["runner"])
    commanded = np.array([timeline.at(t).velocity for t in a["t"]])
    dt = a["t"][1] - a["t"][0]
    position_error = (np.cumsum(a["v_e"][:, :2] - commanded, axis=0) * dt)[after]
    return a, after, force_error, lever, position_error


@pytest.mark.slow
def test_sec_iv_c_frictionless_plane_force_alignment_and_lever_converge():
    a, after, force_error, lever, position_error = _after("plane_frictionless")
    t, mis = a["t"], a["misalignment_deg"]
    print(f"\nplane_frictionless after 5 s: |force error| max {np.abs(force_error[after]).max():.4f} N, "
          f"misalignment max {np.nanmax(mis[after]):.4f} deg, lever max {lever[after].max() * 1e3:.4f} mm, "
          f"position error max {np.abs(position_error).max() * 100:.4f} cm")
    assert mis[0] > 10.0  # it did start misaligned
    assert np.all(np.isfinite(mis[after]))  # contact held the whole time
    # converge towards zero after the alignment phase, and stay there while sliding
    assert np.abs(force_error[after]).max() < 0.05
    assert np.nanmax(mis[after]) < 0.1
    assert lever[after].max() < 1e-4
    assert np.abs(position_error).max() < 0.002  # steps of +/-1.5 cm/s (Fig. 6)
    late = t >= 30.0
    assert np.abs(force_error[late]).max() <= np.abs(force_error[after]).max()


@pytest.mark.slow
def test_sec_v_c_frictional_plane_meets_the_papers_bounds():
    a, after, force_error, lever, position_error = _after("plane_friction")
    e_norm, mis = a["quaternion_error"], a["misalignment_deg"]
    print(f"\nplane_friction after 5 s: |force error| max {np.abs(force_error[after]).max():.3f} N, "
          f"|e| max {e_norm[after].max():.4f}, tangential position error max {np.abs(position_error).max() * 100:.3f} cm, "
          f"misalignment max {np.nanmax(mis[after]):.3f} deg")
    assert mis[0] > 10.0
    assert np.abs(force_error[after]).max() < 0.5  # Fig. 10: within 0.5 N
    assert e_norm[after].max() < 0.01  # Fig. 11: quaternion error within 0.01
    assert np.abs(position_error).max() < 0.002  # Fig. 12: tracking error within 0.2 cm
    assert np.nanmax(mis[after]) < 1.0  # Fig. 13: the misalignment angle converges to ~0
    # the slide really happened: the tool moved the commanded 22.5 cm out along tool y
    v = a["v_e"][:, 1]
    assert np.mean(v[(a["t"] > 6) & (a["t"] < 19)]) == pytest.approx(0.015, abs=5e-4)
    assert np.mean(v[(a["t"] > 21) & (a["t"] < 34)]) == pytest.approx(-0.015, abs=5e-4)
