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

"""Where the package finds its robots: example-robot-data from ROS first, else from pip."""

from __future__ import annotations

from pathlib import Path

from phri_controller.description.files import example_robot_data_dir
import pytest


def fake_ament_prefix(prefix: Path, with_robots: bool) -> Path:
    """Lay out an install prefix holding example-robot-data as colcon/apt would."""
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'example-robot-data').write_text('')
    share = prefix / 'share' / 'example-robot-data'
    (share / 'robots' if with_robots else share).mkdir(parents=True)
    return share


def test_the_ros_package_found_through_the_ament_index_wins(tmp_path, monkeypatch):
    share = fake_ament_prefix(tmp_path, with_robots=True)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert example_robot_data_dir() == share


def test_without_the_ros_package_the_pip_distribution_is_used(tmp_path, monkeypatch):
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    pip_share = example_robot_data_dir()
    assert (pip_share / 'robots').is_dir() and 'cmeel.prefix' in pip_share.parts
    fake_ament_prefix(tmp_path, with_robots=False)  # a ROS package without its robots
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    assert example_robot_data_dir() == pip_share


def test_with_neither_the_error_says_how_to_install_it(tmp_path, monkeypatch):
    import importlib.metadata

    def missing(name: str) -> None:
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    monkeypatch.setattr(importlib.metadata, 'distribution', missing)
    with pytest.raises(FileNotFoundError, match='rosdep install, or pip install'):
        example_robot_data_dir()
