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
``phri``: the umbrella CLI.

A dispatcher only: each subcommand lives in its own module, which provides
``add_parser(subparsers)`` (adding its parser and ``set_defaults(_run=run)``) and ``run(args) ->
int`` (the exit code). To add a subcommand, add its module to ``COMMAND_MODULES``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    'phri_controller.recording.recorder_node',  # record
    'phri_controller.recording.replay',  # replay
    'phri_controller.recording.repair',  # bag info | bag repair
    'phri_controller.analysis.report',  # report
    'phri_controller.apps.demo',  # demo
    'phri_controller.apps.user_commands',  # pub, engage, zero-ft, reset
    'phri_controller.apps.lifecycle',  # lifecycle get | set
    'phri_controller.apps.params',  # params
    'phri_controller.apps.bench.cli',  # bench
    'phri_controller.apps.sweep.cli',  # sweep
    'phri_controller.apps.results',  # results
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='phri', description='phri_controller: run, record, replay and report'
    )
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args._run(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
