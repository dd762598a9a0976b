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
One cell of a sweep: its plan, its key, its headless run and its verdict; and the cells of a sweep.

Every cell is one headless run (:func:`~phri_controller.apps.headless.run_scenario`) of a short
timeline (align, slide, stop), judged by :mod:`phri_controller.analysis.judge` from the sim's
ground truth against what the cell commanded.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import itertools
import math
import time
from typing import Any

import numpy as np
from phri_controller.apps.sweep.axes import AXES, fmt_value, overrides_of, Value

DEFAULT_SCENARIO = 'plane_frictionless'


@dataclass(frozen=True)
class CellPlan:
    """The shape of every cell's run (the short timeline of a sweep)."""

    scenario: str = DEFAULT_SCENARIO
    align: float = 4.0  # s pressing with zero tangential velocity (the paper's alignment)
    slide: float = 3.0  # s sliding along the tool y axis at the commanded speed
    stop: float = 2.0  # s pressing still again; the steady errors are judged over its last 1 s
    force: float = 10.0  # N, unless the cell's 'force' axis sets it
    speed: float = 0.015  # m/s, unless the cell's 'speed' axis sets it (Sec. IV-C's 1.5 cm/s)
    window: float = 1.0  # s: steady values are means over the last `window` of the run
    settle: float = (
        0.5  # s: the slide's first `settle` s (at most half) are not in the tracking error
    )

    @property
    def duration(self) -> float:
        return self.align + self.slide + self.stop


def cell_key(values: Mapping[str, Value], seed: int) -> str:
    """Return the key that names a cell in the CSV (its axis values and seed, sorted by axis)."""
    parts = [f'{k}={fmt_value(v)}' for k, v in sorted(values.items())]
    return ';'.join([*parts, f'seed={seed}'])


def tolerances() -> dict[str, float]:
    """
    Return the pass thresholds: the acceptance levels the report uses for the paper's claims.

    From :data:`phri_controller.analysis.claims.CLAIMS` (Sec. IV-C, Figs. 4, 5, 8): the steady
    force error (N), the tangential velocity error (cm/s) and the misalignment angle (deg).
    """
    from phri_controller.analysis.claims import CLAIMS

    by_figure = {c.figure: c for c in CLAIMS if c.scenario == 'plane_frictionless'}

    def level(figure: str) -> float:
        threshold = by_figure[figure].threshold
        assert threshold is not None
        return float(threshold)

    return {
        'force_error': level('Fig. 4'),
        'tracking_error': level('Fig. 5'),
        'alignment_error_deg': level('Fig. 8 (top)'),
    }


METRICS = (
    'force_error',  # N: mean |ground-truth pressing force - commanded| over the last window
    'alignment_error_deg',  # deg: mean ground-truth misalignment over the last window
    'tracking_error',  # cm/s: RMS |v_e,xy - commanded| over the slide (after `settle`)
    'peak_force',  # N: largest ground-truth pressing force of the run (impact, contact onset)
    'contact_time',  # s: ground-truth contact onset (0: started in contact)
    'impact_excess',  # N: free-space start: most pressing force above the ramp in 1 s from onset
    'contact_energy',  # J: int of -f.v at the contact point over the run (into the surface)
    'peak_contact_energy',  # J: the largest running value of that integral
    'min_contact_energy',  # J: the lowest (< 0: the start penetration's spring pushed back)
)
COLUMNS = (
    'key',
    'seed',
    'scenario',
    'robot',
    'sim_seconds',
    'wall_seconds',
    'passed',
    'converged',
    'failure',
    'fault',
    'fault_kind',
    'fault_time',
    *METRICS,
)


def run_cell(spec: Mapping[str, Any]) -> dict[str, Any]:
    """
    Run one cell headless and return its CSV row (axis values, metrics, verdict).

    ``spec``: ``values`` (axis name -> value), ``seed``, ``plan`` (a :class:`CellPlan` as a
    dict). Plain data in and out, so a process pool and Ray can ship it.
    """
    from phri_controller.apps.headless import run_scenario
    from phri_controller.description.robot import DEFAULT_ROBOT

    values: dict[str, Value] = dict(spec['values'])
    seed = int(spec['seed'])
    plan = CellPlan(**spec['plan'])
    o = overrides_of(values)
    force = o.command.get('force', plan.force)
    speed = o.command.get('speed', plan.speed)
    robot = o.robot or DEFAULT_ROBOT
    runner = {
        'duration': plan.duration,
        'engage_at': 0.0,
        'timeline': [
            {'t': 0.0, 'phase': 'align', 'force': force, 'velocity': [0.0, 0.0]},
            {'t': plan.align, 'phase': 'slide', 'velocity': [0.0, speed]},
            {'t': plan.align + plan.slide, 'phase': 'stop', 'velocity': [0.0, 0.0]},
        ],
    }
    row: dict[str, Any] = {'key': cell_key(values, seed), 'seed': seed, 'robot': robot}
    row.update({name: fmt_value(v) for name, v in values.items()})
    row['scenario'] = plan.scenario
    started = time.perf_counter()
    try:
        result = run_scenario(
            plan.scenario,
            robot=robot,
            seed=seed,
            sample_every=1,
            controller_overrides=o.controller or None,
            sim_overrides=o.sim or None,
            runner_overrides=runner,
        )
    except (ValueError, RuntimeError) as exc:  # a cell the sim or controller refuses to set up
        row.update(
            sim_seconds=0.0,
            wall_seconds=time.perf_counter() - started,
            passed=False,
            converged=False,
            failure='refused',
            fault=f'refused: {exc}',
            fault_kind='',
            fault_time='',
        )
        row.update(dict.fromkeys(METRICS, ''))
        return row
    row.update(judge_cell(result, plan, runner, robot))
    row['sim_seconds'] = result.sim_seconds
    row['wall_seconds'] = round(result.wall_seconds, 3)
    return row


def judge_cell(
    result: Any, plan: CellPlan, runner: Mapping[str, Any], robot: str
) -> dict[str, Any]:
    """
    Return a run's metrics and verdict, from the sim's ground truth against the commands.

    Judged by :func:`~phri_controller.analysis.judge.judge`: the commanded force with the
    controller's first-order ramp (from the scenario's ``force_ramp_rate``, as ``phri report``
    computes it) is the reference of the force error; the pressing force is the ground-truth
    contact wrench's -f_z (eq. 12's force). Alignment: the ground-truth angle between the tool
    axis and the surface normal. Tracking: the tool's tangential velocity against the commanded
    one. A cell *converged* when no fault latched and the steady force and alignment errors are
    within :func:`tolerances`; it *passed* when its tracking error is too.
    """
    from phri_controller.analysis import metrics as mx
    from phri_controller.analysis.judge import end_of_run, judge, JudgeSettings, RunSignals
    from phri_controller.control.params import ControllerParams
    from phri_controller.description.robot import load_robot
    from phri_controller.description.scenario import controller_section, load_scenario

    profile = load_robot(robot)
    params = ControllerParams.from_dict(controller_section(load_scenario(plan.scenario), profile))
    run = RunSignals.from_trace(result.trace)
    settings = JudgeSettings(
        params.force_ramp_rate,
        float(runner['engage_at']),
        profile.tool,
        approach_force=params.approach_force,
    )
    phases = mx.phases_from_timeline(dict(runner), plan.duration)
    j = judge(run, phases, settings, data_end=plan.duration, duration=plan.duration)
    tracked = (plan.align + min(plan.settle, 0.5 * plan.slide), plan.align + plan.slide)
    e = end_of_run(j, run, plan.window, tracked)
    tol = tolerances()
    failures = []
    if result.fault:
        failures.append('fault')
    if not np.isfinite(e.alignment_error_deg) or not e.in_contact_at_end:
        failures.append('no contact')
    if e.force_error > tol['force_error']:
        failures.append('force')
    if e.alignment_error_deg > tol['alignment_error_deg']:
        failures.append('alignment')
    converged = not failures
    if e.tracking_error > tol['tracking_error']:
        failures.append('tracking')
    return {
        'passed': not failures,
        'converged': converged,
        'failure': '+'.join(failures),
        'fault': result.fault,
        'fault_kind': result.latched.kind.value if result.latched is not None else '',
        'fault_time': '' if math.isnan(e.fault_time) else round(e.fault_time, 3),
        'force_error': e.force_error,
        'alignment_error_deg': e.alignment_error_deg,
        'tracking_error': e.tracking_error,
        'peak_force': e.peak_force,
        'contact_time': e.contact_time if math.isfinite(e.contact_time) else '',
        'impact_excess': '' if math.isnan(e.impact_excess) else e.impact_excess,
        'contact_energy': result.contact_energy,
        'peak_contact_energy': e.peak_contact_energy,
        'min_contact_energy': e.min_contact_energy,
    }


def grid_cells(axes: Mapping[str, Sequence[Value]], seed: int) -> list[dict[str, Any]]:
    """Return the cells of the full grid over ``axes`` (every combination, one seed)."""
    names = list(axes)
    return [
        {'values': dict(zip(names, combo)), 'seed': seed}
        for combo in itertools.product(*(axes[n] for n in names))
    ]


def monte_carlo_cells(
    ranges: Mapping[str, Sequence[Value]], samples: int, seed: int
) -> list[dict[str, Any]]:
    """
    Return ``samples`` cells drawn with ``numpy.random.default_rng(seed)``.

    A numeric axis given as (lo, hi) is drawn uniformly (log-uniformly for a ``log`` axis);
    a categorical axis, or one given as a list of values, is drawn from the list. Each cell's
    sim seed is ``seed + i`` (the sensor noise differs from cell to cell).
    """
    rng = np.random.default_rng(seed)
    cells = []
    for i in range(samples):
        values: dict[str, Value] = {}
        for name, spec in ranges.items():
            axis = AXES[name]
            if axis.choices or len(spec) != 2:
                values[name] = spec[int(rng.integers(len(spec)))]
            else:
                lo, hi = float(spec[0]), float(spec[1])
                if axis.log:
                    x = math.exp(rng.uniform(math.log(lo), math.log(hi)))
                else:
                    x = float(rng.uniform(lo, hi))
                values[name] = float(f'{x:.4g}')
        cells.append({'values': values, 'seed': seed + i})
    return cells
