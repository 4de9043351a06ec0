"""rosbag2 bags in MCAP storage: write, read, describe and repair them (no ROS needed).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` and ``metadata.yaml`` (rosbag2 version 9,
storage ``mcap``), the layout ``ros2 bag info/play``, ``rosbags`` and Foxglove read. Messages are
exact CDR bytes (from a raw subscription, or serialised by the rosbags type store, never by
``rclpy.serialize_message``, which can append junk bytes). The writer closes a chunk at least
every ``flush_interval_s`` of log time, so a crash loses at most that much; ``repair`` salvages
every complete chunk of a truncated file with a linear scan.

The run's configuration is stored as MCAP metadata (``blade_rig_config``), written at the start,
outside any chunk, so that it survives a crash too.
"""

from __future__ import annotations

import json
import os
from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from blade_rig_sim.errors import BladeRigError

CONFIG_METADATA = "blade_rig_config"
#: The latched topic on which the rig (and a replay) announce the run's parameters as JSON.
CONFIG_TOPIC = "/blade_rig/config"
RECORDING_METADATA = "blade_rig_recording"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DEFAULT_FLUSH_INTERVAL_S = 1.0
DEFAULT_CHUNK_BYTES = 4 * 1024 * 1024


class BagError(BladeRigError):
    """A bag is missing, not a bag, damaged or of no use for the asked operation."""


def _mcap_path(bag: Path) -> Path:
    return bag / f"{bag.name}_0.mcap"


def find_mcap(path: str | Path) -> Path:
    """The MCAP file of a bag directory, or ``path`` itself when it is an ``.mcap`` file."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"no such bag: {p}")
    if p.is_file():
        if p.suffix != ".mcap":
            raise BagError(f"{p} is not a rosbag2 directory or an .mcap file")
        return p
    files = sorted(p.glob("*.mcap"))
    if not files:
        raise BagError(f"{p} holds no .mcap file: not an MCAP bag")
    return files[0]


@dataclass
class _Topic:
    name: str
    msgtype: str
    channel_id: int
    count: int = 0


class BagWriter:
    """Write a rosbag2 MCAP bag; a context manager that refuses to overwrite anything."""

    def __init__(
        self, path: str | Path, *, flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES, compression: str = "zstd",
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; a bag is never overwritten")
        if flush_interval_s <= 0:
            raise BagError("flush_interval_s must be positive")
        self.path.mkdir(parents=True)
        self.file = _mcap_path(self.path)
        self._stream = self.file.open("wb")
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}.get(compression)
        if kind is None:
            raise BagError(f"unknown compression {compression!r}: zstd, lz4 or none")
        self._writer = Writer(self._stream, chunk_size=chunk_bytes, compression=kind)
        self._writer.start(profile="ros2", library="blade_rig_sim")
        self._topics: dict[str, _Topic] = {}
        self._schemas: dict[str, int] = {}
        self.flush_interval_ns = int(flush_interval_s * 1e9)
        self._last_flush: int | None = None
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False
        self.add_metadata(RECORDING_METADATA, {"flush_interval_s": str(flush_interval_s)})

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare a topic of type ``pkg/msg/Type`` (its schema comes from the type store)."""
        if topic in self._topics:
            return
        if msgtype not in self._schemas:
            try:
                text = TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]
            except Exception as exc:  # rosbags raises several types for unknown messages
                raise BagError(f"unknown message type {msgtype!r}: {exc}") from None
            self._schemas[msgtype] = self._writer.register_schema(
                name=msgtype, encoding="ros2msg", data=text.encode())
        cid = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[msgtype],
            metadata={"offered_qos_profiles": ""})
        self._topics[topic] = _Topic(topic, msgtype, cid)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record, written (and flushed) at once."""
        self._writer.add_metadata(name, dict(data))
        self._stream.flush()

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        t = self._topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic!r} was not added")
        self._writer.add_message(channel_id=t.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns)
        t.count += 1
        if self.start_ns is None:
            self.start_ns = self._last_flush = log_time_ns
        self.end_ns = log_time_ns
        assert self._last_flush is not None
        if log_time_ns - self._last_flush >= self.flush_interval_ns:
            self._writer.flush()  # type: ignore[no-untyped-call]
            self._last_flush = log_time_ns

    @property
    def counts(self) -> dict[str, int]:
        return {t.name: t.count for t in self._topics.values()}

    def _topic_table(self) -> dict[str, tuple[str, int]]:
        return {t.name: (t.msgtype, t.count) for t in self._topics.values()}

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``; idempotent."""
        if self.closed:
            return
        self.closed = True
        self._writer.finish()  # type: ignore[no-untyped-call]
        self._stream.close()
        write_metadata_yaml(self.path, self.file.name, self._topic_table(),
                            self.start_ns or 0, self.end_ns or 0)


def write_metadata_yaml(
    bag: Path, mcap_name: str, topics: Mapping[str, tuple[str, int]], start_ns: int, end_ns: int
) -> Path:
    """rosbag2 version 9 ``metadata.yaml`` for one MCAP file."""
    count = sum(c for _, c in topics.values())
    duration = max(0, end_ns - start_ns)
    info: dict[str, Any] = {
        "version": 9,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": name, "type": msgtype, "serialization_format": "cdr",
                    "offered_qos_profiles": [],
                    "type_description_hash": TYPESTORE.hash_rihs01(msgtype),
                },
                "message_count": n,
            }
            for name, (msgtype, n) in topics.items()
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{
            "path": mcap_name,
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "duration": {"nanoseconds": duration},
            "message_count": count,
        }],
        "custom_data": None,
        "ros_distro": "jazzy",
    }
    path = bag / "metadata.yaml"
    path.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    return path


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass
class BagContents:
    """Everything a bag holds, in log-time order per topic."""

    messages: list[BagMessage]
    topics: dict[str, str]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)

    def config_values(self) -> dict[str, Any] | None:
        raw = self.metadata.get(CONFIG_METADATA, {}).get("values")
        return None if raw is None else dict(json.loads(raw))


def _damaged(file: Path, path: str | Path, exc: Exception) -> BagError:
    return BagError(f"{file} is damaged or truncated ({type(exc).__name__}: {exc}); "
                    f"try 'blade-rig bag repair {path}'")


_READ_ERRORS = (McapError, ValueError, EOFError, OSError, KeyError)


def iter_messages(
    path: str | Path, topics: Collection[str] | None = None
) -> Iterator[BagMessage]:
    """Stream a bag's messages (file order), optionally of some topics only."""
    file = find_mcap(path)
    try:
        with file.open("rb") as f:
            reader = make_reader(f)
            for schema, channel, msg in reader.iter_messages(
                    topics=list(topics) if topics is not None else None, log_time_order=False):
                yield BagMessage(channel.topic, schema.name if schema is not None else "",
                                 msg.log_time, msg.data)
    except _READ_ERRORS as exc:
        raise _damaged(file, path, exc) from None


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The MCAP metadata records of a bag, by name."""
    file = find_mcap(path)
    try:
        with file.open("rb") as f:
            return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    except _READ_ERRORS as exc:
        raise _damaged(file, path, exc) from None


def read_bag(path: str | Path) -> BagContents:
    """Read a whole bag into memory; a damaged file is a :class:`BagError`."""
    messages = list(iter_messages(path))
    topics: dict[str, str] = {}
    for m in messages:
        topics.setdefault(m.topic, m.msgtype)
    return BagContents(messages, topics, read_metadata(path))


def bag_info(path: str | Path) -> dict[str, Any]:
    """Topics, types, counts, duration and rates of a bag."""
    contents = read_bag(path)
    per: dict[str, list[int]] = {}
    for m in contents.messages:
        per.setdefault(m.topic, []).append(m.log_time_ns)
    all_t = [t for ts in per.values() for t in ts]
    start, end = (min(all_t), max(all_t)) if all_t else (0, 0)
    duration = (end - start) * 1e-9
    return {
        "path": str(path),
        "duration_s": duration,
        "message_count": len(contents.messages),
        "has_config": CONFIG_METADATA in contents.metadata,
        "topics": [
            {"name": name, "type": contents.topics[name], "count": len(ts),
             "rate_hz": (len(ts) - 1) / ((max(ts) - min(ts)) * 1e-9) if len(ts) > 1
             and max(ts) > min(ts) else 0.0}
            for name, ts in sorted(per.items())
        ],
    }


def _scan(file: Path) -> Iterator[Schema | Channel | Message | Metadata]:
    """Linear scan of every complete record, stopping quietly at the first damaged one."""
    with file.open("rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=False)
        try:
            for record in reader.records:
                if isinstance(record, (Schema, Channel, Message, Metadata)):
                    yield record
        except (McapError, EOFError, ValueError, OSError):
            return


def repair(path: str | Path) -> dict[str, Any]:
    """Salvage the complete chunks of a truncated bag into a valid bag in place.

    The damaged file is kept as ``*.mcap.damaged``. Returns what was saved and lost.
    """
    bag = Path(path)
    file = find_mcap(bag)
    if bag.is_file():
        raise BagError("repair works on a bag directory")
    try:
        read_bag(bag)
        if (bag / "metadata.yaml").exists():
            return {"path": str(bag), "repaired": False, "reason": "the bag is intact"}
    except BagError:
        pass
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    kept: list[tuple[str, str, int, bytes]] = []
    metadata: list[Metadata] = []
    for record in _scan(file):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Metadata):
            metadata.append(record)
        else:
            ch = channels.get(record.channel_id)
            if ch is not None:
                sch = schemas.get(ch.schema_id)
                kept.append((ch.topic, sch.name if sch else "", record.log_time, record.data))
    damaged = file.with_name(file.name + ".damaged")
    os.replace(file, damaged)
    flush = DEFAULT_FLUSH_INTERVAL_S
    for m in metadata:
        if m.name == RECORDING_METADATA:
            flush = float(m.metadata.get("flush_interval_s", flush))
    tmp = bag.with_name(bag.name + ".repairing")
    with BagWriter(tmp, flush_interval_s=flush) as out:
        for m in metadata:
            if m.name != RECORDING_METADATA:
                out.add_metadata(m.name, m.metadata)
        for topic, msgtype, t, data in kept:
            out.add_topic(topic, msgtype)
            out.write(topic, t, data)
    os.replace(_mcap_path(tmp), file)
    (tmp / "metadata.yaml").unlink()
    tmp.rmdir()
    write_metadata_yaml(bag, file.name, out._topic_table(), out.start_ns or 0, out.end_ns or 0)
    last = max((k[2] for k in kept), default=0)
    first = min((k[2] for k in kept), default=0)
    return {
        "path": str(bag), "repaired": True, "messages_saved": len(kept),
        "recovered_duration_s": (last - first) * 1e-9,
        "lost_at_most_s": flush,
        "damaged_copy": str(damaged),
    }
