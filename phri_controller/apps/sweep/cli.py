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
``phri sweep``: where the controller stops working, as a map.

A grid (``--axis NAME=V1,V2,...``) or a seeded Monte-Carlo (``--samples N``, ``--axis
NAME=LO:HI``) over the axes of ``AXES`` (phri_controller.apps.sweep.axes); every cell is one
headless run of a short timeline (align, slide, stop), judged from the sim's ground truth
against what the cell commanded. Cells run in a local process pool (one worker per core) or,
with ``--ray ADDRESS``, as Ray tasks streamed back as they finish. Every finished cell is
appended to ``sweep.csv`` at once, so a sweep resumes where it stopped (cells whose key is in
the CSV are skipped). Then ``summary.md`` and heat maps (``map_<a>__<b>.png``, two axes at a
time) are written from the whole CSV.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
from typing import Any

from phri_controller.apps.sweep.axes import AXES, DEFAULT_GRID, parse_axis
from phri_controller.apps.sweep.cells import (
    CellPlan,
    DEFAULT_SCENARIO,
    grid_cells,
    monte_carlo_cells,
)
from phri_controller.apps.sweep.runners import sweep


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        'sweep',
        help='robustness map: a grid or Monte-Carlo of headless runs, judged from ground truth',
        description=__doc__.split('\n\n')[1] if __doc__ else None,
    )
    p.add_argument(
        '--axis',
        action='append',
        default=[],
        metavar='NAME[=V1,V2,...|=LO:HI]',
        help=f'a swept axis (repeatable); axes: {", ".join(sorted(AXES))}; '
        f'default: {" ".join(DEFAULT_GRID)} with their default values',
    )
    p.add_argument('--samples', type=int, default=0, help='Monte-Carlo: this many random cells')
    p.add_argument('--seed', type=int, default=0, help='sim seed (Monte-Carlo: the draw seed)')
    p.add_argument('--scenario', default=DEFAULT_SCENARIO, help='the base scenario')
    p.add_argument('--align', type=float, default=CellPlan.align, help='s of alignment')
    p.add_argument('--slide', type=float, default=CellPlan.slide, help='s of sliding')
    p.add_argument('--stop', type=float, default=CellPlan.stop, help='s still at the end')
    p.add_argument('--out', type=Path, default=Path('runs/sweep'), help='results directory')
    p.add_argument('--workers', type=int, default=None, help='processes (default: cores)')
    p.add_argument(
        '--ray',
        default=None,
        metavar='ADDRESS',
        help="run the cells on Ray: HOST:PORT, 'auto' or 'local' (start a local runtime)",
    )
    p.add_argument('--quiet', action='store_true', help='no progress line')
    p.set_defaults(_run=run)


def cells_from_args(args: argparse.Namespace) -> tuple[list[dict[str, Any]], list[str]]:
    specs = [parse_axis(a) for a in (args.axis or DEFAULT_GRID)]
    names = [name for name, _, _ in specs]
    if len(set(names)) != len(names):
        raise ValueError(f'an axis is given twice: {names}')
    if args.samples > 0:
        return monte_carlo_cells({n: v for n, v, _ in specs}, args.samples, args.seed), names
    ranged = [n for n, _, is_range in specs if is_range]
    if ranged:
        raise ValueError(f'LO:HI ranges need --samples N (Monte-Carlo): {ranged}')
    return grid_cells({n: v for n, v, _ in specs}, args.seed), names


def run(args: argparse.Namespace) -> int:
    try:
        cells, names = cells_from_args(args)
    except ValueError as exc:
        print(f'phri sweep: {exc}', file=sys.stderr)
        return 2
    plan = CellPlan(args.scenario, args.align, args.slide, args.stop)
    backend = f'ray ({args.ray})' if args.ray else f'local pool ({args.workers or os.cpu_count()})'
    print(
        f'phri sweep: {len(cells)} cells over {", ".join(names)} on {backend} -> {args.out}',
        file=sys.stderr,
    )
    result = sweep(
        cells,
        names,
        args.out,
        plan=plan,
        workers=args.workers,
        ray_address=args.ray,
        progress=not args.quiet,
        command='phri sweep ' + ' '.join(sys.argv[2:]) if sys.argv[1:2] == ['sweep'] else '',
    )
    n_pass = sum(r['passed'] for r in result.rows)
    print(
        f'{result.ran} cells run, {result.skipped} already done, '
        f'{n_pass}/{len(result.rows)} pass, '
        f'{result.wall_seconds:.0f} s; {result.csv}, {result.summary}, '
        f'{len(result.maps)} map(s)'
    )
    return 0
