"""Bags on disk: round trips through our writer and both standard readers, damage and repair."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages
from rosbags.rosbag2 import Reader

from blade_rig_sim.bags import cdr as messages
from blade_rig_sim.bags.reader import bag_info, read_bag
from blade_rig_sim.bags.repair import repair
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.errors import BagError

SAMPLE = Path(__file__).resolve().parent.parent / "bags/sample"


def write_bag(path: Path, n: int = 3000, flush_s: float = 0.5) -> None:
    with BagWriter(path, flush_interval_s=flush_s) as w:
        w.add_topic("/joint_states", messages.JOINT_STATE)
        w.add_topic("/swashplate", messages.FLOAT64_ARRAY)
        w.add_metadata("blade_rig_config", {"values": json.dumps({"case": "A"})})
        for i in range(n):
            t = i * 1_000_000
            w.write("/joint_states", t, messages.joint_state(
                t // 10**9, t % 10**9, ["flap", "pitch"], [0.001 * i, -0.002 * i], [1, 2], [3, 4]))
        w.write("/swashplate", n * 1_000_000, messages.float64_array([0.0, 0.02, 62.8]))


def test_round_trip_through_rosbags_and_mcap(tmp_path: Path) -> None:
    bag = tmp_path / "b"
    write_bag(bag)
    meta = (bag / "metadata.yaml").read_text()
    assert "version: 9" in meta and "storage_identifier: mcap" in meta
    with Reader(bag) as r:
        got = [(c.topic, t, raw) for c, t, raw in r.messages()]
        assert {c.topic: c.msgcount for c in r.connections} == {"/joint_states": 3000,
                                                                "/swashplate": 1}
    assert len(got) == 3001
    decoded = messages.decode(got[1234][2], messages.JOINT_STATE)
    np.testing.assert_array_equal(decoded.position, [1.234, -2.468])  # type: ignore[attr-defined]
    ours = read_bag(bag)
    assert len(ours.messages) == 3001 and ours.config_values() == {"case": "A"}
    mcap_msgs = list(read_ros2_messages(str(bag / "b_0.mcap")))
    assert len(mcap_msgs) == 3001
    assert list(mcap_msgs[10].ros_msg.position) == [0.01, -0.02]
    info = bag_info(bag)
    assert info.message_count == 3001 and info.has_config
    assert info.topics[0].rate_hz == pytest.approx(1000.0)


def test_a_bag_is_never_overwritten(tmp_path: Path) -> None:
    write_bag(tmp_path / "b", n=10)
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "b")


def test_truncated_bag_is_refused_then_repaired(tmp_path: Path) -> None:
    bag = tmp_path / "b"
    write_bag(bag, n=6000, flush_s=0.5)
    (bag / "metadata.yaml").unlink()  # as after kill -9
    data = (bag / "b_0.mcap").read_bytes()
    (bag / "b_0.mcap").write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(BagError, match=r"damaged or truncated.*bag repair"):
        read_bag(bag)
    report = repair(bag)
    assert report.repaired and report.lost_at_most_s == 0.5
    saved = report.messages_saved
    assert 3000 < saved < 6000  # everything up to the last complete chunk
    with Reader(bag) as r:
        assert sum(1 for _ in r.messages()) == saved
    assert read_bag(bag).config_values() == {"case": "A"}  # the configuration survives
    assert repair(bag).repaired is False


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda p: None, "no such bag"),
        (lambda p: p.mkdir(), "holds no .mcap file"),
        (lambda p: p.with_suffix(".txt").write_text("x"), "not a rosbag2 directory"),
    ],
)
def test_not_bags(tmp_path: Path, make, needle: str) -> None:  # type: ignore[no-untyped-def]
    target = tmp_path / "x"
    make(target)
    path = target.with_suffix(".txt") if needle.startswith("not a") else target
    with pytest.raises(BagError, match=needle):
        bag_info(path)


def blade_rig(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "blade_rig_sim", *args],
                          capture_output=True, text=True, timeout=300, check=False)


@pytest.mark.integration
def test_bag_cli_info_and_repair(tmp_path: Path) -> None:
    bag = tmp_path / "s"
    shutil.copytree(SAMPLE, bag)
    info = json.loads(blade_rig("bag", "info", "--json", str(bag)).stdout)
    assert {t["name"] for t in info["topics"]} >= {"/joint_states", "/aero/coefficients"}
    table = blade_rig("bag", "info", str(bag)).stdout
    assert "/joint_states" in table and "Duration:" in table and "10001" in table
    data = (bag / "sample_0.mcap").read_bytes()
    (bag / "sample_0.mcap").write_bytes(data[: len(data) // 2])
    res = blade_rig("bag", "info", str(bag))
    assert res.returncode == 2 and "bag repair" in res.stderr and "Traceback" not in res.stderr
    res = blade_rig("bag", "repair", str(bag))
    assert res.returncode == 0 and json.loads(res.stdout)["messages_saved"] > 1000


def test_the_chunk_scans_stop_at_a_damaged_length() -> None:
    """Found by hypothesis (a segfault): lengths ≥ 2⁶³ read negative, tiny records outnumber
    the output arrays."""
    import struct

    import numpy as np

    from blade_rig_sim.bags.chunkscan import find_records, scan_chunk

    huge = np.frombuffer(struct.pack("<BQ", 5, 2**63 + 5) + bytes(64), np.uint8)
    tiny = np.frombuffer(struct.pack("<BQ", 5, 0) * 100, np.uint8)
    for buf in (huge, tiny):
        out = [np.empty(4, np.int64), np.empty(4, np.uint64), np.empty(4, np.int64),
               np.empty(4, np.int64)]
        assert scan_chunk(buf, *out) <= 4
        assert find_records(buf, 5, np.empty(4, np.int64), np.empty(4, np.int64)) <= 4
