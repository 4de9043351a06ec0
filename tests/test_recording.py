"""The rig recording itself: a 20 s run at 1 kHz lands whole in the bag; kill -9 loses ≤ 1 flush."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages
from rosbags.rosbag2 import Reader

from blade_rig_sim.bags import cdr as messages
from blade_rig_sim.bags.reader import read_bag
from blade_rig_sim.bags.repair import repair
from tests.rig_harness import rig, stamp_s

pytestmark = pytest.mark.integration  # real processes, ROS or a browser


def test_twenty_seconds_at_1_khz_round_trip(tmp_path: Path) -> None:
    params = ("rig.record:=true", f"rig.bag_dir:={tmp_path}", "rig.bag_name:=run",
              "rig.duration_s:=20.0", "rig.real_time_factor:=4.0")
    with rig(*params) as (proc, probe):
        assert probe.spin_until(lambda: proc.poll() is not None, 60)
        assert proc.returncode == 0  # stops by itself at 20 s and closes the bag
        received = {stamp_s(m): m for m in probe.joints}
        err = proc.communicate()[1]
    assert "closed" in err and "Traceback" not in err
    bag = tmp_path / "run"
    with Reader(bag) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        joints = [(t, messages.decode(raw, c.msgtype)) for c, t, raw in r.messages()
                  if c.topic == "/joint_states"]
    for topic in ("/joint_states", "/aero/coefficients", "/pitch/applied", "/clock"):
        assert counts[topic] == 20001  # every published step, t = 0 … 20 s
    stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in joints])
    assert np.all(np.diff(stamps) > 0)
    by_stamp = {round(s, 6): m for s, (_, m) in zip(stamps, joints, strict=True)}
    assert len(received) > 1000
    for s, live in list(received.items())[::50]:
        np.testing.assert_array_equal(by_stamp[round(s, 6)].position, live.position)
    assert sum(1 for _ in read_ros2_messages(str(bag / "run_0.mcap"))) == sum(counts.values())
    assert read_bag(bag).config_values()["rig.duration_s"] == 20.0  # type: ignore[index]


def test_kill_9_loses_at_most_one_flush_interval(tmp_path: Path) -> None:
    params = ("rig.record:=true", f"rig.bag_dir:={tmp_path}", "rig.bag_name:=crash",
              "rig.flush_interval_s:=0.5", "rig.qos:=reliable")
    with rig(*params) as (proc, probe):
        assert probe.spin_until(lambda: bool(probe.joints) and stamp_s(probe.joints[-1]) > 3.0)
        proc.kill()
        proc.wait()
        last_seen = stamp_s(probe.joints[-1])
    bag = tmp_path / "crash"
    assert not (bag / "metadata.yaml").exists()
    report = repair(bag)
    assert report.repaired and report.lost_at_most_s == 0.5
    saved = read_bag(bag)
    joints = [messages.decode(m.data, m.msgtype) for m in saved.messages
              if m.topic == "/joint_states"]
    last_saved = max(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # type: ignore[attr-defined]
                     for m in joints)
    assert last_saved >= last_seen - 0.5 - 0.05
    assert saved.config_values() is not None
    assert len(joints) == math.floor(last_saved * 1000 + 1e-6) + 1  # nothing missing before it
    assert min(m.log_time_ns for m in saved.messages) > 1.7e18  # log times are real: 2023 on
