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

"""controller_node's safe-state hold after deactivate / shutdown (:class:`WindDown`)."""

from __future__ import annotations

from phri_controller.ros.controller_node import WindDown


def test_the_hold_answers_states_for_its_sim_time_then_ends_for_good():
    hold = WindDown(0.5, zero_idle=False)
    answered = [hold.answers(10.0 + 0.001 * k) for k in range(700)]
    assert sum(answered) == 500 and all(answered[:500]) and not any(answered[500:])
    assert hold.done and not hold.answers(10.0)  # over is over, whatever the next stamp


def test_a_stamp_jumping_back_ends_the_hold():
    hold = WindDown(0.5, zero_idle=True)
    assert hold.answers(3.0) and hold.answers(3.1)
    assert not hold.answers(0.0)  # a sim reset: the hold's clock is gone, so it ends
    assert hold.done
