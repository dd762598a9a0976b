"""rosbag2-layout MCAP bags: writer, reader, repair, message-definition texts. Pure Python (no rclpy).

A bag is a directory ``<dir>/metadata.yaml`` + ``<dir>/<name>_0.mcap`` laid out as rosbag2 (Jazzy,
metadata version 9, storage ``mcap``) writes it: MCAP profile ``ros2``, one schema per message type
(name ``pkg/msg/Type``, encoding ``ros2msg``, text = the root ``.msg`` followed by every dependency
behind a line of 80 ``=`` and ``MSG: pkg/Type``, as rosbag2's LocalMessageDefinitionSource builds
it), channels with message encoding ``cdr`` and metadata ``offered_qos_profiles`` (YAML) and
``topic_type_hash`` (RIHS01), chunked and compressed (zstd or lz4).

Crash safety: chunks are appended with a single ``pwrite`` that also writes a provisional trailer
(DataEnd + Footer without summary + magic), so between chunk writes the file on disk is always a
complete, valid (unindexed) MCAP file; ``metadata.yaml`` is rewritten (atomically) at every chunk
boundary. A SIGKILL therefore loses at most the chunk being built in memory (at most
``chunk_size`` bytes or ``max_chunk_interval_s`` of data). :func:`repair_bag` rewrites a bag with
a full summary (index) and a correct ``metadata.yaml``; it also recovers a file whose last write
was cut in the middle.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import re
import shutil
import struct
import sys
import time
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import yaml

MCAP_MAGIC = b"\x89MCAP0\r\n"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_VERSION = 9  # rosbag2 Jazzy
STORAGE_IDENTIFIER = "mcap"
RUN_METADATA_NAME = "phri_run"
DEFAULT_CHUNK_SIZE = 1024 * 1024
DEFAULT_MAX_CHUNK_INTERVAL_S = 1.0
DEFAULT_MIN_FREE_BYTES = 64 * 1024 * 1024
COMPRESSIONS = ("zstd", "lz4", "none")
LIBRARY = "phri_controller.recording.bag"
DELIMITER = "=" * 80 + "\n"

# MCAP opcodes
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT, OP_ATTACHMENT_INDEX = 0x07, 0x08, 0x09, 0x0A
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0B, 0x0C, 0x0D, 0x0E, 0x0F

_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, length, channel id, sequence, log time, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
# a field type at the start of a line (rosbag2's MSG_FIELD_TYPE_REGEX)
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}


class BagError(Exception):
    """A bag cannot be written, read or repaired; the message says which file/field and why."""


# ---------------------------------------------------------------------------------------------
# Message definitions
# ---------------------------------------------------------------------------------------------


def normalize_type(msg_type: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type``."""
    parts = msg_type.split("/")
    if len(parts) == 2 and all(parts):
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and all(parts):
        return msg_type
    raise BagError(f"message type {msg_type!r} is not of the form pkg/msg/Type")


def _share_candidates(package: str) -> Iterator[Path]:
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield Path(prefix) / "share" / package
    yield Path(sys.prefix) / "share" / package
    try:  # the message wheel's python package: <prefix>/lib/pythonX.Y/site-packages/<pkg>
        import importlib.util

        spec = importlib.util.find_spec(package)
        if spec is not None and spec.origin:
            for parent in Path(spec.origin).resolve().parents:
                yield parent / "share" / package
    except (ImportError, ValueError):
        pass
    for distro in sorted(Path("/opt/ros").glob("*")) if Path("/opt/ros").is_dir() else []:
        yield distro / "share" / package


def interface_file(msg_type: str, extension: str = ".msg") -> Path:
    """The ``.msg`` (or ``.json``) file of a message type, from the package's share directory."""
    package, namespace, name = normalize_type(msg_type).split("/")
    for share in _share_candidates(package):
        candidate = share / namespace / f"{name}{extension}"
        if candidate.is_file():
            return candidate
    raise BagError(f"no {extension} file for {msg_type!r}: package {package!r} has no share/{package}/{namespace}")


def msg_dependencies(text: str, package: str) -> set[str]:
    """Non-primitive field types named in a ``.msg`` text, as ``pkg/Type`` (rosbag2's rule)."""
    deps: set[str] = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        deps.add(name if "/" in name else f"{package}/{name}")
    return deps


def message_definition_text(msg_type: str) -> str:
    """The full ``ros2msg`` text: root definition, then each dependency (depth first, sorted, each
    once) behind ``"=" * 80`` and ``MSG: pkg/Type`` lines, exactly as rosbag2 writes it."""
    seen: set[str] = set()

    def text_of(type_name: str) -> str:
        return interface_file(type_name).read_text()

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f"message definition of {msg_type!r} nests too deeply")
        text = text_of(type_name)
        result = text
        for dep in sorted(msg_dependencies(text, type_name.split("/")[0])):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(normalize_type(msg_type), 50)


def type_description_hash(msg_type: str) -> str:
    """The RIHS01 type hash of a message type (from the package's ``.json`` type description),
    or ``""`` when the package ships none."""
    full = normalize_type(msg_type)
    try:
        data = json.loads(interface_file(full, ".json").read_text())
    except BagError:
        return ""
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def has_leading_header(msg_type: str) -> bool:
    """True when the first field of the message is a ``std_msgs/Header`` (its stamp is the
    publish time)."""
    return _definition_has_leading_header(interface_file(msg_type).read_text())


def header_stamp_ns(cdr: bytes | memoryview) -> int:
    """``header.stamp`` in ns of a CDR message whose first field is a std_msgs/Header."""
    if len(cdr) < 12:
        raise BagError(f"CDR message of {len(cdr)} bytes is too short for a header stamp")
    little = cdr[1] & 1
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", cdr, 4)
    return sec * 1_000_000_000 + nanosec


# ---------------------------------------------------------------------------------------------
# QoS description (rosbag2 metadata form)
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class QosProfileDescription:
    """An offered QoS profile as rosbag2 stores it (v9: policy names as lowercase strings,
    durations as ``{sec, nsec}``)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline: tuple[int, int] = (INFINITE_DURATION["sec"], INFINITE_DURATION["nsec"])
    lifespan: tuple[int, int] = (INFINITE_DURATION["sec"], INFINITE_DURATION["nsec"])
    liveliness: str = "automatic"
    liveliness_lease_duration: tuple[int, int] = (INFINITE_DURATION["sec"], INFINITE_DURATION["nsec"])
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict[str, Any]:
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": {"sec": int(self.deadline[0]), "nsec": int(self.deadline[1])},
            "lifespan": {"sec": int(self.lifespan[0]), "nsec": int(self.lifespan[1])},
            "liveliness": self.liveliness,
            "liveliness_lease_duration": {
                "sec": int(self.liveliness_lease_duration[0]),
                "nsec": int(self.liveliness_lease_duration[1]),
            },
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @staticmethod
    def from_dict(data: dict[str, Any]) -> QosProfileDescription:
        names = {
            "history": ["system_default", "keep_last", "keep_all", "unknown"],
            "reliability": ["system_default", "reliable", "best_effort", "unknown", "best_available"],
            "durability": ["system_default", "transient_local", "volatile", "unknown", "best_available"],
            "liveliness": ["system_default", "automatic", "", "manual_by_topic", "unknown", "best_available"],
        }

        def policy(key: str) -> str:
            value = data.get(key, "unknown")
            if isinstance(value, int):  # metadata version <= 8 stored the enum values
                table = names[key]
                return table[value] if 0 <= value < len(table) and table[value] else "unknown"
            return str(value).lower()

        def duration(key: str) -> tuple[int, int]:
            value = data.get(key) or INFINITE_DURATION
            return int(value["sec"]), int(value["nsec"])

        return QosProfileDescription(
            history=policy("history"),
            depth=int(data.get("depth", 0)),
            reliability=policy("reliability"),
            durability=policy("durability"),
            deadline=duration("deadline"),
            lifespan=duration("lifespan"),
            liveliness=policy("liveliness"),
            liveliness_lease_duration=duration("liveliness_lease_duration"),
            avoid_ros_namespace_conventions=bool(data.get("avoid_ros_namespace_conventions", False)),
        )


def offered_qos_yaml(profiles: Iterable[QosProfileDescription]) -> str:
    """The ``offered_qos_profiles`` channel-metadata string (a YAML list, as rosbag2 dumps it)."""
    dicts = [p.to_dict() for p in profiles]
    if not dicts:
        return ""
    return yaml.safe_dump(dicts, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_offered_qos(text: str | list | None) -> list[QosProfileDescription]:
    """Inverse of :func:`offered_qos_yaml` (also accepts metadata.yaml's list form)."""
    if not text:
        return []
    items = yaml.safe_load(text) if isinstance(text, str) else text
    if not isinstance(items, list):
        raise BagError(f"offered_qos_profiles is not a list: {text!r}")
    return [QosProfileDescription.from_dict(item) for item in items]


# ---------------------------------------------------------------------------------------------
# Low-level record encoding
# ---------------------------------------------------------------------------------------------


def _string(value: str) -> bytes:
    raw = value.encode()
    return struct.pack("<I", len(raw)) + raw


def _string_map(values: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in values.items())
    return struct.pack("<I", len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _RECORD_HEAD.pack(opcode, len(body)) + body


def _schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(OP_SCHEMA, struct.pack("<H", schema_id) + _string(name) + _string(encoding) + struct.pack("<I", len(data)) + data)


def _channel_record(channel_id: int, schema_id: int, topic: str, encoding: str, metadata: dict[str, str]) -> bytes:
    return _record(OP_CHANNEL, struct.pack("<HH", channel_id, schema_id) + _string(topic) + _string(encoding) + _string_map(metadata))


def _metadata_record(name: str, data: dict[str, str]) -> bytes:
    return _record(OP_METADATA, _string(name) + _string_map(data))


def _data_end(crc: int = 0) -> bytes:
    return _record(OP_DATA_END, struct.pack("<I", crc))


def _footer(summary_start: int, summary_offset_start: int, crc: int) -> bytes:
    return _record(OP_FOOTER, struct.pack("<QQI", summary_start, summary_offset_start, crc))


PROVISIONAL_TRAILER = _data_end() + _footer(0, 0, 0) + MCAP_MAGIC


def _compress(data: bytes, compression: str) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=3).compress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress(data)
    return data


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    if compression == "":
        return bytes(data)
    raise BagError(f"unsupported chunk compression {compression!r}")


# ---------------------------------------------------------------------------------------------
# Writer
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class _Topic:
    name: str
    msg_type: str
    channel_id: int
    schema_id: int
    qos: list[QosProfileDescription]
    type_hash: str
    has_header: bool
    count: int = 0
    encoder: Any = None


def bag_file_name(name: str) -> str:
    return f"{name}_0.mcap"


def check_writable(directory: Path, min_free_bytes: int = DEFAULT_MIN_FREE_BYTES) -> None:
    """Raise :class:`BagError` unless a new bag can be written at ``directory``: it must not hold a
    bag already, its nearest existing ancestor must be a writable directory, and the file system
    must have ``min_free_bytes`` free."""
    directory = Path(directory)
    if directory.exists():
        if not directory.is_dir():
            raise BagError(f"output {str(directory)!r} exists and is not a directory")
        if any(directory.iterdir()):
            raise BagError(f"output {str(directory)!r} already exists and is not empty (choose a new name)")
    ancestor = directory
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise BagError(f"output {str(directory)!r}: {str(ancestor)!r} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise BagError(f"output {str(directory)!r}: no write permission in {str(ancestor)!r}")
    free = shutil.disk_usage(ancestor).free
    if free < min_free_bytes:
        raise BagError(
            f"output {str(directory)!r}: only {free / 1e6:.1f} MB free on the disk, need at least {min_free_bytes / 1e6:.1f} MB"
        )


class BagWriter:
    """Writes one rosbag2 directory (``metadata.yaml`` + ``<name>_0.mcap``). A context manager.

    ``write`` takes CDR bytes (e.g. from a ``raw=True`` subscription), ``write_msg`` serializes a
    message object (rclpy message or anything with the fields as attributes) with mcap_ros2's
    CDR encoder built from the bag's own schema text.
    """

    def __init__(
        self,
        directory: Path | str,
        *,
        name: str | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        max_chunk_interval_s: float = DEFAULT_MAX_CHUNK_INTERVAL_S,
        min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
        fsync: bool = True,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagError(f"compression {compression!r} not one of {COMPRESSIONS}")
        if chunk_size <= 0:
            raise BagError(f"chunk_size must be > 0, got {chunk_size}")
        self.directory = Path(directory)
        self.name = name or self.directory.name
        if not self.name or "/" in self.name:
            raise BagError(f"bag name {self.name!r} is not a file name")
        check_writable(self.directory, min_free_bytes)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.path = self.directory / bag_file_name(self.name)
        self.compression = "" if compression == "none" else compression
        self.chunk_size = int(chunk_size)
        self.max_chunk_interval_s = float(max_chunk_interval_s)
        self.fsync = fsync
        self.custom_data = dict(custom_data or {})
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, tuple[int, bytes]] = {}  # type -> (id, schema record)
        self._channel_records: list[bytes] = []
        self._schema_records: list[bytes] = []
        self._chunk = bytearray()
        self._chunk_index: dict[int, list[tuple[int, int]]] = {}
        self._chunk_start = 2**64 - 1
        self._chunk_end = 0
        self._chunk_opened = 0.0
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._message_count = 0
        self._chunk_count = 0
        self._metadata_count = 0
        self._start_time = 2**64 - 1
        self._end_time = 0
        self._channel_counts: dict[int, int] = {}
        self._closed = False
        self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        head = MCAP_MAGIC + _record(OP_HEADER, _string(PROFILE) + _string(LIBRARY))
        os.pwrite(self._fd, head + PROVISIONAL_TRAILER, 0)
        self._tail = len(head)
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
        """Declare a topic (once). ``msg_type`` like ``sensor_msgs/msg/JointState``; ``qos`` the
        publisher's offered profile(s); ``definition``/``type_hash`` default to the installed
        message package's texts."""
        self._check_open()
        if not topic.startswith("/"):
            raise BagError(f"topic {topic!r} must be absolute (start with '/')")
        full = normalize_type(msg_type)
        if topic in self._topics:
            if self._topics[topic].msg_type != full:
                raise BagError(f"topic {topic!r} already added with type {self._topics[topic].msg_type}, not {full}")
            return
        if qos is None:
            profiles = [QosProfileDescription()]
        elif isinstance(qos, QosProfileDescription):
            profiles = [qos]
        else:
            profiles = list(qos)
        text = definition if definition is not None else message_definition_text(full)
        if not self._chunk:
            self._chunk_opened = time.monotonic()
        if full not in self._schemas:
            schema_id = len(self._schemas) + 1
            record = _schema_record(schema_id, full, SCHEMA_ENCODING, text.encode())
            self._schemas[full] = (schema_id, record)
            self._schema_records.append(record)
            self._chunk += record
        schema_id = self._schemas[full][0]
        channel_id = len(self._topics) + 1
        digest = type_hash if type_hash is not None else type_description_hash(full)
        metadata = {"offered_qos_profiles": offered_qos_yaml(profiles), "topic_type_hash": digest}
        record = _channel_record(channel_id, schema_id, topic, MESSAGE_ENCODING, metadata)
        self._channel_records.append(record)
        self._chunk += record
        header = _definition_has_leading_header(text)
        self._topics[topic] = _Topic(topic, full, channel_id, schema_id, profiles, digest, header)
        self._channel_counts[channel_id] = 0

    @property
    def topics(self) -> dict[str, str]:
        return {t.name: t.msg_type for t in self._topics.values()}

    def message_count(self, topic: str | None = None) -> int:
        return self._message_count if topic is None else self._topics[topic].count

    # -- messages -------------------------------------------------------------------------------
    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one CDR-serialized message. ``publish_time_ns`` defaults to the header stamp
        for types whose first field is a std_msgs/Header, else to ``log_time_ns``."""
        info = self._topics.get(topic)
        if info is None:
            self._check_open()
            raise BagError(f"topic {topic!r} was not added (call add_topic first)")
        if self._closed:
            raise BagError(f"bag {self.path} is closed")
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
            if info.has_header and len(data) >= 12:  # a garbage stamp must not stop a recording
                stamp_ns = header_stamp_ns(data)
                if stamp_ns >= 0:
                    publish_time_ns = stamp_ns
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(f"negative timestamp on {topic}: log {log_time_ns}, publish {publish_time_ns}")
        chunk = self._chunk
        if not chunk:
            self._chunk_opened = time.monotonic()
        cid = info.channel_id
        index = self._chunk_index.get(cid)
        if index is None:
            index = self._chunk_index[cid] = []
        index.append((log_time_ns, len(chunk)))
        chunk += _MESSAGE_HEAD.pack(OP_MESSAGE, _MESSAGE_FIXED + len(data), cid, info.count, log_time_ns, publish_time_ns)
        chunk += data
        info.count += 1
        self._message_count += 1
        if log_time_ns < self._chunk_start:
            self._chunk_start = log_time_ns
        if log_time_ns > self._chunk_end:
            self._chunk_end = log_time_ns
        if len(chunk) >= self.chunk_size or time.monotonic() - self._chunk_opened >= self.max_chunk_interval_s:
            self.flush()

    def write_msg(self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Serialize ``msg`` (fields as attributes) to CDR with mcap_ros2's encoder and write it."""
        info = self._topics.get(topic)
        if info is None:
            raise BagError(f"topic {topic!r} was not added (call add_topic first)")
        if info.encoder is None:
            from mcap_ros2._dynamic import serialize_dynamic

            schema_text = _schema_text(self._schemas[info.msg_type][1])
            encode = serialize_dynamic(info.msg_type, schema_text)[info.msg_type]
            if _BYTE_FIELD.search(schema_text):  # rclpy holds `byte` fields as bytes objects
                info.encoder = lambda m, _encode=encode: _encode(plain_message(m))
            else:
                info.encoder = encode
        self.write(topic, info.encoder(msg), log_time_ns, publish_time_ns)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Append an MCAP Metadata record (string keys and values)."""
        self._check_open()
        bad = {k: v for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)}
        if bad:
            raise BagError(f"metadata {name!r}: keys and values must be strings, not {bad!r}")
        record = _metadata_record(name, data)
        offset = self._tail
        self._append(record)
        self._metadata_indexes.append(_record(OP_METADATA_INDEX, struct.pack("<QQ", offset, len(record)) + _string(name)))
        self._metadata_count += 1

    # -- durability -----------------------------------------------------------------------------
    def flush(self) -> None:
        """Finalize the chunk being built: compress it, append it and its message indexes to the
        file (the file stays valid), update metadata.yaml."""
        self._check_open()
        if not self._chunk:
            return
        raw = bytes(self._chunk)
        has_messages = bool(self._chunk_index)
        start = self._chunk_start if has_messages else 0
        end = self._chunk_end if has_messages else 0
        compressed = _compress(raw, self.compression)
        body = (
            struct.pack("<QQQI", start, end, len(raw), zlib.crc32(raw))
            + _string(self.compression)
            + struct.pack("<Q", len(compressed))
            + compressed
        )
        chunk_record = _record(OP_CHUNK, body)
        indexes = bytearray()
        index_offsets: dict[int, int] = {}
        for cid in sorted(self._chunk_index):
            entries = self._chunk_index[cid]
            index_offsets[cid] = len(chunk_record) + len(indexes)
            payload = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
            indexes += _record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, len(payload)) + payload)
        chunk_start = self._tail
        offsets_map = b"".join(struct.pack("<HQ", cid, chunk_start + off) for cid, off in index_offsets.items())
        self._chunk_indexes.append(
            _record(
                OP_CHUNK_INDEX,
                struct.pack("<QQQQ", start, end, chunk_start, len(chunk_record))
                + struct.pack("<I", len(offsets_map))
                + offsets_map
                + struct.pack("<Q", len(indexes))
                + _string(self.compression)
                + struct.pack("<QQ", len(compressed), len(raw)),
            )
        )
        self._append(chunk_record + bytes(indexes))
        if has_messages:
            self._start_time = min(self._start_time, start)
            self._end_time = max(self._end_time, end)
        for cid, entries in self._chunk_index.items():
            self._channel_counts[cid] += len(entries)
        self._chunk_count += 1
        self._chunk = bytearray()
        self._chunk_index = {}
        self._chunk_start, self._chunk_end = 2**64 - 1, 0
        self._chunk_opened = time.monotonic()
        self._write_metadata_yaml()

    def flush_if_older_than(self, seconds: float) -> None:
        """Finalize the current chunk if it was opened more than ``seconds`` ago (idle topics)."""
        if self._chunk and time.monotonic() - self._chunk_opened >= seconds:
            self.flush()

    def _append(self, data: bytes) -> None:
        """One pwrite of ``data`` + a provisional trailer at the end of the data section."""
        blob = data + PROVISIONAL_TRAILER
        written = os.pwrite(self._fd, blob, self._tail)
        if written != len(blob):
            raise BagError(f"short write to {self.path}: {written} of {len(blob)} bytes (disk full?)")
        self._tail += len(data)
        if self.fsync:
            os.fsync(self._fd)

    def close(self) -> None:
        """Flush, write DataEnd + summary (schemas, channels, statistics, chunk and metadata
        indexes, summary offsets) + footer, and the final metadata.yaml."""
        if self._closed:
            return
        try:
            self.flush()
            summary_start = self._tail + len(_data_end())
            groups: list[tuple[int, bytes]] = [
                (OP_SCHEMA, b"".join(self._schema_records)),
                (OP_CHANNEL, b"".join(self._channel_records)),
                (OP_STATISTICS, self._statistics_record()),
                (OP_CHUNK_INDEX, b"".join(self._chunk_indexes)),
                (OP_METADATA_INDEX, b"".join(self._metadata_indexes)),
            ]
            summary = bytearray()
            offsets = bytearray()
            for opcode, blob in groups:
                if blob:
                    offsets += _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", opcode, summary_start + len(summary), len(blob)))
                    summary += blob
            summary_offset_start = summary_start + len(summary)
            summary += offsets
            footer_fields = _RECORD_HEAD.pack(OP_FOOTER, 20) + struct.pack("<QQ", summary_start, summary_offset_start)
            crc = zlib.crc32(footer_fields, zlib.crc32(bytes(summary)))
            blob = _data_end() + bytes(summary) + footer_fields + struct.pack("<I", crc) + MCAP_MAGIC
            written = os.pwrite(self._fd, blob, self._tail)
            if written != len(blob):
                raise BagError(f"short write to {self.path} (disk full?)")
            os.ftruncate(self._fd, self._tail + len(blob))
            if self.fsync:
                os.fsync(self._fd)
            self._write_metadata_yaml()
        finally:
            self._closed = True
            os.close(self._fd)

    def _statistics_record(self) -> bytes:
        counts = b"".join(struct.pack("<HQ", cid, n) for cid, n in sorted(self._channel_counts.items()))
        start = self._start_time if self._message_count else 0
        end = self._end_time if self._message_count else 0
        return _record(
            OP_STATISTICS,
            struct.pack(
                "<QHIIIIQQ",
                self._message_count,
                len(self._schemas),
                len(self._topics),
                0,
                self._metadata_count,
                self._chunk_count,
                start,
                end,
            )
            + struct.pack("<I", len(counts))
            + counts,
        )

    def _write_metadata_yaml(self) -> None:
        flushed = sum(self._channel_counts.values())
        start = self._start_time if flushed else 0
        duration = (self._end_time - self._start_time) if flushed else 0
        write_metadata_yaml(
            self.directory,
            file_name=self.path.name,
            starting_time_ns=start,
            duration_ns=duration,
            topics=[
                (t.name, t.msg_type, t.qos, t.type_hash, self._channel_counts.get(t.channel_id, 0))
                for t in self._topics.values()
            ],
            custom_data=self.custom_data,
        )

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self.path} is closed")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_BYTE_FIELD = re.compile(r"(?:^|\n)\s*byte(?:\[[^\]]*\])?\s+")


def plain_message(value: Any, field_type: str = "") -> Any:
    """An rclpy message as nested dicts/lists/numbers, ``byte`` (``octet``) fields as ints (what
    mcap_ros2's encoder expects)."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: plain_message(getattr(value, name), t) for name, t in value.get_fields_and_field_types().items()}
    if field_type == "octet":
        return value[0] if isinstance(value, (bytes, bytearray)) else int(value)
    if field_type.startswith(("sequence<octet", "octet[")):
        return [x[0] if isinstance(x, (bytes, bytearray)) else int(x) for x in value] if not isinstance(value, (bytes, bytearray)) else list(value)
    if isinstance(value, (list, tuple)) and value and hasattr(value[0], "get_fields_and_field_types"):
        return [plain_message(v) for v in value]
    return value


def _definition_has_leading_header(text: str) -> bool:
    root = text.split(DELIMITER, 1)[0]
    for line in root.splitlines():
        parts = line.split("#", 1)[0].split()
        if parts:
            return len(parts) >= 2 and parts[0] in ("std_msgs/Header", "Header") and "=" not in parts[1]
    return False


def _schema_text(record: bytes) -> str:
    body = memoryview(record)[9:]
    pos = 2
    (n,) = struct.unpack_from("<I", body, pos)
    pos += 4 + n
    (n,) = struct.unpack_from("<I", body, pos)
    pos += 4 + n
    (n,) = struct.unpack_from("<I", body, pos)
    return bytes(body[pos + 4 : pos + 4 + n]).decode()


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
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": int(duration_ns)},
        "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": name,
                    "type": msg_type,
                    "serialization_format": MESSAGE_ENCODING,
                    "offered_qos_profiles": [p.to_dict() for p in qos],
                    "type_description_hash": digest,
                },
                "message_count": count,
            }
            for name, msg_type, qos, digest, count in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
                "duration": {"nanoseconds": int(duration_ns)},
                "message_count": total,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": "jazzy",
    }
    target = Path(directory) / "metadata.yaml"
    tmp = target.with_name(".metadata.yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False, default_flow_style=False))
    os.replace(tmp, target)
    return target


# ---------------------------------------------------------------------------------------------
# Reader (tolerant scanner: finalized, provisional and truncated files alike)
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ChannelInfo:
    channel_id: int
    topic: str
    msg_type: str
    schema_text: str
    message_encoding: str
    metadata: dict[str, str]

    @property
    def qos(self) -> list[QosProfileDescription]:
        return parse_offered_qos(self.metadata.get("offered_qos_profiles", ""))


@dataclasses.dataclass(frozen=True)
class RawMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    channel: ChannelInfo


@dataclasses.dataclass
class ScanResult:
    """What a scan of an MCAP file found."""

    path: Path
    channels: dict[int, ChannelInfo]
    metadata: list[tuple[str, dict[str, str]]]
    messages: list[RawMessage]
    finalized: bool  # the file ends with a summary (closed cleanly)
    complete: bool  # no damaged or truncated record was found
    problems: list[str]


def mcap_file(bag: Path | str) -> Path:
    """The ``.mcap`` file of a bag directory (from metadata.yaml, else the lone ``*.mcap``) or the
    file itself."""
    bag = Path(bag)
    if bag.is_file():
        return bag
    if not bag.is_dir():
        raise BagError(f"bag {str(bag)!r} does not exist")
    meta = bag / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            for rel in info.get("relative_file_paths", []):
                if (bag / Path(rel).name).is_file():
                    return bag / Path(rel).name
        except (yaml.YAMLError, KeyError, TypeError):
            pass
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"bag {str(bag)!r}: expected one .mcap file, found {[f.name for f in files]}")
    return files[0]


def _read_str(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n


def _read_map(buf: memoryview, pos: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    pos += 4
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _read_str(buf, pos)
        value, pos = _read_str(buf, pos)
        out[key] = value
    return out, end


def scan_mcap(path: Path | str, topics: Iterable[str] | None = None, *, with_data: bool = True) -> ScanResult:
    """Read every record of an MCAP file in file order, tolerating a missing summary and a
    truncated or damaged tail (everything before the damage is returned)."""
    path = Path(path)
    wanted = set(topics) if topics is not None else None
    schemas: dict[int, tuple[str, str]] = {}
    channels: dict[int, ChannelInfo] = {}
    metadata: list[tuple[str, dict[str, str]]] = []
    messages: list[RawMessage] = []
    problems: list[str] = []
    finalized = False
    complete = True
    size = path.stat().st_size
    if size < len(MCAP_MAGIC) + 9:
        raise BagError(f"{path} is not an MCAP file ({size} bytes)")
    buf = memoryview(path.read_bytes())
    size = len(buf)
    if bytes(buf[:8]) != MCAP_MAGIC:
        raise BagError(f"{path} is not an MCAP file (bad magic)")

    def handle(opcode: int, body: memoryview) -> None:
        if opcode == OP_HEADER:
            profile, _ = _read_str(body, 0)
            if profile != PROFILE:
                problems.append(f"profile is {profile!r}, not {PROFILE!r}")
        elif opcode == OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, pos = _read_str(body, 2)
            _enc, pos = _read_str(body, pos)
            (n,) = struct.unpack_from("<I", body, pos)
            schemas[sid] = (name, bytes(body[pos + 4 : pos + 4 + n]).decode())
        elif opcode == OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, pos = _read_str(body, 4)
            encoding, pos = _read_str(body, pos)
            meta, _ = _read_map(body, pos)
            name, text = schemas.get(sid, ("", ""))
            channels[cid] = ChannelInfo(cid, topic, name, text, encoding, meta)
        elif opcode == OP_MESSAGE:
            cid, seq, log_time, pub_time = struct.unpack_from("<HIQQ", body, 0)
            channel = channels.get(cid)
            if channel is None:
                raise BagError(f"message on unknown channel {cid}")
            if wanted is None or channel.topic in wanted:
                data = bytes(body[_MESSAGE_FIXED:]) if with_data else b""
                messages.append(RawMessage(channel.topic, log_time, pub_time, seq, data, channel))
        elif opcode == OP_METADATA:
            name, pos = _read_str(body, 0)
            meta, _ = _read_map(body, pos)
            metadata.append((name, meta))

    pos = 8
    while True:
        if pos + 9 > size:
            complete = False
            problems.append(f"file ends inside a record header at byte {pos}")
            break
        opcode, length = _RECORD_HEAD.unpack_from(buf, pos)
        if pos + 9 + length > size:
            complete = False
            problems.append(f"record 0x{opcode:02x} at byte {pos} is truncated")
            break
        body = buf[pos + 9 : pos + 9 + length]
        if opcode == OP_DATA_END:
            after = pos + 9 + length
            if after + 9 <= size:
                op2, _ = _RECORD_HEAD.unpack_from(buf, after)
                if op2 != OP_FOOTER:
                    finalized = True  # summary section follows
                else:
                    (summary_start,) = struct.unpack_from("<Q", buf, after + 9)
                    finalized = summary_start != 0
            break
        if opcode == OP_FOOTER:
            break
        if opcode == OP_CHUNK:
            start, end, usize, crc = struct.unpack_from("<QQQI", body, 0)
            compression, cpos = _read_str(body, 28)
            (csize,) = struct.unpack_from("<Q", body, cpos)
            try:
                raw = _decompress(bytes(body[cpos + 8 : cpos + 8 + csize]), compression, usize)
                if crc and zlib.crc32(raw) != crc:
                    raise BagError("CRC mismatch")
            except Exception as exc:  # a damaged chunk: skip it, keep the rest
                complete = False
                problems.append(f"chunk at byte {pos} is damaged ({exc}); skipped")
                pos += 9 + length
                continue
            inner = memoryview(raw)
            ipos = 0
            while ipos + 9 <= len(raw):
                iop, ilen = _RECORD_HEAD.unpack_from(inner, ipos)
                handle(iop, inner[ipos + 9 : ipos + 9 + ilen])
                ipos += 9 + ilen
        else:
            handle(opcode, body)
        pos += 9 + length
    return ScanResult(path, channels, metadata, messages, finalized, complete, problems)


def iter_raw(bag: Path | str, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
    """Every message of a bag (directory or .mcap) in file order (= log-time order for bags written
    by :class:`BagWriter` from a recorder), with its CDR bytes."""
    yield from scan_mcap(mcap_file(bag), topics).messages


def iter_decoded(bag: Path | str, topics: Iterable[str] | None = None) -> Iterator[tuple[RawMessage, Any]]:
    """(raw message, decoded message) pairs; decoded with mcap_ros2's CDR decoder from the bag's
    own schema texts (fields as attributes, like the ROS message)."""
    from mcap_ros2._dynamic import generate_dynamic

    decoders: dict[int, Any] = {}
    for raw in iter_raw(bag, topics):
        decoder = decoders.get(raw.channel.channel_id)
        if decoder is None:
            decoder = generate_dynamic(raw.channel.msg_type, raw.channel.schema_text)[raw.channel.msg_type]
            decoders[raw.channel.channel_id] = decoder
        yield raw, decoder(raw.data)


def messages_by_topic(bag: Path | str, topics: Iterable[str] | None = None) -> dict[str, list[tuple[int, Any]]]:
    """``{topic: [(log_time_ns, decoded message), ...]}`` for the report."""
    out: dict[str, list[tuple[int, Any]]] = {}
    for raw, msg in iter_decoded(bag, topics):
        out.setdefault(raw.topic, []).append((raw.log_time_ns, msg))
    return out


def read_metadata_records(bag: Path | str) -> list[tuple[str, dict[str, str]]]:
    return scan_mcap(mcap_file(bag), topics=(), with_data=False).metadata


def read_run_metadata(bag: Path | str) -> dict[str, Any]:
    """The ``phri_run`` metadata record of a run: ``{"scenario": str, "timeline": <decoded JSON>,
    ...other keys as strings}``. Raises :class:`BagError` if the bag has none."""
    for name, data in read_metadata_records(bag):
        if name == RUN_METADATA_NAME:
            out: dict[str, Any] = dict(data)
            if "timeline" in out:
                try:
                    out["timeline"] = json.loads(out["timeline"])
                except json.JSONDecodeError as exc:
                    raise BagError(f"{bag}: phri_run.timeline is not JSON: {exc}") from None
            return out
    raise BagError(f"bag {str(bag)!r} has no {RUN_METADATA_NAME!r} metadata record")


def write_run_metadata(writer: BagWriter, scenario: str, timeline: Any, **extra: str) -> None:
    """Store the ``phri_run`` record (scenario name, JSON of the runner section)."""
    writer.add_metadata(RUN_METADATA_NAME, {"scenario": scenario, "timeline": json.dumps(timeline), **extra})


# ---------------------------------------------------------------------------------------------
# Repair and info
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class RepairResult:
    path: Path
    messages: int
    was_finalized: bool
    was_complete: bool
    problems: list[str]


def repair_bag(bag: Path | str, *, compression: str = "zstd") -> RepairResult:
    """Rewrite a bag's MCAP file with everything readable in it, a full summary and a correct
    metadata.yaml (the original file is replaced atomically)."""
    source = mcap_file(bag)
    directory = source.parent
    scan = scan_mcap(source)
    tmp_dir = directory / ".repair"
    if tmp_dir.exists():
        shutil.rmtree(tmp_dir)
    name = source.name[: -len("_0.mcap")] if source.name.endswith("_0.mcap") else source.stem
    custom = {}
    meta_path = directory / "metadata.yaml"
    if meta_path.is_file():
        try:
            custom = (yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"].get("custom_data") or {})
        except (yaml.YAMLError, KeyError, TypeError):
            custom = {}
    writer = BagWriter(tmp_dir, name=name, compression=compression, min_free_bytes=0, fsync=True, custom_data=custom,
                       max_chunk_interval_s=float("inf"))
    try:
        for channel in sorted(scan.channels.values(), key=lambda c: c.channel_id):
            writer.add_topic(
                channel.topic,
                channel.msg_type,
                channel.qos or None,
                definition=channel.schema_text,
                type_hash=channel.metadata.get("topic_type_hash", ""),
            )
        for mname, data in scan.metadata:
            writer.add_metadata(mname, data)
        for msg in scan.messages:
            writer.write(msg.topic, msg.data, msg.log_time_ns, msg.publish_time_ns)
    finally:
        writer.close()
    os.replace(writer.path, directory / bag_file_name(name))
    if source != directory / bag_file_name(name):
        source.unlink()
    os.replace(tmp_dir / "metadata.yaml", directory / "metadata.yaml")
    shutil.rmtree(tmp_dir)
    return RepairResult(directory / bag_file_name(name), len(scan.messages), scan.finalized, scan.complete, scan.problems)


def bag_info(bag: Path | str) -> str:
    """A ``ros2 bag info``-like text of a bag."""
    path = mcap_file(bag)
    scan = scan_mcap(path, with_data=False)
    counts: dict[int, int] = {}
    for m in scan.messages:
        counts[m.channel.channel_id] = counts.get(m.channel.channel_id, 0) + 1
    times = [m.log_time_ns for m in scan.messages]
    start, end = (min(times), max(times)) if times else (0, 0)
    lines = [
        f"Files:             {path}",
        f"Bag size:          {path.stat().st_size / 1e6:.2f} MB",
        f"Storage id:        {STORAGE_IDENTIFIER}",
        f"State:             {'finalized' if scan.finalized else 'not finalized (run `phri bag repair`)'}"
        + ("" if scan.complete else f"; damaged: {'; '.join(scan.problems)}"),
        f"Duration:          {(end - start) / 1e9:.3f}s",
        f"Start:             {start / 1e9:.9f}",
        f"End:               {end / 1e9:.9f}",
        f"Messages:          {len(scan.messages)}",
        "Topic information:",
    ]
    for ch in sorted(scan.channels.values(), key=lambda c: c.topic):
        qos = ch.qos
        q = f"{qos[0].reliability}/{qos[0].durability}/depth {qos[0].depth}" if qos else "?"
        lines.append(f"  Topic: {ch.topic} | Type: {ch.msg_type} | Count: {counts.get(ch.channel_id, 0)} | "
                     f"Serialization Format: {ch.message_encoding} | QoS: {q}")
    for name, data in scan.metadata:
        lines.append(f"Metadata {name}: {', '.join(sorted(data))}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# `phri bag info|repair`
# ---------------------------------------------------------------------------------------------


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("bag", help="inspect or repair a recorded bag")
    sub = parser.add_subparsers(dest="bag_command", required=True)
    info = sub.add_parser("info", help="print topics, counts, duration of a bag")
    info.add_argument("bag", type=Path, help="bag directory or .mcap file")
    repair = sub.add_parser("repair", help="rewrite a bag (e.g. after a crash) with a summary and metadata.yaml")
    repair.add_argument("bag", type=Path, help="bag directory or .mcap file")
    parser.set_defaults(_run=run)


def run(args: argparse.Namespace) -> int:
    try:
        if args.bag_command == "info":
            print(bag_info(args.bag))
            return 0
        result = repair_bag(args.bag)
        state = "was finalized" if result.was_finalized else "was not finalized"
        print(f"repaired {result.path}: {result.messages} messages ({state}"
              + ("" if result.was_complete else "; " + "; ".join(result.problems)) + ")")
        return 0
    except (BagError, OSError) as exc:
        print(f"phri bag {args.bag_command}: {exc}", file=sys.stderr)
        return 2
