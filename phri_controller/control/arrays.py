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
Shape-typed numpy arrays for the annotations of the control core.

numpy's stubs carry an array's shape as a tuple type: ``np.zeros(3)`` is a one-dimensional
``ndarray[tuple[int], dtype[float64]]``, ``np.zeros((6, 7))`` a two-dimensional one, so mypy
(test/packaging/test_types.py) reports a matrix passed or returned where a vector is annotated.
"""

import numpy as np

Vector = np.ndarray[tuple[int], np.dtype[np.float64]]
"""A 1-D float array: a 3-vector, a wrench (6,), joint values (n,), diagonal gains."""

Matrix = np.ndarray[tuple[int, int], np.dtype[np.float64]]
"""A 2-D float array: a rotation (3, 3), a Jacobian (6, n), an inertia matrix (n, n)."""

IndexVector = np.ndarray[tuple[int], np.dtype[np.intp]]
"""A 1-D integer array of indices (a permutation of joints)."""
