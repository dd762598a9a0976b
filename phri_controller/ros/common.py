"""Small ROS helpers shared by the package's nodes and CLIs (rclpy only, no math).

* :func:`run_node` / :class:`SpinLoop`: the process skeleton of every node here. rclpy is
  initialised without its own signal handlers; SIGINT and SIGTERM set a flag that the
  ``EventsExecutor.spin_once`` loop checks (``EventsExecutor.spin()`` ignores signals and
  spins at 100 % CPU, a bounded ``spin_once`` loop does not), so a node stops cleanly within
  one loop period and its ``close()`` runs.
* :class:`ParamSpec`, :func:`declare_parameters`, :class:`ParameterError`: declare every
  parameter of a node in one place with a :class:`ParameterDescriptor`, validate the values
  once at start (the error names the bad parameter and says why), and refuse bad runtime
  changes (``ros2 param set``) with the same reason through an on-set-parameters callback.
* :class:`ThrottledLog`: a log call that says at most once per period per *key* and reports
  how many similar messages it swallowed meanwhile.
* Stamp <-> nanoseconds/seconds, and numpy <-> message converters for ``JointState``,
  ``WrenchStamped``, ``Vector3Stamped``, ``TwistStamped``, ``PoseStamped`` and
  ``Float64MultiArray``. The ``fill_*`` functions write into an existing message so a 1 kHz
  loop allocates nothing; :class:`JointStateBuffer` keeps numpy views on a JointState's arrays.
"""

from __future__ import annotations

import array
import math
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import (
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

NS_PER_S = 1_000_000_000

# --------------------------------------------------------------------------- time stamps


def stamp_to_ns(stamp: Time) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def stamp_to_sec(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def fill_stamp(stamp: Time, ns: int) -> Time:
    """Write ``ns`` (>= 0) into ``stamp`` in place and return it."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nanosec
    return stamp


def ns_to_stamp(ns: int) -> Time:
    return fill_stamp(Time(), ns)


def sec_to_stamp(seconds: float) -> Time:
    return ns_to_stamp(round(seconds * NS_PER_S))


# --------------------------------------------------------------------------- converters


def float64_array(msg: Float64MultiArray) -> np.ndarray:
    """The data of a Float64MultiArray as a float64 numpy array (a copy; layout ignored)."""
    return np.array(msg.data, dtype=np.float64)


def fill_float64_array(msg: Float64MultiArray, values: Sequence[float] | np.ndarray) -> Float64MultiArray:
    msg.data = array.array("d", np.asarray(values, dtype=np.float64).tobytes())
    return msg


class JointStateBuffer:
    """One reusable JointState with fixed joint names and numpy views on its arrays.

    ``position``, ``velocity`` and ``effort`` are writable numpy views on the message's own
    ``array('d')`` storage: writing into them updates the message without allocating.
    """

    def __init__(self, names: Iterable[str], frame_id: str = "") -> None:
        self.msg = JointState()
        self.msg.header.frame_id = frame_id
        self.msg.name = list(names)
        n = len(self.msg.name)
        if n == 0:
            raise ValueError("JointStateBuffer: names must not be empty")
        self.msg.position = array.array("d", bytes(8 * n))
        self.msg.velocity = array.array("d", bytes(8 * n))
        self.msg.effort = array.array("d", bytes(8 * n))
        self.position = np.frombuffer(self.msg.position, dtype=np.float64)
        self.velocity = np.frombuffer(self.msg.velocity, dtype=np.float64)
        self.effort = np.frombuffer(self.msg.effort, dtype=np.float64)

    def fill(self, q: np.ndarray, qdot: np.ndarray, effort: np.ndarray) -> JointState:
        self.position[:] = q
        self.velocity[:] = qdot
        self.effort[:] = effort
        return self.msg


class JointStateReader:
    """Reads a JointState into arrays ordered by ``names``: matched by name, never by position.

    The name -> index map is cached for the last seen name list. ``read`` raises ValueError
    naming the missing joints, or a field whose length does not match ``name``.
    """

    def __init__(self, names: Sequence[str]) -> None:
        self.names = tuple(names)
        self._key: tuple[str, ...] | None = None
        self._index = np.zeros(len(self.names), dtype=np.intp)

    def _update_index(self, msg_names: Sequence[str]) -> None:
        key = tuple(msg_names)
        if key == self._key:
            return
        where = {name: i for i, name in enumerate(key)}
        missing = [name for name in self.names if name not in where]
        if missing:
            raise ValueError(f"JointState lacks joint(s) {missing}")
        self._index = np.array([where[name] for name in self.names], dtype=np.intp)
        self._key = key

    def read(self, msg: JointState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, velocity, effort) in ``names`` order; an empty field reads as zeros."""
        self._update_index(msg.name)
        n = len(msg.name)
        out = []
        for field_name in ("position", "velocity", "effort"):
            values = getattr(msg, field_name)
            if len(values) == 0:
                out.append(np.zeros(len(self.names)))
                continue
            if len(values) != n:
                raise ValueError(f"JointState.{field_name} has {len(values)} values for {n} names")
            out.append(np.frombuffer(values, dtype=np.float64)[self._index].copy()
                       if isinstance(values, array.array) else np.asarray(values, dtype=np.float64)[self._index])
        return out[0], out[1], out[2]


def wrench_to_array(msg: WrenchStamped) -> np.ndarray:
    """(fx, fy, fz, tx, ty, tz)."""
    f, t = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def fill_wrench(msg: WrenchStamped, wrench: np.ndarray) -> WrenchStamped:
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z = float(wrench[0]), float(wrench[1]), float(wrench[2])
    t.x, t.y, t.z = float(wrench[3]), float(wrench[4]), float(wrench[5])
    return msg


def vector3_to_array(msg: Vector3Stamped) -> np.ndarray:
    v = msg.vector
    return np.array([v.x, v.y, v.z])


def fill_vector3(msg: Vector3Stamped, vector: np.ndarray) -> Vector3Stamped:
    v = msg.vector
    v.x, v.y, v.z = float(vector[0]), float(vector[1]), float(vector[2])
    return msg


def twist_to_array(msg: TwistStamped) -> np.ndarray:
    """(vx, vy, vz, wx, wy, wz)."""
    v, w = msg.twist.linear, msg.twist.angular
    return np.array([v.x, v.y, v.z, w.x, w.y, w.z])


def fill_twist(msg: TwistStamped, twist: np.ndarray) -> TwistStamped:
    v, w = msg.twist.linear, msg.twist.angular
    v.x, v.y, v.z = float(twist[0]), float(twist[1]), float(twist[2])
    w.x, w.y, w.z = float(twist[3]), float(twist[4]), float(twist[5])
    return msg


def pose_to_arrays(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), quaternion xyzw (4,))."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])


def fill_pose(msg: PoseStamped, position: np.ndarray, quat_xyzw: np.ndarray) -> PoseStamped:
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = float(position[0]), float(position[1]), float(position[2])
    q.x, q.y, q.z, q.w = float(quat_xyzw[0]), float(quat_xyzw[1]), float(quat_xyzw[2]), float(quat_xyzw[3])
    return msg


# --------------------------------------------------------------------------- logging


class ThrottledLog:
    """Log at most once per ``period`` (wall seconds) per key; say how many were swallowed.

    ``warn("bad_length", "rejected ...")`` logs the first time, then stays quiet for
    ``period`` seconds, then logs again with "(N similar messages suppressed)". Keys keep
    different problems from silencing each other (rclpy's own ``throttle_duration_sec``
    throttles per call site).
    """

    def __init__(self, logger: Any, period: float = 1.0) -> None:
        if not period > 0:
            raise ValueError(f"ThrottledLog period must be > 0, got {period}")
        self._logger = logger
        self._period = period
        self._next: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def _emit(self, level: Callable[[str], Any], key: str, message: str) -> bool:
        now = time.monotonic()
        if now < self._next.get(key, -math.inf):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        suppressed = self._suppressed.pop(key, 0)
        if suppressed:
            message = f"{message} ({suppressed} similar message(s) suppressed in the last {self._period:g} s)"
        level(message)
        self._next[key] = now + self._period
        return True

    def warn(self, key: str, message: str) -> bool:
        return self._emit(self._logger.warning, key, message)

    def error(self, key: str, message: str) -> bool:
        return self._emit(self._logger.error, key, message)

    def info(self, key: str, message: str) -> bool:
        return self._emit(self._logger.info, key, message)


# --------------------------------------------------------------------------- parameters


class ParameterError(ValueError):
    """A node parameter has a bad value; ``str()`` names the parameter and the reason."""

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f"parameter '{name}': {reason}")
        self.name = name
        self.reason = reason


_TYPE_NAMES = {bool: "bool", int: "integer", float: "double", str: "string", tuple: "string array"}
_DESCRIPTOR_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    tuple: ParameterType.PARAMETER_STRING_ARRAY,  # a tuple default of strings
}


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: name, default (its type is the parameter's type), description,
    optional numeric bounds and an optional ``check(value) -> reason | None``.

    ``runtime=False`` (the default) makes the parameter read-only after start. Integers are
    accepted for a double parameter (``-p timeout:=1``); nothing else is converted.
    """

    name: str
    default: bool | int | float | str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    min_exclusive: bool = False
    check: Callable[[Any], str | None] | None = None
    runtime: bool = False
    constraints: str = field(default="")

    @property
    def type(self) -> type:
        return type(self.default)

    def descriptor(self) -> ParameterDescriptor:
        """The descriptor shown by ``ros2 param describe``; bounds go into the constraints text
        (rclpy's own range check would reject ``-p x:=1`` for a double and say less)."""
        return ParameterDescriptor(
            name=self.name,
            type=_DESCRIPTOR_TYPES[self.type],
            description=self.description,
            additional_constraints=self.constraints or self._bounds_text(),
            dynamic_typing=True,  # types are checked by coerce(), to give the clear error
        )

    def _bounds_text(self) -> str:
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.min_exclusive else '>='} {self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum:g}")
        return " and ".join(parts)

    def coerce(self, value: Any) -> Any:
        """The value converted to the parameter's type, or ParameterError naming it."""
        expected = self.type
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if expected is tuple and isinstance(value, list) and all(isinstance(v, str) for v in value):
            value = tuple(value)
        if type(value) is not expected:
            shown = "not set" if value is None else f"{_python_type_name(value)} {value!r}"
            raise ParameterError(self.name, f"expected a {_TYPE_NAMES[expected]}, got {shown}")
        if expected in (int, float):
            if expected is float and not math.isfinite(value):
                raise ParameterError(self.name, f"must be finite, got {value}")
            if self.minimum is not None:
                if value < self.minimum or (self.min_exclusive and value == self.minimum):
                    raise ParameterError(self.name, f"must be {self._bounds_text()}, got {value:g}")
            if self.maximum is not None and value > self.maximum:
                raise ParameterError(self.name, f"must be {self._bounds_text()}, got {value:g}")
        if self.check is not None:
            reason = self.check(value)
            if reason:
                raise ParameterError(self.name, reason)
        return value


def _python_type_name(value: Any) -> str:
    return _TYPE_NAMES.get(type(value), type(value).__name__)


def declare_parameters(
    node: Node,
    specs: Sequence[ParamSpec],
    on_change: Callable[[str, Any], None] | None = None,
) -> dict[str, Any]:
    """Declare ``specs`` on ``node``, validate their values and return them by name.

    Raises :class:`ParameterError` for the first bad one. Afterwards an on-set-parameters
    callback refuses bad values (and changes of non-runtime parameters) with the reason, and
    calls ``on_change(name, value)`` for each accepted change of a runtime parameter.
    """
    by_name = {spec.name: spec for spec in specs}
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, spec.descriptor())
        except ParameterException as err:
            raise ParameterError(spec.name, str(err)) from err
        values[spec.name] = spec.coerce(param.value)

    def on_set(params: list[Parameter]) -> SetParametersResult:
        accepted: list[tuple[str, Any]] = []
        for param in params:
            spec = by_name.get(param.name)
            if spec is None:
                continue
            if not spec.runtime:
                return SetParametersResult(
                    successful=False, reason=f"parameter '{spec.name}' is fixed at start: restart the node to change it")
            try:
                accepted.append((spec.name, spec.coerce(param.value)))
            except ParameterError as err:
                return SetParametersResult(successful=False, reason=str(err))
        for name, value in accepted:
            values[name] = value
            if on_change is not None:
                on_change(name, value)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def require_parameter_value(node: Node, name: str, expected: Any, why: str) -> None:
    """ParameterError unless the (already declared) parameter ``name`` equals ``expected``."""
    value = node.get_parameter(name).value
    if value != expected:
        raise ParameterError(name, f"must be {expected!r} for this node ({why}), got {value!r}")


# --------------------------------------------------------------------------- process skeleton


class StopSignals:
    """SIGINT and SIGTERM set a flag instead of raising: a process loop checks :attr:`stopped`
    and ends cleanly (finalizing what it must). rclpy's own handlers are off (init_context)."""

    def __init__(self) -> None:
        self.stopped = False
        self.signal_received: int | None = None

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.signal_received = signum
        self.stopped = True

    def install(self) -> "StopSignals":
        signal.signal(signal.SIGINT, self._on_signal)
        signal.signal(signal.SIGTERM, self._on_signal)
        return self


class SpinLoop:
    """Spins an EventsExecutor with bounded ``spin_once`` calls until stopped.

    ``stop()`` (also called by SIGINT/SIGTERM once :meth:`install_signal_handlers` ran) makes
    :meth:`run` return within ``max_wait`` seconds.
    """

    def __init__(self, context: Context, max_wait: float = 0.1) -> None:
        self.context = context
        self.executor = EventsExecutor(context=context)
        self.max_wait = max_wait
        self.signals = StopSignals()

    @property
    def stopped(self) -> bool:
        return self.signals.stopped

    @property
    def signal_received(self) -> int | None:
        return self.signals.signal_received

    def add_node(self, node: Node) -> None:
        self.executor.add_node(node)

    def stop(self) -> None:
        self.signals.stopped = True

    def install_signal_handlers(self) -> None:
        self.signals.install()

    def ok(self) -> bool:
        return not self.stopped and self.context.ok()

    def spin_once(self, timeout: float) -> None:
        """Dispatch at most one ready callback, waiting at most ``min(timeout, max_wait)``."""
        self.executor.spin_once(timeout_sec=max(0.0, min(timeout, self.max_wait)))

    def spin_until(self, predicate: Callable[[], Any], timeout: float) -> bool:
        """Dispatch callbacks until ``predicate()`` is truthy (True), ``timeout`` s pass or the
        loop is stopped (False)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not self.ok():
                return bool(predicate())
            self.spin_once(remaining)
        return True

    def run(self, tick: Callable[[], float] | None = None) -> None:
        """Until stopped: ``tick()`` returns how long (s) the loop may block before the next
        tick; without ``tick`` the loop only dispatches callbacks."""
        wait = self.max_wait
        while self.ok():
            self.spin_once(wait)
            if tick is not None:
                wait = tick()

    def shutdown(self) -> None:
        self.executor.shutdown()


def init_context(args: Sequence[str] | None) -> Context:
    """A fresh rclpy context initialised with ``args`` and without rclpy's signal handlers."""
    context = Context()
    rclpy.init(args=list(args) if args is not None else None, context=context,
               signal_handler_options=SignalHandlerOptions.NO)
    return context


def run_node(
    build: Callable[[Context], Any],
    args: Sequence[str] | None = None,
    *,
    program: str = "node",
) -> int:
    """The whole life of a node process; returns the exit code.

    ``build(context)`` returns an object with ``node`` (an rclpy Node), ``loop_tick()`` (the
    periodic work, returning how long the loop may block) and ``close()``. A
    :class:`ParameterError` (or ValueError) raised by ``build`` is printed to stderr naming the
    parameter, and the exit code is 2. SIGINT/SIGTERM end the loop cleanly with exit code 0.
    """
    argv = list(sys.argv if args is None else args)
    context = init_context(argv)
    loop = SpinLoop(context)
    loop.install_signal_handlers()
    app = None
    code = 0
    try:
        try:
            app = build(context)
        except (ParameterError, ValueError) as err:
            print(f"{program}: error: {err}", file=sys.stderr, flush=True)
            return 2
        loop.add_node(app.node)
        loop.run(app.loop_tick)
    except KeyboardInterrupt:
        code = 0
    finally:
        if app is not None:
            app.close()
        loop.shutdown()
        if context.ok():
            rclpy.shutdown(context=context)
    return code
