"""phri_controller.ros helpers in process (no DDS peers): parameter declaration, the throttled
log, message conversion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from phri_controller.ros import messages as rm
from phri_controller.ros import parameters as rp
from phri_controller.ros import process as rpr




@pytest.fixture
def context(rclpy_context):
    """An rclpy context in this test's own ROS domain (conftest.py)."""
    return rclpy_context


SPECS = (
    rp.ParamSpec("rate", 10.0, "Hz", minimum=0.0, min_exclusive=True, runtime=True),
    rp.ParamSpec("mode", "a", "mode", check=lambda v: None if v in ("a", "b") else f"must be 'a' or 'b', got {v!r}"),
    rp.ParamSpec("flag", True, "a switch"),
    rp.ParamSpec("count", 3, "how many", minimum=1, maximum=5),
)


def make_node(context, **overrides):
    import rclpy

    return rclpy.create_node("param_test", context=context,
                             parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_declare_parameters_defaults_and_int_for_double(context):
    node = make_node(context, rate=20)
    values = rp.declare_parameters(node, SPECS)
    assert values == {"rate": 20.0, "mode": "a", "flag": True, "count": 3}
    assert isinstance(values["rate"], float)
    node.destroy_node()


@pytest.mark.parametrize("overrides, name, text", [
    ({"rate": 0.0}, "rate", "must be > 0"),
    ({"rate": "fast"}, "rate", "expected a double, got string 'fast'"),
    ({"mode": "c"}, "mode", "must be 'a' or 'b'"),
    ({"flag": 1}, "flag", "expected a bool, got integer 1"),
    ({"count": 9}, "count", "must be >= 1 and <= 5, got 9"),
    ({"rate": math.inf}, "rate", "must be finite"),
])
def test_bad_parameter_error_names_parameter(context, overrides, name, text):
    node = make_node(context, **overrides)
    with pytest.raises(rp.ParameterError) as err:
        rp.declare_parameters(node, SPECS)
    assert err.value.name == name
    assert str(err.value).startswith(f"parameter '{name}': ")
    assert text in str(err.value)
    node.destroy_node()


def test_runtime_changes_validated_and_fixed_parameters_refused(context):
    node = make_node(context)
    changes = []
    values = rp.declare_parameters(node, SPECS, on_change=lambda n, v: changes.append((n, v)))
    result = node.set_parameters([Parameter("rate", value=-1.0)])[0]
    assert not result.successful and "parameter 'rate': must be > 0" in result.reason
    result = node.set_parameters([Parameter("mode", value="b")])[0]
    assert not result.successful and "fixed at start" in result.reason
    result = node.set_parameters([Parameter("rate", value=50)])[0]
    assert result.successful
    assert values["rate"] == 50.0 and changes == [("rate", 50.0)]
    assert node.describe_parameter("rate").additional_constraints == "> 0"
    node.destroy_node()


class FakeLogger:
    def __init__(self):
        self.lines = []

    def warning(self, msg):
        self.lines.append(msg)

    error = info = warning


def test_throttled_log_once_per_period_per_key(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(rpr.time, "monotonic", lambda: now[0])
    logger = FakeLogger()
    log = rpr.ThrottledLog(logger, period=1.0)
    assert log.warn("a", "first a")
    assert not log.warn("a", "again a")
    assert log.warn("b", "first b")  # another key is not silenced
    now[0] += 0.5
    assert not log.warn("a", "again a")
    now[0] += 0.6
    assert log.warn("a", "later a")
    assert logger.lines == ["first a", "first b", "later a (2 similar message(s) suppressed in the last 1 s)"]


def test_stamp_conversions():
    same = Time()
    assert rm.fill_stamp(same, 3_000_000_123) is same
    assert (same.sec, same.nanosec) == (3, 123)
    assert rm.stamp_to_sec(rm.fill_stamp(Time(), 1_250_000_000)) == 1.25


def test_joint_state_buffer_writes_in_place():
    names = ["a", "b", "c"]
    buf = rm.JointStateBuffer(names)
    msg = buf.fill(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7.0, 8.0, 9.0]))
    assert list(msg.name) == names
    assert list(msg.position) == [1.0, 2.0, 3.0] and list(msg.effort) == [7.0, 8.0, 9.0]
    storage = msg.position
    buf.fill(np.zeros(3), np.zeros(3), np.zeros(3))
    assert msg.position is storage, "the buffer must write in place, not allocate"
    with pytest.raises(ValueError, match="must not be empty"):
        rm.JointStateBuffer([])


def test_message_converters_round_trip():
    w = np.array([1.0, -2.0, 3.0, -0.1, 0.2, -0.3])
    np.testing.assert_array_equal(rm.wrench_to_array(rm.fill_wrench(WrenchStamped(), w)), w)
    np.testing.assert_array_equal(rm.twist_to_array(rm.fill_twist(TwistStamped(), w)), w)
    v = rm.fill_vector3(Vector3Stamped(), np.array([0.5, -0.25, 1.0])).vector
    assert (v.x, v.y, v.z) == (0.5, -0.25, 1.0)
    pose = rm.fill_pose(PoseStamped(), np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)])).pose
    assert (pose.position.x, pose.position.y, pose.position.z) == (0.1, 0.2, 0.3)
    assert (pose.orientation.z, pose.orientation.w) == (math.sqrt(0.5), math.sqrt(0.5))
    data = np.arange(7, dtype=float)
    np.testing.assert_array_equal(np.array(rm.fill_float64_array(Float64MultiArray(), data).data), data)
