"""Bags from the rosbag2 world: written by the ``rosbags`` Writer with other joint orders and
names, split bags, bags without a summary, malformed ones; the classification's length rule;
a reset during a recording."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer
from rosbags.rosbag2 import Reader, StoragePlugin
from rosbags.rosbag2 import Writer as RosbagsWriter

from blade_rig_sim.analysis.classify import Classification
from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.signals import (
    JointNames,
    Recording,
    load_recording,
    load_segments,
)
from blade_rig_sim.analysis.summary import classify, summarize
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag, bag_info, read_bag
from blade_rig_sim.bags.writer import TYPESTORE, BagWriter
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.model.presets import load_config
from blade_rig_sim.protocol import CONFIG_METADATA
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.stepping.trajectory import Trajectory

BASE_NS = 1_765_000_000 * 10**9  # a real start time (December 2025)


@pytest.fixture(scope="module")
def run() -> Trajectory:
    return simulate(load_config(), 20.0)


def write_rosbags(
    path: Path, traj: Trajectory, names: Sequence[str], *, every: int = 1,
    zero_stamps: bool = False, position_only: bool = False, repeat: int = 1,
) -> Path:
    """/joint_states with ``names`` (flap and pitch wherever ``names`` puts the rig's own
    names, other joints zero), written by rosbags' Writer (rosbag2 version 9, MCAP)."""
    order = {"flap": ("beta", "beta_dot"), "pitch": ("phi", "phi_dot")}
    with RosbagsWriter(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", cdr.JOINT_STATE, typestore=TYPESTORE)
        for i in range(0, traj.t.size, every):
            pos, vel = [], []
            for n in names:
                key = {"flap": "flap", "pitch": "pitch", "b": "flap", "p": "pitch"}.get(n)
                x, xd = order[key] if key else ("", "")
                pos.append(float(traj.state(x)[i]) if key else 0.0)
                vel.append(float(traj.state(xd)[i]) if key else 0.0)
            sec, nsec = (0, 0) if zero_stamps else divmod(round(traj.t[i] * 1e9), 10**9)
            data = cdr.joint_state(sec, nsec, names, pos, [] if position_only else vel, [])
            for _ in range(repeat):
                w.write(conn, BASE_NS + round(traj.t[i] * 1e9), data)
    return path


def blade_rig(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "blade_rig_sim", *args], capture_output=True,
                          text=True, timeout=300, check=False)


def test_joints_are_found_by_name_in_any_order(tmp_path: Path, run: Trajectory) -> None:
    rig_order = summarize(load_recording(write_rosbags(tmp_path / "a", run, ["flap", "pitch"])),
                          lyapunov=False)
    swapped = load_recording(write_rosbags(tmp_path / "b", run, ["pitch", "extra", "flap"]))
    renamed = load_recording(write_rosbags(tmp_path / "c", run, ["b", "p"]),
                             JointNames.parse("flap=b,pitch=p"))
    np.testing.assert_allclose(swapped.phi, run.phi)
    for rec in (swapped, renamed):
        s = summarize(rec, lyapunov=False)
        assert (s.mu, s.mu_pp, s.motion) == (rig_order.mu, rig_order.mu_pp, rig_order.motion)
    assert rig_order.motion.startswith("periodic")  # autonomous: no forcing is recorded
    with pytest.raises(BagError, match=r"no joint 'flap' \(its joints: 'joint1', 'joint2', "
                                       r"'joint3'\).*--joints"):
        load_recording(write_rosbags(tmp_path / "d", run, ["joint1", "joint2", "joint3"]))
    for bad in ("flap", "flap=a,flap=b", "flap=x,pitch=x", "roll=a", "flap="):
        with pytest.raises(InputError):
            JointNames.parse(bad)


def test_info_counts_and_times_equal_rosbags(tmp_path: Path, run: Trajectory) -> None:
    bag = write_rosbags(tmp_path / "r", run, ["flap", "pitch"], every=7)
    info = bag_info(bag)
    with Reader(bag) as r:
        assert info.message_count == r.message_count
        assert (info.start_ns, info.end_ns + 1) == (r.start_time, r.end_time)
        assert {t.name: t.count for t in info.topics} == {c.topic: c.msgcount
                                                          for c in r.connections}


def test_a_split_bag_reads_to_its_last_file(tmp_path: Path, run: Trajectory) -> None:
    whole, split = tmp_path / "whole", tmp_path / "split"
    for path, limit in ((whole, 0.0), (split, 3.0)):
        with BagWriter(path, max_file_duration_s=limit) as bag:
            bag.add_topic("/joint_states", cdr.JOINT_STATE)
            bag.add_metadata(CONFIG_METADATA, {"values": json.dumps(dict(run.config.values))})
            for i in range(run.t.size):
                sec, nsec = divmod(round(run.t[i] * 1e9), 10**9)
                bag.write("/joint_states", BASE_NS + round(run.t[i] * 1e9), cdr.joint_state(
                    sec, nsec, ["flap", "pitch"], [run.beta[i], run.phi[i]],
                    [run.state("beta_dot")[i], run.phi_dot[i]], []))
    files = sorted(p.name for p in split.glob("*.mcap"))
    assert len(files) == 7  # 20 s in files of 3 s
    info = bag_info(split)
    assert [Path(f.path).name for f in info.files] == [f"split_{k}.mcap" for k in range(7)]
    with Reader(split) as r:
        assert info.message_count == r.message_count == run.t.size
        assert (info.start_ns, info.end_ns + 1) == (r.start_time, r.end_time)
        assert r.duration == 20 * 10**9 + 1
    a, b = load_recording(whole), load_recording(split)
    np.testing.assert_array_equal(a.phi, b.phi)
    assert b.config is not None and b.config.values == run.config.values
    (split / "metadata.yaml").unlink()  # a folder of files without metadata reads the same
    assert bag_info(split).message_count == run.t.size
    np.testing.assert_array_equal(load_recording(split).phi, a.phi)
    (split / "split_3.mcap").unlink()
    assert len(list(Bag(split).messages())) < run.t.size
    (whole / "whole_0.mcap").rename(whole / "gone.mcap")
    with pytest.raises(BagError, match=r"lists whole_0\.mcap, which is missing"):
        Bag(whole)


def test_a_file_without_a_summary_is_scanned(tmp_path: Path) -> None:
    path = tmp_path / "bare.mcap"
    with path.open("wb") as f:
        w = Writer(f, index_types=IndexType.NONE, use_statistics=False,
                   use_summary_offsets=False, repeat_channels=False, repeat_schemas=False,
                   compression=CompressionType.ZSTD)
        w.start(profile="ros2")
        sid = w.register_schema(cdr.FLOAT64, "ros2msg", b"float64 data")
        cid = w.register_channel("/x", "cdr", sid)
        for i in range(500):
            w.add_message(cid, BASE_NS + i * 10**6, cdr.float64(i), BASE_NS + i * 10**6)
        w.finish()
    info = bag_info(path)
    assert info.message_count == 500 and info.topics[0].count == 500
    assert info.duration_s == pytest.approx(0.499) and info.warnings
    assert len(read_bag(path).messages) == 500


@pytest.mark.integration
@pytest.mark.parametrize(("kind", "needle"), [
    ("position_only", "no velocity"),
    ("two", "2 message(s); at least 16"),
    ("bad_json", "stored rig configuration is not JSON"),
    ("float64", "is a std_msgs/msg/Float64, not a sensor_msgs/msg/JointState"),
])
def test_malformed_bags_are_one_line_and_exit_2(
    tmp_path: Path, run: Trajectory, kind: str, needle: str
) -> None:
    bag = tmp_path / kind
    if kind == "position_only":
        write_rosbags(bag, run, ["flap", "pitch"], position_only=True, every=10)
    elif kind == "two":
        short = simulate(load_config(), 0.001)
        write_rosbags(bag, short, ["flap", "pitch"])
    else:
        with BagWriter(bag) as w:
            if kind == "bad_json":
                w.add_metadata(CONFIG_METADATA, {"values": "{not json"})
            topic_type = cdr.FLOAT64 if kind == "float64" else cdr.JOINT_STATE
            w.add_topic("/joint_states", topic_type)
            for i in range(50):
                w.write("/joint_states", BASE_NS + i, cdr.float64(i) if kind == "float64"
                        else cdr.joint_state(0, i * 10**6, ["flap", "pitch"], [0, 0], [0, 0], []))
    res = blade_rig("analyze", str(bag), "--out", str(tmp_path / "out"))
    assert res.returncode == 2, res.stderr
    assert needle in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_unstamped_and_repeated_messages_are_said(tmp_path: Path, run: Trajectory) -> None:
    rec = load_recording(write_rosbags(tmp_path / "z", run, ["flap", "pitch"], zero_stamps=True))
    assert any("header stamps of /joint_states are all 0" in w for w in rec.warnings)
    np.testing.assert_allclose(rec.t, run.t, atol=1e-9)  # timed by the log times
    twice = load_recording(write_rosbags(tmp_path / "d", run, ["flap", "pitch"], repeat=2))
    assert twice.t.size == run.t.size and np.all(np.diff(twice.t) > 0)
    assert any("repeated stamps" in w for w in twice.warnings)


def _classes(config_overrides: dict[str, object], durations: Sequence[float]) -> list[
        tuple[Classification, np.ndarray]]:
    out = []
    config = load_config(None, config_overrides)
    for d in durations:
        rec = Recording.from_trajectory(simulate(config, DEFAULTS.transient_s + d))
        result = classify(rec, lyapunov=False)
        from blade_rig_sim.analysis.sections import external_section

        out.append((result, np.unique(np.round(external_section(rec).phi, 6))))
    return out


def test_the_class_does_not_depend_on_the_bags_length() -> None:
    """The rule: the whole transient is discarded, and a run is classified only with at least
    2·max_period + 2 section points after it (else 'unresolved', with a warning)."""
    results = _classes({}, (10.0, 20.0, 60.0))
    assert {r.motion for r, _ in results} == {"periodic-11"}
    assert len({r.evidence.distinct_points for r, _ in results}) == 1
    for _, points in results[1:]:
        np.testing.assert_allclose(points, results[0][1], atol=2e-6)
    short = Recording.from_trajectory(simulate(load_config(), 12.0))
    s = summarize(short, lyapunov=False)
    assert s.motion == "unresolved"
    assert any("needs the 10 s transient and 66 forcing periods (6.0 s)" in w for w in s.warnings)


@pytest.mark.integration
def test_a_reset_starts_a_new_segment(tmp_path: Path) -> None:
    from tests.test_session import session

    rig, out, wall = session(rig__record=True, rig__bag_dir=str(tmp_path), rig__bag_name="run")
    for ticks in (3000, 2000):
        for _ in range(ticks):
            wall.advance(1e-3)
            rig.tick()
        if ticks == 3000:
            rig.reset()
    rig.close()
    assert len(out.events) == 1 and json.loads(out.events[0])["event"] == "reset"
    segments = load_segments(tmp_path / "run")
    assert [s.segment for s in segments] == [(1, 2), (2, 2)]
    assert segments[0].t[-1] == pytest.approx(3.0)
    assert segments[1].t[0] == 0.0 and segments[1].t[-1] == pytest.approx(2.0)
    assert any("2 segments" in w for w in segments[1].warnings)
    bag = read_bag(tmp_path / "run")
    events = [m for m in bag.messages if m.topic == "/blade_rig/events"]
    assert len(events) == 1 and json.loads(cdr.decode(  # type: ignore[attr-defined]
        events[0].data, cdr.STRING).data)["event"] == "reset"
    assert "blade_rig_reset_1" in bag.metadata
    log = [m.log_time_ns for m in bag.messages if m.topic == "/joint_states"]
    assert np.all(np.diff(log) > 0)  # log time never goes back
    res = blade_rig("analyze", str(tmp_path / "run"), "--transient", "0.5", "--no-lyapunov",
                    "--out", str(tmp_path / "an"))
    assert res.returncode == 0 and "each is analysed on its own" in res.stderr, res.stderr
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    assert [s["segment"] for s in summary["segments"]] == [[1, 2], [2, 2]]
    assert (tmp_path / "an" / "segment-2" / "time_history.png").exists()


def test_a_bag_split_by_size_lists_every_file(tmp_path: Path) -> None:
    bag = tmp_path / "sized"
    with BagWriter(bag, max_file_bytes=100_000, chunk_bytes=20_000, compression="none") as w:
        w.add_topic("/x", cdr.FLOAT64)
        for i in range(20_000):
            w.write("/x", BASE_NS + i * 10**6, cdr.float64(i))
    files = [f.path for f in bag_info(bag).files]
    assert len(files) >= 3 and all(Path(f).stat().st_size < 200_000 for f in files)
    with Reader(bag) as r:
        assert r.message_count == 20_000 == sum(1 for _ in Bag(bag).messages())
