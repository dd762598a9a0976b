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
``phri params``: every node's parameters, from their one declaration.

``phri params`` prints each node's parameter table; ``phri params --write`` regenerates the
files that come from the declarations: ``config/phri_controller.yaml``,
``config/sim_bridge.yaml``, ``config/recorder.yaml`` (ROS params files with every default) and
``docs/parameters.md``; ``phri params --check`` exits 1 if any of them differs (a test runs it).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
import sys
from typing import Any

from phri_controller.control.params import ControllerParams
from phri_controller.control.params import PARAMS_FILE_HEADER as CONTROLLER_HEADER
from phri_controller.description.parameters import Parameters, params_file
from phri_controller.recording.recorder_node import (
    PARAMS_FILE_HEADER as RECORDER_HEADER,
)
from phri_controller.recording.recorder_node import RecorderParams
from phri_controller.ros.controller_node import ControllerNodeParams
from sim_bridge.parameters import PARAMS_FILE_HEADER as SIM_HEADER
from sim_bridge.parameters import SimNodeParams

SOURCE = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class NodeParameters:
    node: str  # node name (the params file's top key)
    executable: str
    file: str  # relative to the source tree
    header: str
    groups: tuple[tuple[str, type[Parameters]], ...]  # (section title, declaration)
    extra: tuple[tuple[str, Any], ...] = ()  # ROS's own parameters worth stating


NODES = (
    NodeParameters(
        'phri_controller',
        'controller_node',
        'config/phri_controller.yaml',
        CONTROLLER_HEADER,
        (
            ('the node', ControllerNodeParams),
            ('the control law (changeable at run time unless read-only)', ControllerParams),
        ),
    ),
    NodeParameters(
        'sim_bridge',
        'sim_bridge_node',
        'config/sim_bridge.yaml',
        SIM_HEADER,
        (('the node', SimNodeParams),),
        (('use_sim_time', False),),
    ),
    NodeParameters(
        'recorder',
        'recorder_node',
        'config/recorder.yaml',
        RECORDER_HEADER,
        (('the node', RecorderParams),),
    ),
)

DOCS_HEADER = """# Parameters

Every parameter of every node, generated from the one declaration each has in the code
(`phri params --write`; a test keeps this page, the params files in `config/` and the code
equal). The same rules are in each parameter's ROS descriptor (`ros2 param describe NODE NAME`):
type, description with units, `FloatingPointRange`/`IntegerRange` where a range exists, the
rules in words, and `read_only` for what cannot change at run time. A bad value is refused with
a message naming the parameter: at start the node exits with code 2, at run time the change is
refused and the old value stays. An integer is accepted for a double (`-p timeout:=1`).
"""


def generated() -> dict[Path, str]:
    """Every file that comes from the declarations, by path in the source tree."""
    out = {
        SOURCE / n.file: params_file(n.node, n.header, [g for _, g in n.groups], dict(n.extra))
        for n in NODES
    }
    parts = [DOCS_HEADER]
    for n in NODES:
        parts.append(f'\n## `{n.executable}` (node `{n.node}`, defaults in `{n.file}`)\n')
        for title, group in n.groups:
            if len(n.groups) > 1:
                parts.append(f'\n### {title[0].upper() + title[1:]} (`{group.__name__}`)\n')
            parts.append('\n' + group.markdown_table())
    out[SOURCE / 'docs' / 'parameters.md'] = ''.join(parts)
    return out


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'params',
        help="print every node's parameters, or regenerate their files",
        description=__doc__.strip(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        '--write', action='store_true', help='regenerate config/*.yaml and docs/parameters.md'
    )
    mode.add_argument(
        '--check', action='store_true', help='exit 1 if a generated file is out of date'
    )
    parser.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    files = generated()
    if (args.write or args.check) and not (SOURCE / 'package.xml').is_file():
        print(
            f'phri params: --write/--check work in a source checkout; {SOURCE} is not one',
            file=sys.stderr,
        )
        return 2
    if args.write:
        for path, text in files.items():
            path.write_text(text)
            print(f'wrote {path.relative_to(SOURCE)}')
        return 0
    if args.check:
        stale = [
            str(p.relative_to(SOURCE))
            for p, text in files.items()
            if not p.is_file() or p.read_text() != text
        ]
        if stale:
            print(f'out of date (run `phri params --write`): {stale}', file=sys.stderr)
            return 1
        return 0
    for n in NODES:
        print(f'{n.executable} (node {n.node}):')
        for title, group in n.groups:
            print(f' {title}:')
            print(group.help_text())
    return 0
