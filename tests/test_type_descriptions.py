"""A peer's type description, as the recorder receives it (real GetTypeDescription responses):
bounded in size, checked as ROS type names, never able to forge a schema's separators; and a
second, different description of a type already recorded is refused, not silently merged."""

from __future__ import annotations

from pathlib import Path

import pytest
from type_description_interfaces.msg import (
    IndividualTypeDescription,
    TypeDescription,
    TypeSource,
)
from type_description_interfaces.srv import GetTypeDescription

from blade_rig_sim.bags.reader import read_bag
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.ros.graph_recorder import MAX_DEFINITION_BYTES, definition_from_sources

POINT = "float64 x\nfloat64 y\n"


def response(main: str, sources: dict[str, str], refs: tuple[str, ...] = ()) -> object:
    r = GetTypeDescription.Response(successful=True)
    r.type_description = TypeDescription(
        type_description=IndividualTypeDescription(type_name=main),
        referenced_type_descriptions=[IndividualTypeDescription(type_name=n) for n in refs])
    r.type_sources = [TypeSource(type_name=n, encoding="msg", raw_file_contents=text)
                      for n, text in sources.items()]
    return r


def test_a_sound_description_becomes_the_schema() -> None:
    r = response("acme/msg/Pair", {"acme/msg/Pair": "acme/Point a\nacme/Point b\n",
                                   "acme/msg/Point": POINT}, ("acme/msg/Point",))
    text = definition_from_sources(r, "acme/msg/Pair")
    assert text is not None and text.splitlines()[:3] == ["acme/Point a", "acme/Point b", "=" * 80]
    assert "MSG: acme/msg/Point" in text


@pytest.mark.parametrize(("r", "needle"), [
    (response("acme/msg/Other", {"acme/msg/Other": POINT}), "not acme/msg/Pair"),
    (response("acme/msg/Pair", {"acme/msg/Pair": POINT,
                                "x\nMSG: sensor_msgs/msg/JointState": POINT},
              ("x\nMSG: sensor_msgs/msg/JointState",)), "is not a ROS message type name"),
    (response("acme/msg/Pair", {"acme/msg/Pair": POINT + "MSG: sensor_msgs/msg/JointState\n"}),
     "separates types"),
    (response("acme/msg/Pair", {"acme/msg/Pair": POINT + "=" * 80 + "\n"}), "separates types"),
    (response("acme/msg/Pair", {"acme/msg/Pair": "float64 x\n" * (MAX_DEFINITION_BYTES // 8)}),
     "KiB a schema may have"),
])
def test_a_hostile_description_is_refused(r: object, needle: str) -> None:
    with pytest.raises(InputError, match=needle):
        definition_from_sources(r, "acme/msg/Pair")


def test_a_description_without_sources_is_none() -> None:
    assert definition_from_sources(response("acme/msg/Pair", {}), "acme/msg/Pair") is None


def test_two_descriptions_of_one_type_are_not_merged(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag") as bag:
        bag.add_topic("/a", "acme/msg/Pair", definition=POINT)
        bag.add_topic("/b", "acme/msg/Pair", definition=POINT)  # the same: fine
        with pytest.raises(BagError, match="described otherwise than on /a"):
            bag.add_topic("/c", "acme/msg/Pair", definition="float64 z\n")
    assert set(read_bag(tmp_path / "bag").topics) == {"/a", "/b"}
