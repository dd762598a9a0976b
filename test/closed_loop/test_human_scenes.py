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
The human scenes (example-robot-data's human body) closed loop with a 6- and a 7-joint arm.

Headless, deterministic, lockstep, 14 s of each 24 s timeline: the alignment, the first slide
and half the second (the rest retraces the path). Judged from ground truth against the user's
command (judged_run.py). The paper has no numbers for these scenes: the bounds are this
package's targets for assistive wiping (5 N, 1.5-2 cm/s), set above what the runs measure
(printed with pytest -s; the full runs' numbers are in docs/studies.md).
"""

from judged_run import judge_run
import numpy as np
import pytest

DURATION = 14.0
# scenario: (max |force error| N, max misalignment deg, max tracking error m) while sliding
TARGETS = {
    'human_forearm': (0.3, 4.0, 0.002),  # along the forearm at 2 cm/s
    'human_back': (0.8, 12.0, 0.002),  # across the back's curve at 1.5 cm/s: the tool lags it
}


@pytest.mark.parametrize('robot', ['panda', 'jaco2'])
@pytest.mark.parametrize('scenario', sorted(TARGETS))
def test_wipes_a_human_with_the_commanded_force_and_speed(scenario: str, robot: str) -> None:
    run = judge_run(scenario, DURATION, robot)
    moving = run.moving
    force = float(np.max(np.abs(run.force_error[moving])))
    misalignment = run.misalignment_deg[moving]
    tracking = float(np.max(run.position_error[moving]))
    end_of_alignment = run.alignment & (run.t >= run.t[run.alignment][-1] - 0.5)
    print(
        f'\n{scenario} {robot}: while sliding |force error| max {force:.3f} N, misalignment '
        f'max {np.max(misalignment):.2f} mean {np.mean(misalignment):.2f} deg, tracking max '
        f'{tracking * 100:.3f} cm; aligned to '
        f'{np.max(run.misalignment_deg[end_of_alignment]):.2f} deg before sliding'
    )
    assert np.all(np.isfinite(misalignment))  # in contact all along
    f_max, mis_max, track_max = TARGETS[scenario]
    assert force <= f_max
    assert np.max(misalignment) <= mis_max
    assert tracking <= track_max
    assert np.max(run.misalignment_deg[end_of_alignment]) < 3.0
