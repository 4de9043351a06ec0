"""``blade-rig bag repair``: salvage every complete chunk of a bag's truncated MCAP files.

Each damaged file of the bag (usually the last of a split bag, after a crash) is sealed into
``NAME.repairing/`` (a stale one, left by an interrupted repair, is cleared first), and the
results are swapped in, with a fresh ``metadata.yaml`` for all files, only once they read
back: a repair that fails, for a full disk or anything else, leaves the bag as it found it.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from blade_rig_sim.bags.metadata import METADATA_FILE, FileMeta, TopicMeta, write_metadata_yaml
from blade_rig_sim.bags.reader import Bag, bag_files
from blade_rig_sim.bags.seal import Scan, seal
from blade_rig_sim.bags.writer import DEFAULT_FLUSH_INTERVAL_S, type_hash
from blade_rig_sim.errors import BagError
from blade_rig_sim.protocol import RECORDING_METADATA

__all__ = ["RepairReport", "repair"]


@dataclass(frozen=True)
class RepairReport:
    """What ``blade-rig bag repair`` did: nothing (``reason``), or what it saved and lost."""

    path: str
    repaired: bool
    reason: str = ""
    messages_saved: int = 0
    recovered_duration_s: float = 0.0
    lost_at_most_s: float = 0.0
    damaged_copies: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The report as JSON shows it, without its empty fields."""
        """The report as JSON shows it, without its empty fields."""
        return {k: v for k, v in asdict(self).items() if v not in ("", ()) or k == "path"}


def _readable(file: Path) -> bool:
    """Whether every record of ``file`` reads."""
    try:
        for _ in Bag(file).messages():
            pass
    except BagError:
        return False
    return True


def _flush_interval(recording: dict[str, str]) -> float:
    """The writer's flush interval from its metadata, or the default if it is unreadable."""
    try:
        value = float(recording.get("flush_interval_s", DEFAULT_FLUSH_INTERVAL_S))
    except ValueError:
        return DEFAULT_FLUSH_INTERVAL_S
    return value if math.isfinite(value) and value > 0 else DEFAULT_FLUSH_INTERVAL_S


def _metadata_of(bag: Bag, into: Path) -> None:
    """``metadata.yaml`` for the files of ``bag``, written into ``into``."""
    write_metadata_yaml(
        into, [FileMeta(f.path.name, f.start_ns, f.end_ns, f.message_count) for f in bag.files],
        [TopicMeta(t.name, t.type, t.count, t.qos, type_hash(t.type))
         for t in bag.topics.values()])


def repair(path: str | Path) -> RepairReport:
    """Salvage the complete chunks (and the metadata records) of a bag's truncated files.

    Each damaged file is kept as ``*.mcap.damaged``. Returns what was saved and lost.

    Parameters
    ----------
    path : str or Path
        The bag (a rosbag2 directory or one .mcap file).
    """
    bag = Path(path)
    if bag.is_file():
        raise BagError("repair works on a bag directory")
    files, _ = bag_files(bag)
    damaged = [f for f in files if not _readable(f)]
    if not damaged and (bag / METADATA_FILE).exists():
        return RepairReport(path=str(bag), repaired=False, reason="the bag is intact")
    work = bag.with_name(bag.name + ".repairing")
    shutil.rmtree(work, ignore_errors=True)  # a stale one from an interrupted repair
    kept: list[Scan] = []
    try:
        work.mkdir()
        for f in damaged:
            kept.append(seal(f, into=work / f.name))
            if not _readable(work / f.name):  # it reads back before it replaces anything
                raise BagError(f"{f.name} does not read back after sealing")
    except (OSError, BagError) as exc:
        shutil.rmtree(work, ignore_errors=True)
        why = exc.strerror if isinstance(exc, OSError) else str(exc)
        raise BagError(f"cannot repair {bag}: {why}; the bag is left as it was") from None
    copies = []
    for f in damaged:
        copies.append(f.with_name(f.name + ".damaged"))
        os.replace(f, copies[-1])
        os.replace(work / f.name, f)
    repaired = Bag(bag)  # the files listed before, or (without metadata.yaml) the *.mcap
    _metadata_of(repaired, work)
    os.replace(work / METADATA_FILE, bag / METADATA_FILE)
    work.rmdir()
    flush = _flush_interval(repaired.mcap_metadata().get(RECORDING_METADATA, {}))
    ranges = [k.time_range_ns() for k in kept]
    return RepairReport(
        path=str(bag), repaired=True, messages_saved=sum(k.message_count for k in kept),
        recovered_duration_s=sum(t1 - t0 for t0, t1 in ranges) * 1e-9, lost_at_most_s=flush,
        damaged_copies=tuple(str(c) for c in copies))
