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
Node parameters over ROS (rclpy only, no math).

The declarations of :mod:`phri_controller.description.parameters` turned into declared rclpy
parameters.

:func:`declare` declares every field of a parameter dataclass on a node with a full
:class:`ParameterDescriptor` (type, description with units, ``FloatingPointRange`` /
``IntegerRange`` where a range exists, the rules in words, ``read_only`` where a change at run
time is not supported) and returns the validated values; a bad value raises
:class:`ParameterError` naming it. :func:`on_set` refuses bad runtime changes
(``ros2 param set``) with the same validation's reason and hands accepted ones to the node.

Parameters are declared with dynamic typing so that ``-p timeout:=1`` is accepted for a double
(the validation converts it) and a wrong type gets our message naming the parameter and the
expected type; the descriptor's ``type`` is the declared one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
import math
from typing import Any, TypeVar

from phri_controller.description.parameters import Parameters, ParamValueError, Spec
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

P = TypeVar('P', bound=Parameters)

_TYPES = {
    'bool': ParameterType.PARAMETER_BOOL,
    'int': ParameterType.PARAMETER_INTEGER,
    'float': ParameterType.PARAMETER_DOUBLE,
    'str': ParameterType.PARAMETER_STRING,
    'float[]': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str[]': ParameterType.PARAMETER_STRING_ARRAY,
}


class ParameterError(ValueError):
    """A node parameter has a bad value; ``str()`` names the parameter and the reason."""

    def __init__(self, name: str, reason: str) -> None:
        super().__init__(f"parameter '{name}': {reason}")
        self.name = name
        self.reason = reason

    @classmethod
    def of(cls, err: ParamValueError) -> 'ParameterError':
        return cls(err.name, err.reason)


def descriptor(spec: Spec) -> ParameterDescriptor:
    """Return what ``ros2 param describe`` shows for ``spec``."""
    rule = spec.rule
    d = ParameterDescriptor(
        name=spec.name,
        type=_TYPES[spec.kind],
        description=rule.description,
        additional_constraints=rule.constraints(),
        read_only=rule.read_only,
        dynamic_typing=True,
    )
    if spec.kind == 'float' and (rule.minimum is not None or rule.maximum is not None):
        low = -math.inf if rule.minimum is None else float(rule.minimum)
        high = math.inf if rule.maximum is None else float(rule.maximum)
        d.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    elif spec.kind == 'int' and (rule.minimum is not None or rule.maximum is not None):
        low_i = (
            -(2**63)
            if rule.minimum is None
            else int(math.ceil(rule.minimum + (1 if rule.exclusive_minimum else 0)))
        )
        high_i = 2**63 - 1 if rule.maximum is None else int(math.floor(rule.maximum))
        d.integer_range = [IntegerRange(from_value=low_i, to_value=high_i, step=1)]
    return d


def _ros_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


EMPTY_ARRAY_TYPES = {
    'str[]': Parameter.Type.STRING_ARRAY,
    'float[]': Parameter.Type.DOUBLE_ARRAY,
}


def declare(node: Node, cls: type[P], defaults: Mapping[str, Any] | None = None) -> P:
    """
    Declare every parameter of ``cls`` on ``node`` and return the validated values.

    The default is ``defaults[name]`` if given (e.g. a scenario's section), else the declared
    default.

    ``-p`` and ``--params-file`` overrides win, as always in ROS.
    """
    start = cls.from_dict(defaults or {})  # the defaults themselves must be valid
    values: dict[str, Any] = {}
    for spec in cls.specs():
        default = getattr(start, spec.name)
        try:
            if spec.kind in EMPTY_ARRAY_TYPES and not default:  # rclpy cannot type an empty list
                d = descriptor(spec)
                d.dynamic_typing = False
                node.declare_parameter(spec.name, EMPTY_ARRAY_TYPES[spec.kind], d)
                try:
                    values[spec.name] = node.get_parameter(spec.name).value
                except ParameterUninitializedException:
                    values[spec.name] = ()
                continue
            values[spec.name] = node.declare_parameter(
                spec.name, _ros_value(default), descriptor(spec)
            ).value
        except ParameterException as err:
            raise ParameterError(spec.name, str(err)) from err
    try:
        return cls.from_dict(values)
    except ParamValueError as err:
        raise ParameterError.of(err) from err


def on_set(
    node: Node,
    groups: Sequence[tuple[Callable[[], Parameters], Callable[[Any], None]]],
    extra: Callable[[Parameter], str | None] | None = None,
) -> None:
    """
    Validate runtime changes.

    ``groups`` are (current values, apply new values) pairs, one per parameter dataclass the node
    declared.

    A change is refused with the reason if a value is bad (the old values stay); read-only
    parameters are refused by rclpy itself. ``extra`` may look at parameters of no group
    (``use_sim_time``) and return a refusal reason.
    """

    def callback(params: list[Parameter]) -> SetParametersResult:
        pending = []
        for current, apply in groups:
            old = current()
            names = {s.name for s in old.specs()}
            changes = {p.name: p.value for p in params if p.name in names}
            if not changes:
                continue
            try:
                pending.append((apply, old.replace(**changes)))
            except ParamValueError as err:
                return SetParametersResult(successful=False, reason=str(ParameterError.of(err)))
        if extra is not None:
            for p in params:
                reason = extra(p)
                if reason:
                    return SetParametersResult(successful=False, reason=reason)
        for apply, new in pending:
            try:
                apply(new)
            except ParamValueError as err:  # the values do not fit what they configure
                return SetParametersResult(successful=False, reason=str(ParameterError.of(err)))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(callback)


def require_parameter_value(node: Node, name: str, expected: Any, why: str) -> None:
    """Raise ParameterError unless the (declared) parameter ``name`` equals ``expected``."""
    value = node.get_parameter(name).value
    if value != expected:
        raise ParameterError(name, f'must be {expected!r} for this node ({why}), got {value!r}')
