"""Fast bulk reading of MCAP messages: whole chunks decompressed and scanned by a compiled loop.

The ``mcap`` package parses each message record in Python (~17 µs a message); a one-hour 1 kHz
rig bag has ten million. Here each chunk is decompressed once and a numba loop finds its message
records; messages of one channel in a chunk come back as one (n, length) byte matrix when they
are all as long (a JointState topic always is), ready for vectorised decoding.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import lz4.frame
import numba
import numpy as np
import numpy.typing as npt
import zstandard
from mcap.exceptions import McapError
from mcap.records import Chunk
from mcap.stream_reader import StreamReader

from blade_rig_sim.errors import BagError

__all__ = ["MAX_CHUNK_BYTES", "OP_MESSAGE", "MessageBatch", "MessageRecords",
           "OversizedChunkError", "decompress", "find_records", "iter_batches", "message_records",
           "scan_chunk"]


OP_MESSAGE = 0x05
_MESSAGE_HEADER = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time


@dataclass(frozen=True)
class MessageBatch:
    """Messages of one topic from one chunk: log times and payloads."""

    topic: str
    msgtype: str
    log_time_ns: npt.NDArray[np.uint64]
    rows: npt.NDArray[np.uint8] | list[bytes]  # (n, length) when all are equally long


@numba.njit(cache=True)
def _u64(buf: npt.NDArray[np.uint8], i: int) -> int:
    v = 0
    for k in range(7, -1, -1):
        v = (v << 8) | int(buf[i + k])
    return v


@numba.njit(cache=True)
def scan_chunk(
    buf: npt.NDArray[np.uint8], channel: npt.NDArray[np.int64], log_time: npt.NDArray[np.uint64],
    offset: npt.NDArray[np.int64], length: npt.NDArray[np.int64],
) -> int:
    """Find the message records of a decompressed chunk.

    Returns how many were found (at most the arrays' size: a damaged chunk never makes the scan
    write past them).
    """
    i = 0
    n = 0
    size = buf.size
    while i + 9 <= size and n < channel.size:
        op = buf[i]
        rec_len = _u64(buf, i + 1)
        body = i + 9
        if rec_len < 0 or body + rec_len > size:  # a damaged length (≥ 2⁶³ reads negative)
            break
        if op == OP_MESSAGE and rec_len >= _MESSAGE_HEADER:
            channel[n] = int(buf[body]) | (int(buf[body + 1]) << 8)
            log_time[n] = _u64(buf, body + 6)
            offset[n] = body + _MESSAGE_HEADER
            length[n] = rec_len - _MESSAGE_HEADER
            n += 1
        i = body + rec_len
    return n


@numba.njit(cache=True)
def find_records(
    buf: npt.NDArray[np.uint8], opcode: int, offset: npt.NDArray[np.int64],
    length: npt.NDArray[np.int64],
) -> int:
    """Offsets and lengths of the bodies of the records with ``opcode`` in a decompressed chunk.

    Schemas and channels, which a chunked writer keeps inside its chunks.
    """
    i = 0
    n = 0
    size = buf.size
    while i + 9 <= size and n < offset.size:
        rec_len = _u64(buf, i + 1)
        body = i + 9
        if rec_len < 0 or body + rec_len > size:  # a damaged length (≥ 2⁶³ reads negative)
            break
        if buf[i] == opcode:
            offset[n] = body
            length[n] = rec_len
            n += 1
        i = body + rec_len
    return n


@dataclass(frozen=True)
class MessageRecords:
    """The message records of a decompressed chunk, in file order.

    Channel ids, log times, and where each one's payload lies in the chunk.
    """

    channel: npt.NDArray[np.int64]
    log_time: npt.NDArray[np.uint64]
    offset: npt.NDArray[np.int64]
    length: npt.NDArray[np.int64]


def message_records(buf: npt.NDArray[np.uint8]) -> MessageRecords:
    """Every message record of ``buf`` (a decompressed chunk), found by :func:`scan_chunk`.

    Parameters
    ----------
    buf : numpy.ndarray
        A decompressed chunk's records.
    """
    cap = buf.size // (9 + _MESSAGE_HEADER) + 1
    channel, log_time = np.empty(cap, np.int64), np.empty(cap, np.uint64)
    offset, length = np.empty(cap, np.int64), np.empty(cap, np.int64)
    n = scan_chunk(buf, channel, log_time, offset, length)
    return MessageRecords(channel[:n], log_time[:n], offset[:n], length[:n])


#: The most a chunk may hold uncompressed [bytes]: writers use 1–8 MiB, and one message larger
#: than their chunk size gets a chunk of its own. Decompression never produces more than a
#: chunk's claim, and never more than this: a chunk claiming more, or whose data decompresses
#: past its claim (a compression bomb, whatever its frame says), is refused after at most this
#: much output.
MAX_CHUNK_BYTES = 256 << 20
#: Output taken from a decompressor at one time [bytes].
_PIECE = 1 << 20


def _bounded_zstd(data: bytes, out: memoryview) -> int:
    """Decompress the zstd frames of ``data`` into ``out``, at most its size.

    The frames' own content-size claims are not trusted: the output is taken piece by piece.
    """
    reader = zstandard.ZstdDecompressor().stream_reader(data, read_across_frames=True)
    n = 0
    while n < len(out):
        got = reader.readinto(out[n:n + _PIECE])
        if not got:
            break
        n += got
    return n


def _bounded_lz4(data: bytes, out: memoryview) -> int:
    """Decompress the lz4 frames of ``data`` into ``out``, at most its size."""
    n = 0
    rest = data
    while rest and n < len(out):
        d = lz4.frame.LZ4FrameDecompressor()
        piece = d.decompress(rest, max_length=min(_PIECE, len(out) - n))
        while True:
            out[n:n + len(piece)] = piece
            n += len(piece)
            if d.eof or n == len(out) or d.needs_input:
                break
            piece = d.decompress(b"", max_length=min(_PIECE, len(out) - n))
        if not d.eof:
            break
        rest = d.unused_data
    return n


class OversizedChunkError(BagError):
    """A chunk that claims, or decompresses to, more than it may hold: a compression bomb."""


def decompress(chunk: Chunk) -> bytes | bytearray:
    """A chunk's records, uncompressed, bounded by what the output is.

    At most its claimed size, and at most :data:`MAX_CHUNK_BYTES`: a chunk that claims more, or
    decompresses to more than it claims, is refused with :class:`OversizedChunkError` (a damaged
    stream, with the codec's own error).

    Parameters
    ----------
    chunk : mcap.records.Chunk
        The chunk record.
    """
    claimed = chunk.uncompressed_size
    if claimed > MAX_CHUNK_BYTES:
        raise OversizedChunkError(f"a chunk claims {claimed} bytes uncompressed, more than "
                                  f"the {MAX_CHUNK_BYTES >> 20} MiB a chunk may hold")
    if chunk.compression == "":
        out: bytes | bytearray = chunk.data
    elif chunk.compression in ("zstd", "lz4"):
        out = bytearray(claimed + 1)  # one byte more than claimed tells a bomb
        view = memoryview(out)
        n = (_bounded_zstd if chunk.compression == "zstd" else _bounded_lz4)(chunk.data, view)
        view.release()
        del out[n:]
    else:
        raise McapError(f"unsupported chunk compression {chunk.compression!r}")
    if len(out) > claimed:
        raise OversizedChunkError(
            f"a {chunk.compression or 'plain'} chunk decompresses to more than the {claimed} "
            "bytes it claims (a compression bomb, or damaged)")
    return out


def iter_batches(
    file: Path, channels: Mapping[int, tuple[str, str]], topics: Collection[str],
    max_message_bytes: int = MAX_CHUNK_BYTES,
) -> Iterator[MessageBatch]:
    """Batches of the given topics, chunk by chunk, in file order.

    ``channels`` maps the file's channel ids to (topic, type), as its summary (or a scan) gives
    them. A message of a given topic longer than ``max_message_bytes`` is a
    :class:`~blade_rig_sim.errors.BagError`, before it is copied or decoded.

    Parameters
    ----------
    file : Path
        The MCAP file.
    channels : mapping
        The file's channel ids mapped to (topic, type).
    topics : iterable of str
        The topics to read.
    max_message_bytes : int, optional
        The longest message accepted.
    """
    wanted = {cid: tc for cid, tc in channels.items() if tc[0] in topics}
    with file.open("rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if not isinstance(record, Chunk) or not wanted:
                continue
            try:
                buf = np.frombuffer(decompress(record), dtype=np.uint8)
            except OversizedChunkError as exc:
                raise OversizedChunkError(f"{file}: {exc}") from None
            found = message_records(buf)
            offset, length = found.offset, found.length
            for cid, (topic, msgtype) in wanted.items():
                sel = np.nonzero(found.channel == cid)[0]
                if sel.size == 0:
                    continue
                lens = length[sel]
                if int(lens.max()) > max_message_bytes:
                    raise BagError(f"{file}: a {topic} message of {int(lens.max())} bytes, more "
                                   f"than the {max_message_bytes} read here")
                rows: npt.NDArray[np.uint8] | list[bytes]
                if np.all(lens == lens[0]):
                    rows = buf[offset[sel][:, None] + np.arange(lens[0])]
                else:
                    rows = [buf[o:o + ln].tobytes() for o, ln in
                            zip(offset[sel], lens, strict=True)]
                yield MessageBatch(topic, msgtype, found.log_time[sel], rows)
