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
Repair and inspect recorded bags, and the ``phri bag info|repair`` command.

Repair rewrites everything readable in a bag with a full summary (index) and a correct
``metadata.yaml``; it also recovers a file whose last write was cut in the middle.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path
import shutil
import sys

from phri_controller.recording.msgdefs import BagError
from phri_controller.recording.reader import read_mcap
from phri_controller.recording.writer import bag_file_name, BagWriter, STORAGE_IDENTIFIER
import yaml


@dataclasses.dataclass
class RepairResult:
    path: Path
    messages: int
    was_finalized: bool
    was_complete: bool
    problems: list[str]


def repair_bag(bag: Path | str, *, compression: str = 'zstd') -> RepairResult:
    """
    Rewrite a bag's MCAP file with everything readable in it.

    With a full summary and a correct metadata.yaml (the original file is replaced atomically).
    """
    contents = read_mcap(bag)
    source = contents.path
    directory = source.parent
    tmp_dir = directory / '.repair'
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    name = source.name[: -len('_0.mcap')] if source.name.endswith('_0.mcap') else source.stem
    custom = {}
    meta_path = directory / 'metadata.yaml'
    if meta_path.is_file():
        try:
            custom = (
                yaml.safe_load(meta_path.read_text())['rosbag2_bagfile_information'].get(
                    'custom_data'
                )
                or {}
            )
        except (yaml.YAMLError, KeyError, TypeError):
            custom = {}
    writer = BagWriter(
        tmp_dir,
        name=name,
        compression=compression,
        min_free_bytes=0,
        fsync=True,
        custom_data=custom,
        max_chunk_interval_s=float('inf'),
    )
    try:
        for channel in sorted(contents.channels.values(), key=lambda c: c.channel_id):
            writer.add_topic(
                channel.topic,
                channel.msg_type,
                channel.qos or None,
                definition=channel.schema_text,
                type_hash=channel.metadata.get('topic_type_hash', ''),
            )
        for mname, data in contents.metadata:
            writer.add_metadata(mname, data)
        for msg in contents.messages:
            writer.write(msg.topic, msg.data, msg.log_time_ns, msg.publish_time_ns)
    finally:
        writer.close()
    target = directory / bag_file_name(name)
    os.replace(writer.path, target)
    if source != target:
        source.unlink()
    os.replace(tmp_dir / 'metadata.yaml', directory / 'metadata.yaml')
    shutil.rmtree(tmp_dir)
    return RepairResult(
        target, len(contents.messages), contents.finalized, contents.complete, contents.problems
    )


def bag_info(bag: Path | str) -> str:
    """Return a ``ros2 bag info``-like text of a bag."""
    contents = read_mcap(bag, with_data=False)
    path = contents.path
    counts: dict[int, int] = {}
    for m in contents.messages:
        counts[m.channel.channel_id] = counts.get(m.channel.channel_id, 0) + 1
    times = [m.log_time_ns for m in contents.messages]
    start, end = (min(times), max(times)) if times else (0, 0)
    lines = [
        f'Files:             {path}',
        f'Bag size:          {path.stat().st_size / 1e6:.2f} MB',
        f'Storage id:        {STORAGE_IDENTIFIER}',
        f'Written by:        {contents.library}',
        'State:             '
        f'{"finalized" if contents.finalized else "not finalized (run `phri bag repair`)"}'
        + ('' if contents.complete else f'; damaged: {"; ".join(contents.problems)}'),
        f'Duration:          {(end - start) / 1e9:.3f}s',
        f'Start:             {start / 1e9:.9f}',
        f'End:               {end / 1e9:.9f}',
        f'Messages:          {len(contents.messages)}',
        'Topic information:',
    ]
    for ch in sorted(contents.channels.values(), key=lambda c: c.topic):
        qos = ch.qos
        q = f'{qos[0].reliability}/{qos[0].durability}/depth {qos[0].depth}' if qos else '?'
        lines.append(
            f'  Topic: {ch.topic} | Type: {ch.msg_type} | Count: {counts.get(ch.channel_id, 0)} | '
            f'Serialization Format: {ch.message_encoding} | QoS: {q}'
        )
    for name, data in contents.metadata:
        lines.append(f'Metadata {name}: {", ".join(sorted(data))}')
    return '\n'.join(lines)


# ---------------------------------------------------------------------------------------------
# `phri bag info|repair`
# ---------------------------------------------------------------------------------------------


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser('bag', help='inspect or repair a recorded bag')
    sub = parser.add_subparsers(dest='bag_command', required=True)
    info = sub.add_parser('info', help='print topics, counts, duration of a bag')
    info.add_argument('bag', type=Path, help='bag directory or .mcap file')
    repair = sub.add_parser(
        'repair', help='rewrite a bag (e.g. after a crash) with a summary and metadata.yaml'
    )
    repair.add_argument('bag', type=Path, help='bag directory or .mcap file')
    parser.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    try:
        if args.bag_command == 'info':
            print(bag_info(args.bag))
            return 0
        result = repair_bag(args.bag)
        state = 'was finalized' if result.was_finalized else 'was not finalized'
        print(
            f'repaired {result.path}: {result.messages} messages ({state}'
            + ('' if result.was_complete else '; ' + '; '.join(result.problems))
            + ')'
        )
        return 0
    except (BagError, OSError) as exc:
        print(f'phri bag {args.bag_command}: {exc}', file=sys.stderr)
        return 2
