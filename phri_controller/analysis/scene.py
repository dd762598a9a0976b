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
Pictures of a run: the arm on the surface at key moments, rendered from a bag.

The recorded ``/joint_states`` are put back into a :class:`sim_bridge.world.SimWorld` built
from the run's scenario, and PyBullet's software renderer (headless) draws the scene. Pure
Python, no ROS; used by the report.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import sys
from typing import Iterator

import numpy as np
from phri_controller.description.robot import load_robot
from phri_controller.description.scenario import load_scenario


def key_times(phases: list[tuple[str, float, float]], t_end: float) -> list[tuple[str, float]]:
    """(label, time): the start, the end of each phase (just before the next one), the end."""
    out = [('start', 0.0)]
    for name, start, end in phases:
        t = min(end, t_end) - 0.05
        if t > start:
            out.append((f'end of {name}', t))
    return out


def render_frames(
    scenario: str,
    robot: str,
    names: list[str],
    stamps: np.ndarray,
    positions: np.ndarray,
    moments: list[tuple[str, float]],
    out_dir: Path,
    *,
    width: int = 480,
    height: int = 360,
) -> list[tuple[str, float, Path]]:
    """
    Render the joint positions recorded nearest each moment (sim time) to PNG files.

    ``positions`` are in the order of ``names`` (the recorded /joint_states'); the robot
    profile's joints are taken from them by name.
    """
    import matplotlib.image as mpimg
    from sim_bridge.world import world_for

    sc = load_scenario(scenario)
    profile = load_robot(robot)
    missing = [j for j in profile.joints if j not in names]
    if missing:
        raise ValueError(f'the recorded joint states lack joint(s) {missing} of robot {robot!r}')
    columns = [names.index(j) for j in profile.joints]
    frames = []
    with _quiet_stdout():  # PyBullet's C code prints its build time and URDF warnings
        world = world_for(sc, profile)
    with world:
        for k, (label, t) in enumerate(moments):
            i = int(np.clip(np.searchsorted(stamps, t), 0, len(stamps) - 1))
            world.set_joint_state(positions[i][columns])
            path = out_dir / f'scene_{k}.png'
            mpimg.imsave(path, world.render(width, height))
            frames.append((label, float(stamps[i]), path))
    return frames


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence what C code writes to file descriptor 1 (a report's output stays readable)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, 'w') as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
