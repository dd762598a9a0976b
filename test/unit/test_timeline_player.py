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

"""What the timeline player sends and when: the same for ``phri demo`` and a headless run."""

from __future__ import annotations

from phri_controller.description.timeline import Command, Timeline, TimelinePlayer
import pytest

TIMELINE = Timeline.from_dict(
    {
        'duration': 1.0,
        'timeline': [
            {'t': 0.0, 'phase': 'align', 'force': 10.0, 'velocity': [0.0, 0.0]},
            {'t': 0.5, 'phase': 'slide', 'velocity': [0.0, 0.015]},
        ],
    }
)
DT = 0.001


def play(lead: float) -> list[tuple[int, Command]]:
    """Return (step, command) of every command sent over 1 s at 1 kHz, engage left out."""
    player = TimelinePlayer(TIMELINE, lead=lead)
    return [
        (k, c) for k in range(1000) for c in player.due(k * DT)[1] if c.kind != 'engage'
    ]


def test_without_lead_the_velocity_goes_with_the_force_at_the_knot_and_is_refreshed():
    sent = play(0.0)
    assert [(k, c.kind, c.value, c.at) for k, c in sent if k in (0, 500)] == [
        (0, 'force', 10.0, None),
        (0, 'velocity', (0.0, 0.0), None),
        (500, 'force', 10.0, None),
        (500, 'velocity', (0.0, 0.015), None),
    ]
    refreshes = [k for k, c in sent if c.kind == 'velocity']
    assert refreshes == [0, 100, 200, 300, 400, 500, 600, 700, 800, 900]


def test_with_a_lead_the_velocity_knot_goes_ahead_stamped_for_the_knot():
    sent = play(0.005)
    knot = [(k, c) for k, c in sent if c.kind == 'velocity' and c.value == (0.0, 0.015)]
    first_k, first = knot[0]
    assert first_k == 495 and first.at == 0.5  # 5 ms ahead, meant for t = 0.5 s
    # the force has no stamp: it goes at the knot; the refreshes count from the knot, stamped now
    assert [k for k, c in sent if c.kind == 'force'] == [0, 500]
    assert [(k, c.at) for k, c in knot[1:]] == [(600, None), (700, None), (800, None), (900, None)]
    # nothing sends the new velocity "now" before the knot
    assert all(c.at is not None for k, c in knot if k < 500)


def test_a_lead_must_be_shorter_than_the_refresh():
    with pytest.raises(ValueError, match='lead must be in'):
        TimelinePlayer(TIMELINE, lead=0.1)
