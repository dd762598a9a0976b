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
What every part of ``phri bench`` shares: the run's sizes, per-iteration statistics, profile text.

Also the environment of a measured ROS graph, adopted by this process so its own nodes join it.
"""

from __future__ import annotations

import cProfile
from dataclasses import dataclass
import io
import math
from pathlib import Path
import pstats
import time
from typing import Any, Callable

import numpy as np
from phri_controller.ros_common.environment import adopt_ros_environment, ros_environment

SCENARIO = 'plane_friction'
# The timed closed loops start pressing (1 mm in), so that their steps are the contact steps a
# bench times; the scenarios themselves start 1 cm in free space (the engage flow).
IN_CONTACT_START = {'surface': {'placement': {'depth': 0.001}}}
ROBOTS = ('baxter', 'panda', 'jaco2')
WARMUP = 200  # untimed iterations before every timed loop
PROFILE_TOP = 30  # rows of a profile


@dataclass(frozen=True)
class Sizes:
    """How long each part runs (``--quick`` shrinks everything)."""

    iterations: int  # timed iterations of the micro benchmarks (model floor)
    record_seconds: float  # sim seconds of the recorded closed loop (control and sim steps)
    headless_seconds: float  # sim seconds of the headless real-time-factor run
    ros_seconds: float  # sim seconds (lockstep) or wall seconds (real time) per ROS run
    profile_seconds: float  # sim seconds of the profiled ROS run
    reference_repeats: int
    surface_steps: int  # SimWorld steps per scenario and command of ``--surfaces``


FULL = Sizes(20000, 6.0, 10.0, 10.0, 4.0, 200, 5000)
QUICK = Sizes(3000, 1.5, 1.5, 1.5, 1.0, 40, 500)


def stats(samples_s: np.ndarray) -> dict[str, float]:
    """Return median, p99, max and mean of per-iteration times (s), in microseconds."""
    us = np.asarray(samples_s, dtype=float) * 1e6
    return {
        'median_us': float(np.median(us)),
        'p99_us': float(np.percentile(us, 99)),
        'max_us': float(np.max(us)),
        'mean_us': float(np.mean(us)),
        'n': int(us.size),
    }


def time_calls(fn: Callable[[int], Any], n: int, warmup: int = WARMUP) -> np.ndarray:
    """Return the wall time (s) of each of ``n`` calls ``fn(i)`` after ``warmup`` untimed ones."""
    for i in range(warmup):
        fn(i)
    out = np.empty(n)
    clock = time.perf_counter
    for i in range(n):
        a = clock()
        fn(i)
        out[i] = clock() - a
    return out


def after_warmup(times: list[float]) -> np.ndarray:
    """Drop the first WARMUP timed iterations (when there are enough to spare)."""
    return np.array(times[WARMUP:] if len(times) > 2 * WARMUP else times)


def profile_text(profile: cProfile.Profile | pstats.Stats, title: str, calls: int) -> str:
    """Return the top functions by tottime and by cumulative time, per how many steps."""
    out = io.StringIO()
    st = profile if isinstance(profile, pstats.Stats) else pstats.Stats(profile, stream=out)
    st.stream = out  # type: ignore[attr-defined]
    out.write(f'{title}\n{calls} steps profiled; times are totals (divide by {calls} per step)\n')
    st.sort_stats('tottime').print_stats(PROFILE_TOP)
    out.write('\nthe same, by cumulative time (what each call costs with its callees)\n')
    st.sort_stats('cumulative').print_stats(PROFILE_TOP)
    return out.getvalue()


def finite_positive(value: Any, path: str = '') -> list[str]:
    """Return the paths of every number in ``value`` that is not finite and positive."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in finite_positive(v, f'{path}.{k}')]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in finite_positive(v, f'{path}[{i}]')]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return []
    return [] if math.isfinite(value) and value > 0 else [path]


BENCH_DOMAIN_IDS = range(120, 200)  # not phri demo's: a bench beside a demo does not meet it


def graph_environment(log_dir: Path) -> dict[str, str]:
    """Return a measured graph's environment and adopt its domain here (the bench's own nodes)."""
    env = ros_environment(log_dir, domain_ids=BENCH_DOMAIN_IDS)
    adopt_ros_environment(env)
    return env
