"""Measure the simulator's step rate: ``python -m sim_bridge.bench [--steps N]``.

For each scenario surface it builds the world, runs N steps under the position hold (contact
force, joint friction, noise all as configured) and N steps with a gravity-compensating effort
command, and prints steps per second (wall clock, this machine, one core).
"""

from __future__ import annotations

import argparse
import time

from phri_controller.scenario import load_scenario, scenario_path, tool_geometry
from sim_bridge.config import SimConfig
from sim_bridge.world import SimWorld

SCENARIOS = ("plane_frictionless", "plane_friction", "ball_move", "mannequin")


def steps_per_second(world: SimWorld, steps: int, hold: bool) -> float:
    start = time.perf_counter()
    for _ in range(steps):
        world.step(None if hold else world.gravity_torque())
        world.measured_wrench()
    return steps / (time.perf_counter() - start)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("scenarios", nargs="*", default=list(SCENARIOS))
    args = ap.parse_args()
    for name in args.scenarios:
        scenario = load_scenario(str(scenario_path(name)))
        with SimWorld(SimConfig.from_dict(scenario["sim_bridge"]), tool_geometry(scenario)) as world:
            held = steps_per_second(world, args.steps, hold=True)
            world.reset()
            commanded = steps_per_second(world, args.steps, hold=False)
            surface = world.config.surface.type
        print(f"{name:20s} {surface:10s} hold: {held:8.0f} steps/s   effort command: {commanded:8.0f} steps/s", flush=True)


if __name__ == "__main__":
    main()
