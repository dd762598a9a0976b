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

Sections: ``tool`` (the physical tool geometry, read by sim and controller alike),
``sim_bridge`` (the simulated world), ``phri_controller`` (law variant, model errors, gain
overrides) and ``runner`` (the command timeline). Pure Python, no ROS.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from phri_controller.description.robot import ToolGeometry
import yaml

PACKAGE = 'phri_controller'
SECTIONS = ('name', 'description', 'tool', 'sim_bridge', 'phri_controller', 'runner')


def config_dir() -> Path:
    """
    Return the package's ``config`` folder.

    The ament share dir when installed by colcon, else the source tree (``pip install -e .``
    installs no data files, and a plain venv has no AMENT_PREFIX_PATH).
    """
    override = os.environ.get('PHRI_CONFIG_DIR')
    if override:
        return Path(override)
    try:
        from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

        try:
            share = Path(get_package_share_directory(PACKAGE)) / 'config'
            if share.is_dir():
                return share
        except (
            PackageNotFoundError,
            ValueError,
            KeyError,
            OSError,
        ):  # OSError: AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    source = Path(__file__).resolve().parents[2] / 'config'
    if source.is_dir():
        return source
    raise FileNotFoundError('phri_controller config folder not found (set PHRI_CONFIG_DIR)')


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
    for section in ('tool', 'sim_bridge', 'phri_controller', 'runner'):
        data[section] = data.get(section) or {}
    return data


def tool_geometry(scenario: dict[str, Any]) -> ToolGeometry:
    """Return the tool of a scenario (defaults of :class:`ToolGeometry` for missing keys)."""
    section = scenario.get('tool') or {}
    allowed = {'r_off', 'r_R', 'mass'}
    unknown = set(section) - allowed
    if unknown:
        raise ValueError(f'tool: unknown key(s) {sorted(unknown)}; allowed: {sorted(allowed)}')
    return ToolGeometry(**{k: float(v) for k, v in section.items()})
