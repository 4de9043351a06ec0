"""Writing rosbag2 bags in MCAP storage (no ROS needed).

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` (and ``NAME_1.mcap``… when split) and
``metadata.yaml`` (rosbag2 version 9, storage ``mcap``: :mod:`~blade_rig_sim.bags.metadata`),
the layout ``ros2 bag info/play``, ``rosbags`` and Foxglove read. Messages are exact CDR
bytes (from a raw subscription, or serialised by the rosbags type store, never by
``rclpy.serialize_message``, which can append junk bytes). The writer closes a chunk at least
every ``flush_interval_s`` of log time, so a crash loses at most that much.

The run's configuration is stored as MCAP metadata (``blade_rig_config``), written at the start,
outside any chunk, so that it survives a crash too.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, cast

from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

from blade_rig_sim.bags.metadata import FileMeta, QosDict, TopicMeta, qos_yaml, write_metadata_yaml
from blade_rig_sim.bags.seal import seal
from blade_rig_sim.errors import BagError
from blade_rig_sim.protocol import RECORDING_METADATA

__all__ = ["DEFAULT_CHUNK_BYTES", "DEFAULT_FLUSH_INTERVAL_S", "RESERVE_BYTES", "TYPESTORE",
           "BagWriter", "mcap_name", "type_definition", "type_hash"]


TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
DEFAULT_FLUSH_INTERVAL_S = 1.0
DEFAULT_CHUNK_BYTES = 4 * 1024 * 1024
#: Room kept free beside every bag being written, given back when it ends, so that a full
#: disk still leaves space for the summary and metadata.yaml of what was written.
RESERVE_BYTES = 1 << 20


class _WholeWrites:
    """An unbuffered file whose ``write`` writes everything or raises.

    What the MCAP writer hands over is on disk when the call returns, and a full disk is an
    error at once (a buffered or raw file may hold or drop part of it, and the writer would
    not notice).
    """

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


def mcap_name(bag: Path, index: int) -> str:
    """rosbag2's name of a bag's ``index``-th file.

    Parameters
    ----------
    bag : Path
        The bag directory.
    index : int
        The file's index, from 0.
    """
    return f"{bag.name}_{index}.mcap"


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: tuple[QosDict, ...]
    definition: str  # the schema text (ros2msg) written with it


@dataclass
class _File:
    """One MCAP file of the bag being written."""

    name: str
    stream: _WholeWrites
    writer: Writer
    channels: dict[str, int] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None

    def meta(self) -> FileMeta:
        return FileMeta(self.name, self.start_ns or 0, self.end_ns or 0,
                        sum(self.counts.values()))


_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}


class BagWriter:
    """Write a rosbag2 MCAP bag; a context manager that refuses to overwrite anything.

    ``max_file_bytes`` and ``max_file_duration_s`` (0: no limit) split it as ``ros2 bag
    record --max-bag-size/--max-bag-duration`` do: a new file ``NAME_k.mcap`` starts, with
    every schema, channel and metadata record again (each file reads on its own), once the
    current one holds that many bytes or that much log time; ``metadata.yaml`` lists them all.

    Parameters
    ----------
    path : str or Path
        The bag directory to create; it must not exist.
    flush_interval_s : float
        How often written chunks are flushed to disk [s]: at most this much is lost to a crash.
    chunk_bytes : int
        The uncompressed size a chunk is closed at [bytes].
    compression : {"zstd", "lz4", "none"}
        The chunks' compression.
    max_file_bytes : int
        Split into a new file at this size [bytes]; 0: no limit.
    max_file_duration_s : float
        Split into a new file after this much log time [s]; 0: no limit.

    Raises
    ------
    BagError
        When ``path`` exists, or cannot be created.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from blade_rig_sim.bags import cdr
    >>> with BagWriter(pathlib.Path(tempfile.mkdtemp()) / "run") as bag:
    ...     bag.add_topic("/speed", "std_msgs/msg/Float64")
    ...     bag.write("/speed", 1_000_000_000, cdr.float64(12.5))
    ...     bag.counts
    {'/speed': 1}
    """

    def __init__(
        self, path: str | Path, *, flush_interval_s: float = DEFAULT_FLUSH_INTERVAL_S,
        chunk_bytes: int = DEFAULT_CHUNK_BYTES, compression: str = "zstd",
        max_file_bytes: int = 0, max_file_duration_s: float = 0.0,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f"{self.path} exists already; a bag is never overwritten")
        if not 0 < flush_interval_s < math.inf:
            raise BagError("flush_interval_s must be positive and finite")
        if not (max_file_bytes >= 0 and 0 <= max_file_duration_s < math.inf):
            raise BagError("split limits must be ≥ 0 and finite (0: no limit)")
        kind = _COMPRESSION.get(compression)
        if kind is None:
            raise BagError(f"unknown compression {compression!r}: zstd, lz4 or none")
        self._compression, self._chunk_bytes = kind, chunk_bytes
        self._max_bytes = int(max_file_bytes)
        self._max_duration_ns = int(max_file_duration_s * 1e9)
        self._reserve = self.path / ".reserve"
        self._topics: dict[str, _Topic] = {}
        self._counts: dict[str, int] = {}
        self._metadata: list[tuple[str, dict[str, str]]] = []
        self._done: list[FileMeta] = []
        self.flush_interval_ns = int(flush_interval_s * 1e9)
        self._last_flush: int | None = None
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False
        try:
            self.path.mkdir(parents=True)
            self._reserve.write_bytes(bytes(RESERVE_BYTES))
        except OSError as exc:
            raise BagError(f"cannot create the bag {self.path}: {exc.strerror}") from None
        self._file = self._open_file()
        self.add_metadata(RECORDING_METADATA, {"flush_interval_s": str(flush_interval_s)})

    @property
    def file(self) -> Path:
        """The MCAP file being written."""
        return self.path / self._file.name

    @property
    def files(self) -> list[Path]:
        """The bag's MCAP files so far."""
        done = [self.path / f.path for f in self._done]
        return done if self.closed else [*done, self.file]

    def _open_file(self) -> _File:
        name = mcap_name(self.path, len(self._done))
        try:
            stream = _WholeWrites(self.path / name)
            writer = Writer(cast(BinaryIO, stream), chunk_size=self._chunk_bytes,
                            compression=self._compression)
            writer.start(profile="ros2", library="blade_rig_sim")
        except OSError as exc:
            raise BagError(f"cannot create {self.path / name}: {exc.strerror}") from None
        file = _File(name, stream, writer)
        for topic in self._topics.values():
            self._register(file, topic)
        for record_name, data in self._metadata:
            writer.add_metadata(record_name, data)
        return file

    def __enter__(self) -> BagWriter:
        """The writer; leaving the block closes it."""
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Close the bag, whether the block ended or raised."""
        self.close()

    @staticmethod
    def _register(file: _File, topic: _Topic) -> None:
        if topic.msgtype not in file.schemas:
            file.schemas[topic.msgtype] = file.writer.register_schema(
                name=topic.msgtype, encoding="ros2msg", data=topic.definition.encode())
        file.channels[topic.name] = file.writer.register_channel(
            topic=topic.name, message_encoding="cdr", schema_id=file.schemas[topic.msgtype],
            metadata={"offered_qos_profiles": qos_yaml(topic.qos)})
        file.counts.setdefault(topic.name, 0)

    def add_topic(
        self, topic: str, msgtype: str, *, qos: Sequence[QosDict] = (),
        definition: str | None = None,
    ) -> None:
        """Declare a topic of type ``pkg/msg/Type`` with the QoS profiles its publishers offered.

        Its schema is the type store's definition, or ``definition`` (ros2msg text, e.g. from
        the publisher's type description) for a type the store does not know.

        Parameters
        ----------
        topic : str
            The topic's name.
        msgtype : str
            Its type, as ``pkg/msg/Type``.
        qos : sequence of dict, optional
            The QoS profiles its publishers offered.
        definition : str or None, optional
            Its ros2msg schema text; None: the store's (:func:`type_definition`).
        """
        if topic in self._topics:
            return
        if definition is None:
            definition = type_definition(msgtype)
        other = next((t for t in self._topics.values()
                      if t.msgtype == msgtype and t.definition != definition), None)
        if other is not None:  # one schema per type in a file: the first may not win silently
            raise BagError(f"its {msgtype} is described otherwise than on {other.name}, "
                           "which is recorded with the first description")
        entry = _Topic(topic, msgtype, tuple(qos), definition)
        try:
            self._register(self._file, entry)
        except OSError as exc:
            self._failed(exc)
        self._topics[topic] = entry
        self._counts[topic] = 0

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record (and flush it) at once.

        It is written again in every later file of a split bag.

        Parameters
        ----------
        name : str
            The record's name.
        data : mapping
            Its entries.
        """
        self._metadata.append((name, dict(data)))
        try:
            self._file.writer.add_metadata(name, dict(data))
        except OSError as exc:
            self._failed(exc)

    def _split_due(self, log_time_ns: int) -> bool:
        f = self._file
        if f.start_ns is None:
            return False
        too_big = self._max_bytes and f.stream.tell() >= self._max_bytes
        too_long = (self._max_duration_ns
                    and log_time_ns - f.start_ns >= self._max_duration_ns)
        return bool(too_big or too_long)

    def write(self, topic: str, log_time_ns: int, data: bytes) -> None:
        """Add a message.

        A write error (a full disk) ends the bag: it is sealed with every chunk written
        completely, its metadata.yaml written, and :class:`~blade_rig_sim.errors.BagError` says so.

        Parameters
        ----------
        topic : str
            A declared topic.
        log_time_ns : int
            The log time [ns].
        data : bytes
            The message's CDR bytes.
        """
        if self.closed:
            raise BagError(f"{self.path} is closed")
        if topic not in self._topics:
            raise BagError(f"topic {topic!r} was not added")
        try:
            if self._split_due(log_time_ns):
                self._file.writer.finish()  # type: ignore[no-untyped-call]
                self._file.stream.close()
                self._done.append(self._file.meta())
                self._file = self._open_file()
                self._last_flush = log_time_ns
            f = self._file
            f.writer.add_message(channel_id=f.channels[topic], log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns)
            f.counts[topic] += 1
            self._counts[topic] += 1
            if f.start_ns is None:
                f.start_ns = log_time_ns
            f.end_ns = log_time_ns
            if self.start_ns is None:
                self.start_ns = self._last_flush = log_time_ns
            self.end_ns = log_time_ns
            assert self._last_flush is not None
            if log_time_ns - self._last_flush >= self.flush_interval_ns:
                f.writer.flush()  # type: ignore[no-untyped-call]
                self._last_flush = log_time_ns
        except OSError as exc:
            self._failed(exc)

    def _failed(self, exc: OSError) -> None:
        """Seal what is on disk after a write error, then raise it as a BagError."""
        self.closed = True
        self._file.stream.close()
        self._reserve.unlink(missing_ok=True)  # room for the summary and metadata.yaml
        kept = seal(self.file)
        t0, t1 = kept.time_range_ns()
        kept_counts = kept.topic_counts()
        for t, n in self._file.counts.items():  # what the seal could not keep is not counted
            self._counts[t] -= n - kept_counts.get(t, ("", 0))[1]
        self._done.append(FileMeta(self._file.name, t0, t1, kept.message_count))
        self._write_metadata_yaml()
        raise BagError(f"writing {self.file} failed ({exc.strerror}): the bag is closed "
                       f"with its {sum(self._counts.values())} messages up to "
                       f"t = {t1 * 1e-9:.3f} s")

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return dict(self._counts)

    def _write_metadata_yaml(self) -> None:
        write_metadata_yaml(self.path, self._done, [
            TopicMeta(t.name, t.msgtype, self._counts[t.name], t.qos, type_hash(t.msgtype))
            for t in self._topics.values()])

    def close(self) -> None:
        """Finish the MCAP file and write ``metadata.yaml``; idempotent."""
        if self.closed:
            return
        self._reserve.unlink(missing_ok=True)
        try:
            self._file.writer.finish()  # type: ignore[no-untyped-call]
        except OSError as exc:
            self._failed(exc)
        self.closed = True
        self._file.stream.close()
        self._done.append(self._file.meta())
        self._write_metadata_yaml()


def type_definition(msgtype: str) -> str:
    """The ros2msg schema text of a type the store knows; a BagError for one it does not.

    Parameters
    ----------
    msgtype : str
        The type, as ``pkg/msg/Type``.
    """
    try:
        return str(TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0])
    except Exception as exc:  # rosbags raises several types for unknown messages
        raise BagError(f"unknown message type {msgtype!r}: {exc}") from None


def type_hash(msgtype: str) -> str:
    """The RIHS01 hash of a type the store knows.

    It is empty for a type the store does not know (a foreign or a damaged bag's).

    Parameters
    ----------
    msgtype : str
        The type, as ``pkg/msg/Type``.
    """
    try:
        return str(TYPESTORE.hash_rihs01(msgtype))
    except (KeyError, ValueError):
        return ""
