"""``blade-rig bag repair``: salvage every complete chunk of a truncated MCAP bag.

The repaired bag is built beside the damaged one, in ``NAME.repairing/`` (a stale one, left by
an interrupted repair, is cleared first), and swapped in only once it reads back: a repair
that fails, for a full disk or anything else, leaves the bag exactly as it found it.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from blade_rig_sim.bags.reader import find_mcap, read_bag, read_metadata
from blade_rig_sim.bags.seal import seal
from blade_rig_sim.bags.writer import (
    DEFAULT_FLUSH_INTERVAL_S,
    RECORDING_METADATA,
    write_metadata_yaml,
)
from blade_rig_sim.errors import BagError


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


def _intact(bag: Path) -> bool:
    try:
        read_bag(bag)
    except BagError:
        return False
    return (bag / "metadata.yaml").exists()


def _flush_interval(recording: dict[str, str]) -> float:
    """The writer's flush interval from its metadata, or the default if it is unreadable."""
    try:
        value = float(recording.get("flush_interval_s", DEFAULT_FLUSH_INTERVAL_S))
    except ValueError:
        return DEFAULT_FLUSH_INTERVAL_S
    return value if math.isfinite(value) and value > 0 else DEFAULT_FLUSH_INTERVAL_S


def repair(path: str | Path) -> RepairReport:
    """Salvage the complete chunks (and the metadata records) of a truncated bag.

    The damaged file is kept as ``*.mcap.damaged``. Returns what was saved and lost.
    """
    bag = Path(path)
    if bag.is_file():
        raise BagError("repair works on a bag directory")
    file = find_mcap(bag)
    if _intact(bag):
        return RepairReport(path=str(bag), repaired=False, reason="the bag is intact")
    work = bag.with_name(bag.name + ".repairing")
    shutil.rmtree(work, ignore_errors=True)  # a stale one from an interrupted repair
    try:
        work.mkdir()
        kept = seal(file, into=work / file.name)
        t0, t1 = kept.time_range_ns()
        write_metadata_yaml(work, file.name, kept.topic_counts(), t0, t1)
        read_bag(work)  # it reads back before it replaces anything
    except (OSError, BagError) as exc:
        shutil.rmtree(work, ignore_errors=True)
        why = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise BagError(f"cannot repair {bag}: {why}; the bag is left as it was") from None
    damaged = file.with_name(file.name + ".damaged")
    os.replace(file, damaged)
    os.replace(work / file.name, file)
    os.replace(work / "metadata.yaml", bag / "metadata.yaml")
    work.rmdir()
    flush = _flush_interval(read_metadata(bag).get(RECORDING_METADATA, {}))
    return RepairReport(path=str(bag), repaired=True, messages_saved=kept.message_count,
                        recovered_duration_s=(t1 - t0) * 1e-9, lost_at_most_s=flush,
                        damaged_copy=str(damaged))
