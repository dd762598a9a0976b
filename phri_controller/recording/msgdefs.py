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
Message definitions, type hashes and offered-QoS descriptions as rosbag2 stores them.

Pure Python.

- :func:`message_definition_text`: the full ``ros2msg`` schema text of a type: the root ``.msg``
  followed by every dependency behind a line of 80 ``=`` and ``MSG: pkg/Type``, as rosbag2's
  LocalMessageDefinitionSource builds it, from the installed message packages' ``share/`` folders.
- :func:`type_description_hash`: the RIHS01 hash from the package's ``.json`` type description.
- :class:`QosProfileDescription`: an offered QoS profile in rosbag2's metadata form (v9).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
import dataclasses
import json
import os
from pathlib import Path
import re
import struct
import sys
from typing import Any

import yaml

DELIMITER = '=' * 80 + '\n'
_PRIMITIVES = frozenset(
    'bool byte char float32 float64 int8 uint8 int16 '
    'uint16 int32 uint32 int64 uint64 string wstring'.split()
)
# a field type at the start of a line (rosbag2's MSG_FIELD_TYPE_REGEX)
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
# Root definitions of message types the bags carry although no wheel here ships their package:
# the text of the package's .msg file (tf2_msgs 0.36, Jazzy); their dependencies are installed.
BUILTIN_DEFINITIONS = {
    'tf2_msgs/msg/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n',
}


class BagError(Exception):
    """A bag cannot be written, read or repaired; the message says which file/field and why."""


def normalize_type(msg_type: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    parts = msg_type.split('/')
    if len(parts) == 2 and all(parts):
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 3 and all(parts):
        return msg_type
    raise BagError(f'message type {msg_type!r} is not of the form pkg/msg/Type')


def _share_candidates(package: str) -> Iterator[Path]:
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            yield Path(prefix) / 'share' / package
    yield Path(sys.prefix) / 'share' / package
    try:  # the message wheel's python package: <prefix>/lib/pythonX.Y/site-packages/<pkg>
        import importlib.util

        spec = importlib.util.find_spec(package)
        if spec is not None and spec.origin:
            for parent in Path(spec.origin).resolve().parents:
                yield parent / 'share' / package
    except (ImportError, ValueError):
        pass
    for distro in sorted(Path('/opt/ros').glob('*')) if Path('/opt/ros').is_dir() else []:
        yield distro / 'share' / package


def interface_file(msg_type: str, extension: str = '.msg') -> Path:
    """
    Return the ``.msg`` (or ``.json``) file of a message type.

    It is taken from the package's share directory.
    """
    package, namespace, name = normalize_type(msg_type).split('/')
    for share in _share_candidates(package):
        candidate = share / namespace / f'{name}{extension}'
        if candidate.is_file():
            return candidate
    raise BagError(
        f'no {extension} file for {msg_type!r}: package {package!r} has no '
        f'share/{package}/{namespace}'
    )


def msg_dependencies(text: str, package: str) -> set[str]:
    """Non-primitive field types named in a ``.msg`` text, as ``pkg/Type`` (rosbag2's rule)."""
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return deps


def message_definition_text(msg_type: str) -> str:
    """
    Return the full ``ros2msg`` text, exactly as rosbag2 writes it.

    Root definition, then each dependency (depth first, sorted, each once) behind ``"=" * 80`` and
    ``MSG: pkg/Type`` lines. A type whose package is not installed is taken from
    :data:`BUILTIN_DEFINITIONS` when it is there.
    """
    seen: set[str] = set()

    def text_of(type_name: str) -> str:
        full = normalize_type(type_name)
        try:
            return interface_file(full).read_text()
        except BagError:
            if full in BUILTIN_DEFINITIONS:
                return BUILTIN_DEFINITIONS[full]
            raise

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'message definition of {msg_type!r} nests too deeply')
        text = text_of(type_name)
        result = text
        for dep in sorted(msg_dependencies(text, type_name.split('/')[0])):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + DELIMITER + f'MSG: {dep}\n' + append(dep, depth - 1)
        return result

    return append(normalize_type(msg_type), 50)


def type_description_hash(msg_type: str) -> str:
    """
    Return the RIHS01 type hash of a message type, or ``""`` when the package ships none.

    From the package's ``.json`` type description.
    """
    full = normalize_type(msg_type)
    try:
        data = json.loads(interface_file(full, '.json').read_text())
    except BagError:
        return ''
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def definition_has_leading_header(text: str) -> bool:
    """
    Return True when the first field of a ``ros2msg`` definition is a ``std_msgs/Header``.

    Its stamp is then the publish time.
    """
    root = text.split(DELIMITER, 1)[0]
    for line in root.splitlines():
        parts = line.split('#', 1)[0].split()
        if parts:
            return (
                len(parts) >= 2
                and parts[0] in ('std_msgs/Header', 'Header')
                and '=' not in parts[1]
            )
    return False


def header_stamp_ns(cdr: bytes | memoryview) -> int:
    """``header.stamp`` in ns of a CDR message whose first field is a std_msgs/Header."""
    if len(cdr) < 12:
        raise BagError(f'CDR message of {len(cdr)} bytes is too short for a header stamp')
    little = cdr[1] & 1
    sec, nanosec = struct.unpack_from('<iI' if little else '>iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


# ---------------------------------------------------------------------------------------------
# QoS description (rosbag2 metadata form)
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class QosProfileDescription:
    """
    Return an offered QoS profile as rosbag2 stores it.

    v9: policy names as lowercase strings, durations as ``{sec, nsec}``.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] = (INFINITE_DURATION['sec'], INFINITE_DURATION['nsec'])
    lifespan: tuple[int, int] = (INFINITE_DURATION['sec'], INFINITE_DURATION['nsec'])
    liveliness: str = 'automatic'
    liveliness_lease_duration: tuple[int, int] = (
        INFINITE_DURATION['sec'],
        INFINITE_DURATION['nsec'],
    )
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            'history': self.history,
            'depth': int(self.depth),
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': {'sec': int(self.deadline[0]), 'nsec': int(self.deadline[1])},
            'lifespan': {'sec': int(self.lifespan[0]), 'nsec': int(self.lifespan[1])},
            'liveliness': self.liveliness,
            'liveliness_lease_duration': {
                'sec': int(self.liveliness_lease_duration[0]),
                'nsec': int(self.liveliness_lease_duration[1]),
            },
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @staticmethod
    def from_dict(data: dict[str, Any]) -> QosProfileDescription:
        names = {
            'history': ['system_default', 'keep_last', 'keep_all', 'unknown'],
            'reliability': [
                'system_default',
                'reliable',
                'best_effort',
                'unknown',
                'best_available',
            ],
            'durability': [
                'system_default',
                'transient_local',
                'volatile',
                'unknown',
                'best_available',
            ],
            'liveliness': [
                'system_default',
                'automatic',
                '',
                'manual_by_topic',
                'unknown',
                'best_available',
            ],
        }

        def policy(key: str) -> str:
            value = data.get(key, 'unknown')
            if isinstance(value, int):  # metadata version <= 8 stored the enum values
                table = names[key]
                return table[value] if 0 <= value < len(table) and table[value] else 'unknown'
            return str(value).lower()

        def duration(key: str) -> tuple[int, int]:
            value = data.get(key) or INFINITE_DURATION
            return int(value['sec']), int(value['nsec'])

        return QosProfileDescription(
            history=policy('history'),
            depth=int(data.get('depth', 0)),
            reliability=policy('reliability'),
            durability=policy('durability'),
            deadline=duration('deadline'),
            lifespan=duration('lifespan'),
            liveliness=policy('liveliness'),
            liveliness_lease_duration=duration('liveliness_lease_duration'),
            avoid_ros_namespace_conventions=bool(
                data.get('avoid_ros_namespace_conventions', False)
            ),
        )


def offered_qos_yaml(profiles: Iterable[QosProfileDescription]) -> str:
    """
    Return the ``offered_qos_profiles`` channel-metadata string.

    A YAML list, as rosbag2 dumps it.
    """
    dicts = [p.to_dict() for p in profiles]
    if not dicts:
        return ''
    return yaml.safe_dump(dicts, sort_keys=False, default_flow_style=False).rstrip('\n')


def parse_offered_qos(text: str | list | None) -> list[QosProfileDescription]:
    """Inverse of :func:`offered_qos_yaml` (also accepts metadata.yaml's list form)."""
    if not text:
        return []
    items = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(items, list):
        raise BagError(f'offered_qos_profiles is not a list: {text!r}')
    return [QosProfileDescription.from_dict(item) for item in items]
