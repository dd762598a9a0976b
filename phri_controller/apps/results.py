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
``phri results``: our measured results beside the paper's, rendered into docs/results.md.

``--run`` runs the paper's scenarios headless (bags and reports under ``--out``) and
``--ros-bag`` adds the report of a recorded ROS run; both write their ``metrics.json`` into the
measured file (``runs/results/measured.json``), and ``--bench`` copies ``make bench``'s bench.json
into it. Then, always, the page is rendered from the measured file
(:mod:`phri_controller.analysis.results`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import time
from typing import Any

from phri_controller.analysis import claims
from phri_controller.analysis.results import render, with_readme_block
from phri_controller.description.robot import DEFAULT_ROBOT

DEFAULT_OUT = Path('runs/results')
DEFAULT_DOC = Path('docs/results.md')
DEFAULT_README = Path('README.md')


def load_json(path: Path) -> dict[str, Any]:
    """Return a JSON file's object, with a clear error naming the file."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f'phri results: cannot read {path}: {exc}') from exc
    if not isinstance(data, dict):
        raise SystemExit(f'phri results: {path} holds no JSON object')
    return data


def report_metrics(bag: Path) -> dict[str, Any]:
    """Return the metrics.json of a bag's report, writing the report if it has none yet."""
    from phri_controller.analysis.report import default_out_dir, make_report

    metrics = default_out_dir(bag) / 'metrics.json'
    if not metrics.is_file():
        make_report(bag)
    return load_json(metrics)


def entry(metrics: dict[str, Any], bag: Path) -> tuple[str, dict[str, Any]]:
    """Return the paper scenario a run's metrics belong to, and its measured-file entry."""
    scenario = claims.paper_scenario(metrics.get('scenario'))
    if scenario is None:
        raise SystemExit(
            f'phri results: {bag} is a run of {metrics.get("scenario")!r}, no paper scenario '
            f'({", ".join(claims.SCENARIOS)})'
        )
    return scenario, {'robot': metrics.get('robot'), 'bag': str(bag), 'metrics': metrics}


def run_headless(scenarios: list[str], robot: str, out: Path) -> dict[str, Any]:
    """Run each scenario headless into ``out/<scenario>_<robot>``, report it, return its entry."""
    from phri_controller.apps.headless import run_scenario

    runs = {}
    for scenario in scenarios:
        started = time.monotonic()
        result = run_scenario(scenario, robot=robot, bag_dir=out / f'{scenario}_{robot}')
        assert result.bag is not None  # a bag_dir was given
        name, run = entry(report_metrics(result.bag), result.bag)
        runs[name] = run
        print(f'phri results: {scenario} headless in {time.monotonic() - started:.0f} s')
    return runs


def add_parser(subparsers: Any) -> None:
    """Add ``phri results`` to the CLI."""
    p = subparsers.add_parser(
        'results',
        help="measure the paper's claims and render docs/results.md",
        description=__doc__.strip(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        '--run',
        action='store_true',
        help="run the paper's scenarios headless first (about 1-2 min each)",
    )
    p.add_argument(
        '--scenario',
        action='append',
        choices=claims.SCENARIOS,
        help='with --run: only this scenario (repeatable; default all five)',
    )
    p.add_argument('--robot', default=DEFAULT_ROBOT, help='with --run: the robot profile')
    p.add_argument(
        '--ros-bag',
        action='append',
        type=Path,
        default=[],
        help='a ROS run of a paper scenario (a `phri demo` bag); repeatable',
    )
    p.add_argument(
        '--out', type=Path, default=DEFAULT_OUT, help='where --run writes its bags (runs/results)'
    )
    p.add_argument(
        '--measured',
        type=Path,
        default=None,
        help='the measured file (default <out>/measured.json)',
    )
    p.add_argument(
        '--bench', type=Path, default=None, help="`make bench`'s bench.json (kept in --measured)"
    )
    p.add_argument('--doc', type=Path, default=DEFAULT_DOC, help='the page written')
    p.add_argument(
        '--readme',
        default=str(DEFAULT_README),
        help="the README whose short results table is rewritten ('' for none)",
    )
    p.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    """Measure what the arguments ask for, keep it in the measured file, render the page."""
    measured_path = args.measured or args.out / 'measured.json'
    measured: dict[str, Any] = (
        load_json(measured_path) if measured_path.is_file() else {'headless': {}, 'ros': {}}
    )
    if args.run:
        measured['headless'].update(
            run_headless(args.scenario or list(claims.SCENARIOS), args.robot, args.out)
        )
    for bag in args.ros_bag:
        name, ros_run = entry(report_metrics(bag), bag)
        measured['ros'][name] = ros_run
    if args.bench is not None:
        measured['bench'] = load_json(args.bench)
    if args.run or args.ros_bag or args.bench is not None:
        measured_path.parent.mkdir(parents=True, exist_ok=True)
        measured_path.write_text(json.dumps(measured, indent=1, allow_nan=False))
        print(f'phri results: measured: {measured_path}')
    if not measured['headless'] and not measured['ros']:
        raise SystemExit(f'phri results: nothing measured in {measured_path}: run with --run')
    args.doc.write_text(render(measured))
    print(f'phri results: wrote {args.doc}')
    if args.readme:
        readme = Path(args.readme)
        try:
            readme.write_text(with_readme_block(readme.read_text(), measured))
        except (OSError, ValueError) as exc:
            raise SystemExit(f'phri results: {args.readme}: {exc}') from exc
        print(f'phri results: wrote its table into {readme}')
    return 0
