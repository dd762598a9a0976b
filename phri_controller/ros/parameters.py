"""Node parameters: declared once with a descriptor, validated once (rclpy only, no math).

:class:`ParamSpec`, :func:`declare_parameters`, :class:`ParameterError`: declare every
parameter of a node in one place with a :class:`ParameterDescriptor`, validate the values
once at start (the error names the bad parameter and says why), and refuse bad runtime
changes (``ros2 param set``) with the same reason through an on-set-parameters callback.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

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


