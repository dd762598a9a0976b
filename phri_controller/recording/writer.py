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
Write rosbag2-layout MCAP bags on the ``mcap`` library, so that a crash leaves a readable file.

A bag is a directory ``<dir>/metadata.yaml`` + ``<dir>/<name>_0.mcap`` laid out as rosbag2 (Jazzy,
metadata version 9, storage ``mcap``) writes it: MCAP profile ``ros2``, one schema per message type
(name ``pkg/msg/Type``, encoding ``ros2msg``, the full definition text of
:func:`~phri_controller.recording.msgdefs.message_definition_text`), channels with message
encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash`` (RIHS01),
chunked and compressed (zstd, lz4 or none). Every MCAP record is written by ``mcap.writer.Writer``.

Crash safety: the library writes into a :class:`_TrailerFile`, which puts each write at the tail
of the file in one ``pwrite`` together with a provisional trailer (DataEnd + Footer without
summary + magic), so between writes the file on disk is always a complete, valid (unindexed) MCAP
file; ``metadata.yaml`` is rewritten (atomically) at every chunk boundary. A SIGKILL therefore
loses at most the chunk being built in memory (at most ``chunk_size`` bytes or
``max_chunk_interval_s`` of data). :func:`~phri_controller.recording.repair.repair_bag` rewrites
a bag with a full summary (index) and a correct ``metadata.yaml``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
import dataclasses
import json
import os
from pathlib import Path
import shutil
import time
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER, MCAP0_MAGIC, Writer
from phri_controller.recording.msgdefs import (
    BagError,
    definition_has_leading_header,
    header_stamp_ns,
    message_definition_text,
    normalize_type,
    offered_qos_yaml,
    QosProfileDescription,
    type_description_hash,
)
from phri_controller.recording.serialization_guard import (
    empty_wide_sequence,
    SequencePlan,
    wide_sequence_plan,
)
import yaml

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
METADATA_VERSION = 9  # rosbag2 Jazzy
STORAGE_IDENTIFIER = 'mcap'
RUN_METADATA_NAME = 'phri_run'
# the recorder's names: {'namespace': its namespace, '/clock': what /clock resolved to, ...} so a
# bag recorded under a namespace (or with /clock remapped) reads back as the contract's names
NAMES_METADATA_NAME = 'phri_names'
DEFAULT_CHUNK_SIZE = 1024 * 1024
DEFAULT_MAX_CHUNK_INTERVAL_S = 1.0
DEFAULT_MIN_FREE_BYTES = 64 * 1024 * 1024
COMPRESSIONS = {
    'zstd': CompressionType.ZSTD,
    'lz4': CompressionType.LZ4,
    'none': CompressionType.NONE,
}
LIBRARY = f'{LIBRARY_IDENTIFIER} phri_controller'  # the Header's library string


def _provisional_trailer() -> bytes:
    builder = RecordBuilder()
    DataEnd(data_section_crc=0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return builder.end() + MCAP0_MAGIC


PROVISIONAL_TRAILER = _provisional_trailer()  # DataEnd + Footer without summary + magic


class _TrailerFile:
    """
    The output stream of ``mcap.writer.Writer``.

    Each ``write`` is one ``pwrite`` of the data and a provisional trailer at the tail (the file
    stays a valid MCAP file), ``tell`` is the tail.

    Between :meth:`begin_finish` and :meth:`end_finish` (the summary and footer) writes are
    collected and land in one ``pwrite`` over the provisional trailer, and the file is cut there.
    """

    def __init__(self, path: Path, fsync: bool) -> None:
        self.path = path
        self.fsync = fsync
        self.tail = 0
        self._finish: bytearray | None = None
        self._fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)

    def write(self, data: bytes | bytearray | memoryview) -> int:
        if self._finish is not None:
            self._finish += data
        elif data:
            self._pwrite(bytes(data) + PROVISIONAL_TRAILER)
            self.tail += len(data)
        return len(data)

    def tell(self) -> int:
        return self.tail + (len(self._finish) if self._finish is not None else 0)

    def flush(self) -> None:
        """Nothing is buffered here (each write is already in the file)."""

    def begin_finish(self) -> None:
        self._finish = bytearray()

    def end_finish(self) -> None:
        blob, self._finish = bytes(self._finish or b''), None
        self._pwrite(blob)
        self.tail += len(blob)
        os.ftruncate(self._fd, self.tail)

    def close(self) -> None:
        os.close(self._fd)

    def _pwrite(self, blob: bytes) -> None:
        written = os.pwrite(self._fd, blob, self.tail)
        if written != len(blob):
            raise BagError(
                f'short write to {self.path}: {written} of {len(blob)} bytes (disk full?)'
            )
        if self.fsync:
            os.fsync(self._fd)


@dataclasses.dataclass
class _Topic:
    name: str
    msg_type: str
    channel_id: int
    qos: list[QosProfileDescription]
    type_hash: str
    has_header: bool
    sequence_plan: SequencePlan | None = None  # wide_sequence_plan of write_msg's message class
    count: int = 0  # messages written
    pending: int = 0  # of those, in the chunk being built (not yet in the file)


def bag_file_name(name: str) -> str:
    return f'{name}_0.mcap'


def check_writable(directory: Path, min_free_bytes: int = DEFAULT_MIN_FREE_BYTES) -> None:
    """
    Raise :class:`BagError` unless a new bag can be written at ``directory``.

    It must not hold a bag already, its nearest existing ancestor must be a writable directory, and
    the file system must have ``min_free_bytes`` free.
    """
    directory = Path(directory)
    if directory.exists():
        if not directory.is_dir():
            raise BagError(f'output {str(directory)!r} exists and is not a directory')
        if any(directory.iterdir()):
            raise BagError(
                f'output {str(directory)!r} already exists and is not empty (choose a new name)'
            )
    ancestor = directory
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise BagError(f'output {str(directory)!r}: {str(ancestor)!r} is not a directory')
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise BagError(f'output {str(directory)!r}: no write permission in {str(ancestor)!r}')
    free = shutil.disk_usage(ancestor).free
    if free < min_free_bytes:
        raise BagError(
            f'output {str(directory)!r}: only {free / 1e6:.1f} MB free on the disk, need at least '
            f'{min_free_bytes / 1e6:.1f} MB'
        )


class BagWriter:
    """
    Writes one rosbag2 directory (``metadata.yaml`` + ``<name>_0.mcap``).

    A context manager.

    ``write`` takes CDR bytes (e.g. from a ``raw=True`` subscription), ``write_msg`` serializes an
    rclpy message with ``rclpy.serialization.serialize_message``.
    """

    def __init__(
        self,
        directory: Path | str,
        *,
        name: str | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = 'zstd',
        max_chunk_interval_s: float = DEFAULT_MAX_CHUNK_INTERVAL_S,
        min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
        fsync: bool = True,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f'compression {compression!r} not one of {tuple(COMPRESSIONS)}')
        if chunk_size <= 0:
            raise BagError(f'chunk_size must be > 0, got {chunk_size}')
        self.directory = Path(directory)
        self.name = name or self.directory.name
        if not self.name or '/' in self.name:
            raise BagError(f'bag name {self.name!r} is not a file name')
        check_writable(self.directory, min_free_bytes)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.path = self.directory / bag_file_name(self.name)
        self.max_chunk_interval_s = float(max_chunk_interval_s)
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._pending = 0  # messages in the chunk being built
        self._pending_start, self._pending_end = 2**64 - 1, 0
        self._chunk_opened = 0.0
        self._start_time, self._end_time = 2**64 - 1, 0  # log times of the messages in the file
        self._serialize: Callable[[Any], bytes] | None = None
        self._closed = False
        self._file = _TrailerFile(self.path, fsync)
        self._mcap = Writer(
            self._file, chunk_size=int(chunk_size), compression=COMPRESSIONS[compression]
        )
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        self._write_metadata_yaml()

    # -- topics ---------------------------------------------------------------------------------
    def add_topic(
        self,
        topic: str,
        msg_type: str,
        qos: QosProfileDescription | Iterable[QosProfileDescription] | None = None,
        *,
        definition: str | None = None,
        type_hash: str | None = None,
    ) -> None:
        """
        Declare a topic (once).

        ``msg_type`` like ``sensor_msgs/msg/JointState``; ``qos`` the publisher's offered
        profile(s); ``definition``/``type_hash`` default to the installed message package's texts.
        """
        self._check_open()
        if not topic.startswith('/'):
            raise BagError(f"topic {topic!r} must be absolute (start with '/')")
        full = normalize_type(msg_type)
        if topic in self._topics:
            if self._topics[topic].msg_type != full:
                raise BagError(
                    f'topic {topic!r} already added with type '
                    f'{self._topics[topic].msg_type}, not {full}'
                )
            return
        if qos is None:
            profiles = [QosProfileDescription()]
        elif isinstance(qos, QosProfileDescription):
            profiles = [qos]
        else:
            profiles = list(qos)
        text = definition if definition is not None else message_definition_text(full)
        digest = type_hash if type_hash is not None else type_description_hash(full)
        tail = self._file.tail
        if full not in self._schema_ids:
            self._schema_ids[full] = self._mcap.register_schema(
                full, SCHEMA_ENCODING, text.encode()
            )
        channel_id = self._mcap.register_channel(
            topic,
            MESSAGE_ENCODING,
            self._schema_ids[full],
            metadata={
                'offered_qos_profiles': offered_qos_yaml(profiles),
                'topic_type_hash': digest,
            },
        )
        self._topics[topic] = _Topic(
            topic, full, channel_id, profiles, digest, definition_has_leading_header(text)
        )
        if self._file.tail != tail:  # the library wrote the full chunk
            self._chunk_written()

    @property
    def topics(self) -> dict[str, str]:
        return {t.name: t.msg_type for t in self._topics.values()}

    def message_count(self, topic: str | None = None) -> int:
        if topic is None:
            return sum(t.count for t in self._topics.values())
        return self._topics[topic].count

    # -- messages -------------------------------------------------------------------------------
    def write(
        self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """
        Append one CDR-serialized message.

        ``publish_time_ns`` defaults to the header stamp for types whose first field is a
        std_msgs/Header, else to ``log_time_ns``.
        """
        info = self._topics.get(topic)
        if info is None:
            self._check_open()
            raise BagError(f'topic {topic!r} was not added (call add_topic first)')
        if self._closed:
            raise BagError(f'bag {self.path} is closed')
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
            if info.has_header and len(data) >= 12:  # a garbage stamp must not stop a recording
                stamp_ns = header_stamp_ns(data)
                if stamp_ns >= 0:
                    publish_time_ns = stamp_ns
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(
                f'negative timestamp on {topic}: log {log_time_ns}, publish {publish_time_ns}'
            )
        if not self._pending:
            self._chunk_opened = time.monotonic()
        tail = self._file.tail
        self._mcap.add_message(
            info.channel_id, log_time_ns, data, publish_time_ns, sequence=info.count
        )
        info.count += 1
        info.pending += 1
        self._pending += 1
        if log_time_ns < self._pending_start:
            self._pending_start = log_time_ns
        if log_time_ns > self._pending_end:
            self._pending_end = log_time_ns
        if self._file.tail != tail:  # the chunk reached chunk_size: the library wrote it
            self._chunk_written()
        elif time.monotonic() - self._chunk_opened >= self.max_chunk_interval_s:
            self.flush()

    def write_msg(
        self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """
        Serialize an rclpy message with ``rclpy.serialization.serialize_message`` and write it.

        Refuses (:class:`BagError`) a message with an empty float64/int64/uint64 sequence at any
        depth (e.g. a JointState with ``effort=[]``): for those, serialize_message returns the
        right CDR followed by 4 to 12 bytes of uninitialised memory, which rosbags rejects
        ("CDR message size mismatch"). Publish such messages and record them, or fill the list.
        """
        info = self._topics.get(topic)
        if info is None:
            raise BagError(f'topic {topic!r} was not added (call add_topic first)')
        if info.sequence_plan is None:
            info.sequence_plan = wide_sequence_plan(type(msg))
        if info.sequence_plan:
            field = empty_wide_sequence(msg, info.sequence_plan)
            if field is not None:
                raise BagError(
                    f'write_msg({topic!r}): field {field!r} of the {info.msg_type} is an empty '
                    'float64/int64/uint64 '
                    "list, which rclpy's serialize_message encodes with trailing garbage bytes; "
                    'fill it, or publish the message and record the wire bytes'
                )
        if self._serialize is None:
            from rclpy.serialization import serialize_message

            self._serialize = serialize_message
        self.write(topic, self._serialize(msg), log_time_ns, publish_time_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Append an MCAP Metadata record (string keys and values); it is in the file at once."""
        self._check_open()
        bad = {k: v for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)}
        if bad:
            raise BagError(f'metadata {name!r}: keys and values must be strings, not {bad!r}')
        self._mcap.add_metadata(name, data)

    # -- durability -----------------------------------------------------------------------------
    def flush(self) -> None:
        """
        Write the chunk being built and update metadata.yaml.

        The library compresses the chunk and appends it and its message indexes; the file stays
        valid.
        """
        self._check_open()
        if not self._pending:
            return
        self._mcap.flush()
        self._chunk_written()

    def flush_if_older_than(self, seconds: float) -> None:
        """Write the current chunk if it was opened more than ``seconds`` ago (idle topics)."""
        if self._pending and time.monotonic() - self._chunk_opened >= seconds:
            self.flush()

    def _chunk_written(self) -> None:
        """Every pending message is in the file now."""
        for t in self._topics.values():
            t.pending = 0
        if self._pending:
            self._start_time = min(self._start_time, self._pending_start)
            self._end_time = max(self._end_time, self._pending_end)
        self._pending = 0
        self._pending_start, self._pending_end = 2**64 - 1, 0
        self._write_metadata_yaml()

    def close(self) -> None:
        """
        Write the last chunk, DataEnd, the summary and footer, and the final metadata.yaml.

        After the last chunk, in one write: DataEnd, the library's summary (schemas, channels,
        statistics, chunk and metadata indexes, summary offsets) and footer.
        """
        if self._closed:
            return
        try:
            self.flush()
            self._file.begin_finish()
            self._mcap.finish()
            self._file.end_finish()
            self._write_metadata_yaml()
        finally:
            self._closed = True
            self._file.close()

    def _write_metadata_yaml(self) -> None:
        flushed = {t.name: t.count - t.pending for t in self._topics.values()}
        written = sum(flushed.values()) > 0
        write_metadata_yaml(
            self.directory,
            file_name=self.path.name,
            starting_time_ns=self._start_time if written else 0,
            duration_ns=(self._end_time - self._start_time) if written else 0,
            topics=[
                (t.name, t.msg_type, t.qos, t.type_hash, flushed[t.name])
                for t in self._topics.values()
            ],
            custom_data=self.custom_data,
        )

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'bag {self.path} is closed')

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_metadata_yaml(
    directory: Path,
    *,
    file_name: str,
    starting_time_ns: int,
    duration_ns: int,
    topics: list[tuple[str, str, list[QosProfileDescription], str, int]],
    custom_data: dict[str, str] | None = None,
) -> Path:
    """Write ``metadata.yaml`` (rosbag2 Jazzy, version 9) atomically (temp file + rename)."""
    total = sum(t[4] for t in topics)
    info = {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': int(duration_ns)},
        'starting_time': {'nanoseconds_since_epoch': int(starting_time_ns)},
        'message_count': total,
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': name,
                    'type': msg_type,
                    'serialization_format': MESSAGE_ENCODING,
                    'offered_qos_profiles': [p.to_dict() for p in qos],
                    'type_description_hash': digest,
                },
                'message_count': count,
            }
            for name, msg_type, qos, digest, count in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [
            {
                'path': file_name,
                'starting_time': {'nanoseconds_since_epoch': int(starting_time_ns)},
                'duration': {'nanoseconds': int(duration_ns)},
                'message_count': total,
            }
        ],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': 'jazzy',
    }
    target = Path(directory) / 'metadata.yaml'
    tmp = target.with_name('.metadata.yaml.tmp')
    tmp.write_text(
        yaml.safe_dump(
            {'rosbag2_bagfile_information': info}, sort_keys=False, default_flow_style=False
        )
    )
    os.replace(tmp, target)
    return target


def write_run_metadata(writer: BagWriter, scenario: str, timeline: Any, **extra: str) -> None:
    """Store the ``phri_run`` record (scenario name, JSON of the runner section)."""
    writer.add_metadata(
        RUN_METADATA_NAME, {'scenario': scenario, 'timeline': json.dumps(timeline), **extra}
    )
