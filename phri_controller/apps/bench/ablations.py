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
The ablations of ``phri bench``: each in-process optimisation off and on, interleaved in one run.

(a) ``compiled_step``, the numba step vs the pure reference, replayed like the control step;
(b) ``bound_client``, ``SimWorld.step`` on the bound client vs pybullet_utils' ``BulletClient``;
(c) ``crba_mirror``, a micro-benchmark of the two mirrors of crba's matrix.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np
from phri_controller.apps.bench.common import after_warmup, stats, WARMUP
from phri_controller.apps.bench.parts import Recording, Replay, SimLoop
from phri_controller.control.controller import HybridController
from phri_controller.description.robot import RobotProfile
import pinocchio as pin  # type: ignore[import-untyped]

ABLATION_BLOCK = 250  # steps per block of an interleaved off/on comparison


def interleave(
    off: Callable[[int, int], list[float]],
    on: Callable[[int, int], list[float]],
    steps: int,
    block: int,
) -> tuple[list[float], list[float], int]:
    """
    Run ``off`` and ``on`` over steps [0, steps) in alternating blocks; return their times.

    Each block of ``block`` steps runs on both, the one that goes first alternating (off on,
    on off, off on, ...), so a change of the machine's load during the run falls on both alike.
    The third value is the number of blocks.
    """
    times: dict[str, list[float]] = {'off': [], 'on': []}
    variants = {'off': off, 'on': on}
    blocks = 0
    for j, start in enumerate(range(0, steps, block)):
        stop = min(start + block, steps)
        for key in ('off', 'on') if j % 2 == 0 else ('on', 'off'):
            times[key].extend(variants[key](start, stop))
        blocks += 1
    return times['off'], times['on'], blocks


def ablation(off: np.ndarray, on: np.ndarray, blocks: int, block: int, **what: str) -> dict:
    """Return the stats of both variants and the speedups (off / on) of median and p99."""
    a, b = stats(off), stats(on)
    return {
        **what,
        'off': a,
        'on': b,
        'speedup_median': a['median_us'] / b['median_us'],
        'speedup_p99': a['p99_us'] / b['p99_us'],
        'blocks': blocks,
        'block_size': block,
    }


def _qualname(fn: Any) -> str:
    return f'{fn.__module__}.{fn.__qualname__}'


def ablate_control_step(scenario: str, robot: RobotProfile, rec: Recording) -> dict:
    """
    Time (a): ``HybridController.update`` with the numba step (on), the pure reference (off).

    Two fresh controllers, ``compiled_step`` false and true, replay the same recording in
    interleaved blocks; both must reproduce the recorded torques.
    """
    off = Replay(scenario, robot, rec, {'compiled_step': False})
    on = Replay(scenario, robot, rec, {'compiled_step': True})
    t_off, t_on, blocks = interleave(off.run, on.run, len(rec.t), ABLATION_BLOCK)
    off.check()
    on.check()
    return ablation(
        after_warmup(t_off),
        after_warmup(t_on),
        blocks,
        ABLATION_BLOCK,
        what='HybridController.update replayed in contact: compiled_step false vs true',
        off_impl=_qualname(off.ctl._contact_torque),  # noqa: SLF001 (which step really ran)
        on_impl=_qualname(on.ctl._contact_torque),  # noqa: SLF001
    )


def ablate_sim_client(scenario: str, robot: RobotProfile, seconds: float) -> dict:
    """
    Time (b): ``SimWorld.step`` on the bound client (on), on the plain BulletClient (off).

    Two identical closed loops run in interleaved blocks; the physics is the same, so both must
    end in the same joint state (RuntimeError otherwise).
    """
    from pybullet_utils.bullet_client import BulletClient

    off = SimLoop(scenario, robot, BulletClient)
    on = SimLoop(scenario, robot)
    try:
        steps = int(round(seconds / on.world.dt))
        t_off, t_on, blocks = interleave(off.run, on.run, steps, ABLATION_BLOCK)
        q_off, q_on = off.world.joint_state()[0], on.world.joint_state()[0]
        if not np.array_equal(q_off, q_on):
            raise RuntimeError(
                f'{robot.name}: the two clients diverged by {np.max(np.abs(q_off - q_on)):g} rad'
            )
        impl = (type(off.client).__name__, type(on.client).__name__)
    finally:
        off.close()
        on.close()
    if not t_on:
        raise RuntimeError(f'{robot.name}: the tool never touched the surface in {seconds} s')
    return ablation(
        after_warmup(t_off),
        after_warmup(t_on),
        blocks,
        ABLATION_BLOCK,
        what='SimWorld.step in contact: pybullet_utils BulletClient vs the bound client',
        off_impl=impl[0],
        on_impl=impl[1],
    )


def mirror_tril(out: np.ndarray, m: np.ndarray, lower: tuple[np.ndarray, np.ndarray]) -> None:
    """Mirror crba's upper triangle the plain way, by ``np.tril_indices`` fancy indexing."""
    out[:] = m
    out[lower] = out.T[lower]


def mirror_flat(out: np.ndarray, m: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    """Mirror crba's upper triangle with precomputed flat indices (``RobotModel.evaluate``)."""
    np.copyto(out, m)
    flat = out.reshape(-1)
    flat[lower] = flat[upper]


def ablate_crba_mirror(ctl: HybridController, q: np.ndarray, n: int) -> dict:
    """
    Time (c): a micro-benchmark of the two ways to mirror crba's matrix, on one matrix.

    Not a switch in model.py: the mirror is two lines inside ``RobotModel.evaluate``. Both
    functions get pin.crba's output at a recorded in-contact state, interleaved in blocks, and
    must give the same matrix as ``RobotModel.evaluate`` (RuntimeError otherwise).
    """
    rm = ctl.model
    pin.crba(rm.model, rm.data, q)
    m = np.array(rm.data.M)
    nv = m.shape[0]
    lower = np.tril_indices(nv, -1)
    lower_flat = rm._lower_flat  # noqa: SLF001 (the model's own precomputed indices)
    upper_flat = rm._upper_flat  # noqa: SLF001
    out_off, out_on = np.empty((nv, nv)), np.empty((nv, nv))

    def timed(fn: Callable[[], None]) -> Callable[[int, int], list[float]]:
        def run(start: int, stop: int) -> list[float]:
            clock = time.perf_counter
            times = []
            for _ in range(start, stop):
                a = clock()
                fn()
                times.append(clock() - a)
            return times

        return run

    def off() -> None:
        mirror_tril(out_off, m, lower)

    def on() -> None:
        mirror_flat(out_on, m, lower_flat, upper_flat)

    block = max(1, n // 20)
    t_off, t_on, blocks = interleave(timed(off), timed(on), n + WARMUP, block)
    reference = rm.evaluate(q, np.zeros(nv)).M
    if not (np.array_equal(out_off, reference) and np.array_equal(out_on, reference)):
        raise RuntimeError('the two crba mirrors disagree with RobotModel.evaluate')
    return ablation(
        np.array(t_off[WARMUP:]),
        np.array(t_on[WARMUP:]),
        blocks,
        block,
        what=f'micro-benchmark, the mirror alone on one {nv}x{nv} crba matrix: '
        'np.tril_indices fancy indexing vs precomputed flat indices',
        off_impl=_qualname(mirror_tril),
        on_impl=_qualname(mirror_flat),
    )
