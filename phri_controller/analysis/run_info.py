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
A recorded run's description: scenario, timeline, sim-time origin and what to judge it with.

Read from the ``phri_run`` record of the bag (:mod:`phri_controller.analysis.decode`), with the
installed scenario files and the controller's defaults as fallbacks for older records.
"""

from __future__ import annotations

import json
import math
from typing import Any

from phri_controller.analysis.decode import Bag, RUN_METADATA
from phri_controller.analysis.judge import JudgeSettings
from phri_controller.description import topics
from phri_controller.description.robot import DEFAULT_ROBOT, load_robot, ToolGeometry


def run_description(bag: Bag) -> tuple[str | None, dict[str, Any] | None, list[str]]:
    """Scenario name and runner section from the ``phri_run`` metadata record (None if absent)."""
    notes: list[str] = []
    record = bag.metadata.get(RUN_METADATA)
    if record is None:
        return (
            None,
            None,
            [
                f"no '{RUN_METADATA}' metadata record: phases inferred from "
                f'{topics.TWIST_REFERENCE}'
            ],
        )
    scenario: Any = record.get('scenario')
    if isinstance(scenario, str) and scenario.strip().startswith('{'):
        try:
            scenario = json.loads(scenario).get('name')
        except (ValueError, AttributeError):
            notes.append("metadata 'scenario' is not valid JSON")
            scenario = None
    runner = None
    if 'timeline' in record:
        try:
            runner = json.loads(record['timeline'])
            if isinstance(runner, list):
                runner = {'timeline': runner}
            if not isinstance(runner, dict):
                raise ValueError('not a mapping')
        except ValueError as exc:
            notes.append(f"metadata 'timeline' unusable ({exc}): phases inferred instead")
            runner = None
    if runner is not None and 't0' in record:
        runner = dict(runner, t0=record['t0'])
    return (str(scenario) if scenario else None), runner, notes


def timeline_origin(bag: Bag, runner: dict[str, Any] | None) -> float:
    """
    Return the sim time (s) of the timeline's t = 0.

    It is the ``t0`` metadata key if the runner wrote one; else 0 (sim time starts at 0 with the
    sim) when the bag's earliest header stamp is a sim time (< 1e6 s); else (wall-clock stamps) the
    earliest stamp.
    """
    if runner is not None and runner.get('t0') is not None:
        return float(runner['t0'])
    stamps = [s['stamp'][0] for s in bag.series.values() if 'stamp' in s and len(s['stamp'])]
    earliest = min(stamps) if stamps else 0.0
    return 0.0 if earliest < 1e6 else float(earliest)


def _positive_number(value: Any) -> float | None:
    try:
        out = float(value)
    except (TypeError, ValueError):
        return None
    return out if math.isfinite(out) and out > 0.0 else None


def _tool_from_record(value: Any) -> ToolGeometry | None:
    """Return a run record's ``tool`` entry: a mapping (or its JSON) of ToolGeometry's fields."""
    try:
        fields = json.loads(value) if isinstance(value, str) else value
        return ToolGeometry(**{k: float(v) for k, v in fields.items()})
    except (TypeError, ValueError, AttributeError):
        return None


def _installed_scenario(name: str | None) -> dict[str, Any] | None:
    from phri_controller.description.scenario import load_scenario

    try:
        return load_scenario(name) if name else None
    except (ValueError, OSError):
        return None


def judge_settings(bag: Bag) -> JudgeSettings:
    """
    Return the judge of a bag.

    ``force_ramp_rate`` and ``tool`` come from its run record (``/phri/run``,
    :func:`~phri_controller.description.timeline.run_announcement`), ``engage_at`` from its
    timeline.

    A bag from before these keys existed takes them from the installed scenario file of the same
    name, else the controller's defaults (the paper's Sec. VI ramp, 0.2/s, and the default tool);
    each fallback is noted.
    """
    from phri_controller.control.params import ControllerParams
    from phri_controller.description.scenario import controller_section

    scenario, runner, _ = run_description(bag)
    record = bag.metadata.get(RUN_METADATA) or {}
    try:
        engage_at = float((runner or {}).get('engage_at', 0.0))
    except (TypeError, ValueError):
        engage_at = 0.0
    rate = _positive_number(record.get('force_ramp_rate'))
    tool = _tool_from_record(record.get('tool'))
    approach = _positive_number(record.get('approach_force'))
    notes: list[str] = []
    if rate is None or tool is None:
        missing = ' and '.join(
            k for k, v in (('force_ramp_rate', rate), ('tool', tool)) if v is None
        )
        sc = _installed_scenario(scenario)
        if sc is not None:
            try:
                profile = load_robot(record.get('robot') or DEFAULT_ROBOT)
                rate = (
                    rate
                    if rate is not None
                    else ControllerParams.from_dict(
                        controller_section(sc, profile)
                    ).force_ramp_rate
                )
                tool = tool if tool is not None else profile.tool
                notes.append(
                    f'the run record lacks {missing}: taken from '
                    f'the installed scenario file {scenario!r} and robot {profile.name!r}'
                )
            except (ValueError, OSError) as exc:
                notes.append(
                    f'the run record lacks {missing}, and '
                    f'scenario {scenario!r} is unusable ({exc})'
                )
        if rate is None:
            rate = ControllerParams().force_ramp_rate
            notes.append(
                f"no force ramp rate known: the controller's default {rate:g}/s is assumed"
            )
        if tool is None:
            tool = ToolGeometry()
            notes.append(
                f'no tool geometry known: the default one (r_off {tool.r_off:g} m, r_R '
                f'{tool.r_R:g} m) is assumed'
            )
    return JudgeSettings(rate, engage_at, tool, tuple(notes), approach)
