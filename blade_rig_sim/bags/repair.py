"""``blade-rig bag repair``: salvage every complete chunk of a truncated MCAP bag."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from blade_rig_sim.bags.reader import find_mcap, read_bag
from blade_rig_sim.bags.writer import (
    DEFAULT_FLUSH_INTERVAL_S,
    RECORDING_METADATA,
    BagWriter,
    mcap_path,
    write_metadata_yaml,
)
from blade_rig_sim.errors import BagError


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


@dataclass(frozen=True)
class RepairReport:
    """What ``blade-rig bag repair`` did: nothing (``reason``), or what it saved and lost."""

    path: str
    repaired: bool
    reason: str = ""
    messages_saved: int = 0
    recovered_duration_s: float = 0.0
    lost_at_most_s: float = 0.0
    damaged_copy: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {k: v for k, v in asdict(self).items() if v != "" or k == "path"}


def repair(path: str | Path) -> RepairReport:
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
            return RepairReport(path=str(bag), repaired=False, reason="the bag is intact")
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
    os.replace(mcap_path(tmp), file)
    (tmp / "metadata.yaml").unlink()
    tmp.rmdir()
    write_metadata_yaml(bag, file.name, out.topic_table(), out.start_ns or 0, out.end_ns or 0)
    last = max((k[2] for k in kept), default=0)
    first = min((k[2] for k in kept), default=0)
    return RepairReport(path=str(bag), repaired=True, messages_saved=len(kept),
                        recovered_duration_s=(last - first) * 1e-9, lost_at_most_s=flush,
                        damaged_copy=str(damaged))
