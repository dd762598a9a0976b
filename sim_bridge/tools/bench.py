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
Measure the simulator's step rate: ``python -m sim_bridge.tools.bench [--steps N]``.

For each scenario surface it builds the world, runs N steps under the position hold (contact
force, joint friction, noise all as configured) and N steps with a gravity-compensating effort
command, and prints steps per second (wall clock, and per CPU second of this process).
"""

from __future__ import annotations

import argparse
import time

from phri_controller.description.robot import DEFAULT_ROBOT, load_robot
from phri_controller.description.scenario import load_scenario, scenario_path
from sim_bridge.world import SimWorld, world_for

SCENARIOS = ('plane_frictionless', 'plane_friction', 'ball_move', 'mannequin')


def steps_per_second(world: SimWorld, steps: int, hold: bool) -> tuple[float, float]:
    """
    Return (steps per wall-clock second, steps per CPU second of this process).

    On a shared machine the second is the one that says what the code costs.
    """
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        world.step(None if hold else world.gravity_torque())
        world.measured_wrench()
    return steps / (time.perf_counter() - wall), steps / (time.process_time() - cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--steps', type=int, default=5000)
    ap.add_argument('--robot', default=DEFAULT_ROBOT)
    ap.add_argument('scenarios', nargs='*', default=list(SCENARIOS))
    args = ap.parse_args()
    for name in args.scenarios:
        scenario = load_scenario(str(scenario_path(name)))
        with world_for(scenario, load_robot(args.robot)) as world:
            held = steps_per_second(world, args.steps, hold=True)
            world.reset()
            commanded = steps_per_second(world, args.steps, hold=False)
            surface = world.config.surface.kind
        print(
            f'{name:20s} {surface:10s} hold: {held[0]:6.0f} steps/s ({held[1]:6.0f} per CPU s)   '
            f'effort command: {commanded[0]:6.0f} steps/s ({commanded[1]:6.0f} per CPU s)',
            flush=True,
        )


if __name__ == '__main__':
    main()
