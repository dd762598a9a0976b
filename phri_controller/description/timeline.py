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
A scenario's command timeline (its ``runner`` section): what a user would command, when.

```yaml
runner:
  duration: 40.0          # s of sim time
  engage_at: 0.0          # s; contact control starts here (the arm is held passively before)
  zero_ft_at: null        # s or null: take the sensor bias (out of contact!) before engaging
  timeline:               # each entry holds from its t until the next entry's t
    - {t: 0.0,  phase: align,  force: 10.0, velocity: [0.0, 0.0]}
    - {t: 5.0,  phase: slide+, velocity: [0.0, 0.015]}
```
An entry that omits ``force`` or ``velocity`` keeps the previous value. Pure Python, no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from typing import Any, Mapping

from phri_controller.description.robot import ToolGeometry


@dataclass(frozen=True)
class Segment:
    t: float
    phase: str
    force: float
    velocity: tuple[float, float]


@dataclass(frozen=True)
class Timeline:
    duration: float
    engage_at: float
    zero_ft_at: float | None
    segments: tuple[Segment, ...]

    @classmethod
    def from_dict(cls, runner: Mapping[str, Any]) -> 'Timeline':
        allowed = {'duration', 'engage_at', 'zero_ft_at', 'timeline'}
        unknown = set(runner) - allowed
        if unknown:
            raise ValueError(
                f'runner: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}'
            )
        duration = _finite('runner.duration', runner.get('duration', 10.0))
        if duration <= 0:
            raise ValueError(f'runner.duration: must be > 0, got {duration}')
        engage_at = _finite('runner.engage_at', runner.get('engage_at', 0.0))
        zero_ft_at = runner.get('zero_ft_at')
        if zero_ft_at is not None:
            zero_ft_at = _finite('runner.zero_ft_at', zero_ft_at)
            if zero_ft_at >= engage_at:
                raise ValueError(
                    'runner.zero_ft_at: must be before engage_at (zero the sensor out of contact)'
                )
        entries = runner.get('timeline') or [
            {'t': 0.0, 'phase': 'hold', 'force': 0.0, 'velocity': [0.0, 0.0]}
        ]
        segments: list[Segment] = []
        force, velocity = 0.0, (0.0, 0.0)
        for i, entry in enumerate(entries):
            where = f'runner.timeline[{i}]'
            if not isinstance(entry, Mapping):
                raise ValueError(f'{where}: expected a mapping')
            extra = set(entry) - {'t', 'phase', 'force', 'velocity'}
            if extra:
                raise ValueError(f'{where}: unknown key(s) {sorted(extra)}')
            t = _finite(f'{where}.t', entry.get('t'))
            if segments and t <= segments[-1].t:
                raise ValueError(f'{where}.t: times must increase, got {t} after {segments[-1].t}')
            if 'force' in entry:
                force = _finite(f'{where}.force', entry['force'])
                if force < 0:
                    raise ValueError(f'{where}.force: a pressing force is >= 0, got {force}')
            if 'velocity' in entry:
                v = entry['velocity']
                if not isinstance(v, (list, tuple)) or len(v) != 2:
                    raise ValueError(f'{where}.velocity: expected [vx, vy] in m/s, got {v!r}')
                velocity = (
                    _finite(f'{where}.velocity[0]', v[0]),
                    _finite(f'{where}.velocity[1]', v[1]),
                )
            segments.append(Segment(t, str(entry.get('phase', f'phase{i}')), force, velocity))
        return cls(duration, engage_at, zero_ft_at, tuple(segments))

    def at(self, t: float) -> Segment:
        """Return the segment in force at time ``t`` (the first one before it starts)."""
        current = self.segments[0]
        for segment in self.segments:
            if segment.t <= t:
                current = segment
            else:
                break
        return current

    def phases(self) -> list[tuple[str, float, float]]:
        """(name, start, end) of each segment, the last one ending at ``duration``."""
        ends = [s.t for s in self.segments[1:]] + [self.duration]
        return [(s.phase, s.t, end) for s, end in zip(self.segments, ends)]

    def to_json(self) -> str:
        return json.dumps(
            {
                'duration': self.duration,
                'engage_at': self.engage_at,
                'zero_ft_at': self.zero_ft_at,
                'timeline': [
                    {'t': s.t, 'phase': s.phase, 'force': s.force, 'velocity': list(s.velocity)}
                    for s in self.segments
                ],
            }
        )


VELOCITY_REFRESH = (
    0.1  # s: the desired velocity is re-sent this often, as a user's 10 Hz publisher would
)


@dataclass(frozen=True)
class Command:
    """
    One thing the user sends.

    ``zero_ft``, ``force`` (N), ``velocity`` ((vx, vy), m/s) or ``engage``. ``at``: the
    timeline time a velocity sent ahead of its knot is meant for (its stamp); None: now.
    """

    kind: str
    value: Any = None
    at: float | None = None


class TimelinePlayer:
    """
    What a user sends while a timeline plays, and when.

    The same for ``phri demo`` over ROS and for a headless run.

    Call :meth:`due` with increasing times t (s since the timeline's t = 0): it returns the
    segment in force and the commands due now, in this order: ``zero_ft`` once t reaches
    ``zero_ft_at``; the segment's ``force`` when a segment starts; its ``velocity`` ``lead`` s
    before the segment starts, with ``at`` = the segment's start (a stamped command the
    controller applies at that time: over ROS a message arrives some sim time after it was sent,
    while a lockstep sim keeps stepping), and again every ``refresh`` s from the start (the
    controller's deadman must not stop a slide); ``engage`` once t reaches ``engage_at``.
    ``lead`` = 0 (the headless run, where a command arrives before the next step) sends the
    velocity with the force, at the segment's start.
    """

    def __init__(
        self, timeline: Timeline, refresh: float = VELOCITY_REFRESH, lead: float = 0.0
    ) -> None:
        if not 0.0 <= lead < refresh:
            raise ValueError(f'lead must be in [0, refresh = {refresh:g}) s, got {lead:g}')
        self.timeline = timeline
        self.refresh = refresh
        self.lead = lead
        self.segment: Segment | None = None  # the segment in force (its force was sent)
        self.velocity_segment: Segment | None = None  # the segment whose velocity was sent
        self.last_velocity = -math.inf
        self.zeroed = timeline.zero_ft_at is None
        self.engaged = False

    def due(self, t: float) -> tuple[Segment, list[Command]]:
        timeline = self.timeline
        commands: list[Command] = []
        if not self.zeroed and t >= timeline.zero_ft_at - 1e-9:  # type: ignore[operator]
            self.zeroed = True
            commands.append(Command('zero_ft'))
        current = timeline.at(t)
        if current is not self.segment:
            self.segment = current
            commands.append(Command('force', current.force))
        ahead = timeline.at(t + self.lead) if self.lead > 0.0 else current
        if ahead is not self.velocity_segment:
            self.velocity_segment = ahead
            at = ahead.t if self.lead > 0.0 else None
            commands.append(Command('velocity', ahead.velocity, at))
            self.last_velocity = max(t, ahead.t)
        elif t - self.last_velocity >= self.refresh - 1e-9:
            commands.append(Command('velocity', ahead.velocity))
            self.last_velocity = t
        if not self.engaged and t >= timeline.engage_at - 1e-9:
            self.engaged = True
            commands.append(Command('engage'))
        return current, commands

    def skip(self, t: float) -> Segment:
        """Time passes but nothing is sent (the user's publisher died): the segment in force."""
        self.segment = self.velocity_segment = self.timeline.at(t)
        return self.segment


def run_announcement(
    scenario: str,
    timeline: Timeline,
    time_offset: float,
    *,
    force_ramp_rate: float | None = None,
    tool: ToolGeometry | None = None,
    robot: str | None = None,
    approach_force: float | None = None,
) -> str:
    """
    Return the JSON of ``/phri/run``.

    Which scenario, its timeline, and the sim time of its t = 0; with what a report needs to judge
    the run from the user's side: the controller's ``force_ramp_rate`` (1/s, the paper's ramp on
    the commanded force), the ``tool`` geometry (recorded as ``{r_off, r_R, mass}``), the
    ``robot`` profile's name and the controller's ``approach_force`` (N: where the force ramp
    of a run started in free space begins at contact).

    Each of these is left out when None.
    """
    run: dict[str, Any] = {
        'scenario': scenario,
        'time_offset': time_offset,
        'timeline': json.loads(timeline.to_json()),
    }
    if robot is not None:
        run['robot'] = robot
    if force_ramp_rate is not None:
        run['force_ramp_rate'] = float(force_ramp_rate)
    if tool is not None:
        run['tool'] = tool_record(tool)
    if approach_force is not None:
        run['approach_force'] = float(approach_force)
    return json.dumps(run)


def tool_record(tool: ToolGeometry) -> dict[str, float]:
    """Return the tool as a run records it (``/phri/run``, a bag's ``phri_run`` record)."""
    return {'r_off': float(tool.r_off), 'r_R': float(tool.r_R), 'mass': float(tool.mass)}


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or value is None:
        raise ValueError(f'{name}: expected a number, got {value!r}')
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name}: expected a number, got {value!r}') from None
    if not math.isfinite(out):
        raise ValueError(f'{name}: must be finite, got {value!r}')
    return out
