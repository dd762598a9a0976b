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
phri_controller.ros_common helpers in process (no DDS peers).

Parameter declaration, the throttled log, message conversion.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
import numpy as np
from phri_controller.description.parameters import param, Parameters
from phri_controller.ros_common import messages as rm
from phri_controller.ros_common import parameters as rp
from phri_controller.ros_common import process as rpr
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray


@pytest.fixture
def context(rclpy_context):
    """Return an rclpy context in this test's own ROS domain (conftest.py)."""
    return rclpy_context


@dataclass(frozen=True)
class Demo(Parameters):
    """A node's parameters as the package declares them."""

    rate: float = param(10.0, 'a rate, Hz', positive=True)
    mode: str = param('a', 'a mode', choices=('a', 'b'), read_only=True)
    flag: bool = param(True, 'a switch')
    count: int = param(3, 'how many', minimum=1, maximum=5)
    gains: tuple[float, ...] = param((1.0, 2.0), 'two gains, 1/s', length=2, nonnegative=True)
    names: tuple[str, ...] = param((), 'names', kind='str[]', read_only=True)


def make_node(context, **overrides):
    import rclpy

    return rclpy.create_node(
        'param_test',
        context=context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )


def test_declare_returns_the_validated_values_and_an_int_is_a_double(context):
    node = make_node(context, rate=20, names=['x', 'y'])
    values = rp.declare(node, Demo, {'count': 4})
    assert values == Demo(rate=20.0, count=4, names=('x', 'y'))  # -p wins over the given defaults
    assert isinstance(values.rate, float)
    assert rp.declare(make_node(context), Demo).names == ()  # an empty string array when not given
    node.destroy_node()


def test_descriptors_carry_type_range_rules_and_read_only(context):
    node = make_node(context)
    rp.declare(node, Demo)
    rate, mode, count, gains = node.describe_parameters(['rate', 'mode', 'count', 'gains'])
    assert rate.type == ParameterType.PARAMETER_DOUBLE and rate.description == 'a rate, Hz'
    assert rate.floating_point_range[0].from_value == 0.0 and math.isinf(
        rate.floating_point_range[0].to_value
    )
    assert rate.additional_constraints == '> 0' and not rate.read_only
    assert mode.read_only and 'one of a, b' in mode.additional_constraints
    assert (count.integer_range[0].from_value, count.integer_range[0].to_value) == (1, 5)
    assert (
        gains.type == ParameterType.PARAMETER_DOUBLE_ARRAY
        and gains.additional_constraints == '2 values; each >= 0'
    )
    node.destroy_node()


@pytest.mark.parametrize(
    'overrides, name, text',
    [
        ({'rate': 0.0}, 'rate', 'must be > 0'),
        ({'rate': 'fast'}, 'rate', "expected a double, got string 'fast'"),
        ({'mode': 'c'}, 'mode', "must be one of ['a', 'b']"),
        ({'flag': 1}, 'flag', 'expected a bool, got integer 1'),
        ({'count': 9}, 'count', 'out of range'),  # rclpy's own IntegerRange check at declare
        ({'rate': math.inf}, 'rate', 'must be finite'),
        ({'gains': [1.0]}, 'gains', 'expected 2 values, got 1'),
    ],
)
def test_bad_parameter_error_names_parameter(context, overrides, name, text):
    node = make_node(context, **overrides)
    with pytest.raises(rp.ParameterError) as err:
        rp.declare(node, Demo)
    assert err.value.name == name
    assert str(err.value).startswith(f"parameter '{name}': ")
    assert text in str(err.value)
    node.destroy_node()


def test_runtime_changes_validated_and_read_only_parameters_refused(context):
    node = make_node(context)
    current = [rp.declare(node, Demo)]
    rp.on_set(node, [(lambda: current[0], lambda new: current.__setitem__(0, new))])
    result = node.set_parameters([Parameter('rate', value=-1.0)])[0]
    assert not result.successful and 'rate' in result.reason and current[0].rate == 10.0
    result = node.set_parameters([Parameter('gains', value=[1.0, -2.0])])[0]
    assert not result.successful and "parameter 'gains': each value must be >= 0" in result.reason
    result = node.set_parameters([Parameter('mode', value='b')])[0]
    assert not result.successful and 'read-only' in result.reason and current[0].mode == 'a'
    result = node.set_parameters([Parameter('rate', value=50)])[0]
    assert result.successful
    assert current[0].rate == 50.0 and isinstance(current[0].rate, float)
    node.destroy_node()


class FakeLogger:
    """A stand-in for an rclpy logger that keeps the lines it is given."""

    def __init__(self):
        self.lines = []

    def warning(self, msg):
        self.lines.append(msg)

    error = info = warning


def test_throttled_log_once_per_period_per_key(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(rpr.time, 'monotonic', lambda: now[0])
    logger = FakeLogger()
    log = rpr.ThrottledLog(logger, period=1.0)
    assert log.warn('a', 'first a')
    assert not log.warn('a', 'again a')
    assert log.warn('b', 'first b')  # another key is not silenced
    now[0] += 0.5
    assert not log.warn('a', 'again a')
    now[0] += 0.6
    assert log.warn('a', 'later a')
    assert logger.lines == [
        'first a',
        'first b',
        'later a (2 similar message(s) suppressed in the last 1 s)',
    ]


def test_stamp_conversions():
    same = Time()
    assert rm.fill_stamp(same, 3_000_000_123) is same
    assert (same.sec, same.nanosec) == (3, 123)
    assert rm.stamp_to_sec(rm.fill_stamp(Time(), 1_250_000_000)) == 1.25


def test_joint_state_buffer_writes_in_place():
    names = ['a', 'b', 'c']
    buf = rm.JointStateBuffer(names)
    msg = buf.fill(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7.0, 8.0, 9.0]))
    assert list(msg.name) == names
    assert list(msg.position) == [1.0, 2.0, 3.0] and list(msg.effort) == [7.0, 8.0, 9.0]
    storage = msg.position
    buf.fill(np.zeros(3), np.zeros(3), np.zeros(3))
    assert msg.position is storage, 'the buffer must write in place, not allocate'
    with pytest.raises(ValueError, match='must not be empty'):
        rm.JointStateBuffer([])


def test_message_converters_round_trip():
    w = np.array([1.0, -2.0, 3.0, -0.1, 0.2, -0.3])
    np.testing.assert_array_equal(rm.wrench_to_array(rm.fill_wrench(WrenchStamped(), w)), w)
    np.testing.assert_array_equal(rm.twist_to_array(rm.fill_twist(TwistStamped(), w)), w)
    v = rm.fill_vector3(Vector3Stamped(), np.array([0.5, -0.25, 1.0])).vector
    assert (v.x, v.y, v.z) == (0.5, -0.25, 1.0)
    pose = rm.fill_pose(
        PoseStamped(),
        np.array([0.1, 0.2, 0.3]),
        np.array([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)]),
    ).pose
    assert (pose.position.x, pose.position.y, pose.position.z) == (0.1, 0.2, 0.3)
    assert (pose.orientation.z, pose.orientation.w) == (math.sqrt(0.5), math.sqrt(0.5))
    data = np.arange(7, dtype=float)
    np.testing.assert_array_equal(
        np.array(rm.fill_float64_array(Float64MultiArray(), data).data), data
    )
