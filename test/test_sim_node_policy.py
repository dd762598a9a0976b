"""In-process tests of the sim node's pure parts (stepping policy, command checks, parameter
rules) and of phri_controller.ros.common (parameters, throttled log, converters). No DDS peers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from phri_controller.ros import common as rc
from sim_bridge.node import MAX_LAG, PARAMETERS, Action, LockstepPolicy, Phase, RealtimePolicy, publish_decimation, reject_reason

DT = 0.001


def policy(**kw) -> LockstepPolicy:
    p = LockstepPolicy(command_timeout=kw.get("timeout", 0.2), resync_window=kw.get("resync", 0.02), hold_period=DT)
    p.start(0.0)
    return p


# --------------------------------------------------------------------------- lockstep policy


def test_lockstep_waits_then_holds_at_real_time_pace():
    p = policy()
    assert p.poll(0.1) is Action.NONE and p.phase is Phase.WAIT
    assert p.next_deadline() == pytest.approx(0.2)
    assert p.poll(0.2) is Action.STEP_HOLD and p.holding()
    assert p.poll(0.2) is Action.NONE  # next hold step one period later
    assert p.poll(0.2 + DT) is Action.STEP_HOLD


def test_lockstep_first_command_resyncs_then_one_command_one_step():
    p = policy()
    assert p.on_command(0.01) is Action.NONE and p.phase is Phase.RESYNC
    assert p.on_command(0.015) is Action.NONE  # queued answers extend the quiet window
    assert p.poll(0.03) is Action.NONE
    assert p.poll(0.035) is Action.STEP_COMMAND and p.phase is Phase.WAIT
    for k in range(5):
        assert p.on_command(0.04 + k * 1e-4) is Action.STEP_COMMAND
    # no command for command_timeout after the last step -> hold
    assert p.poll(0.04 + 4e-4 + 0.19) is Action.NONE
    assert p.poll(0.04 + 4e-4 + 0.2) is Action.STEP_HOLD


def test_lockstep_resync_is_bounded_by_command_timeout_under_a_steady_stream():
    p = policy(resync=0.02)
    t = 0.3
    p.on_command(t)
    for k in range(1, 300):  # a command every 10 ms never leaves the stream quiet for 20 ms
        now = t + k * 0.01
        action = p.poll(now)
        if action is Action.STEP_COMMAND:
            break
        p.on_command(now)
    assert action is Action.STEP_COMMAND
    assert now - t == pytest.approx(0.2, abs=0.011)


def test_lockstep_hold_then_command_resumes_via_resync_and_reset_resyncs_again():
    p = policy()
    assert p.poll(0.25) is Action.STEP_HOLD
    assert p.on_command(0.26) is Action.NONE and p.phase is Phase.RESYNC and not p.holding()
    assert p.poll(0.28) is Action.STEP_COMMAND
    assert p.on_command(0.281) is Action.STEP_COMMAND
    p.start(0.3)  # reset
    assert p.on_command(0.301) is Action.NONE and p.phase is Phase.RESYNC


def test_hold_pacing_drops_a_backlog_instead_of_racing():
    p = policy()
    assert p.poll(0.2) is Action.STEP_HOLD
    steps = 0
    while p.poll(1.2) is Action.STEP_HOLD:  # 1 s late
        steps += 1
    assert steps <= MAX_LAG / DT + 2  # at most MAX_LAG of backlog is stepped, not the whole second


def test_realtime_policy_steps_every_period():
    p = RealtimePolicy(period=DT)
    p.start(1.0)
    assert p.poll(1.0) and not p.poll(1.0)
    assert p.poll(1.0 + DT)
    assert p.next_deadline() == pytest.approx(1.0 + 2 * DT)


# --------------------------------------------------------------------------- command and parameter rules


@pytest.mark.parametrize("values, reason", [
    (np.zeros(7), None),
    (np.zeros(6), "length"),
    (np.zeros(8), "length"),
    (np.zeros(0), "length"),
    (np.array([0, 0, math.nan, 0, 0, 0, 0.0]), "nonfinite"),
    (np.array([0, 0, 0, 0, 0, 0, -math.inf]), "nonfinite"),
])
def test_reject_reason(values, reason):
    assert reject_reason(values, 7) == reason


def test_publish_decimation_divides_the_physics_rate():
    assert publish_decimation(1000.0, DT) == 1
    assert publish_decimation(500.0, DT) == 2
    assert publish_decimation(100.0, DT) == 10
    for bad in (300.0, 2000.0, 0.3):
        with pytest.raises(rc.ParameterError, match="publish_rate"):
            publish_decimation(bad, DT)


def test_parameter_defaults_match_config_file():
    import yaml

    from phri_controller.description.scenario import config_dir

    params = yaml.safe_load((config_dir() / "sim_bridge.yaml").read_text())["sim_bridge"]["ros__parameters"]
    defaults = {spec.name: spec.default for spec in PARAMETERS}
    params = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
    assert params.pop("use_sim_time") is False
    assert params == defaults


# --------------------------------------------------------------------------- ros_common


@pytest.fixture
def context(rclpy_context):
    """An rclpy context in this test's own ROS domain (conftest.py)."""
    return rclpy_context


SPECS = (
    rc.ParamSpec("rate", 10.0, "Hz", minimum=0.0, min_exclusive=True, runtime=True),
    rc.ParamSpec("mode", "a", "mode", check=lambda v: None if v in ("a", "b") else f"must be 'a' or 'b', got {v!r}"),
    rc.ParamSpec("flag", True, "a switch"),
    rc.ParamSpec("count", 3, "how many", minimum=1, maximum=5),
)


def make_node(context, **overrides):
    import rclpy

    return rclpy.create_node("param_test", context=context,
                             parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_declare_parameters_defaults_and_int_for_double(context):
    node = make_node(context, rate=20)
    values = rc.declare_parameters(node, SPECS)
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
    with pytest.raises(rc.ParameterError) as err:
        rc.declare_parameters(node, SPECS)
    assert err.value.name == name
    assert str(err.value).startswith(f"parameter '{name}': ")
    assert text in str(err.value)
    node.destroy_node()


def test_runtime_changes_validated_and_fixed_parameters_refused(context):
    node = make_node(context)
    changes = []
    values = rc.declare_parameters(node, SPECS, on_change=lambda n, v: changes.append((n, v)))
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
    monkeypatch.setattr(rc.time, "monotonic", lambda: now[0])
    logger = FakeLogger()
    log = rc.ThrottledLog(logger, period=1.0)
    assert log.warn("a", "first a")
    assert not log.warn("a", "again a")
    assert log.warn("b", "first b")  # another key is not silenced
    now[0] += 0.5
    assert not log.warn("a", "again a")
    now[0] += 0.6
    assert log.warn("a", "later a")
    assert logger.lines == ["first a", "first b", "later a (2 similar message(s) suppressed in the last 1 s)"]


def test_stamp_conversions():
    t = rc.ns_to_stamp(3_000_000_123)
    assert (t.sec, t.nanosec) == (3, 123)
    assert rc.stamp_to_ns(t) == 3_000_000_123
    assert rc.stamp_to_sec(rc.sec_to_stamp(1.25)) == 1.25
    same = Time()
    assert rc.fill_stamp(same, 42) is same and same.nanosec == 42


def test_joint_state_buffer_and_reader_match_by_name():
    names = ["a", "b", "c"]
    buf = rc.JointStateBuffer(names)
    msg = buf.fill(np.array([1.0, 2.0, 3.0]), np.array([4.0, 5.0, 6.0]), np.array([7.0, 8.0, 9.0]))
    assert list(msg.position) == [1.0, 2.0, 3.0] and list(msg.effort) == [7.0, 8.0, 9.0]
    storage = msg.position
    buf.fill(np.zeros(3), np.zeros(3), np.zeros(3))
    assert msg.position is storage, "the buffer must write in place, not allocate"
    shuffled = JointState(name=["c", "a", "x", "b"], position=[3.0, 1.0, 0.0, 2.0], velocity=[], effort=[9.0, 7.0, 0.0, 8.0])
    q, qd, tau = rc.JointStateReader(names).read(shuffled)
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(qd, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(tau, [7.0, 8.0, 9.0])
    with pytest.raises(ValueError, match=r"lacks joint\(s\) \['c'\]"):
        rc.JointStateReader(names).read(JointState(name=["a", "b"], position=[1.0, 2.0]))
    with pytest.raises(ValueError, match="position has 1 values for 3 names"):
        rc.JointStateReader(names).read(JointState(name=["a", "b", "c"], position=[1.0]))


def test_message_converters_round_trip():
    w = np.array([1.0, -2.0, 3.0, -0.1, 0.2, -0.3])
    np.testing.assert_array_equal(rc.wrench_to_array(rc.fill_wrench(WrenchStamped(), w)), w)
    np.testing.assert_array_equal(rc.twist_to_array(rc.fill_twist(TwistStamped(), w)), w)
    v = np.array([0.5, -0.25, 1.0])
    np.testing.assert_array_equal(rc.vector3_to_array(rc.fill_vector3(Vector3Stamped(), v)), v)
    pos, quat = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)])
    got_pos, got_quat = rc.pose_to_arrays(rc.fill_pose(PoseStamped(), pos, quat))
    np.testing.assert_array_equal(got_pos, pos)
    np.testing.assert_array_equal(got_quat, quat)
    data = np.arange(7, dtype=float)
    np.testing.assert_array_equal(rc.float64_array(rc.fill_float64_array(Float64MultiArray(), data)), data)
