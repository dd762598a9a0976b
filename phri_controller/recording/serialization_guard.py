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
Find empty float64/int64/uint64 sequences in an rclpy message before it is serialized.

rclpy's ``serialize_message`` returns the right CDR followed by 4 to 12 bytes of uninitialised
memory for such a message (e.g. a JointState with ``effort=[]``), so the bag writer refuses it.
"""

from __future__ import annotations

import importlib
import re
from typing import Any

# rclpy's names of the float64/int64/uint64 sequences (which serialize_message pads wrongly when
# empty)
_WIDE_SEQUENCE_TYPE = re.compile(r'sequence<(?:double|u?int64)(?:, ?\d+)?>')
_NESTED_TYPE = re.compile(r'(?:sequence<)?([A-Za-z0-9_]+)/([A-Za-z0-9_]+)(?:, ?\d+>|>|\[\d+\])?')

# where empty float64/int64/uint64 sequences can be in a message class: (field, None) for such a
# sequence, (field, plan of the nested message) for a nested message, (field + "[]", plan) for a
# sequence or array of messages
SequencePlan = list[tuple[str, 'SequencePlan | None']]


def wide_sequence_plan(cls: type) -> SequencePlan:
    """
    Return the fields of an rclpy message class that reach a float64/int64/uint64 sequence.

    Those through which an empty such sequence can be reached (empty for most types).
    """
    plan: SequencePlan = []
    for name, kind in cls.get_fields_and_field_types().items():
        if _WIDE_SEQUENCE_TYPE.fullmatch(kind):
            plan.append((name, None))
            continue
        nested = _NESTED_TYPE.fullmatch(kind)
        if nested is None:
            continue  # a primitive, string or primitive array
        inner = wide_sequence_plan(getattr(importlib.import_module(f'{nested[1]}.msg'), nested[2]))
        if inner:
            plan.append((name + ('' if kind == f'{nested[1]}/{nested[2]}' else '[]'), inner))
    return plan


def empty_wide_sequence(msg: Any, plan: SequencePlan) -> str | None:
    """
    Return the path of the first empty float64/int64/uint64 sequence of a message, or None.

    A path such as ``"effort"``, ``"new_parameters[0].value.integer_array_value"``, in an rclpy
    message, along ``plan`` (:func:`wide_sequence_plan`).
    """
    for field, inner in plan:
        if inner is None:
            if len(getattr(msg, field)) == 0:
                return field
        elif field.endswith('[]'):
            for i, item in enumerate(getattr(msg, field[:-2])):
                found = empty_wide_sequence(item, inner)
                if found is not None:
                    return f'{field[:-2]}[{i}].{found}'
        else:
            found = empty_wide_sequence(getattr(msg, field), inner)
            if found is not None:
                return f'{field}.{found}'
    return None
