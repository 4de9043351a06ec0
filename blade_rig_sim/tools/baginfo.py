"""``blade-rig bag info``: the human-readable page, laid out like ``ros2 bag info``."""

from __future__ import annotations

import datetime as dt
import math

from blade_rig_sim.bags.metadata import QosDict
from blade_rig_sim.bags.reader import BagInfo

__all__ = ["info_table"]


def _size(n: int) -> str:
    if n < 1024:
        return f"{n} B"
    exponent = min(3, int(math.log(n, 1024)))
    return f"{n / 1024**exponent:.1f} {('KiB', 'MiB', 'GiB')[exponent - 1]}"


def _time(ns: int) -> str:
    sec, nsec = divmod(ns, 1_000_000_000)
    when = dt.datetime.fromtimestamp(sec, tz=dt.UTC)
    return f"{when:%b %d %Y %H:%M:%S}.{nsec:09d} UTC ({sec}.{nsec:09d})"


def _qos(profiles: list[QosDict]) -> str:
    if not profiles:
        return "-"
    return "; ".join(f"{p.get('reliability', '?')}, {p.get('durability', '?')}, "
                     f"depth {p.get('depth', '?')}" for p in profiles)


def info_table(info: BagInfo) -> str:
    """The ``bag info`` table of a bag.

    Files, size, duration, start and end, messages, then a row per topic (those without messages
    too): type, count, rate and the offered QoS.

    Parameters
    ----------
    info : BagInfo
        What :func:`~blade_rig_sim.bags.reader.bag_info` found.
    """
    lines = [
        f"Files:             {', '.join(f.path for f in info.files)}",
        f"Bag size:          {_size(info.size_bytes)}",
        "Storage id:        mcap",
        f"Duration:          {info.duration_s:.9f} s",
        f"Start:             {_time(info.start_ns)}",
        f"End:               {_time(info.end_ns)}",
        f"Messages:          {info.message_count}",
        f"Rig configuration: {'stored' if info.has_config else 'none'}",
        "",
    ]
    rows = [("Topic", "Type", "Count", "Rate [Hz]", "QoS offered")] + [
        (t.name, t.type, str(t.count), f"{t.rate_hz:.1f}", _qos(t.qos)) for t in info.topics]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for r in rows:
        cells = [r[0].ljust(widths[0]), r[1].ljust(widths[1]), r[2].rjust(widths[2]),
                 r[3].rjust(widths[3]), r[4]]
        lines.append("  ".join(cells).rstrip())
    lines += [f"warning: {w}" for w in info.warnings]
    return "\n".join(lines)
