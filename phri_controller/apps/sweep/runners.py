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
Running a sweep's cells: a local process pool or Ray, each finished row streamed to the CSV.

Every finished cell is appended to ``sweep.csv`` at once, so a sweep resumes where it stopped
(cells whose key is in the CSV are skipped); a progress line with an ETA goes to stderr. Then
the summary and the heat maps are written from the whole CSV.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import as_completed, ProcessPoolExecutor
import csv
from dataclasses import dataclass
import multiprocessing
import os
from pathlib import Path
import sys
import time
from typing import Any

from phri_controller.apps.sweep.cells import cell_key, CellPlan, COLUMNS, run_cell
from phri_controller.apps.sweep.summary import summary_markdown, write_maps


BOOLEAN_COLUMNS = ('passed', 'converged')


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Return the rows of a results CSV, with :data:`BOOLEAN_COLUMNS` as ``bool``."""
    if not path.is_file():
        return []
    with path.open(newline='') as f:
        return [_typed(row, path) for row in csv.DictReader(f)]


def _typed(row: dict[str, str], path: Path) -> dict[str, Any]:
    out: dict[str, Any] = dict(row)
    for column in BOOLEAN_COLUMNS:
        text = row[column]
        if text not in ('True', 'False'):
            raise ValueError(f'{path}: {column} of {row["key"]} is {text!r}, not True or False')
        out[column] = text == 'True'
    return out


class CsvSink:
    """Append rows to the results CSV as cells finish (flushed, so a killed sweep resumes)."""

    def __init__(self, path: Path, axes: Sequence[str]) -> None:
        self.path = path
        self.fields = [*COLUMNS[:4], *(a for a in axes if a not in COLUMNS), *COLUMNS[4:]]
        exists = path.is_file() and path.stat().st_size > 0
        if exists:
            with path.open(newline='') as f:
                header = next(csv.reader(f), [])
            if header != self.fields:
                raise ValueError(
                    f"{path}: its columns {header} are not this sweep's {self.fields}; "
                    'use another --out or the same axes'
                )
        self.file = path.open('a', newline='')
        self.writer = csv.DictWriter(self.file, self.fields, extrasaction='ignore')
        if not exists:
            self.writer.writeheader()

    def write(self, row: Mapping[str, Any]) -> None:
        self.writer.writerow({k: _csv_value(row.get(k, '')) for k in self.fields})
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _csv_value(v: Any) -> Any:
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return f'{v:.6g}'
    return v


class Progress:
    """A progress line with an ETA on stderr (one line per cell when stderr is not a tty)."""

    def __init__(self, total: int, skipped: int, stream: Any = None) -> None:
        self.total, self.skipped, self.done = total, skipped, 0
        self.stream = sys.stderr if stream is None else stream
        self.started = time.monotonic()
        self.tty = hasattr(self.stream, 'isatty') and self.stream.isatty()

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        elapsed = time.monotonic() - self.started
        left = self.total - self.done
        eta = elapsed / self.done * left
        width = 24
        filled = int(width * self.done / max(self.total, 1))
        verdict = 'pass' if row['passed'] else f'FAIL {row["failure"]}'
        line = (
            f'[{"#" * filled}{"." * (width - filled)}] {self.done}/{self.total} '
            f'({self.skipped} done before) {_clock(elapsed)} elapsed, ETA {_clock(eta)}  '
            f'{row["key"]}: {verdict}'
        )
        if self.tty:
            self.stream.write('\r\033[K' + line)
            if left == 0:
                self.stream.write('\n')
        else:
            self.stream.write(line + '\n')
        self.stream.flush()


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f'{m}:{s:02d}'


def run_local(specs: Sequence[Mapping[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    """Yield the rows of ``specs`` as a pool of ``workers`` processes finishes them."""
    if workers <= 1:
        for spec in specs:
            yield run_cell(spec)
        return
    # spawn: a fresh interpreter per worker (no PyBullet client or thread inherited by fork)
    context = multiprocessing.get_context('spawn')
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_quiet_stdout
    ) as pool:
        futures = [pool.submit(run_cell, spec) for spec in specs]
        for future in as_completed(futures):
            yield future.result()


def _quiet_stdout() -> None:
    """Send a worker's stdout to /dev/null: PyBullet prints its banner and URDF warnings there."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


def run_ray(
    specs: Sequence[Mapping[str, Any]], address: str, num_cpus: int | None = None
) -> Iterator[dict[str, Any]]:
    """
    Yield the rows of ``specs`` run as Ray tasks, in the order they finish.

    ``address``: a cluster (``HOST:PORT``, ``ray://HOST:PORT``), ``auto`` (the one this machine
    belongs to) or ``local`` (start a Ray runtime here, ``num_cpus`` workers). The workers
    import this package: on a cluster it must be installed on every node (or shipped with a
    ``runtime_env``); a local runtime's workers inherit this process's environment.
    """
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError(f'--ray needs ray (pip install -r requirements.txt): {exc}') from None
    started_here = not ray.is_initialized()
    if started_here:
        if address == 'local':
            ray.init(
                num_cpus=num_cpus,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
            )
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(run_cell)
        pending = [task.remote(dict(spec)) for spec in specs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
    finally:
        if started_here:
            ray.shutdown()


@dataclass
class SweepResult:
    rows: list[dict[str, Any]]  # every cell in the CSV (done before and now)
    ran: int  # cells run now
    skipped: int  # cells found in the CSV and not run again
    wall_seconds: float
    csv: Path
    summary: Path
    maps: list[Path]


def sweep(
    cells: Sequence[Mapping[str, Any]],
    axes: Sequence[str],
    out: Path,
    *,
    plan: CellPlan = CellPlan(),
    workers: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    title: str = '',
    command: str = '',
) -> SweepResult:
    """
    Run the ``cells`` not yet in ``out/sweep.csv``; then write the summary and the heat maps.

    ``cells``: ``{'values': {axis: value}, 'seed': int}``; ``axes``: the swept axis names (the
    CSV's columns). ``workers``: local processes (default: one per core).
    """
    out.mkdir(parents=True, exist_ok=True)
    path = out / 'sweep.csv'
    done = {r['key'] for r in read_rows(path)}
    plan_dict = plan.__dict__.copy()
    todo = [
        {**cell, 'plan': plan_dict}
        for cell in cells
        if cell_key(cell['values'], cell['seed']) not in done
    ]
    skipped = len(cells) - len(todo)
    workers = workers or os.cpu_count() or 1
    started = time.monotonic()
    sink = CsvSink(path, axes)
    bar = Progress(len(todo), skipped) if progress else None
    try:
        if todo:
            rows: Iterable[dict[str, Any]] = (
                run_ray(todo, ray_address, workers)
                if ray_address
                else run_local(todo, min(workers, len(todo)))
            )
            for row in rows:
                sink.write(row)
                if bar is not None:
                    bar.update(row)
    finally:
        sink.close()
    wall = time.monotonic() - started
    keys = {cell_key(c['values'], c['seed']) for c in cells}
    rows_all = [r for r in read_rows(path) if r['key'] in keys]
    maps = write_maps(rows_all, axes, out)
    summary = out / 'summary.md'
    summary.write_text(
        summary_markdown(rows_all, axes, plan, title=title, command=command, maps=maps)
    )
    return SweepResult(rows_all, len(todo), skipped, wall, path, summary, maps)
