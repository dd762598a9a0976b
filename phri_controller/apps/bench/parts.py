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
The in-process parts of ``phri bench``: the model floor, the control step, the sim step, headless.

Also the machine reference every time is divided by, and the per-surface sim step rate of
``--surfaces`` (docs/bench.md says what each number means).
"""

from __future__ import annotations

import cProfile
from dataclasses import dataclass
import inspect
import time
from typing import Any, Callable

import numpy as np
from phri_controller.apps.bench.common import after_warmup, IN_CONTACT_START, stats, time_calls
from phri_controller.control.controller import controller_for, HybridController
from phri_controller.control.supervisor import InputSupervisor
from phri_controller.description.robot import RobotProfile, SENSOR_FRAME
from phri_controller.description.scenario import (
    load_scenario,
    merged,
    scenario_path,
    sim_section,
)
from phri_controller.description.timeline import Timeline
import pinocchio as pin  # type: ignore[import-untyped]

SURFACE_SCENARIOS = ('plane_frictionless', 'plane_friction', 'ball_move', 'mannequin')

# --------------------------------------------------------------------------- 7. reference


def _python_workload() -> int:
    """Run a fixed pure-Python workload: integer arithmetic, a dict, a list comprehension."""
    acc = 0
    table: dict[int, int] = {}
    for i in range(2000):
        acc = (acc * 31 + i) % 1_000_003
        table[i & 255] = acc
    return acc + sum(table.values()) + len([x for x in range(500) if x % 3])


def _numpy_workload(a: np.ndarray, b: np.ndarray, v: np.ndarray) -> float:
    """Run a fixed small-array numpy workload like a control step: 7x7 products, a solve."""
    total = 0.0
    for _ in range(20):
        m = a @ a.T + np.eye(7)
        x = np.linalg.solve(m, v)
        j = b @ x
        total += float(np.dot(j, j)) + float(np.linalg.norm(np.clip(x, -1.0, 1.0)))
    return total


def machine_reference(repeats: int) -> dict[str, Any]:
    """Return the medians (us) of the fixed pure-Python and numpy workloads."""
    rng = np.random.default_rng(0)
    a, b, v = rng.normal(size=(7, 7)), rng.normal(size=(6, 7)), rng.normal(size=7)
    py = stats(time_calls(lambda _i: _python_workload(), repeats, warmup=5))
    npy = stats(time_calls(lambda _i: _numpy_workload(a, b, v), repeats, warmup=5))
    return {'python': py, 'numpy': npy}


# --------------------------------------------------------------------------- 1. model floor


def model_floor(ctl: HybridController, q: np.ndarray, qdot: np.ndarray, n: int) -> dict:
    """
    Time Pinocchio's calls for one state, as ``RobotModel.evaluate`` makes them, without copies.

    The gravity term runs on a copy of the model with gravity (the controller keeps G^ on such a
    copy); the rest on the controller's own model and data.
    """
    rm = ctl.model
    model, data = rm.model, rm.data
    gravity_model = pin.Model(model)
    gravity_model.gravity.linear = np.array([0.0, 0.0, -9.81])
    gravity_data = gravity_model.createData()
    zero = np.zeros(model.nv)
    frame, world = rm.sensor_id, pin.LOCAL_WORLD_ALIGNED

    def pinocchio_terms(_i: int) -> None:
        pin.forwardKinematics(model, data, q, qdot, zero)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        pin.getFrameJacobian(model, data, frame, world)
        pin.getFrameClassicalAcceleration(model, data, frame, world)
        pin.crba(model, data, q)
        pin.computeGeneralizedGravity(gravity_model, gravity_data, q)
        pin.nonLinearEffects(model, data, q, qdot)

    floor = stats(time_calls(pinocchio_terms, n))
    evaluate = stats(time_calls(lambda _i: rm.evaluate(q, qdot), n))
    return {'model_floor': floor, 'model_evaluate': evaluate}


# --------------------------------------------------------------------------- 2. control step


@dataclass
class Recording:
    """The controller's inputs of a headless closed-loop run, step by step."""

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    wrench: np.ndarray
    effort: np.ndarray  # the torques the controller answered (model order)
    timed: np.ndarray  # engaged and in contact (ground truth): the steps a bench times
    wall_seconds: float
    sim_seconds: float


def record_closed_loop(scenario: str, robot: RobotProfile, seconds: float) -> Recording:
    """Run the scenario headless; record every step's inputs and answer (``run_scenario``)."""
    from phri_controller.apps.headless import run_scenario, StepInputs

    rows: list[tuple] = []
    answers: list[np.ndarray] = []

    def inject(step: StepInputs) -> None:
        if step.k > 0:  # the answer to the previous step's inputs
            answers.append(step.ctl.telemetry.effort.copy())
        in_contact = step.world.contact().in_contact
        rows.append((step.t, step.q.copy(), step.qdot.copy(), step.wrench.copy(), in_contact))

    result = run_scenario(
        scenario,
        robot=robot,
        duration=seconds,
        inject=inject,
        sample_every=100,
        sim_overrides=IN_CONTACT_START,
    )
    rows = rows[: len(answers)]
    engaged = np.array(result.trace.engaged)
    if not engaged[-1]:
        raise RuntimeError(f'{robot.name}: the recorded run is not engaged at its end')
    return Recording(
        t=np.array([r[0] for r in rows]),
        q=np.array([r[1] for r in rows]),
        qdot=np.array([r[2] for r in rows]),
        wrench=np.array([r[3] for r in rows]),
        effort=np.array(answers),
        timed=np.array([r[4] for r in rows]),
        wall_seconds=result.wall_seconds,
        sim_seconds=result.sim_seconds,
    )


class Replay:
    """
    A fresh controller fed a recording's inputs in order, as the run fed them.

    The user's commands arrive between steps from the scenario's timeline (as in
    ``run_scenario``), so the replay reproduces the recorded torques (:meth:`check`). ``run``
    may be called on consecutive ranges of steps, so two replays can be interleaved.
    """

    def __init__(
        self,
        scenario: str,
        robot: RobotProfile,
        rec: Recording,
        overrides: dict[str, Any] | None = None,
    ) -> None:
        from phri_controller.apps.headless import UserSide

        sc = load_scenario(scenario)
        self.robot = robot
        self.ctl = controller_for(sc, robot, overrides)
        self.sup = InputSupervisor(self.ctl)
        self.user = UserSide(Timeline.from_dict(sc['runner']), self.sup)
        self.rec = rec
        self.worst = 0.0  # largest difference to the recorded torques so far, N*m

    def run(self, start: int, stop: int, profile: cProfile.Profile | None = None) -> list[float]:
        """Replay steps [start, stop); return the times (s) of those engaged and in contact."""
        rec, ctl, sup = self.rec, self.ctl, self.sup
        clock = time.perf_counter
        times = []
        for k in range(start, stop):
            t, q, qdot, wrench = rec.t[k], rec.q[k], rec.qdot[k], rec.wrench[k]
            timed = bool(rec.timed[k]) and ctl.engaged
            if deliver(sup, k, t, q, qdot, wrench):
                self.user.send(t, None, k)
                continue
            if timed and profile is not None:
                profile.enable()
            a = clock()
            ctl.update(t, q, qdot, sup.wrench)
            b = clock()
            if timed and profile is not None:
                profile.disable()
            if timed:
                times.append(b - a)
            diff = float(np.max(np.abs(ctl.telemetry.effort - rec.effort[k])))
            self.worst = max(self.worst, diff)
            self.user.send(t, None, k)
        return times

    def check(self) -> None:
        """Raise RuntimeError unless every replayed step answered the recorded torques."""
        if self.worst > 1e-9:
            raise RuntimeError(
                f'{self.robot.name}: the replay differs from the run by {self.worst:g} N*m'
            )


def replay(
    scenario: str, robot: RobotProfile, rec: Recording, profile: cProfile.Profile | None = None
) -> tuple[np.ndarray, int]:
    """
    Feed the recorded inputs to a fresh controller as the run did; return the timed updates (s).

    RuntimeError if the replay does not reproduce the recorded torques. Only steps that were
    engaged and in contact are returned (and profiled); the second value is how many of them
    there were, before the warm-up was dropped.
    """
    run = Replay(scenario, robot, rec)
    times = run.run(0, len(rec.t), profile)
    run.check()
    return after_warmup(times), len(times)


def deliver(
    sup: InputSupervisor, k: int, t: float, q: np.ndarray, qdot: np.ndarray, wrench: np.ndarray
) -> bool:
    """
    Give the supervisor the step's messages as ``run_scenario`` does; True if it also stepped.

    The first step goes through the supervisor whole (so it has seen a joint state and accepts
    the engage: True); later ones only note the joint state (False), so the caller can time
    ``HybridController.update`` alone.
    """
    sup.on_wrench(wrench, SENSOR_FRAME, t)
    if k == 0:
        sup.on_joint_state(sup.ctl.robot.joints, q, qdot, t)
        return True
    sup.watchdog.note_joint_state(t, None)
    return False


# --------------------------------------------------------------------------- 3. sim step


class SimLoop:
    """
    A closed loop of a world and its controller in which each ``SimWorld.step`` is timed.

    The controller closes the loop untimed; only steps taken engaged and with the tool on the
    surface are timed. ``run`` may be called on consecutive ranges of steps, so two loops can
    be interleaved.
    """

    def __init__(
        self, scenario: str, robot: RobotProfile, client_factory: Callable[..., Any] | None = None
    ) -> None:
        from phri_controller.apps.headless import UserSide
        from sim_bridge.world import SimConfig, SimWorld

        sc = load_scenario(scenario)
        sc['sim_bridge'] = merged(sc['sim_bridge'], IN_CONTACT_START)
        config = SimConfig.from_dict(sim_section(sc, robot), robot)
        if client_factory is None:  # the world's own default client
            client_factory = inspect.signature(SimWorld).parameters['client_factory'].default
        self._factory = client_factory
        self.client: Any = None
        self.world = SimWorld(config, robot, client_factory=self._make_client)
        self.ctl = controller_for(sc, robot)
        self.sup = InputSupervisor(self.ctl)
        self.user = UserSide(Timeline.from_dict(sc['runner']), self.sup)
        self.effort = np.empty(robot.n)

    def _make_client(self, **kwargs: Any) -> Any:
        """Make the world's PyBullet client and keep it (the bench steps its engine bare)."""
        self.client = self._factory(**kwargs)
        return self.client

    def run(self, start: int, stop: int) -> list[float]:
        """Close the loop over steps [start, stop); return the timed world steps (s)."""
        world, ctl, sup, effort = self.world, self.ctl, self.sup, self.effort
        clock = time.perf_counter
        times = []
        for k in range(start, stop):
            t = k * world.dt
            q, qdot, _ = world.joint_state()
            if deliver(sup, k, t, q, qdot, world.measured_wrench()):
                command = ctl.telemetry.effort[ctl.command_order]
            else:
                command = ctl.update(t, q, qdot, sup.wrench)
            effort[ctl.command_order] = command
            self.user.send(t, None, k)
            timed = ctl.engaged and world.contact().in_contact
            a = clock()
            world.step(effort)
            if timed:
                times.append(clock() - a)
        return times

    def close(self) -> None:
        self.world.close()


def sim_step(scenario: str, robot: RobotProfile, seconds: float) -> dict:
    """
    Time ``SimWorld.step`` in contact within a closed loop, then bare ``stepSimulation``.

    After the timed steps, the same world is stepped with PyBullet's ``stepSimulation`` alone
    (the torques of the last step stay set, no contact force, no sensor): the physics engine's
    floor for this arm and surface.
    """
    loop = SimLoop(scenario, robot)
    try:
        times = loop.run(0, int(round(seconds / loop.world.dt)))
        client = loop.client
        bare = time_calls(lambda _i: client.stepSimulation(), max(len(times), 1000))
    finally:
        loop.close()
    step = after_warmup(times)
    if step.size == 0:
        raise RuntimeError(f'{robot.name}: the tool never touched the surface in {seconds} s')
    return {'sim_step': stats(step), 'sim_bare_step': stats(bare)}


# --------------------------------------------------------------------------- 4. headless


def headless(scenario: str, robot: RobotProfile, seconds: float) -> dict[str, float]:
    """Return the real-time factor of ``run_scenario`` (sim and controller in one process)."""
    from phri_controller.apps.headless import run_scenario

    run = run_scenario(scenario, robot=robot, duration=seconds, sample_every=100)
    return {
        'sim_seconds': run.sim_seconds,
        'wall_seconds': run.wall_seconds,
        'rtf': run.sim_seconds / run.wall_seconds,
    }


# --------------------------------------------------------------------------- --surfaces


def _steps_per_second(world: Any, steps: int, hold: bool) -> dict[str, float]:
    """
    Step ``world`` ``steps`` times; return its steps per wall second and per CPU second.

    ``hold``: the sim's position hold (no command), else a gravity-compensating effort. On a
    shared machine the CPU rate is the one that says what the code costs.
    """
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        world.step(None if hold else world.gravity_torque())
        world.measured_wrench()
    return {
        'steps_per_second': steps / (time.perf_counter() - wall),
        'steps_per_cpu_second': steps / (time.process_time() - cpu),
    }


def sim_surfaces(robot: RobotProfile, steps: int) -> dict[str, dict[str, Any]]:
    """
    Return the sim's step rate on each scenario's surface, holding and under an effort command.

    Each scenario's world as configured (contact force, joint friction, noise), from its own
    start; the world is reset between the two commands.
    """
    from sim_bridge.world import world_for

    out: dict[str, dict[str, Any]] = {}
    for name in SURFACE_SCENARIOS:
        with world_for(load_scenario(str(scenario_path(name))), robot) as world:
            held = _steps_per_second(world, steps, hold=True)
            world.reset()
            commanded = _steps_per_second(world, steps, hold=False)
            surface = world.config.surface.kind
        out[name] = {'surface': surface, 'hold': held, 'effort': commanded}
    return out
