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
Signal conditioning on the controller side (Sec. VI).

F/T averaging and bias, command shaping.
"""

from __future__ import annotations

import math

import numpy as np
from phri_controller.control.arrays import Vector


class MovingAverage:
    """
    Running mean over the last ``window`` samples of a fixed-size vector (Sec. VI: 45 at 1 kHz).

    O(1) per sample (ring buffer and running sum, re-summed every ``window`` samples so that
    floating-point drift cannot accumulate). Before the window is full it averages what it has.
    """

    def __init__(self, window: int, size: int) -> None:
        if window < 1:
            raise ValueError(f'moving average window must be >= 1, got {window}')
        self.window = window
        self._buf = np.zeros((window, size))
        self._sum = np.zeros(size)
        self._count = 0
        self._index = 0
        self.value = np.zeros(size)

    def reset(self) -> None:
        self._buf[:] = 0.0
        self._sum[:] = 0.0
        self._count = 0
        self._index = 0
        self.value[:] = 0.0

    def update(self, sample: Vector) -> Vector:
        self._sum += sample - self._buf[self._index]
        self._buf[self._index] = sample
        self._index = (self._index + 1) % self.window
        self._count = min(self._count + 1, self.window)
        if self._index == 0:
            self._sum[:] = self._buf.sum(axis=0)
        np.divide(self._sum, self._count, out=self.value)
        return self.value


def first_order_step(value: float, target: float, rate: float, dt: float) -> float:
    """
    One exact step of x' = rate (target - x).

    A step command c becomes c (1 - exp(-rate t)), the shape of the experiments' 10 (1 - e^(-0.2
    t)) N desired force (Sec. VI).
    """
    return target + (value - target) * math.exp(-rate * dt)


def rate_limited_step(value: Vector, target: Vector, max_rate: float, dt: float) -> Vector:
    """Move ``value`` towards ``target`` by at most ``max_rate * dt`` (Euclidean norm)."""
    delta = target - value
    norm = float(np.linalg.norm(delta))
    limit = max_rate * dt
    if norm <= limit or norm == 0.0:
        return target.copy()
    return value + delta * (limit / norm)
