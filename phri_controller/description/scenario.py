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
Scenario files: one YAML per scenario in ``config/scenarios``, a section per reader.

Sections: ``sim_bridge`` (the simulated world), ``phri_controller`` (law variant, model
errors, gain overrides) and ``runner`` (the command timeline). A scenario names no robot: it
runs with any robot profile (``-p robot:=NAME``), whose own defaults for the
``sim_bridge`` and ``phri_controller`` sections lie under the scenario's values
(:func:`merged`); its start posture is one of the profile's (``start_joints: down``) or a
position for every joint. Pure Python, no ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from phri_controller.description.files import config_dir
from phri_controller.description.robot import RobotProfile
import yaml

SECTIONS = ('name', 'description', 'sim_bridge', 'phri_controller', 'runner')


def scenario_names() -> list[str]:
    return sorted(p.stem for p in (config_dir() / 'scenarios').glob('*.yaml'))


def scenario_path(name_or_path: str) -> Path:
    """
    Return the scenario file of a name or path.

    ``name_or_path`` is a scenario name (file in config/scenarios) or a path to a YAML file.
    """
    candidate = Path(name_or_path)
    if candidate.suffix in ('.yaml', '.yml') and candidate.is_file():
        return candidate
    path = config_dir() / 'scenarios' / f'{name_or_path}.yaml'
    if not path.is_file():
        raise ValueError(
            f'unknown scenario {name_or_path!r}: not a file, and not one of {scenario_names()}'
        )
    return path


def scenario_problem(name_or_path: str) -> str | None:
    """Return why ``name_or_path`` names no scenario file, or None when it names one."""
    try:
        scenario_path(name_or_path)
    except ValueError as err:
        return str(err)
    return None


def optional_scenario_problem(name_or_path: str) -> str | None:
    """Return :func:`scenario_problem`, except that '' (no scenario) is fine."""
    return scenario_problem(name_or_path) if name_or_path else None


def load_scenario(name_or_path: str) -> dict[str, Any]:
    """Return the scenario as a dict with every section present (missing ones are empty dicts)."""
    path = scenario_path(name_or_path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f'scenario {path}: top level must be a mapping')
    unknown = set(data) - set(SECTIONS)
    if unknown:
        raise ValueError(
            f'scenario {path}: unknown section(s) {sorted(unknown)}; allowed: {list(SECTIONS)}'
        )
    data.setdefault('name', path.stem)
    for section in ('sim_bridge', 'phri_controller', 'runner'):
        data[section] = data.get(section) or {}
    return data


def merged(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Return ``base`` with ``override`` laid over it, mapping by mapping (override wins)."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merged(out[key], value)
        else:
            out[key] = value
    return out


def sim_section(scenario: Mapping[str, Any], robot: RobotProfile) -> dict[str, Any]:
    """Return a scenario's ``sim_bridge`` section over the robot profile's defaults."""
    return merged(robot.sim, scenario.get('sim_bridge') or {})


def controller_section(scenario: Mapping[str, Any] | None, robot: RobotProfile) -> dict[str, Any]:
    """Return a scenario's ``phri_controller`` section over the robot profile's defaults."""
    return merged(robot.controller, (scenario or {}).get('phri_controller') or {})
