"""The user guide's tables of the rig's protocol (:mod:`blade_rig_sim.protocol`), in Markdown.

Each table is written between ``<!-- protocol:NAME -->`` and ``<!-- /protocol:NAME -->`` in the
guide's pages; ``python -m blade_rig_sim.protocol_tables docs/guide/*.md`` writes them anew, and
a test fails when a page's differ.
"""

from __future__ import annotations

from collections.abc import Sequence

from blade_rig_sim.protocol import (
    DIAGNOSTIC_KEYS,
    ENDINGS,
    LIVE_CHANNELS,
    PROFILES,
    SERVICES,
    STREAM_QOS,
    TOPICS,
    Topic,
)

__all__ = ["TABLES", "diagnostics_table", "endings_table", "live_table", "markdown_tables",
           "qos_table", "topics_table"]


def _table(header: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _qos_name(t: Topic) -> str:
    """A topic's QoS by the name of its profile in :func:`qos_table`."""
    if t.qos == "stream":
        return "stream"
    return next(name for name, q in PROFILES.items() if q == t.qos)


def topics_table() -> str:
    """The topics as a Markdown table (the user guide's); their QoS by profile name."""
    rows = [(f"`{t.name}`", "rig → you" if t.direction == "out" else "you → rig",
             f"`{t.type.replace('/msg/', '/')}`", _qos_name(t), t.content) for t in TOPICS]
    rows += [(f"`{v.name}`", "service", f"`{v.type.replace('/srv/', '/')}`", "–", v.doc)
             for v in SERVICES]
    return _table(("topic", "direction", "type", "QoS", "content (units)"), rows)


def qos_table() -> str:
    """The QoS profiles the topics table names, as a Markdown table."""
    rows = [("stream", " / ".join(f"`rig.qos: {k}`: {q.text()}" for k, q in STREAM_QOS.items()))]
    rows += [(name, q.text()) for name, q in PROFILES.items()]
    return _table(("profile", "QoS"), rows)


def diagnostics_table() -> str:
    """The diagnostics' keys and meanings as a Markdown table."""
    return _table(("key", "meaning"), [(f"`{k}`", v) for k, v in DIAGNOSTIC_KEYS.items()])


def endings_table() -> str:
    """How a run ends, with the rig's exit status, as a Markdown table."""
    return _table(("ended", "exit status", "when"),
                  [(f"`{e.name}`", str(e.status), e.doc) for e in ENDINGS.values()])


def live_table() -> str:
    """The live view's channels as a Markdown table."""
    return _table(("channel", "content"), [(f"`{k}`", v) for k, v in LIVE_CHANNELS.items()])


#: The user guide's generated tables (``docs/guide/``), between ``<!-- protocol:NAME -->`` and
#: ``<!-- /protocol:NAME -->``.
TABLES = {"topics": topics_table, "qos": qos_table, "diagnostics": diagnostics_table,
          "endings": endings_table, "live": live_table}


def markdown_tables(text: str) -> str:
    """``text`` with every generated table replaced by the protocol's current one.

    Parameters
    ----------
    text : str
        A Markdown page with generated tables between their markers.
    """
    for name, table in TABLES.items():
        start, end = f"<!-- protocol:{name} -->", f"<!-- /protocol:{name} -->"
        head, found, rest = text.partition(start)
        if not found:
            continue
        _, found_end, tail = rest.partition(end)
        if not found_end:
            raise ValueError(f"{start} has no {end}")
        text = f"{head}{start}\n{table()}\n{end}{tail}"
    return text


if __name__ == "__main__":  # python -m blade_rig_sim.protocol_tables docs/guide/*.md: new tables
    import sys
    from pathlib import Path

    for name in sys.argv[1:]:
        path = Path(name)
        path.write_text(markdown_tables(path.read_text()))
