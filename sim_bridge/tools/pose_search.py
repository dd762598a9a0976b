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
Search for start postures of a robot profile (a developer tool, not used at run time).

``python -m sim_bridge.tools.pose_search ROBOT plane|ball|mannequin [--tilt DEG] [--axis x|y]
[--near POSTURE] [--xmin M] [--seed N] [--samples N]`` samples configurations of the profile's
arm with Pinocchio (uniformly within the joint limits, or around one of its postures with
``--near``) and keeps those where

* the tool tip is in front of the robot (base x > ``--xmin``) and points roughly down at a
  surface in front of the robot (plane, mannequin) or forward/down (ball),
* gravity leaves every joint a margin (max |G_i| / limit_i small),
* the scenario's motion (plane: +/-22.5 cm along the aligned tool y; ball: +/-15 cm along the
  aligned tool x over the ball; mannequin: +/-4 cm in x and y) is reachable by damped
  least-squares IK with joint-limit margin and no near-singularity (sigma_min of J),

and prints the best as a posture for the profile's ``postures`` section. Baxter's came from
``baxter plane --xmin 0.45`` and ``baxter ball --tilt 25 --axis y --xmin 0.45``, the Panda's
and the JACO2's from ``--near home --samples 30000 --xmin 0.35`` (plane: ``--tilt 15``).
"""

from __future__ import annotations

import argparse

import numpy as np
from phri_controller.description.robot import (
    build_urdf,
    load_robot,
    RobotProfile,
    TOOL_FRAME,
)
import pinocchio as pin
from sim_bridge.surfaces import rotation_about

LIMIT_MARGIN = 0.15  # rad
NEAR_SIGMA = 0.6  # rad: the spread of the samples around a posture (--near)


class Arm:
    """A robot profile's arm with its tool in Pinocchio: poses, gravity ratio, IK and limits."""

    def __init__(self, robot: RobotProfile):
        self.robot = robot
        self.model = pin.buildModelFromXML(build_urdf(robot))
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(TOOL_FRAME)
        self.lo, self.hi = self.model.lowerPositionLimit, self.model.upperPositionLimit
        self.lim = self.model.effortLimit
        self.tool = robot.tool

    def pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.fid].copy()

    def gravity_ratio(self, q: np.ndarray) -> float:
        return float(
            np.max(np.abs(pin.computeGeneralizedGravity(self.model, self.data, q)) / self.lim)
        )

    def sigma_min(self, q: np.ndarray) -> float:
        j = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL_WORLD_ALIGNED)
        return float(np.linalg.svd(j, compute_uv=False)[-1])

    def ik(self, q0: np.ndarray, target: pin.SE3, iters: int = 80) -> np.ndarray | None:
        q = q0.copy()
        for _ in range(iters):
            err = pin.log6(self.pose(q).inverse() * target).vector
            if np.linalg.norm(err) < 1e-5:
                return q
            j = pin.computeFrameJacobian(self.model, self.data, q, self.fid, pin.LOCAL)
            dq = j.T @ np.linalg.solve(j @ j.T + 1e-4 * np.eye(6), err)
            q = np.clip(q + dq, self.lo, self.hi)
        return (
            q if np.linalg.norm(pin.log6(self.pose(q).inverse() * target).vector) < 1e-4 else None
        )

    def path_ok(self, q0: np.ndarray, targets: list[pin.SE3]) -> tuple[bool, float]:
        """Follow the targets from q0; (reachable with margins, worst margin score)."""
        q, worst = q0.copy(), np.inf
        for t in targets:
            q = self.ik(q, t)
            if q is None:
                return False, 0.0
            margin = float(np.min(np.minimum(q - self.lo, self.hi - q)))
            if margin < LIMIT_MARGIN or self.gravity_ratio(q) > 0.6:
                return False, 0.0
            worst = min(worst, self.sigma_min(q))
        return worst > 0.05, worst


def motion_targets(
    arm: Arm, q0: np.ndarray, kind: str, tilt: float, axis: np.ndarray
) -> list[list[pin.SE3]]:
    """Tool poses along the scenario's motion, from the aligned start pose, both directions."""
    start = arm.pose(q0)
    aligned = pin.SE3(start.rotation @ rotation_about(axis, np.radians(tilt)), start.translation)
    paths = []
    if kind == 'plane':
        for sign in (1.0, -1.0):
            paths.append(
                [
                    pin.SE3(
                        aligned.rotation, aligned.translation + sign * s * aligned.rotation[:, 1]
                    )
                    for s in np.linspace(0, 0.225, 10)
                ]
            )
    elif kind == 'ball':
        radius = 0.325 + arm.tool.r_R
        centre = aligned.translation + radius * aligned.rotation[:, 2]
        for sign in (1.0, -1.0):
            path = []
            for s in np.linspace(0, 0.15, 8):
                r = rotation_about(aligned.rotation[:, 1], -sign * s / 0.325)
                path.append(
                    pin.SE3(r @ aligned.rotation, centre + r @ (aligned.translation - centre))
                )
            paths.append(path)
    else:
        for d in ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]):
            off = aligned.rotation @ np.array(d, dtype=float)
            paths.append(
                [
                    pin.SE3(aligned.rotation, aligned.translation + s * off)
                    for s in np.linspace(0, 0.04, 4)
                ]
            )
    return paths


def search(
    robot: RobotProfile,
    kind: str,
    tilt: float,
    axis: np.ndarray,
    *,
    near: str | None,
    xmin: float,
    seed: int,
    samples: int,
) -> None:
    arm = Arm(robot)
    rng = np.random.default_rng(seed)
    want = (
        np.array([0.0, 0.0, -1.0])
        if kind != 'ball'
        else np.array([0.7, 0.0, -0.7]) / np.sqrt(0.98)
    )
    nominal = None if near is None else np.array(robot.posture(near))
    cands = []
    for _ in range(samples):
        if nominal is None:
            q = rng.uniform(arm.lo + 0.3, arm.hi - 0.3)
        else:
            q = np.clip(
                nominal + rng.normal(0.0, NEAR_SIGMA, len(nominal)), arm.lo + 0.2, arm.hi - 0.2
            )
        pose = arm.pose(q)
        if pose.rotation[:, 2] @ want < 0.93 or pose.translation[0] < xmin:
            continue  # in front of the robot, pointing the right way
        g = arm.gravity_ratio(q)
        if g > 0.45:
            continue
        score = g - 0.5 * arm.sigma_min(q)
        if nominal is not None:
            score += 0.05 * float(np.linalg.norm(q - nominal))
        cands.append((score, q))
    cands.sort(key=lambda c: c[0])
    print(f'{len(cands)} candidates pass orientation/gravity')
    for _score, q in cands[:80]:
        results = [arm.path_ok(q, path) for path in motion_targets(arm, q, kind, tilt, axis)]
        if all(ok for ok, _ in results):
            tip = arm.pose(q).translation
            print(
                f'gravity ratio {arm.gravity_ratio(q):.2f}, sigma_min {arm.sigma_min(q):.3f}, '
                f'worst on path {min(w for _, w in results):.3f}, tip {np.round(tip, 3)}'
            )
            print('posture: [' + ', '.join(f'{v:.4f}' for v in q) + ']')
            return
    print('nothing found; raise --samples')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('robot', help='robot profile name or YAML path')
    ap.add_argument('kind', choices=('plane', 'ball', 'mannequin'))
    ap.add_argument('--tilt', type=float, default=15.0)
    ap.add_argument('--axis', choices=('x', 'y'), default='x')
    ap.add_argument('--near', default=None, help='sample around this posture of the profile')
    ap.add_argument('--xmin', type=float, default=0.45, help='tool tip at least this far ahead, m')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--samples', type=int, default=20000)
    a = ap.parse_args()
    search(
        load_robot(a.robot),
        a.kind,
        a.tilt,
        np.array([1.0, 0, 0]) if a.axis == 'x' else np.array([0, 1.0, 0]),
        near=a.near,
        xmin=a.xmin,
        seed=a.seed,
        samples=a.samples,
    )


if __name__ == '__main__':
    main()
