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
The one reader of recorded bags, for repair, ``phri bag info``, replay and the report.

:func:`read_mcap`, on ``mcap.stream_reader.StreamReader``, returns every record of an MCAP file in
file order; it reads finalized, unfinalized and truncated or damaged files (everything before the
damage is returned, with a list of problems).
"""

from __future__ import annotations

from collections.abc import Iterable
import dataclasses
import io
from pathlib import Path
import struct
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk, StreamReader
from phri_controller.recording.msgdefs import BagError, parse_offered_qos, QosProfileDescription
from phri_controller.recording.writer import PROFILE
import yaml
import zstandard

# what breakup_chunk raises for a damaged chunk: CRC mismatch (a ValueError), zstd's and lz4's
# errors
_CHUNK_ERRORS = (McapError, ValueError, RuntimeError, zstandard.ZstdError)


@dataclasses.dataclass(frozen=True)
class ChannelInfo:
    channel_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]
    schema: (
        Schema | None
    )  # mcap's record: name pkg/msg/Type, encoding ros2msg, data = definition text

    @property
    def msg_type(self) -> str:
        return self.schema.name if self.schema is not None else ''

    @property
    def schema_text(self) -> str:
        return self.schema.data.decode() if self.schema is not None else ''

    @property
    def qos(self) -> list[QosProfileDescription]:
        return parse_offered_qos(self.metadata.get('offered_qos_profiles', ''))


@dataclasses.dataclass(slots=True)
class RawMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    channel: ChannelInfo


@dataclasses.dataclass
class McapContents:
    """What :func:`read_mcap` found in an MCAP file."""

    path: Path
    profile: str
    library: str
    channels: dict[int, ChannelInfo]
    metadata: list[tuple[str, dict[str, str]]]
    messages: list[RawMessage]  # in file order
    finalized: bool  # the file ends with a summary (closed cleanly)
    complete: bool  # no damaged or truncated record was found
    problems: list[str]

    def metadata_record(self, name: str) -> dict[str, str] | None:
        """Return the last metadata record called ``name``, or None."""
        found = [data for n, data in self.metadata if n == name]
        return found[-1] if found else None


def mcap_file(bag: Path | str) -> Path:
    """
    Return the ``.mcap`` file of a bag directory, or the file itself.

    For a directory, from metadata.yaml, else the lone ``*.mcap``.
    """
    bag = Path(bag)
    if bag.is_file():
        return bag
    if not bag.is_dir():
        raise BagError(f'bag {str(bag)!r} does not exist')
    meta = bag / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            for rel in info.get('relative_file_paths', []):
                if (bag / Path(rel).name).is_file():
                    return bag / Path(rel).name
        except (yaml.YAMLError, KeyError, TypeError):
            pass
    files = sorted(bag.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(
            f'bag {str(bag)!r}: expected one .mcap file, found {[f.name for f in files]}'
        )
    return files[0]


def read_mcap(
    bag: Path | str, topics: Iterable[str] | None = None, *, with_data: bool = True
) -> McapContents:
    """
    Return every record of a bag's MCAP file (a bag directory or the file) in file order.

    Read through ``StreamReader``: tolerates a missing summary, skips a damaged chunk (CRC or
    decompression error) and stops at a truncated or damaged record, returning everything before
    it; what went wrong is in ``problems``.

    ``topics`` selects messages; ``with_data=False`` drops their bytes.
    """
    path = mcap_file(bag)
    size = path.stat().st_size
    wanted = set(topics) if topics is not None else None
    schemas: dict[int, Schema] = {}
    channels: dict[int, ChannelInfo] = {}
    metadata: list[tuple[str, dict[str, str]]] = []
    messages: list[RawMessage] = []
    problems: list[str] = []
    header: Header | None = None
    finalized, complete = False, True

    def take(record: Any) -> None:
        if isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise BagError(f'message on unknown channel {record.channel_id}')
            if wanted is None or channel.topic in wanted:
                messages.append(
                    RawMessage(
                        channel.topic,
                        record.log_time,
                        record.publish_time,
                        record.sequence,
                        record.data if with_data else b'',
                        channel,
                    )
                )
        elif isinstance(record, Schema):
            schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            if record.id not in channels:
                channels[record.id] = ChannelInfo(
                    record.id,
                    record.topic,
                    record.message_encoding,
                    dict(record.metadata),
                    schemas.get(record.schema_id),
                )

    # in memory: a garbage length inside a damaged record cannot make a read allocate it. A record
    # cut by the end of the file raises (EndOfFile, struct.error) before StreamReader yields it.
    source = io.BytesIO(path.read_bytes())
    start = 0  # where the record being read starts
    try:
        for record in StreamReader(source, emit_chunks=True, record_size_limit=size).records:
            if isinstance(record, Header):
                header = record
            elif isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except _CHUNK_ERRORS as exc:
                    complete = False
                    problems.append(f'chunk at byte {start} is damaged ({exc}); skipped')
                    inner = []
                for item in inner:
                    take(item)
            elif isinstance(record, Metadata):
                metadata.append((record.name, dict(record.metadata)))
            elif isinstance(record, Footer):
                finalized = record.summary_start != 0
            else:
                take(record)
            start = source.tell()
    except (McapError, BagError, ValueError, struct.error) as exc:
        if header is None:
            raise BagError(f'{path} is not an MCAP file ({type(exc).__name__}: {exc})') from None
        complete = False
        what = (
            'is cut by the end of the file'
            if source.tell() >= size
            else f'is damaged ({type(exc).__name__}: {exc})'
        )
        problems.append(f'the record at byte {start} {what}')
    if header is None:
        raise BagError(f'{path} is not an MCAP file')
    if header.profile != PROFILE:
        problems.append(f'profile is {header.profile!r}, not {PROFILE!r}')
    return McapContents(
        path,
        header.profile,
        header.library,
        channels,
        metadata,
        messages,
        finalized,
        complete,
        problems,
    )
