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
Where a 1 kHz step's time goes, in one process.

Run as `python -m phri_controller.apps.bench [SCENARIO] [SECONDS]`.

Runs the scenario headless (sim and controller in lockstep, no ROS graph, no bag) and times the
controller's update and the sim's step separately with perf_counter; prints microseconds per
step and the real-time factor each would allow alone. A report, not a test: timings depend on
the machine and its load, so compare the two numbers of one run with each other.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from phri_controller.control.controller import controller_for
from phri_controller.description.robot import DEFAULT_ROBOT, load_robot
from phri_controller.description.scenario import load_scenario
from phri_controller.description.timeline import Timeline
from sim_bridge.world import world_for


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    scenario = args[0] if args else 'plane_friction'
    seconds = float(args[1]) if len(args) > 1 else 5.0
    robot = load_robot(args[2] if len(args) > 2 else DEFAULT_ROBOT)
    sc = load_scenario(scenario)
    world = world_for(sc, robot)
    ctl = controller_for(sc, robot)
    segment = Timeline.from_dict(sc['runner']).at(0.0)
    ctl.set_desired_force(segment.force)
    ctl.engage(True)
    steps = int(seconds / world.dt)
    t_ctl = np.empty(steps)
    t_sim = np.empty(steps)
    effort = np.empty(robot.n)
    for k in range(steps):
        q, qdot, _ = world.joint_state()
        wrench = world.measured_wrench()
        a = time.perf_counter()
        command = ctl.update(k * world.dt, q, qdot, wrench)
        b = time.perf_counter()
        effort[ctl.command_order] = command
        world.step(effort)
        t_sim[k] = time.perf_counter() - b
        t_ctl[k] = b - a
    world.close()
    for name, t in (('controller update', t_ctl), ('sim step', t_sim)):
        print(
            f'{name:18s} median {np.median(t) * 1e6:7.1f} us, p99 '
            f'{np.percentile(t, 99) * 1e6:7.1f} us '
            f'-> {1.0 / np.median(t) / 1000:5.1f} x real time alone'
        )
    print(
        f'controller / sim time ratio: {np.median(t_ctl) / np.median(t_sim):.2f} ({scenario}, '
        f'{steps} steps)'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
