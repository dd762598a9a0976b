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
A strict type check of the control core (phri_controller/control/) with mypy.

``--strict`` on control/; the modules it imports (description/, numpy) give their types but
are not themselves reported (``--follow-imports=silent``). The annotations use the shape-typed
aliases of :mod:`phri_controller.control.arrays`, so a matrix where a vector is expected is a
type error, and the second test shows mypy reports one.
"""

from linted import REPO
from mypy import api
import pytest

FLAGS = ['--strict', '--follow-imports=silent', '--no-error-summary']
CONTROL = REPO / 'phri_controller' / 'control'


def mypy(paths: list[str], cache: str) -> tuple[str, int]:
    """Return mypy's report and exit status for ``paths``, with FLAGS."""
    report, errors, status = api.run(FLAGS + ['--cache-dir', cache] + paths)
    assert not errors, errors
    return report, status


@pytest.fixture(scope='module')
def cache(tmp_path_factory):
    """Return a mypy cache folder shared by this module's runs (numpy's stubs parse once)."""
    return str(tmp_path_factory.mktemp('mypy_cache'))


@pytest.mark.linter
def test_control_core_passes_mypy_strict(cache):
    report, status = mypy([str(CONTROL)], cache)
    assert status == 0, report


# A matrix where a vector is annotated: returned from a function, and passed as an argument.
# (A literal like np.zeros((6, 7)) written straight into a Vector slot is not caught: mypy
# infers the shape of a fresh array from the slot. A matrix that has a type already is.)
SHAPES = """
import numpy as np
from phri_controller.control.arrays import Matrix, Vector


def norm2(v: Vector) -> float:
    return float(v @ v)


def jacobian() -> Matrix:
    return np.zeros((6, 7))


def wrench() -> Vector:
    return np.zeros(6)


def tool_force() -> Vector:
    return jacobian()


norm2(wrench())
norm2(jacobian())
"""


def test_mypy_reports_a_matrix_where_a_vector_is_annotated(tmp_path, monkeypatch, cache):
    monkeypatch.setenv('MYPYPATH', str(REPO))
    module = tmp_path / 'shapes.py'
    module.write_text(SHAPES)
    report, status = mypy([str(module)], cache)
    assert status == 1
    lines = report.splitlines()
    assert len(lines) == 2, report
    returned = SHAPES.splitlines().index('    return jacobian()') + 1
    passed = SHAPES.splitlines().index('norm2(jacobian())') + 1
    vector = 'ndarray[tuple[int], dtype[float64]]'
    assert lines[0].startswith(f'{module}:{returned}: error: Incompatible return value'), report
    assert 'tuple[int, int]' in lines[0] and vector in lines[0] and '[return-value]' in lines[0]
    assert lines[1].startswith(f'{module}:{passed}: error: Argument 1 to "norm2"'), report
    assert 'tuple[int, int]' in lines[1] and vector in lines[1] and '[arg-type]' in lines[1]
    # the same module without the two mistakes passes
    fixed = SHAPES.replace('    return jacobian()', '    return wrench()')
    module.write_text(fixed.replace('norm2(jacobian())', 'norm2(jacobian()[0])'))
    report, status = mypy([str(module)], cache)
    assert status == 0, report
