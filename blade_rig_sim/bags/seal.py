"""Sealing an MCAP file whose end is missing: after a crash, a kill -9 or a full disk.

A writer that stops early leaves complete records (the header, schemas, channels, metadata,
chunks and their message indexes) followed by a partial one and no summary or footer, which
the standard readers refuse. :func:`scan` finds every complete record by a linear scan, never
reading past the end of the file; :func:`seal` keeps the data section up to the last complete
record and appends a summary built from what was kept (schemas, channels, statistics counted
from the chunks' own messages, chunk and metadata indexes) and a footer. The result is a valid
MCAP file with every complete chunk, written either in place (the file is cut back first, so
this needs only the summary's few kilobytes of room) or into a new file.
"""

from __future__ import annotations

import io
import struct
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from blade_rig_sim.bags.chunkscan import decompress, find_records, message_records
from blade_rig_sim.errors import BagError

__all__ = ["MAGIC", "Scan", "scan", "seal"]


MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEADER = 9  # opcode (1) and length (8)
_PARSE_ERRORS = (McapError, ValueError, EOFError, struct.error, KeyError, RuntimeError,
                 OverflowError, MemoryError,
                 zstandard.ZstdError)


@dataclass
class _Chunk:
    offset: int
    length: int
    record: Chunk
    counts: dict[int, int]
    start_ns: int
    end_ns: int
    indexes: dict[int, int] = field(default_factory=dict)  # channel → MessageIndex offset
    index_length: int = 0


@dataclass
class Scan:
    """The complete records of an MCAP file, up to ``end`` (the end of the last one kept)."""

    end: int
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[tuple[int, int, Metadata]] = field(default_factory=list)  # offset, length
    chunks: list[_Chunk] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        """Messages in the complete chunks."""
        """Messages in the complete chunks."""
        return sum(sum(c.counts.values()) for c in self.chunks)

    def time_range_ns(self) -> tuple[int, int]:
        """(first, last) log time [ns] of the complete chunks; (0, 0) without any."""
        """(first, last) log time [ns] of the complete chunks; (0, 0) without any."""
        if not self.chunks:
            return 0, 0
        return min(c.start_ns for c in self.chunks), max(c.end_ns for c in self.chunks)

    def topic_counts(self) -> dict[str, tuple[str, int]]:
        """Topic → (type, messages kept)."""
        counts: dict[int, int] = defaultdict(int)
        for c in self.chunks:
            for cid, n in c.counts.items():
                counts[cid] += n
        out: dict[str, tuple[str, int]] = {}
        for cid, ch in self.channels.items():
            schema = self.schemas.get(ch.schema_id)
            out[ch.topic] = (schema.name if schema else "", counts.get(cid, 0))
        return out


def _chunk_contents(result: Scan, chunk: Chunk) -> tuple[dict[int, int], int, int]:
    """Messages per channel in a chunk, counted from its records, and their time range.

    The schemas and channels it declares go into ``result``.
    """
    buf = np.frombuffer(decompress(chunk), dtype=np.uint8)
    for op, cls in ((Opcode.SCHEMA, Schema), (Opcode.CHANNEL, Channel)):
        offs, lens = np.empty(64, np.int64), np.empty(64, np.int64)
        for k in range(find_records(buf, int(op), offs, lens)):
            record = cls.read(ReadDataStream(io.BytesIO(buf[offs[k]:offs[k] + lens[k]]
                                                        .tobytes())))
            if isinstance(record, Schema):
                result.schemas[record.id] = record
            else:
                result.channels[record.id] = record
    found = message_records(buf)
    ids, counts = np.unique(found.channel, return_counts=True)
    if found.channel.size == 0:
        return {}, 0, 0
    times = found.log_time
    return dict(zip(ids.tolist(), counts.tolist(), strict=True)), int(times.min()), int(times.max())


def scan(f: BinaryIO, size: int) -> Scan:
    """Every complete record of the data section of ``f`` (``size`` bytes).

    Parameters
    ----------
    f : typing.BinaryIO
        The MCAP file, open for reading.
    size : int
        Its size [bytes].
    """
    f.seek(0)
    if f.read(len(MAGIC)) != MAGIC:
        raise BagError("not an MCAP file (no magic at its start)")
    result = Scan(end=len(MAGIC))
    pos = len(MAGIC)
    saw_header = False
    while pos + _RECORD_HEADER <= size:
        f.seek(pos)
        op, length = struct.unpack("<BQ", f.read(_RECORD_HEADER))
        end = pos + _RECORD_HEADER + length
        if end > size or op in (Opcode.DATA_END, Opcode.FOOTER):
            break  # a partial record, or the end of the data section
        body = f.read(length)
        try:
            _keep(result, op, body, pos, end - pos)
        except _PARSE_ERRORS:
            break  # a damaged record: keep what came before it
        saw_header = saw_header or op == Opcode.HEADER
        pos = result.end = end
    if not saw_header:
        raise BagError("the file ends before its MCAP header is complete: nothing to salvage")
    return result


def _keep(result: Scan, op: int, body: bytes, offset: int, length: int) -> None:
    stream = ReadDataStream(io.BytesIO(body))
    if op == Opcode.SCHEMA:
        schema = Schema.read(stream)
        result.schemas[schema.id] = schema
    elif op == Opcode.CHANNEL:
        channel = Channel.read(stream)
        result.channels[channel.id] = channel
    elif op == Opcode.METADATA:
        result.metadata.append((offset, length, Metadata.read(stream)))
    elif op == Opcode.CHUNK:
        chunk = Chunk.read(stream)
        counts, start, end = _chunk_contents(result, chunk)
        result.chunks.append(_Chunk(offset, length, chunk, counts, start, end))
    elif op == Opcode.MESSAGE_INDEX and result.chunks:
        index = MessageIndex.read(stream)
        last = result.chunks[-1]
        last.indexes[index.channel_id] = offset
        last.index_length += length


def _summary(s: Scan, start: int) -> bytes:
    """The records that close a file: DataEnd, the summary section, the footer.

    For the records of ``s``, to be written at offset ``start``.
    """
    data_end = RecordBuilder()
    DataEnd(data_section_crc=0).write(data_end)
    head: bytes = data_end.end()  # type: ignore[no-untyped-call]
    summary_start = start + len(head)
    b = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: Opcode, records: list[Schema] | list[Channel] | list[Statistics]
              | list[ChunkIndex] | list[MetadataIndex]) -> None:
        if not records:
            return
        first = b.count
        for record in records:
            record.write(b)
        offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + first,
                                     group_length=b.count - first))

    counts: dict[int, int] = defaultdict(int)
    for c in s.chunks:
        for cid, n in c.counts.items():
            counts[cid] += n
    t0, t1 = s.time_range_ns()
    group(Opcode.SCHEMA, list(s.schemas.values()))
    group(Opcode.CHANNEL, list(s.channels.values()))
    group(Opcode.STATISTICS, [Statistics(
        message_count=s.message_count, schema_count=len(s.schemas),
        channel_count=len(s.channels), attachment_count=0, metadata_count=len(s.metadata),
        chunk_count=len(s.chunks), message_start_time=t0, message_end_time=t1,
        channel_message_counts=dict(counts))])
    group(Opcode.CHUNK_INDEX, [ChunkIndex(
        message_start_time=c.record.message_start_time,
        message_end_time=c.record.message_end_time, chunk_start_offset=c.offset,
        chunk_length=c.length, message_index_offsets=dict(c.indexes),
        message_index_length=c.index_length, compression=c.record.compression,
        compressed_size=len(c.record.data), uncompressed_size=c.record.uncompressed_size)
        for c in s.chunks])
    group(Opcode.METADATA_INDEX, [MetadataIndex(offset=o, length=n, name=m.name)
                                  for o, n, m in s.metadata])
    offset_start = summary_start + b.count
    for so in offsets:
        so.write(b)
    Footer(summary_start=summary_start, summary_offset_start=offset_start,
           summary_crc=0).write(b)
    body: bytes = b.end()  # type: ignore[no-untyped-call]
    return head + body + MAGIC


def seal(path: Path, into: Path | None = None) -> Scan:
    """Make ``path`` a valid MCAP file holding its complete records.

    In place (cut back to the last complete record, then the summary appended), or as a new file
    ``into`` (the original is left as it was). Returns what was kept.

    Parameters
    ----------
    path : Path
        The damaged MCAP file.
    into : Path, optional
        A new file to write instead of sealing in place.
    """
    with path.open("rb" if into is not None else "r+b") as f:
        size = f.seek(0, io.SEEK_END)
        kept = scan(f, size)
        tail = _summary(kept, kept.end)
        if into is None:
            f.truncate(kept.end)
            f.seek(kept.end)
            f.write(tail)
            return kept
        f.seek(0)
        with into.open("xb") as out:
            remaining = kept.end
            while remaining:
                block = f.read(min(remaining, 1 << 20))
                out.write(block)
                remaining -= len(block)
            out.write(tail)
    return kept

