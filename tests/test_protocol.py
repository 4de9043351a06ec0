"""The protocol as data is what every door says: the user guide's tables, the session's diagnostics
and recorded topics, the QoS offered and recorded, the live view's channels, the controllers'
joint names."""

from __future__ import annotations

from pathlib import Path

import pytest

from blade_rig_sim import protocol, protocol_tables
from blade_rig_sim.bags import cdr
from blade_rig_sim.live.server import CHANNELS
from blade_rig_sim.live.wsserver import SUBPROTOCOLS
from blade_rig_sim.rig.own_bag import RECORDED_TOPICS, offered
from blade_rig_sim.ros.qos import as_metadata, profile
from tests.test_session import session

GUIDE = Path(__file__).resolve().parent.parent / "docs/guide"


def test_the_guides_tables_are_the_protocols() -> None:
    pages = {p: p.read_text() for p in sorted(GUIDE.glob("*.md"))}
    for name in protocol_tables.TABLES:
        assert any(f"<!-- protocol:{name} -->" in t for t in pages.values()), name
    for path, text in pages.items():
        assert protocol_tables.markdown_tables(text) == text, (
            f"{path.name}'s generated tables differ from blade_rig_sim/protocol.py: run "
            "'python -m blade_rig_sim.protocol_tables docs/guide/*.md'")


def test_the_diagnostics_are_the_documented_keys_all_strings() -> None:
    rig, _, _ = session()
    values = rig.diagnostics().values
    assert list(values) == list(protocol.DIAGNOSTIC_KEYS)
    assert all(isinstance(v, str) for v in values.values())


@pytest.mark.parametrize("rig_qos", ["reliable", "sensor_data"])
def test_what_a_bag_says_was_offered_is_what_the_node_offers(rig_qos: str) -> None:
    for topic in protocol.TOPICS:
        if not topic.recorded:
            continue
        recorded = offered(topic.name, rig_qos)
        if topic.direction == "in":
            assert recorded == ()
            continue
        node = as_metadata(profile(topic.qos_for(rig_qos)))  # the node's profile
        assert [{k: p[k] for k in ("reliability", "durability", "depth")} for p in recorded] \
            == [{k: node[k] for k in ("reliability", "durability", "depth")}], topic.name


def test_the_recorded_topics_and_types_are_the_protocols() -> None:
    assert {t.name: t.type for t in protocol.TOPICS if t.recorded} == RECORDED_TOPICS
    assert protocol.JOINT_STATES.type == cdr.JOINT_STATE and protocol.CLOCK.type == cdr.CLOCK


def test_the_live_channels_and_subprotocols_are_the_protocols() -> None:
    assert list(CHANNELS) == list(protocol.LIVE_CHANNELS)
    assert tuple(SUBPROTOCOLS) == protocol.SUBPROTOCOLS


def test_the_generated_tables_replace_only_their_own_text() -> None:
    text = "a\n<!-- protocol:live -->\nstale\n<!-- /protocol:live -->\nb\n"
    out = protocol_tables.markdown_tables(text)
    assert out.startswith("a\n<!-- protocol:live -->\n| channel |") and out.endswith("-->\nb\n")
    assert "stale" not in out and protocol_tables.markdown_tables(out) == out
    with pytest.raises(ValueError, match="has no"):
        protocol_tables.markdown_tables("<!-- protocol:live -->\n")
