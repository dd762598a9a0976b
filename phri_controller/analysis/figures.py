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

"""The report's figures, like the paper's, from a run's signals (matplotlib's Agg canvas)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np
from phri_controller.analysis import metrics as mx
from phri_controller.analysis.judge import Thresholds
from phri_controller.analysis.signals import Signals


def _figure(nrows: int, title: str, height: float = 2.3) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 0.6 + height * nrows), dpi=110, layout='constrained')
    axes = [fig.add_subplot(nrows, 1, i + 1) for i in range(nrows)]
    for ax in axes[1:]:
        ax.sharex(axes[0])
    fig.suptitle(title, fontsize=11)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time since timeline start [s] (sim time)')
    return fig, axes


def _mark_phases(axes: list[Any], phases: list[mx.Phase]) -> None:
    for i, ax in enumerate(axes):
        for p in phases[1:]:
            ax.axvline(p.start, color='0.45', linestyle='--', linewidth=0.8)
        if i == 0:
            for p in phases:
                ax.annotate(
                    p.name,
                    xy=(p.start, 1.0),
                    xycoords=('data', 'axes fraction'),
                    xytext=(2, -10),
                    textcoords='offset points',
                    fontsize=7,
                    color='0.3',
                )


def _save(fig: Any, path: Path) -> Path:
    for ax in fig.axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc='best', ncol=2)
    fig.savefig(path)
    return path


def _plot(
    ax: Any,
    sig: tuple[np.ndarray, np.ndarray] | None,
    label: str,
    column: int | None = None,
    scale: float = 1.0,
    **style: Any,
) -> bool:
    if sig is None or sig[0].size == 0:
        return False
    t, v = sig
    y = v if column is None else v[:, column]
    ax.plot(t, y * scale, label=label, linewidth=style.pop('linewidth', 1.0), **style)
    return True


def figure_force(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 4/10/15/21/27: pressing force vs desired, force error, friction forces."""
    if not any(s.get(f'force_press_{n}') for n in ('filtered', 'raw', 'truth')):
        return None
    fig, (a0, a1, a2) = _figure(3, 'Contact force (environment on tool; pressing force = -f_z)')
    _plot(a0, s.get('force_press_raw'), 'measured, raw /wrist_ft', color='0.75', linewidth=0.5)
    _plot(a0, s.get('force_press_truth'), 'ground truth', color='tab:green', linewidth=0.8)
    _plot(a0, s.get('force_press_filtered'), 'measured, filtered', color='tab:blue')
    _plot(
        a0,
        s.get('force_desired'),
        "desired: the user's command, ramped",
        color='k',
        linestyle='--',
    )
    _plot(
        a0,
        s.get('force_desired_controller'),
        "the controller's own f_d",
        color='tab:orange',
        linestyle=':',
    )
    a0.set_ylabel('f_press [N]')
    _plot(a1, s.get('force_error_truth'), 'ground truth', color='tab:green', linewidth=0.8)
    _plot(a1, s.get('force_error_filtered'), 'filtered', color='tab:blue')
    a1.axhline(0.0, color='k', linewidth=0.6)
    a1.set_ylabel('f_press - f_d [N]')
    f = s.get('force_filtered') or s.get('force_raw')
    _plot(a2, f, 'f_x', column=0, color='tab:red')
    _plot(a2, f, 'f_y', column=1, color='tab:purple')
    a2.set_ylabel('tangential (friction) force [N]')
    _mark_phases([a0, a1, a2], phases)
    return _save(fig, path)


def figure_torque(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 16/22/28: measured torques vs the desired torque tau_d = r_d x f."""
    tau = s.get('torque_filtered') or s.get('torque_raw')
    if tau is None:
        return None
    fig, (a0, a1) = _figure(2, 'Torque at the sensor (filtered) vs desired')
    tau_d = s.get('torque_desired')
    for i, (axis, color) in enumerate(zip('xyz', ('tab:red', 'tab:purple', 'tab:blue'))):
        _plot(a0, tau, f'tau_{axis}', column=i, color=color)
        _plot(a0, tau_d, f'tau_d,{axis}', column=i, color=color, linestyle='--')
    a0.set_ylabel('torque [N*m]')
    if not _plot(a1, s.get('torque_error_xy'), '|tau_xy - tau_d,xy|', color='tab:orange'):
        _plot(a1, s.get('torque_xy'), '|tau_xy|', color='tab:orange')
    a1.set_ylabel('tilting torque error [N*m]')
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_velocity(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 5/12/17/23/29: tangential velocity (tool frame) vs desired."""
    if s.get('velocity') is None:
        return None
    fig, axes = _figure(3, 'Tangential velocity in the tool frame')
    for i, axis in enumerate('xy'):
        _plot(
            axes[i],
            s.get('velocity'),
            f'v_{axis} measured',
            column=i,
            scale=100.0,
            color='tab:blue',
        )
        _plot(
            axes[i],
            s.get('velocity_desired_held'),
            f'v_d,{axis}',
            column=i,
            scale=100.0,
            color='k',
            linestyle='--',
        )
        axes[i].set_ylabel(f'v_{axis} [cm/s]')
    _plot(axes[2], s.get('velocity_error'), 'e_v,x', column=0, scale=100.0, color='tab:red')
    _plot(axes[2], s.get('velocity_error'), 'e_v,y', column=1, scale=100.0, color='tab:purple')
    axes[2].set_ylabel('v_d - v [cm/s]')
    _mark_phases(axes, phases)
    return _save(fig, path)


def figure_position(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 6/18/24/30: integral of v_d vs integral of measured v_e (tool frame), and error."""
    if s.get('position') is None:
        return None
    fig, axes = _figure(3, 'Position tracking along the path (integrals of tool-frame velocities)')
    for i, axis in enumerate('xy'):
        _plot(
            axes[i],
            s.get('position'),
            f'x_{axis} = int v_e,{axis} dt',
            column=i,
            scale=100.0,
            color='tab:blue',
        )
        _plot(
            axes[i],
            s.get('position_from_pose'),
            'from tool pose',
            column=i,
            scale=100.0,
            color='tab:green',
            linewidth=0.8,
            linestyle=':',
        )
        _plot(
            axes[i],
            s.get('position_desired'),
            f"x_d,{axis} = int v_d,{axis} dt (controller's reference)",
            column=i,
            scale=100.0,
            color='k',
            linestyle='--',
        )
        _plot(
            axes[i],
            s.get('position_desired_commanded'),
            f'int of the commanded v_{axis}',
            column=i,
            scale=100.0,
            color='tab:orange',
            linewidth=0.8,
            linestyle='-.',
        )
        axes[i].set_ylabel(f'{axis} [cm]')
    commanded = s.get('position_error_commanded') is not None
    error = 'position_error_commanded' if commanded else 'position_error'
    _plot(axes[2], s.get(error), 'e_x', column=0, scale=100.0, color='tab:red')
    _plot(axes[2], s.get(error), 'e_y', column=1, scale=100.0, color='tab:purple')
    axes[2].set_ylabel('commanded - x [cm]' if commanded else 'x_d - x [cm]')
    _mark_phases(axes, phases)
    return _save(fig, path)


def figure_quaternion(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Figs. 7/11: misalignment quaternion q (eq. 27/28) or error e (eq. 57), and its norm."""
    if s.get('quaternion') is None:
        return None
    fig, (a0, a1, a2) = _figure(
        3, 'Misalignment quaternion (q of eq. 27/28, or e of eq. 57)', height=2.0
    )
    for i, (axis, color) in enumerate(zip('xyz', ('tab:red', 'tab:purple', 'tab:blue'))):
        _plot(a0, s.get('quaternion'), f'q_{axis}', column=i, color=color)
    a0.set_ylabel('vector part')
    _plot(a1, s.get('quaternion'), 'q_0', column=3, color='0.3')
    a1.set_ylabel('scalar part')
    _plot(
        a2, s.get('quaternion_norm'), "||q|| (vector part), the controller's", color='tab:orange'
    )
    _plot(
        a2,
        s.get('quaternion_error_truth'),
        '||e|| from the ground-truth wrench',
        color='tab:green',
        linewidth=0.8,
    )
    a2.set_ylabel('norm')
    _mark_phases([a0, a1, a2], phases)
    return _save(fig, path)


def figure_alignment(
    s: Signals, phases: list[mx.Phase], path: Path, th: Thresholds
) -> Path | None:
    """Figs. 8/13/19/25/31: misalignment angle (ground truth) and the equivalent lever."""
    if (
        s.get('misalignment_deg') is None
        and s.get('lever_filtered_m') is None
        and s.get('lever_truth_m') is None
    ):
        return None
    fig, (a0, a1) = _figure(
        2, 'Alignment: angle between tool z and inward surface normal; equivalent lever'
    )
    if _plot(
        a0, s.get('misalignment_deg'), 'arccos(-n_z) from /sim/surface_normal', color='tab:blue'
    ):
        a0.axhline(
            th.align_deg,
            color='tab:red',
            linestyle=':',
            linewidth=0.8,
            label=f'{th.align_deg:g} deg',
        )
    a0.set_ylabel('misalignment [deg]')
    _plot(
        a1,
        s.get('lever_truth_m'),
        'ground-truth wrench',
        scale=1000.0,
        color='tab:green',
        linewidth=0.8,
    )
    _plot(a1, s.get('lever_filtered_m'), 'filtered wrench', scale=1000.0, color='tab:blue')
    a1.set_ylabel('r_tan = |tau_xy|/|F_z| [mm]')
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_sliding_surface(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Fig. 14: the sliding surface S (eq. 18), one line per joint."""
    sig = s.get('sliding_surface_joints')
    if sig is None:
        return None
    fig, (a0,) = _figure(1, 'Sliding surface S (eq. 18)', height=3.0)
    names = s.joints.names
    for i in range(sig[1].shape[1]):
        label = names[i] if sig[1].shape[1] == len(names) else f'S_{i + 1}'
        _plot(a0, sig, label, column=i)
    a0.set_ylabel('S_i [rad/s]')
    _mark_phases([a0], phases)
    return _save(fig, path)


def figure_passivity(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """
    Thms.

    5 and 9: W(t), W(t) - int v_d^T B_e v_d and the energy-tank level.
    """
    sig = s.get('passivity')
    if sig is None:
        return None
    fig, (a0, a1) = _figure(2, 'Passivity: energy delivered to the environment')
    _plot(a0, sig, 'W (Thm. 5)', column=0, color='tab:blue')
    _plot(a0, sig, 'W - int v_d^T B_e v_d (Thm. 9)', column=1, color='tab:orange')
    a0.set_ylabel('energy [J]')
    _plot(a1, sig, 'energy tank', column=2, color='tab:green')
    a1.set_ylabel('tank [J]')
    _mark_phases([a0, a1], phases)
    return _save(fig, path)


def figure_efforts(s: Signals, phases: list[mx.Phase], path: Path) -> Path | None:
    """Commanded joint efforts as a share of each joint's URDF limit."""
    sig = s.get('efforts')
    if sig is None:
        return None
    fig, (a0,) = _figure(1, 'Commanded joint efforts vs URDF limits', height=3.0)
    names = s.joints.names
    width = sig[1].shape[1]
    limits = s.joints.effort_limits if width == len(names) else np.full(width, np.nan)
    for i in range(width):
        if np.isfinite(limits[i]):
            a0.plot(
                sig[0],
                100.0 * sig[1][:, i] / limits[i],
                linewidth=0.9,
                label=f'{names[i]} (limit {limits[i]:g} N*m)',
            )
        else:
            a0.plot(sig[0], sig[1][:, i], linewidth=0.9, label=f'joint {i} [N*m]')
    for y in (-100.0, 100.0):
        a0.axhline(y, color='tab:red', linestyle=':', linewidth=0.8)
    a0.set_ylabel('tau / tau_max [%]')
    _mark_phases([a0], phases)
    return _save(fig, path)


FIGURES: tuple[tuple[str, str, str], ...] = (
    ('force', 'force.png', 'Contact force (paper Figs. 4, 10, 15, 21, 27)'),
    ('torque', 'torque.png', 'Torques (Figs. 16, 22, 28)'),
    ('velocity', 'velocity.png', 'Tangential velocity tracking (Figs. 5, 12, 17, 23, 29)'),
    ('position', 'position.png', 'Position tracking and error (Figs. 6, 18, 24, 30)'),
    ('quaternion', 'quaternion.png', 'Misalignment quaternion / quaternion error (Figs. 7, 11)'),
    (
        'alignment',
        'alignment.png',
        'Misalignment angle and equivalent lever (Figs. 8, 13, 19, 25, 31)',
    ),
    ('sliding_surface', 'sliding_surface.png', 'Sliding surface S (Fig. 14)'),
    ('passivity', 'passivity.png', 'Passivity energy (Thms. 5, 9) and energy tank'),
    ('efforts', 'efforts.png', 'Joint efforts vs limits'),
)


def make_figures(
    s: Signals, phases: list[mx.Phase], out_dir: Path, th: Thresholds
) -> tuple[dict[str, Path], list[str]]:
    """Write every figure whose data exists; returns {key: path} and problems."""
    makers: dict[str, Callable[[Path], Path | None]] = {
        'force': lambda p: figure_force(s, phases, p),
        'torque': lambda p: figure_torque(s, phases, p),
        'velocity': lambda p: figure_velocity(s, phases, p),
        'position': lambda p: figure_position(s, phases, p),
        'quaternion': lambda p: figure_quaternion(s, phases, p),
        'alignment': lambda p: figure_alignment(s, phases, p, th),
        'sliding_surface': lambda p: figure_sliding_surface(s, phases, p),
        'passivity': lambda p: figure_passivity(s, phases, p),
        'efforts': lambda p: figure_efforts(s, phases, p),
    }
    written: dict[str, Path] = {}
    problems: list[str] = []
    for key, filename, _ in FIGURES:
        try:
            path = makers[key](out_dir / filename)
        except Exception as exc:  # noqa: BLE001 - one broken figure must not lose the report
            problems.append(f'figure {filename} failed: {type(exc).__name__}: {exc}')
            continue
        if path is not None:
            written[key] = path
    return written, problems
