"""Writing rosbag2 bags in MCAP storage (no ROS needed).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` and ``metadata.yaml`` (rosbag2 version 9,
storage ``mcap``), the layout ``ros2 bag info/play``, ``rosbags`` and Foxglove read. Messages are
exact CDR bytes (from a raw subscription, or serialised by the rosbags type store, never by
``rclpy.serialize_message``, which can append junk bytes). The writer closes a chunk at least
every ``flush_interval_s`` of log time, so a crash loses at most that much.

The run's configuration is stored as MCAP metadata (``blade_rig_config``), written at the start,
outside any chunk, so that it survives a crash too.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, cast

import yaml
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from blade_rig_sim.bags.seal import seal
from blade_rig_sim.errors import BagError

CONFIG_METADATA = "blade_rig_config"
#: The latched topic on which the rig (and a replay) announce the run's parameters as JSON.
CONFIG_TOPIC = "/blade_rig/config"
RECORDING_METADATA = "blade_rig_recording"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DEFAULT_FLUSH_INTERVAL_S = 1.0
DEFAULT_CHUNK_BYTES = 4 * 1024 * 1024
#: Room kept free beside every bag being written, given back when it ends, so that a full
#: disk still leaves space for the summary and metadata.yaml of what was written.
RESERVE_BYTES = 1 << 20


class _WholeWrites:
    """An unbuffered file whose ``write`` writes everything or raises: what the MCAP writer
    hands over is on disk when the call returns, and a full disk is an error at once (a
    buffered or raw file may hold or drop part of it, and the writer would not notice)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._pos = 0
        self.closed = False

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        done = 0
        while done < len(view):
            done += os.write(self._fd, view[done:])
        self._pos += done
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered."""

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            os.close(self._fd)


def mcap_path(bag: Path) -> Path:
    return bag / f"{bag.name}_0.mcap"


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
        if not 0 < flush_interval_s < math.inf:
            raise BagError("flush_interval_s must be positive and finite")
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}.get(compression)
        if kind is None:
            raise BagError(f"unknown compression {compression!r}: zstd, lz4 or none")
        self.file = mcap_path(self.path)
        self._reserve = self.path / ".reserve"
        try:
            self.path.mkdir(parents=True)
            self._reserve.write_bytes(bytes(RESERVE_BYTES))
            self._stream = _WholeWrites(self.file)
            self._writer = Writer(cast(BinaryIO, self._stream), chunk_size=chunk_bytes,
                                  compression=kind)
            self._writer.start(profile="ros2", library="blade_rig_sim")
        except OSError as exc:
            raise BagError(f"cannot create the bag {self.path}: {exc.strerror}") from None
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
        try:
            self._writer.add_metadata(name, dict(data))
        except OSError as exc:
            self._failed(exc)

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Add a message. A write error (a full disk) ends the bag: it is sealed with every
        chunk written completely, its metadata.yaml written, and :class:`BagError` says so."""
        if self.closed:
            raise BagError(f"{self.path} is closed")
        t = self._topics.get(topic)
        if t is None:
            raise BagError(f"topic {topic!r} was not added")
        try:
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
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        """Seal what is on disk after a write error, then raise it as a BagError."""
        self.closed = True
        self._stream.close()
        self._reserve.unlink(missing_ok=True)  # room for the summary and metadata.yaml
        kept = seal(self.file)
        t0, t1 = kept.time_range_ns()
        write_metadata_yaml(self.path, self.file.name, kept.topic_counts(), t0, t1)
        raise BagError(f"writing {self.file} failed ({exc.strerror}): the bag is closed "
                       f"with its {kept.message_count} messages up to t = {t1 * 1e-9:.3f} s")

    @property
    def counts(self) -> dict[str, int]:
        return {t.name: t.count for t in self._topics.values()}

    def topic_table(self) -> dict[str, tuple[str, int]]:
        return {t.name: (t.msgtype, t.count) for t in self._topics.values()}

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``; idempotent."""
        if self.closed:
            return
        self._reserve.unlink(missing_ok=True)
        try:
            self._writer.finish()  # type: ignore[no-untyped-call]
        except OSError as exc:
            self._failed(exc)
        self.closed = True
        self._stream.close()
        write_metadata_yaml(self.path, self.file.name, self.topic_table(),
                            self.start_ns or 0, self.end_ns or 0)


def _type_hash(msgtype: str) -> str:
    """The RIHS01 hash of a type the store knows; empty for one it does not (a foreign or a
    damaged bag's type)."""
    try:
        return str(TYPESTORE.hash_rihs01(msgtype))
    except (KeyError, ValueError):
        return ""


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
                    "type_description_hash": _type_hash(msgtype),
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
