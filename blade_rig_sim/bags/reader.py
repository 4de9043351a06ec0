"""Reading rosbag2 MCAP bags: find the file, stream messages, metadata, a summary."""

from __future__ import annotations

import json
import struct
from collections.abc import Collection, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader

from blade_rig_sim.bags.writer import CONFIG_METADATA
from blade_rig_sim.errors import BagError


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


#: What the mcap and zstd readers raise on a damaged or truncated file (a damaged length
#: field can make the mcap reader ask for gigabytes: MemoryError is a damaged file here).
READ_ERRORS = (McapError, ValueError, EOFError, OSError, KeyError, IndexError, struct.error,
               RuntimeError, MemoryError, OverflowError, zstandard.ZstdError)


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
    except READ_ERRORS as exc:
        raise _damaged(file, path, exc) from None


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The MCAP metadata records of a bag, by name."""
    file = find_mcap(path)
    try:
        with file.open("rb") as f:
            return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    except READ_ERRORS as exc:
        raise _damaged(file, path, exc) from None


def read_bag(path: str | Path) -> BagContents:
    """Read a whole bag into memory; a damaged file is a :class:`BagError`."""
    messages = list(iter_messages(path))
    topics: dict[str, str] = {}
    for m in messages:
        topics.setdefault(m.topic, m.msgtype)
    return BagContents(messages, topics, read_metadata(path))


@dataclass(frozen=True)
class TopicInfo:
    name: str
    type: str
    count: int
    rate_hz: float


@dataclass(frozen=True)
class BagInfo:
    """What ``blade-rig bag info`` says of a bag."""

    path: str
    duration_s: float
    message_count: int
    has_config: bool
    topics: list[TopicInfo]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def bag_info(path: str | Path) -> BagInfo:
    """Topics, types, counts, duration and rates of a bag."""
    contents = read_bag(path)
    per: dict[str, list[int]] = {}
    for m in contents.messages:
        per.setdefault(m.topic, []).append(m.log_time_ns)
    all_t = [t for ts in per.values() for t in ts]
    start, end = (min(all_t), max(all_t)) if all_t else (0, 0)

    def rate(ts: list[int]) -> float:
        span = (max(ts) - min(ts)) * 1e-9
        return (len(ts) - 1) / span if len(ts) > 1 and span > 0 else 0.0

    return BagInfo(
        path=str(path), duration_s=(end - start) * 1e-9, message_count=len(contents.messages),
        has_config=CONFIG_METADATA in contents.metadata,
        topics=[TopicInfo(name, contents.topics[name], len(ts), rate(ts))
                for name, ts in sorted(per.items())])
