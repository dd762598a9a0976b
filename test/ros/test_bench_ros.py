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
One short lockstep measurement of ``phri bench``: the demo's nodes over DDS, timed on /clock.

No timing threshold: the real-time factor is what it is on this machine; the test checks that
the played sim time is the one asked for, that the factor is computed from it, and that both
node processes ran (their CPU time was read).
"""

from __future__ import annotations

import math

from phri_controller.apps.bench_ros import lockstep
import pytest

pytestmark = pytest.mark.ros


def test_lockstep_real_time_factor(ros_env: dict[str, str]) -> None:
    run = lockstep('baxter', 'plane_friction', 1.0, recorder=False)
    # the runner plays the timeline until its sim time reaches the duration (1 ms steps)
    assert 1.0 <= run['sim_seconds'] <= 1.1
    assert math.isfinite(run['wall_seconds']) and run['wall_seconds'] > 0
    assert run['rtf'] == pytest.approx(run['sim_seconds'] / run['wall_seconds'], rel=1e-12)
    assert set(run['cpu_share']) == {'controller', 'sim'}
    assert all(share > 0 for share in run['cpu_share'].values())
