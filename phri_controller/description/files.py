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
Where the package's files are: its config folder, example-robot-data's robots, the URDF cache.

Pure Python, no ROS (the ament index is asked when it is importable).
"""

from __future__ import annotations

import importlib.metadata
import os
from pathlib import Path
import tempfile

PACKAGE = 'phri_controller'


def config_dir() -> Path:
    """
    Return the package's ``config`` folder.

    The ament share dir when installed by colcon, else the source tree (``pip install -e .``
    installs no data files, and a plain venv has no AMENT_PREFIX_PATH). The environment
    variable ``PHRI_CONFIG_DIR`` wins.
    """
    override = os.environ.get('PHRI_CONFIG_DIR')
    if override:
        return Path(override)
    share = package_share(PACKAGE)
    if share is not None and (share / 'config').is_dir():
        return share / 'config'
    source = Path(__file__).resolve().parents[2] / 'config'
    if source.is_dir():
        return source
    raise FileNotFoundError('phri_controller config folder not found (set PHRI_CONFIG_DIR)')


def package_share(package: str) -> Path | None:
    """Return a ROS package's share directory from the ament index, or None."""
    try:
        from ament_index_python.packages import (
            get_package_share_directory,
            PackageNotFoundError,
        )
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except (
        PackageNotFoundError,
        ValueError,
        KeyError,
        OSError,
    ):  # OSError: AMENT_PREFIX_PATH unset
        return None


ERD_PACKAGE = 'example-robot-data'  # the ROS package's name and the pip distribution's


def example_robot_data_dir() -> Path:
    """
    Return example-robot-data's share folder (robots/ holds the URDFs and meshes).

    The ROS package (``ros-jazzy-example-robot-data``, found through the ament index) wins; else
    the pip distribution's (cmeel) share folder.
    """
    share = package_share(ERD_PACKAGE)
    if share is not None and (share / 'robots').is_dir():
        return share
    try:
        dist = importlib.metadata.distribution(ERD_PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        raise FileNotFoundError(
            'example-robot-data is not installed (rosdep install, or pip install '
            'example-robot-data)'
        )
    path = Path(str(dist.locate_file('cmeel.prefix/share/example-robot-data')))
    if not (path / 'robots').is_dir():
        raise FileNotFoundError(f'example-robot-data has no robots/ folder under {path}')
    return path


def cache_dir() -> Path:
    """Return the folder for generated files (URDFs, meshes); ``PHRI_CACHE_DIR`` wins."""
    folder = Path(
        os.environ.get('PHRI_CACHE_DIR', Path(tempfile.gettempdir()) / 'phri_controller')
    )
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def write_cached(name: str, text: str) -> Path:
    """Write ``text`` to the cache under ``name`` (atomically, once) and return the path."""
    path = cache_dir() / name
    if not path.exists():
        tmp = path.with_suffix(f'.{os.getpid()}.tmp')
        tmp.write_text(text)
        tmp.replace(path)
    return path
