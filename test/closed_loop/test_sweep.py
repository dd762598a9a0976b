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
``phri sweep``: small sweeps on the local pool and on a local Ray runtime.

Cells are short (a few seconds of sim each) and start 1 mm in (``gap`` -1 mm; the scenario's
own start is 1 cm in free space, whose approach would outlast them). The absurdly stiff surface
(200 kN/m against the 1 mm start penetration: 200 N at t = 0) must be reported failing with
the controller's over-force fault; the Table I surface must pass. The energy the sim reports is
checked against the spring's own energy on the frictionless plane.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from phri_controller.apps.headless import run_scenario
from phri_controller.apps.sweep import cells, runners
import pytest

PLAN = cells.CellPlan(align=1.5, slide=1.0, stop=1.0)
ABSURD_K = 200000.0  # N/m
IN_CONTACT = [-1.0]  # mm of gap: 1 mm into the surface


def test_small_sweep_writes_its_results_judges_cells_and_resumes(tmp_path: Path) -> None:
    axes = ['stiffness', 'gap']
    first = cells.grid_cells({'stiffness': [506.0, ABSURD_K], 'gap': IN_CONTACT}, seed=0)
    result = runners.sweep(first, axes, tmp_path, plan=PLAN, workers=2, progress=False)
    assert result.ran == 2 and result.skipped == 0
    assert (tmp_path / 'sweep.csv').is_file() and result.summary.is_file()
    assert result.maps and all(p.suffix == '.png' and p.stat().st_size > 0 for p in result.maps)

    # resume: the done cells are skipped, only the new one runs
    more = cells.grid_cells({'stiffness': [506.0, 2000.0, ABSURD_K], 'gap': IN_CONTACT}, seed=0)
    resumed = runners.sweep(more, axes, tmp_path, plan=PLAN, workers=2, progress=False)
    assert resumed.ran == 1 and resumed.skipped == 2
    rows = runners.read_rows(tmp_path / 'sweep.csv')
    assert sorted(float(r['stiffness']) for r in rows) == [506.0, 2000.0, ABSURD_K]

    by_k = {float(r['stiffness']): r for r in rows}
    for row in rows:  # every cell has every metric, as a number (an impact only from free space)
        assert float(row['contact_time']) <= 0.001 and row['impact_excess'] == ''
        for metric in set(cells.METRICS) - {'impact_excess'}:
            assert not math.isnan(float(row[metric])), (row['key'], metric, row[metric])
        assert float(row['sim_seconds']) == pytest.approx(PLAN.duration)
    tol = cells.tolerances()
    for k in (506.0, 2000.0):
        ok = by_k[k]
        assert ok['passed'] is True and ok['fault'] == '', ok
        assert float(ok['force_error']) <= tol['force_error']
        assert float(ok['alignment_error_deg']) <= tol['alignment_error_deg']
    bad = by_k[ABSURD_K]
    assert bad['passed'] is False and bad['converged'] is False
    assert 'fault' in bad['failure'].split('+')
    assert 'max_contact_force' in bad['fault']
    assert float(bad['peak_force']) > 50.0  # ground truth: far above max_contact_force
    assert float(bad['fault_time']) < 0.1  # the over-force is there from the first steps

    summary = resumed.summary.read_text()
    assert '2 of 3 cells pass' in summary
    assert 'max_contact_force' in summary and f'stiffness = {ABSURD_K:g} N/m' in summary


def test_contact_energy_is_the_frictionless_springs_energy() -> None:
    """With b_e = d_n = mu = 0 the surface only stores energy: int -f.v = k (d1^2 - d0^2) / 2."""
    k = 2000.0
    result = run_scenario(
        'plane_frictionless',
        duration=2.0,
        sample_every=1,
        sim_overrides={'surface': {'contact': {'k_e': k, 'b_e': 0.0}}},
    )
    force = np.linalg.norm(result.trace.arrays()['contact_wrench'][:, :3], axis=1)
    stored = (force[-1] ** 2 - force[0] ** 2) / (2.0 * k)  # spring energy from the force alone
    assert force[-1] > 5.0  # pressing: the integral covers a real compression
    assert result.contact_energy == pytest.approx(stored, rel=0.02)


def test_ray_runs_the_same_cells_as_the_local_pool(tmp_path: Path) -> None:
    ray = pytest.importorskip('ray', reason='ray is not installed (requirements.txt pins it)')
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    except Exception as exc:  # noqa: B902 (any failure to start the runtime is a skip reason)
        pytest.skip(f'a local Ray runtime cannot start here: {exc}')
    plan = cells.CellPlan(align=0.5, slide=0.3, stop=0.2)  # judged all the same, if not converged
    grid = cells.grid_cells({'stiffness': [506.0, ABSURD_K], 'gap': IN_CONTACT}, seed=0)
    try:
        result = runners.sweep(
            grid,
            ['stiffness', 'gap'],
            tmp_path / 'ray',
            plan=plan,
            ray_address='local',
            progress=False,
        )
    finally:
        ray.shutdown()
    local = runners.sweep(
        grid, ['stiffness', 'gap'], tmp_path / 'local', plan=plan, workers=1, progress=False
    )
    assert result.ran == 2
    on_ray = {r['key']: r for r in result.rows}
    here = {r['key']: r for r in local.rows}
    assert set(on_ray) == set(here) and len(on_ray) == 2
    for key, row in here.items():  # lockstep and seeded: the same verdict and numbers
        for column in ('passed', 'failure', 'fault', *cells.METRICS):
            assert on_ray[key][column] == row[column], (key, column)
    by_k = {float(r['stiffness']): r for r in on_ray.values()}
    soft = by_k[506.0]  # too short to converge, but pressing, in contact and within bounds
    assert soft['fault'] == '' and 'no contact' not in soft['failure']
    assert 0.0 < float(soft['peak_force']) < 50.0
    assert 'max_contact_force' in by_k[ABSURD_K]['fault'] and by_k[ABSURD_K]['passed'] is False
