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
A sweep's results in words and pictures: the heat maps and ``summary.md``.

Where the paper's numbers hold (the passing box of axis ranges), where and how the controller
fails (grouped by fault or by the signal out of tolerance), and the contact energy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import itertools
import math
from pathlib import Path
import re
from typing import Any

import numpy as np
from phri_controller.apps.sweep.axes import AXES, fmt_value, Value
from phri_controller.apps.sweep.cells import CellPlan, METRICS, tolerances


def _value(row: Mapping[str, Any], axis: str) -> Value:
    return row[axis] if AXES[axis].choices else float(row[axis])


def _axis_values(rows: Sequence[Mapping[str, Any]], axis: str) -> list[Value]:
    values = {_value(r, axis) for r in rows}
    if AXES[axis].choices:
        return [c for c in AXES[axis].choices if c in values]
    return sorted(values, key=float)


def _axis_title(axis: str) -> str:
    a = AXES[axis]
    return f'{a.label} [{a.unit}]' if a.unit else a.label


def write_maps(rows: Sequence[Mapping[str, Any]], axes: Sequence[str], out: Path) -> list[Path]:
    """
    Write one heat map per pair of swept axes; return their paths.

    Left: the fraction of cells that pass (over the other axes' values); right: the median
    steady force error, N (log colour scale). A grid gives cells; a Monte-Carlo sweep (more than
    12 distinct values on an axis, or fewer cells than pairs of values) gives scatter plots,
    colour = pass/fail and force error.
    """
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.colors import LogNorm
    import matplotlib.pyplot as plt

    swept = [a for a in axes if len(_axis_values(rows, a)) > 1]
    if len(swept) == 1:
        swept = [swept[0], swept[0]]
    paths = []
    for xa, ya in itertools.combinations(swept, 2) if len(set(swept)) > 1 else [tuple(swept)]:
        fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
        xs, ys = _axis_values(rows, xa), _axis_values(rows, ya)
        scatter = len(xs) > 12 or len(ys) > 12 or len(xs) * len(ys) > len(rows)  # Monte-Carlo
        errors = np.array([_float(r['force_error']) for r in rows])
        floor = 1e-3
        norm = LogNorm(vmin=floor, vmax=max(floor * 10, float(np.nanmax(errors, initial=floor))))
        if scatter:
            x = np.array([_plot_coord(_value(r, xa), xa) for r in rows])
            y = np.array([_plot_coord(_value(r, ya), ya) for r in rows])
            ok = np.array([r['passed'] for r in rows])
            left.scatter(x[ok], y[ok], c='tab:green', marker='o', label='pass')
            left.scatter(x[~ok], y[~ok], c='tab:red', marker='x', label='fail')
            left.legend(loc='best', fontsize=8)
            sc = right.scatter(
                x,
                y,
                c=np.clip(np.nan_to_num(errors, nan=1e3), floor, None),
                norm=norm,
                cmap='viridis',
            )
            fig.colorbar(sc, ax=right, label='steady force error [N]')
            for ax, axis, coords in ((left, xa, 'x'), (right, xa, 'x')):
                if AXES[axis].log:
                    ax.set_xscale('log')
            for ax in (left, right):
                if AXES[ya].log:
                    ax.set_yscale('log')
        else:
            frac = np.full((len(ys), len(xs)), np.nan)
            med = np.full((len(ys), len(xs)), np.nan)
            label = np.empty((len(ys), len(xs)), dtype=object)
            for i, yv in enumerate(ys):
                for j, xv in enumerate(xs):
                    sel = [r for r in rows if _value(r, xa) == xv and _value(r, ya) == yv]
                    if not sel:
                        continue
                    passed = [r['passed'] for r in sel]
                    frac[i, j] = float(np.mean(passed))
                    e = np.array([_float(r['force_error']) for r in sel])
                    med[i, j] = float(np.nanmedian(e)) if np.any(np.isfinite(e)) else np.nan
                    label[i, j] = _cell_label(sel)
            im = left.imshow(
                frac, origin='lower', cmap='RdYlGn', vmin=0.0, vmax=1.0, aspect='auto'
            )
            fig.colorbar(im, ax=left, label='fraction of cells that pass')
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if label[i, j]:
                        left.text(j, i, label[i, j], ha='center', va='center', fontsize=9)
            im2 = right.imshow(
                np.clip(med, floor, None), origin='lower', cmap='viridis', norm=norm, aspect='auto'
            )
            fig.colorbar(im2, ax=right, label='median steady force error [N]')
            for ax in (left, right):
                ax.set_xticks(range(len(xs)), [fmt_value(v) for v in xs])
                ax.set_yticks(range(len(ys)), [fmt_value(v) for v in ys])
        for ax in (left, right):
            ax.set_xlabel(_axis_title(xa))
            ax.set_ylabel(_axis_title(ya))
        left.set_title('pass (green) / fail (red); letters: how it failed')
        right.set_title('steady force error vs. command')
        path = out / f'map_{xa}__{ya}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def _plot_coord(v: Value, axis: str) -> float:
    a = AXES[axis]
    return float(a.choices.index(str(v))) if a.choices else float(v)


def _float(text: Any) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


FAILURE_LETTERS = {
    'fault': 'F',
    'no contact': 'N',
    'force': 'f',
    'alignment': 'a',
    'tracking': 't',
    'refused': 'R',
}


def _cell_label(rows: Sequence[Mapping[str, Any]]) -> str:
    """Return the failure letters of a map cell ('' when all pass), most common first."""
    counts: dict[str, int] = {}
    for r in rows:
        for mode in filter(None, r['failure'].split('+')):
            counts[mode] = counts.get(mode, 0) + 1
    order = sorted(counts, key=lambda m: -counts[m])
    return ''.join(FAILURE_LETTERS.get(m, '?') for m in order)


def fault_pattern(reason: str) -> str:
    """Return a fault reason with its numbers taken out, to group cells by how they faulted."""
    return re.sub(r'(?<![\w.])[-+]?\d[\d.]*(e[-+]?\d+)?', '#', reason).strip()


def _ranges(rows: Sequence[Mapping[str, Any]], axes: Sequence[str]) -> str:
    parts = []
    for a in axes:
        vs = _axis_values(rows, a)
        unit = f' {AXES[a].unit}' if AXES[a].unit else ''
        if AXES[a].choices:
            parts.append(f'{a} in {{{", ".join(map(str, vs))}}}')
        elif len(vs) == 1:
            parts.append(f'{a} = {fmt_value(vs[0])}{unit}')
        else:
            parts.append(f'{a} {fmt_value(vs[0])}-{fmt_value(vs[-1])}{unit}')
    return ', '.join(parts)


def passing_box(rows: Sequence[Mapping[str, Any]], axes: Sequence[str]) -> list[Mapping[str, Any]]:
    """
    Return the cells of a box of axis ranges in which every cell passes ([] if none).

    Greedy: from the whole sweep, drop the end value (lowest or highest, or any value of a
    categorical axis) whose cells pass least, until every remaining cell passes.
    """
    box = list(rows)
    while box and not all(r['passed'] for r in box):
        worst: tuple[float, str, Value] | None = None
        for a in axes:
            vs = _axis_values(box, a)
            if len(vs) < 2:
                continue
            for v in vs if AXES[a].choices else {vs[0], vs[-1]}:
                sel = [r for r in box if _value(r, a) == v]
                frac = float(np.mean([r['passed'] for r in sel]))
                if worst is None or frac < worst[0]:
                    worst = (frac, a, v)
        if worst is None:
            return []
        _, a, v = worst
        box = [r for r in box if _value(r, a) != v]
    return box


def _energy_words(
    passed: Sequence[Mapping[str, Any]], failed: Sequence[Mapping[str, Any]], plan: CellPlan
) -> str:
    """Return the passivity paragraph: the energy the robot put into the surface (plant side)."""

    def span(rows: Sequence[Mapping[str, Any]], column: str) -> str:
        x = np.array([_float(r[column]) for r in rows])
        x = x[np.isfinite(x)]
        return f'{x.min() + 0.0:.3g} to {x.max() + 0.0:.3g} J' if x.size else 'n/a'

    words = (
        'Passivity at the contact, measured by the plant (the integral of -f.v at the contact '
        "point, f the ground-truth contact force on the tool, v the contact point's velocity): "
    )
    if passed:
        words += (
            f'over the passing cells the energy put into the surface ends at '
            f'{span(passed, "contact_energy")} and peaks at {span(passed, "peak_contact_energy")}'
        )
    if failed:
        words += ('; ' if passed else '') + (
            f'over the failing cells it ends at {span(failed, "contact_energy")} and peaks at '
            f'{span(failed, "peak_contact_energy")}'
        )
    return words + (
        '. A spring-damper surface holding a force F at stiffness k stores F^2/(2k); more than '
        'that went into damping and friction. A negative running value only means that the '
        "start penetration's spring pushed the tool back before the controller pressed."
    )


def summary_markdown(
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[str],
    plan: CellPlan,
    *,
    title: str = '',
    command: str = '',
    maps: Sequence[Path] = (),
) -> str:
    """Return the sweep's summary: where the paper's numbers hold, where and how it fails."""
    tol = tolerances()
    n = len(rows)
    passed = [r for r in rows if r['passed']]
    failed = [r for r in rows if not r['passed']]
    lines = [f'# {title or "phri sweep"}', '']
    if command:
        lines += ['```', command, '```', '']
    lines += [
        f'{n} cells of the scenario `{plan.scenario}` (each {plan.duration:g} s of sim: '
        f'{plan.align:g} s align, {plan.slide:g} s slide along tool y, {plan.stop:g} s stop), '
        f'axes: {_ranges(rows, axes) if rows else "none"}.',
        '',
        f"A cell **passes** when no fault latched and, from the sim's ground truth against the "
        f'command, the steady force error (mean over the last {plan.window:g} s) is at most '
        f'{tol["force_error"]:g} N, the misalignment at most {tol["alignment_error_deg"]:g} deg '
        f'and the tangential velocity error (RMS over the slide after {plan.settle:g} s) at most '
        f"{tol['tracking_error']:g} cm/s (the acceptance levels of the report's Sec. IV-C "
        'claims, Figs. 4, 5, 8).',
        '',
        f'**{len(passed)} of {n} cells pass.**',
        '',
    ]
    if not rows:
        return '\n'.join(lines)
    lines += ["## Where the paper's numbers hold", '']
    for a in axes:
        vs = _axis_values(rows, a)
        if len(vs) < 2:
            continue
        cells = []
        for v in vs:
            sel = [r for r in rows if _value(r, a) == v]
            k = sum(r['passed'] for r in sel)
            cells.append(f'{fmt_value(v)}: {k}/{len(sel)}')
        clean = [v for v in vs if all(r['passed'] for r in rows if _value(r, a) == v)]
        words = (
            f'every cell passes at {", ".join(fmt_value(v) for v in clean)}'
            if clean
            else 'no value where every cell passes'
        )
        lines.append(f'- {_axis_title(a)}: {words} (pass/cells per value: {"; ".join(cells)}).')
    box = passing_box(rows, axes)
    if box:
        lines += [
            '',
            f"**Every one of the {len(box)} cells with {_ranges(box, axes)} passes**: the paper's "
            'numbers hold there.',
        ]
    if passed:
        lines += ['', f'The passing cells span {_ranges(passed, axes)}.']
        worst = {m: max(_float(r[m]) for r in passed) for m in METRICS}
        lines += [
            f'Over them the worst steady force error is {worst["force_error"]:.3g} N, '
            f'misalignment {worst["alignment_error_deg"]:.3g} deg, velocity error '
            f'{worst["tracking_error"]:.3g} cm/s, peak force {worst["peak_force"]:.3g} N '
            f'(commanded {plan.force:g} N unless swept).'
        ]
    lines += ['', _energy_words(passed, failed, plan)]
    lines += ['', '## Where and how it fails', '']
    if not failed:
        lines.append('No cell failed.')
    groups: dict[str, list[Mapping[str, Any]]] = {}
    for r in failed:
        how = (
            f'fault: {fault_pattern(r["fault"])}'
            if r['fault']
            else f'out of tolerance: {r["failure"]}'
        )
        groups.setdefault(how, []).append(r)
    for how, sel in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        signals = sorted({m for r in sel for m in r['failure'].split('+') if m and m != 'fault'})
        times = [_float(r['fault_time']) for r in sel if r['fault_time']]
        when = f', first at t = {min(times):.2f}-{max(times):.2f} s' if times else ''
        lines.append(
            f'- {len(sel)} cell(s), {how}{when}; at {_ranges(sel, axes)}'
            + (f'; signals out of tolerance: {", ".join(signals)}' if signals else '')
            + f'; median force error {np.nanmedian([_float(r["force_error"]) for r in sel]):.3g} N'
            f', median misalignment '
            f'{np.nanmedian([_float(r["alignment_error_deg"]) for r in sel]):.3g} deg, '
            f'largest peak force {np.nanmax([_float(r["peak_force"]) for r in sel]):.3g} N.'
        )
    if maps:
        lines += ['', '## Maps', '']
        lines += [f'![{p.stem}]({p.name})' for p in maps]
    lines += [
        '',
        'Map letters: F fault, N no contact at the end, f force error, a misalignment, '
        't tracking, R refused (most common first).',
        '',
        '## Cells',
        '',
        f'All rows with every metric: `{"sweep.csv"}`.',
        '',
    ]
    return '\n'.join(lines)
