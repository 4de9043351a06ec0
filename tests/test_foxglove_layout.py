"""The Foxglove layout in the repository opens ready: every topic, field and frame it names is on
the live view of a real rig and in the bag that rig records."""

from __future__ import annotations

import asyncio
import json
import re
from pathlib import Path
from typing import Any

import pytest
import websockets

from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.bags.writer import TYPESTORE
from tests.test_live import frames

LAYOUT = Path(__file__).resolve().parent.parent / "config/foxglove_layout.json"
#: A message path as the layout writes them: a topic, fields with array indices, and functions.
PATH = re.compile(r"(?P<topic>/[\w/]+)\."
                  r"(?P<fields>[A-Za-z_]\w*(\[\d+\])?(\.[A-Za-z_]\w*(\[\d+\])?)*)"
                  r"(?P<functions>(\.@\w+)*)")
FUNCTIONS = {".@degrees"}
FIELD = re.compile(r"(?P<name>\w+)(\[(?P<index>\d+)\])?")


def layout_names() -> tuple[set[str], set[str], set[str], set[str]]:
    """The layout's message paths, scene topics, followed frames and panel kinds."""
    layout = json.loads(LAYOUT.read_text())
    paths, scenes, frames, kinds = set(), set(), set(), set()
    for panel_id, config in layout["configById"].items():
        kinds.add(panel_id.split("!")[0])
        paths |= {p["value"] for p in config.get("paths", [])}
        if "xAxisPath" in config:
            paths.add(config["xAxisPath"]["value"])
        scenes |= set(config.get("topics", {}))
        if "followTf" in config:
            frames.add(config["followTf"])
    return paths, scenes, frames, kinds


def test_the_layout_names_only_what_this_test_can_check() -> None:
    paths, scenes, frames, kinds = layout_names()
    assert kinds == {"3D", "Plot", "Parameters"}
    for path in paths:
        match = PATH.fullmatch(path)
        assert match, f"{path}: not a path this test reads"
        functions = set(re.findall(r"\.@\w+", match["functions"]))
        assert functions <= FUNCTIONS, path
    assert scenes == {"/blade_rig/scene"} and frames == {"tunnel"}


def resolve(message: Any, fields: str) -> float:
    """The value at ``fields`` of a message: a JSON object or a decoded ROS message."""
    value = message
    for part in fields.split("."):
        field = FIELD.fullmatch(part)
        assert field, part
        value = value[field["name"]] if isinstance(value, dict) else getattr(value, field["name"])
        if field["index"] is not None:
            value = value[int(field["index"])]
    return float(value)


async def first_messages(port: int, topics: set[str], timeout_s: float) -> tuple[dict, dict]:
    """The first message of each of ``topics`` on the live view, and the server's info."""
    first: dict[str, Any] = {}
    info: dict[str, Any] = {}
    async with websockets.connect(f"ws://127.0.0.1:{port}",
                                  subprotocols=["foxglove.websocket.v1"]) as ws:
        names: dict[int, str] = {}
        async for msg in frames(ws, timeout_s, lambda: topics <= set(first)):
            if isinstance(msg, dict):
                if msg["op"] == "serverInfo":
                    info = msg
                elif msg["op"] == "advertise":
                    wanted = {c["id"]: c for c in msg["channels"] if c["topic"] in topics}
                    names.update({cid: c["topic"] for cid, c in wanted.items()})
                    info["schemas"] = {c["topic"]: c["schemaName"] for c in wanted.values()}
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": cid, "channelId": cid} for cid in wanted]}))
                continue
            subscription, body = msg
            first.setdefault(names[subscription], body)
    return first, info


@pytest.mark.integration
def test_every_topic_field_and_frame_of_the_layout_is_live_and_in_a_bag(tmp_path: Path) -> None:
    from tests.test_live import live_rig
    from tests.test_scene import FORCED

    paths, scenes, frames, _ = layout_names()
    fields = {(m["topic"], m["fields"]) for m in map(PATH.fullmatch, paths) if m}
    topics = {t for t, _ in fields} | scenes | {"/blade_rig/transforms"}
    with live_rig(*FORCED, "rig.record:=true", f"rig.bag_dir:={tmp_path}",
                  "rig.bag_name:=layout") as (_, ws_port, _):
        first, info = asyncio.run(first_messages(ws_port, topics, 30.0))
    assert topics <= set(first), f"not on the live view: {topics - set(first)}"
    assert "parameters" in info["capabilities"]  # the Parameters panel's
    for topic, chain in fields:
        assert isinstance(resolve(first[topic], chain), float)
    assert info["schemas"]["/blade_rig/scene"] == "foxglove.SceneUpdate"
    assert frames <= {t["parent_frame_id"] for t in first["/blade_rig/transforms"]["transforms"]}

    bag = Bag(tmp_path / "layout")
    recorded: dict[str, Any] = {}
    for m in bag.messages(topics):
        if m.topic not in recorded:
            recorded[m.topic] = TYPESTORE.deserialize_cdr(m.data, m.msgtype)
    assert {t for t, _ in fields} | scenes <= set(recorded), "not in the bag"
    for topic, chain in fields:
        assert isinstance(resolve(recorded[topic], chain), float)
    assert frames <= {marker.header.frame_id for marker in recorded["/blade_rig/scene"].markers}
