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

"""``phri bench``: its options, and one run of every part for each robot (bench.json)."""

from __future__ import annotations

import argparse
import cProfile
import json
import os
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np
from phri_controller.apps.bench.ablations import (
    ablate_control_step,
    ablate_crba_mirror,
    ablate_sim_client,
)
from phri_controller.apps.bench.common import (
    FULL,
    profile_text,
    QUICK,
    ROBOTS,
    SCENARIO,
    Sizes,
    stats,
)
from phri_controller.apps.bench.parts import (
    headless,
    machine_reference,
    model_floor,
    record_closed_loop,
    replay,
    sim_step,
    sim_surfaces,
)
from phri_controller.apps.bench.summary import add_ratios, table
from phri_controller.control.controller import controller_for
from phri_controller.description.robot import load_robot, robot_names
from phri_controller.description.scenario import load_scenario


def bench_robot(
    name: str, sizes: Sizes, scenario: str, out_dir: Path, *, surfaces: bool = False
) -> dict:
    """Return the in-process parts for one robot; write its control-step profile."""
    robot = load_robot(name)
    print(f'phri bench: {name}: recording {sizes.record_seconds:g} s closed loop ...', flush=True)
    rec = record_closed_loop(scenario, robot, sizes.record_seconds)
    ctl = controller_for(load_scenario(scenario), robot)
    k = int(np.flatnonzero(rec.timed)[-1]) if rec.timed.any() else len(rec.t) - 1
    result: dict[str, Any] = model_floor(ctl, rec.q[k], rec.qdot[k], sizes.iterations)
    control, in_contact = replay(scenario, robot, rec)
    if control.size == 0:
        raise RuntimeError(f'{name}: no engaged step in contact in {sizes.record_seconds:g} s')
    result['control_step'] = stats(control)
    result['control_step']['steps_in_contact'] = in_contact
    profile = cProfile.Profile()
    _, profiled = replay(scenario, robot, rec, profile)
    path = out_dir / f'bench_profile_control_{name}.txt'
    path.write_text(
        profile_text(profile, f'HybridController.update, {name}, {scenario}, in contact', profiled)
    )
    result['profile_control'] = str(path)
    print(f'phri bench: {name}: sim step ...', flush=True)
    result.update(sim_step(scenario, robot, sizes.record_seconds))
    print(f'phri bench: {name}: ablations (off/on, interleaved) ...', flush=True)
    result['ablations'] = {
        'compiled_step': ablate_control_step(scenario, robot, rec),
        'bound_client': ablate_sim_client(scenario, robot, sizes.record_seconds),
        'crba_mirror': ablate_crba_mirror(ctl, rec.q[k], sizes.iterations),
    }
    print(f'phri bench: {name}: headless {sizes.headless_seconds:g} s ...', flush=True)
    result['headless'] = headless(scenario, robot, sizes.headless_seconds)
    if surfaces:
        print(f'phri bench: {name}: sim step rate per surface ...', flush=True)
        result['sim_surfaces'] = sim_surfaces(robot, sizes.surface_steps)
    return result


def run_bench(
    robots: list[str],
    sizes: Sizes,
    output: Path,
    *,
    scenario: str = SCENARIO,
    skip_ros: bool = False,
    surfaces: bool = False,
    recorder_executor: str | None = None,
) -> dict:
    """Run every part for ``robots``; write ``output`` (JSON) and the profiles beside it."""
    out_dir = output.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    load = _load_average()
    print('phri bench: machine reference ...', flush=True)
    results: dict[str, Any] = {
        'scenario': scenario,
        'quick': sizes == QUICK,
        'sizes': sizes.__dict__,
        'load_average_before': load,
        'cpu_count': os.cpu_count() or 1,
        'python': sys.version.split()[0],
        'reference': machine_reference(sizes.reference_repeats),
        'robots': {},
    }
    for i, name in enumerate(robots):
        r = bench_robot(name, sizes, scenario, out_dir, surfaces=surfaces)
        if not skip_ros:
            from phri_controller.apps.bench.ros import ros_bench

            r.update(
                ros_bench(
                    name,
                    scenario,
                    sizes,
                    out_dir,
                    first=(i == 0),
                    recorder_executor=recorder_executor,
                )
            )
        results['robots'][name] = r
        # what is measured so far, in case a later part dies (the final write replaces it)
        output.write_text(json.dumps({**results, 'partial': True}, indent=1) + '\n')
    # the reference again at the end: a drift between the two says the load changed meanwhile
    results['reference_end'] = machine_reference(sizes.reference_repeats)
    for r in results['robots'].values():
        add_ratios(r, results['reference'])
    results['load_average_after'] = _load_average()
    results['wall_seconds'] = time.monotonic() - started
    output.write_text(json.dumps(results, indent=1, allow_nan=False) + '\n')
    print(table(results))
    print(f'phri bench: wrote {output} in {results["wall_seconds"]:.0f} s', flush=True)
    return results


def _load_average() -> list[float]:
    try:
        return [float(x) for x in Path('/proc/loadavg').read_text().split()[:3]]
    except OSError:
        return []


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        'bench', help='measure the control step, the sim step and the closed loops (bench.json)'
    )
    p.add_argument('--robot', action='append', help=f'one of {robot_names()} (repeatable)')
    p.add_argument('--scenario', default=SCENARIO)
    p.add_argument('--quick', action='store_true', help='short runs, one robot: a smoke test')
    p.add_argument(
        '--seconds', type=float, default=None, help='sim seconds of each closed-loop run'
    )
    p.add_argument('--output', type=Path, default=Path('bench.json'))
    p.add_argument('--skip-ros', action='store_true', help='only the in-process parts')
    p.add_argument(
        '--surfaces',
        action='store_true',
        help="also the sim's step rate on every scenario's surface (sim_surfaces)",
    )
    p.add_argument(
        '--recorder-executor',
        choices=('events', 'single'),
        default=None,
        help="recorder_node's executor in the ros_recorder part (default: the node's own)",
    )
    p.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    sizes = QUICK if args.quick else FULL
    if args.seconds is not None:
        s = float(args.seconds)
        sizes = Sizes(
            sizes.iterations,
            s,
            s,
            s,
            min(s, sizes.profile_seconds),
            sizes.reference_repeats,
            sizes.surface_steps,
        )
    robots = args.robot or (['baxter'] if args.quick else list(ROBOTS))
    run_bench(
        robots,
        sizes,
        args.output,
        scenario=args.scenario,
        skip_ros=args.skip_ros,
        surfaces=args.surfaces,
        recorder_executor=args.recorder_executor,
    )
    return 0
