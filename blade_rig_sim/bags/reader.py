"""Reading rosbag2 MCAP bags, summary first: any bag of the Jazzy layout, split or not.

A bag is a directory whose ``metadata.yaml`` lists its MCAP files in order (a split bag has
several), a directory of ``.mcap`` files without one (ordered by their first message), or
one ``.mcap`` file. :func:`read_bag` reads only each file's summary section (schemas,
channels, statistics, chunk and metadata indexes: kilobytes, whatever the bag's length); a
file without a summary is counted by a linear scan of its records, with a warning. Messages
are streamed chunk by chunk in log-time order, and a start time seeks through the chunk
index, so memory does not grow with the bag.
"""

from __future__ import annotations

import functools
import heapq
import io
import json
import re
import stat
import struct
from collections.abc import Collection, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader

from blade_rig_sim.bags.chunkscan import OversizedChunkError, decompress, message_records
from blade_rig_sim.bags.filesummary import (
    READ_ERRORS,
    ChunkSpan,
    FileSummary,
    TopicSummary,
    damaged,
    file_summary,
)
from blade_rig_sim.bags.metadata import BagMetadata, QosDict, read_metadata_yaml
from blade_rig_sim.errors import BagError
from blade_rig_sim.protocol import CONFIG_METADATA

__all__ = ["Bag", "BagContents", "BagInfo", "BagMessage", "FileInfo", "TopicInfo", "bag_files",
           "bag_info", "read_bag", "read_metadata"]


_INDEX = re.compile(r"_(\d+)\.mcap$")


def _split_order(file: Path) -> tuple[int, str]:
    match = _INDEX.search(file.name)
    return (int(match.group(1)) if match else -1, file.name)


def _regular(file: Path, bag: Path) -> Path:
    """``file``, checked to be a regular file inside ``bag`` once its links are resolved.

    A FIFO or a device would block or never end a read; a link may not lead out of the bag.
    """
    try:
        info = file.stat()
    except OSError as exc:
        raise BagError(f"{bag}: cannot read {file.name}: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise BagError(f"{bag}: {file.name} is not a regular file")
    if file.is_symlink() and not file.resolve().is_relative_to(bag.resolve()):
        raise BagError(f"{bag}: {file.name} is a link to {file.resolve()}, outside the bag")
    return file


def bag_files(path: str | Path) -> tuple[tuple[Path, ...], BagMetadata | None]:
    """The MCAP files of a bag and its checked metadata.

    The files come in ``metadata.yaml`` order (or by split index without one); each is a
    regular file inside the bag, listed once.

    Parameters
    ----------
    path : str or Path
        A bag directory or an ``.mcap`` file.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f"no such bag: {p}")
    if not p.is_dir():
        if p.suffix != ".mcap":
            raise BagError(f"{p} is not a rosbag2 directory or an .mcap file")
        return (_regular(p, p.parent),), None
    meta = read_metadata_yaml(p)
    if meta is None:
        files = tuple(sorted(p.glob("*.mcap"), key=_split_order))
        if not files:
            raise BagError(f"{p} holds no .mcap file: not an MCAP bag")
        return tuple(_regular(f, p) for f in files), None
    if not meta.files:
        raise BagError(f"{p}/metadata.yaml lists no file")
    if len(set(meta.files)) != len(meta.files):
        twice = next(name for name in meta.files if meta.files.count(name) > 1)
        raise BagError(f"{p}/metadata.yaml lists {twice} more than once")
    for name in meta.files:
        if not name.endswith(".mcap"):
            raise BagError(f"{p}: {name} is not an MCAP file (file-compressed bags are not "
                           "supported; decompress it first)")
        if not (p / name).exists():
            raise BagError(f"{p}: metadata.yaml lists {name}, which is missing")
    return tuple(_regular(p / name, p) for name in meta.files), meta


@dataclass(frozen=True)
class BagMessage:
    """One recorded message: its topic, type, log time [ns] and serialized CDR."""

    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: type, count, times [ns], rate [Hz] and the offered QoS."""

    name: str
    type: str
    count: int
    rate_hz: float
    qos: list[QosDict]


@dataclass(frozen=True)
class FileInfo:
    """One MCAP file of a bag: its size, messages, times, and whether it had a summary."""

    path: str
    size_bytes: int
    message_count: int
    start_ns: int
    end_ns: int
    indexed: bool


@dataclass(frozen=True)
class BagInfo:
    """What ``blade-rig bag info`` says of a bag (as ``ros2 bag info`` does, and rates)."""

    path: str
    files: list[FileInfo]
    size_bytes: int
    start_ns: int
    end_ns: int
    duration_s: float
    message_count: int
    has_config: bool
    topics: list[TopicInfo]
    warnings: list[str]

    def as_dict(self) -> dict[str, Any]:
        """The summary as JSON takes it (what ``blade-rig bag info`` prints)."""
        return asdict(self)


class Bag:
    """An open bag: its files' summaries, its metadata, and its messages as a stream.

    Parameters
    ----------
    path : str or Path
        A bag directory or an ``.mcap`` file.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        files, self.metadata_yaml = bag_files(self.path)
        summaries = [file_summary(f, self.path) for f in files]
        if self.metadata_yaml is None:  # a folder of files: in time order
            summaries.sort(key=lambda s: (s.start_ns, _split_order(s.path)))
        self.files = summaries

    @property
    def start_ns(self) -> int:
        """The first message's log time [ns] (0 for an empty bag)."""
        return min((f.start_ns for f in self.files if f.message_count), default=0)

    @property
    def end_ns(self) -> int:
        """The last message's log time [ns] (0 for an empty bag)."""
        return max((f.end_ns for f in self.files if f.message_count), default=0)

    @property
    def message_count(self) -> int:
        """The messages of every file."""
        return sum(f.message_count for f in self.files)

    @functools.cached_property
    def topics(self) -> dict[str, TopicSummary]:
        """Every topic of every file (those without messages too), merged."""
        merged: dict[str, TopicSummary] = {}
        for f in self.files:
            for name, t in f.topics.items():
                mine = merged.setdefault(name, TopicSummary(name, t.type))
                mine.merge(t)
        if self.metadata_yaml is not None:
            for listed in self.metadata_yaml.topics:
                if listed.name in merged and listed.qos:
                    merged[listed.name].qos = listed.qos
        return merged

    def mcap_metadata(self) -> dict[str, dict[str, str]]:
        """The MCAP metadata records, by name (the first file's where several have one)."""
        out: dict[str, dict[str, str]] = {}
        for f in self.files:
            for name, values in f.metadata.items():
                out.setdefault(name, values)
        return out

    def config_values(self) -> dict[str, Any] | None:
        """The rig's parameters stored in the bag, or None; a damaged record is a BagError."""
        raw = self.mcap_metadata().get(CONFIG_METADATA, {}).get("values")
        if raw is None:
            return None
        try:
            values = json.loads(raw)
        except json.JSONDecodeError as exc:
            raise BagError(f"{self.path}: the stored rig configuration is not JSON "
                           f"({exc.msg} at character {exc.pos})") from None
        if not isinstance(values, dict):
            raise BagError(f"{self.path}: the stored rig configuration is not a JSON object")
        return values

    def messages(
        self, topics: Collection[str] | None = None, start_ns: int | None = None
    ) -> Iterator[BagMessage]:
        """Stream the messages (of ``topics``) from ``start_ns`` [ns] on.

        They come file by file, in log-time order within each; files and chunks that end
        before ``start_ns`` are not read. Every chunk is decompressed within its claimed size
        (:func:`~.chunkscan.decompress`).

        Parameters
        ----------
        topics : iterable of str or None, optional
            The topics to stream; None: all.
        start_ns : int or None, optional
            The first log time to stream [ns]; None: from the start.
        """
        for summary in self.files:
            if start_ns is not None and summary.message_count and summary.end_ns < start_ns:
                continue
            wanted = {cid: tc for cid, tc in summary.channels.items()
                      if topics is None or tc[0] in topics}
            try:
                with summary.path.open("rb") as f:
                    source = (_merged(f, summary, wanted, start_ns or 0) if summary.chunks
                              else _streamed(f, wanted, start_ns or 0))
                    yield from source
            except OversizedChunkError as exc:
                raise OversizedChunkError(f"{summary.path}: {exc}") from None
            except READ_ERRORS as exc:
                raise damaged(summary.path, self.path, exc) from None

    def info(self) -> BagInfo:
        """The bag's summary, from the files' summary sections (or scans of files without)."""
        warnings = [f"{f.path.name} has no summary section: its counts come from a scan of "
                    "its records" for f in self.files if not f.indexed]
        start, end = self.start_ns, self.end_ns

        def rate(t: TopicSummary) -> float:
            if t.count < 2 or t.first_ns is None or t.last_ns is None or t.last_ns <= t.first_ns:
                return 0.0
            return (t.count - 1) / ((t.last_ns - t.first_ns) * 1e-9)

        return BagInfo(
            path=str(self.path),
            files=[FileInfo(str(f.path), f.size, f.message_count, f.start_ns, f.end_ns,
                            f.indexed) for f in self.files],
            size_bytes=sum(f.size for f in self.files), start_ns=start, end_ns=end,
            duration_s=(end - start) * 1e-9, message_count=self.message_count,
            has_config=CONFIG_METADATA in self.mcap_metadata(),
            topics=[TopicInfo(t.name, t.type, t.count, rate(t), list(t.qos))
                    for t in sorted(self.topics.values(), key=lambda t: t.name)],
            warnings=warnings)


def _chunk_at(f: io.BufferedReader, span: ChunkSpan, size: int) -> Chunk:
    """The chunk record at ``span`` (its length checked against the file's)."""
    f.seek(span.offset)
    op, length = struct.unpack("<BQ", f.read(9))
    if op != Opcode.CHUNK or span.offset + 9 + length > size:
        raise McapError(f"no chunk record at offset {span.offset}")
    chunk: Chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(length))))
    return chunk


def _chunk_messages(chunk: Chunk, wanted: dict[int, tuple[str, str]],
                    start_ns: int) -> list[tuple[int, int, BagMessage]]:
    """(log time, position, message) of a chunk's messages on the wanted channels."""
    buf = np.frombuffer(decompress(chunk), dtype=np.uint8)
    found = message_records(buf)
    out = []
    for k, (cid, t, o, n) in enumerate(zip(found.channel.tolist(), found.log_time.tolist(),
                                           found.offset.tolist(), found.length.tolist(),
                                           strict=True)):
        tc = wanted.get(cid)
        if tc is not None and t >= start_ns:
            out.append((t, k, BagMessage(tc[0], tc[1], t, buf[o:o + n].tobytes())))
    return out


def _merged(f: io.BufferedReader, summary: FileSummary, wanted: dict[int, tuple[str, str]],
            start_ns: int) -> Iterator[BagMessage]:
    """A file's messages in log-time order, through its chunk index.

    A chunk is read when the next message could be in it, so overlapping chunks merge and
    others are read one by one.
    """
    spans = sorted((c for c in summary.chunks if c.end_ns >= start_ns
                    and not c.channels.isdisjoint(wanted)), key=lambda c: c.start_ns)
    heap: list[tuple[int, int, int, BagMessage]] = []
    i = 0
    while i < len(spans) or heap:
        while i < len(spans) and (not heap or spans[i].start_ns <= heap[0][0]):
            for t, k, msg in _chunk_messages(_chunk_at(f, spans[i], summary.size), wanted,
                                             start_ns):
                heapq.heappush(heap, (t, i, k, msg))
            i += 1
        if heap:
            yield heapq.heappop(heap)[3]


def _streamed(f: io.BufferedReader, wanted: dict[int, tuple[str, str]],
              start_ns: int) -> Iterator[BagMessage]:
    """A file's messages in file order (a file without a chunk index: unchunked messages)."""
    for record in StreamReader(f, emit_chunks=True).records:
        if isinstance(record, Chunk):
            for _, _, msg in sorted(_chunk_messages(record, wanted, start_ns),
                                    key=lambda m: m[:2]):
                yield msg
        elif isinstance(record, Message) and record.channel_id in wanted \
                and record.log_time >= start_ns:
            topic, msgtype = wanted[record.channel_id]
            yield BagMessage(topic, msgtype, record.log_time, record.data)


def bag_info(path: str | Path) -> BagInfo:
    """Summarize a bag from its summary sections only.

    Parameters
    ----------
    path : str or Path
        A bag directory (with or without ``metadata.yaml``) or one ``.mcap`` file.

    Returns
    -------
    BagInfo
        Files, size, times, and per topic the type, count, rate and offered QoS.

    Raises
    ------
    BagError
        For a missing, damaged or hostile bag, in one line.
    """
    return Bag(path).info()


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The MCAP metadata records of a bag, by name.

    Parameters
    ----------
    path : str or Path
        A bag directory or an ``.mcap`` file.
    """
    return Bag(path).mcap_metadata()


@dataclass
class BagContents:
    """Everything a (small) bag holds, in log-time order per file."""

    messages: list[BagMessage]
    topics: dict[str, str]
    metadata: dict[str, dict[str, str]]
    config: dict[str, Any] | None

    def config_values(self) -> dict[str, Any] | None:
        """The rig's parameters recorded with the run, if the bag has them."""
        return self.config


def read_bag(path: str | Path) -> BagContents:
    """Read a whole bag into memory (tests and small bags; tools stream with :class:`Bag`).

    Parameters
    ----------
    path : str or Path
        A bag directory or an ``.mcap`` file.
    """
    bag = Bag(path)
    return BagContents(list(bag.messages()), {n: t.type for n, t in bag.topics.items()},
                       bag.mcap_metadata(), bag.config_values())
