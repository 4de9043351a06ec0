"""What one MCAP file of a bag holds.

Read from its summary section (schemas, channels, statistics, chunk and metadata indexes: kilobytes,
whatever the file's length) or, for a file without one, counted by a linear scan of its records.
"""

from __future__ import annotations

import io
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, ChunkIndex
from mcap.summary import Summary

from blade_rig_sim.bags.chunkscan import OversizedChunkError
from blade_rig_sim.bags.metadata import QosDict, parse_qos
from blade_rig_sim.bags.seal import scan
from blade_rig_sim.errors import BagError

__all__ = ["READ_ERRORS", "ChunkSpan", "FileSummary", "TopicSummary", "damaged", "file_summary"]


#: What the mcap and zstd readers raise on a damaged or truncated file (a damaged length
#: field can make the mcap reader ask for gigabytes: MemoryError is a damaged file here).
READ_ERRORS = (McapError, ValueError, EOFError, OSError, KeyError, IndexError, struct.error,
               RuntimeError, MemoryError, OverflowError, zstandard.ZstdError)


def damaged(file: Path, bag: Path, exc: BaseException) -> BagError:
    """The error for a file that cannot be read, naming the repair command.

    Parameters
    ----------
    file : Path
        The file that cannot be read.
    bag : Path
        The bag it belongs to (the repair command names it).
    exc : BaseException
        What reading it raised.
    """
    """The error for a file that cannot be read, naming the repair command."""
    return BagError(f"{file} is damaged or truncated ({type(exc).__name__}: {exc}); "
                    f"try 'blade-rig bag repair {bag}'")


@dataclass
class TopicSummary:
    """One topic of a file (or, merged, of a bag)."""

    name: str
    type: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    qos: tuple[QosDict, ...] = ()

    def merge(self, other: TopicSummary) -> None:
        """Add ``other``'s messages (another file of the same bag) to this topic's.

        Parameters
        ----------
        other : TopicSummary
            The same topic's summary in another file of the bag.
        """
        """Add ``other``'s messages (another file of the same bag) to this topic's."""
        self.count += other.count
        firsts = [t for t in (self.first_ns, other.first_ns) if t is not None]
        lasts = [t for t in (self.last_ns, other.last_ns) if t is not None]
        self.first_ns = min(firsts) if firsts else None
        self.last_ns = max(lasts) if lasts else None
        self.qos = self.qos or other.qos


@dataclass(frozen=True)
class ChunkSpan:
    """Where a chunk record lies in its file, its messages' time range and channels."""

    offset: int
    length: int  # the whole record, opcode and length field included [bytes]
    start_ns: int
    end_ns: int
    channels: frozenset[int]


@dataclass
class FileSummary:
    """One file of a bag: its size, messages, time range [ns] and topics."""

    """One file of a bag: its size, messages, time range [ns] and topics."""
    path: Path
    size: int
    message_count: int
    start_ns: int
    end_ns: int
    indexed: bool  # False: the file has no summary section and was scanned
    channels: dict[int, tuple[str, str]]  # channel id → (topic, type)
    topics: dict[str, TopicSummary]
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    chunks: tuple[ChunkSpan, ...] = ()


def _message_index_times(f: io.BufferedReader, offset: int) -> np.ndarray:
    """Log times of one MessageIndex record (opcode, length, channel id, byte length, pairs)."""
    f.seek(offset + 1 + 8 + 2)
    (size,) = struct.unpack("<I", f.read(4))
    pairs = np.frombuffer(f.read(size), dtype="<u8")
    return pairs[0::2]


def _channel_qos(channel: Channel) -> tuple[QosDict, ...]:
    try:
        return parse_qos(channel.metadata.get("offered_qos_profiles"), channel.topic)
    except BagError:
        return ()


def _from_summary(f: io.BufferedReader, file: Path, size: int, summary: Summary,
                  metadata: dict[str, dict[str, str]]) -> FileSummary:
    schemas = {sid: s.name for sid, s in summary.schemas.items()}
    channels = {cid: (c.topic, schemas.get(c.schema_id, "")) for cid, c in
                summary.channels.items()}
    topics = {topic: TopicSummary(topic, msgtype, qos=_channel_qos(summary.channels[cid]))
              for cid, (topic, msgtype) in channels.items()}
    chunks: list[ChunkIndex] = sorted(summary.chunk_indexes,
                                      key=lambda c: c.message_start_time)
    per_channel: dict[int, int] = {}
    if summary.statistics is not None:
        per_channel = dict(summary.statistics.channel_message_counts)
    else:  # count from the chunks' message indexes
        for c in chunks:
            for cid, off in c.message_index_offsets.items():
                per_channel[cid] = per_channel.get(cid, 0) + _message_index_times(f, off).size
    for cid, (topic, _) in channels.items():
        t = topics[topic]
        t.count += per_channel.get(cid, 0)
        holding = [c for c in chunks if cid in c.message_index_offsets]
        if holding:  # exact first and last log times, from two message indexes
            first = _message_index_times(f, holding[0].message_index_offsets[cid])
            last = _message_index_times(f, max(
                holding, key=lambda c: c.message_end_time).message_index_offsets[cid])
            if first.size and last.size:
                t.first_ns, t.last_ns = int(first.min()), int(last.max())
    stats = summary.statistics
    count = stats.message_count if stats is not None else sum(per_channel.values())
    starts = [t.first_ns for t in topics.values() if t.first_ns is not None]
    ends = [t.last_ns for t in topics.values() if t.last_ns is not None]
    start = stats.message_start_time if stats is not None and count else min(starts, default=0)
    end = stats.message_end_time if stats is not None and count else max(ends, default=0)
    spans = tuple(ChunkSpan(c.chunk_start_offset, c.chunk_length, c.message_start_time,
                            c.message_end_time, frozenset(c.message_index_offsets))
                  for c in chunks)
    return FileSummary(file, size, count, start, end, True, channels, topics, metadata, spans)


def _from_scan(f: io.BufferedReader, file: Path, size: int) -> FileSummary:
    kept = scan(f, size)
    schemas = {sid: s.name for sid, s in kept.schemas.items()}
    channels = {cid: (c.topic, schemas.get(c.schema_id, "")) for cid, c in
                kept.channels.items()}
    topics = {topic: TopicSummary(topic, msgtype, qos=_channel_qos(kept.channels[cid]))
              for cid, (topic, msgtype) in channels.items()}
    for chunk in kept.chunks:
        for cid, n in chunk.counts.items():
            if cid in channels:
                topics[channels[cid][0]].merge(TopicSummary(
                    channels[cid][0], channels[cid][1], n, chunk.start_ns, chunk.end_ns))
    start, end = kept.time_range_ns()
    spans = tuple(ChunkSpan(c.offset, c.length, c.start_ns, c.end_ns, frozenset(c.counts))
                  for c in kept.chunks if c.counts)
    return FileSummary(file, size, kept.message_count, start, end, False, channels, topics,
                       {m.name: dict(m.metadata) for _, _, m in kept.metadata}, spans)


def file_summary(file: Path, bag: Path) -> FileSummary:
    """A file's topics, counts and times from its summary section (scanned without one).

    Parameters
    ----------
    file : Path
        The MCAP file.
    bag : Path
        The bag it belongs to (for error messages).
    """
    try:
        with file.open("rb") as f:
            size = file.stat().st_size
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                return _from_scan(f, file, size)
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            return _from_summary(f, file, size, summary, metadata)
    except OversizedChunkError as exc:
        raise OversizedChunkError(f"{file}: {exc}") from None
    except BagError:
        raise
    except READ_ERRORS as exc:
        raise damaged(file, bag, exc) from None
