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
The paper's studies, closed loop on the simulated Baxter (headless, deterministic, lockstep).

Sec. IV-C (frictionless plane) and Sec. V-C (frictional plane with joint friction, F/T noise
and model errors), with Table I's gains and the paper's timeline: 0-5 s align, 5-20 s +1.5
cm/s along tool y, 20-35 s -1.5 cm/s, 35-40 s stop. Judged from ground truth against the
user's command (judged_run.py); bounds are the paper's claims; the numbers we reach are
printed (pytest -s) and tabulated in docs/studies.md.
"""

from judged_run import judge_run
import numpy as np
import pytest

ROBOTS = ('baxter', 'panda', 'jaco2')  # the paper's arm, a 7-joint and a 6-joint assistive one


@pytest.mark.slow
def test_sec_iv_c_frictionless_plane_force_alignment_and_lever_converge():
    run = judge_run('plane_frictionless')
    after, mis = run.after_alignment, run.misalignment_deg
    at_rest = run.last(1.0)  # the last second of the stop phase
    print(
        '\nplane_frictionless after 5 s: |force error| max '
        f'{np.abs(run.force_error[after]).max():.2e} N '
        f'(last 1 s: {np.abs(run.force_error[at_rest]).max():.2e} N), misalignment max '
        f'{np.nanmax(mis[after]):.2e} deg, '
        f'lever max {np.nanmax(run.lever[after]) * 1e3:.2e} mm, '
        f'position error max {run.position_error[after].max() * 100:.4f} cm; wall '
        f'{run.wall_seconds:.1f} s'
    )
    assert run.start_misalignment > 10.0  # it did start misaligned
    assert np.all(np.isfinite(mis[after]))  # contact held the whole time
    # converge towards zero after the alignment phase, and stay there while sliding
    assert np.abs(run.force_error[after]).max() < 0.05
    assert np.nanmax(mis[after]) < 0.1
    assert np.nanmax(run.lever[after]) < 1e-4
    assert run.position_error[after].max() < 0.002  # steps of +/-1.5 cm/s (Fig. 6)
    # Fig. 4, "regulated to zero": once the slide stops, the tool rests and presses the commanded
    # 10 N
    assert np.abs(run.force_error[at_rest]).max() < 1e-3
    assert np.abs(run.v_e[at_rest, :2]).max() < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize('robot', ROBOTS)
def test_sec_v_c_frictional_plane_meets_the_papers_bounds(robot: str):
    run = judge_run('plane_friction', robot=robot)
    after, mis = run.after_alignment, run.misalignment_deg
    print(
        f'\nplane_friction ({robot}) after 5 s: |force error| max '
        f'{np.abs(run.force_error[after]).max():.4f} N, '
        f'|e| max {run.quaternion_error[after].max():.4f} (ground truth), '
        f'tangential position error max {run.position_error[after].max() * 100:.4f} cm, '
        f'misalignment max {np.nanmax(mis[after]):.3f} deg; wall {run.wall_seconds:.1f} s'
    )
    assert run.start_misalignment > 10.0
    assert np.abs(run.force_error[after]).max() < 0.5  # Fig. 10: within 0.5 N
    assert run.quaternion_error[after].max() < 0.01  # Fig. 11: quaternion error within 0.01
    assert run.position_error[after].max() < 0.002  # Fig. 12: tracking error within 0.2 cm
    assert np.nanmax(mis[after]) < 1.0  # Fig. 13: the misalignment angle converges to ~0
    # the slide really happened: the tool moved the commanded 22.5 cm out along tool y and back
    v = run.v_e[:, 1]
    assert np.mean(v[(run.t > 6) & (run.t < 19)]) == pytest.approx(0.015, abs=5e-4)
    assert np.mean(v[(run.t > 21) & (run.t < 34)]) == pytest.approx(-0.015, abs=5e-4)
