"""Hostile files, command lines and faults: one clear line each, nothing lost, nothing worse."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import read_bag
from blade_rig_sim.bags.repair import repair
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.errors import BagError
from blade_rig_sim.tools.cli import main as cli

REPO = Path(__file__).resolve().parent.parent
SAMPLE = REPO / "bags/sample"


def run_cli(*args: str) -> tuple[int, str]:
    """``blade-rig ARGS`` in this process: (exit status, stderr). A traceback fails the test."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli(list(args))
    return code, err.getvalue()


def truncated(tmp: Path, size: int) -> Path:
    bag = tmp / f"cut{size}"
    shutil.copytree(SAMPLE, bag)
    (bag / "metadata.yaml").unlink()
    data = (SAMPLE / "sample_0.mcap").read_bytes()
    (bag / "sample_0.mcap").rename(bag / f"cut{size}_0.mcap")
    (bag / f"cut{size}_0.mcap").write_bytes(data[:size])
    return bag


def offsets() -> list[int]:
    size = (SAMPLE / "sample_0.mcap").stat().st_size
    return sorted({*range(0, 200), *range(200, size, 97_003), size - 1})


@pytest.mark.integration  # every tool on 230 cut files: a long end-to-end sweep
def test_every_truncation_is_repaired_or_one_clear_line(tmp_path: Path) -> None:
    outcomes: dict[str, int] = {}
    for size in offsets():
        bag = truncated(tmp_path, size)
        for command in (("bag", "info", str(bag)), ("analyze", str(bag), "--no-lyapunov"),
                        ("replay", str(bag))):
            code, err = run_cli(*command)
            assert code == 2 and len(err.strip().splitlines()) == 1, (size, command, err)
        code, err = run_cli("bag", "repair", str(bag))
        assert code in (0, 2) and (code == 0 or len(err.strip().splitlines()) == 1), (size, err)
        if code == 0:  # a repaired bag reads, with every complete chunk
            assert run_cli("bag", "info", str(bag))[0] == 0
            outcomes["repaired"] = outcomes.get("repaired", 0) + 1
        else:
            assert "nothing to salvage" in err or "not an MCAP" in err, (size, err)
            assert sorted(p.name for p in bag.iterdir()) == [f"cut{size}_0.mcap"]  # untouched
            outcomes["refused"] = outcomes.get("refused", 0) + 1
        shutil.rmtree(bag)
    assert outcomes["repaired"] >= 150 and outcomes["refused"] >= 20  # (header cut: refused)


def test_repair_keeps_every_complete_chunk_and_analyses(tmp_path: Path) -> None:
    bag = truncated(tmp_path, 2_000_000)
    report = repair(bag)
    kept = read_bag(bag)
    assert report.repaired and report.messages_saved == len(kept.messages) > 20000
    assert kept.config_values() is not None
    assert run_cli("analyze", str(bag), "--no-lyapunov", "--out", str(tmp_path / "a"))[0] == 0
    assert (bag / "cut2000000_0.mcap.damaged").stat().st_size == 2_000_000


def test_a_stale_repairing_folder_does_not_wedge_the_bag(tmp_path: Path) -> None:
    bag = truncated(tmp_path, 1_500_000)
    stale = bag.with_name(bag.name + ".repairing")
    stale.mkdir()
    (stale / "junk").write_text("left by a repair that was killed")
    assert repair(bag).repaired and not stale.exists()
    assert len(read_bag(bag).messages) > 10000


@contextlib.contextmanager
def small_disk(tmp: Path, size: str) -> Iterator[Path]:
    """A tmpfs of ``size``: a real full disk (mounting needs root; elsewhere the test is
    skipped, saying why)."""
    if os.geteuid() != 0:
        pytest.skip("a full disk is a tmpfs mounted for the test: root only")
    mount = tmp / "disk"
    mount.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount)],
                   check=True)
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


@pytest.mark.integration
def test_a_full_disk_seals_the_bag_with_what_was_written(tmp_path: Path) -> None:
    with small_disk(tmp_path, "2m") as disk:
        writer = BagWriter(disk / "full", flush_interval_s=0.05, chunk_bytes=64 * 1024,
                           compression="none")
        writer.add_topic("/joint_states", cdr.JOINT_STATE)
        writer.add_metadata("blade_rig_config", {"values": "{}"})
        data = cdr.joint_state(0, 0, ["flap", "pitch"], [0.0, 0.1], [0.0, -5.0], [1.0, 2.0])
        written = 0
        with pytest.raises(BagError, match=r"failed \(No space left on device\).*closed with"):
            for i in range(10**6):
                writer.write("/joint_states", i * 1_000_000, data)
                written += 1
        bag = read_bag(disk / "full")  # sealed: rosbags and mcap both read it
        assert 0 < len(bag.messages) <= written and (disk / "full/metadata.yaml").exists()
        assert not (disk / "full/.reserve").exists()
        # a repair finds nothing to do, and refuses cleanly where there is no room
        assert not repair(disk / "full").repaired


@pytest.mark.integration
def test_the_rig_reports_a_full_disk_and_keeps_running(tmp_path: Path) -> None:
    from tests.rig_harness import rig

    with small_disk(tmp_path, "2m") as disk, rig(
            "rig.record:=true", f"rig.bag_dir:={disk}", "rig.bag_name:=run",
            "rig.flush_interval_s:=0.2") as (proc, probe):
        assert probe.spin_until(lambda: 2 in probe.levels, 60), "no ERROR in the diagnostics"
        assert probe.diagnostics[probe.levels.index(2)]["recording"] == "false"
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n + 100, 10)  # still running
        assert proc.poll() is None
        bag = read_bag(disk / "run")
        assert len(bag.messages) > 1000 and (disk / "run/metadata.yaml").exists()


BOMB = "\n".join(
    [f"l0: &l0 [{', '.join(['lol'] * 9)}]"]
    + [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)]) + "\n"


@pytest.mark.parametrize(("content", "needle"), [
    (BOMB, "more than 16 aliases"),
    (b"\xff\xfe\x00binary", "not UTF-8"),
    ("x" * (1 << 21), "larger than 1 MiB"),
    ("/**:\n  ros__parameters:\n    airspeed_mps: [1, 2]\n", "expected a number"),
])
def test_hostile_configs_are_refused_by_their_bound(tmp_path: Path, content: str | bytes,
                                                    needle: str) -> None:
    """Each is one line naming the bound that refused it (aliases counted, bytes read at most
    1 MiB + 1), so an alias bomb is never expanded and a huge file never read whole."""
    path = tmp_path / "config.yaml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    code, err = run_cli("simulate", "--config", str(path), "--duration", "0.01")
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_a_device_as_config_is_refused_not_read() -> None:
    code, err = run_cli("simulate", "--config", "/dev/zero")
    assert code == 2 and "not a regular file" in err


@pytest.mark.parametrize(("args", "needle"), [
    (["simulate", "--duration", "1e6"], "GiB of memory"),
    (["simulate", "--duration", "1e-9"], "shorter than one step"),
    (["flutter", "--keq-ratio", "1e300"], "--keq-ratio must be within"),
    (["simulate", "--duration", "0.01", "--out", "/etc/passwd/x.npz"], "is a file"),
    (["simulate", "--duration", "0.01", "--plot", "/etc/passwd"], "is a file"),
    (["record", "-o", "/tmp/never-made", "--flush-interval", "inf"], "--flush-interval must be"),
    (["suppressor-design", "--command-weight", "nan"], "'command_weight': got nan"),
    (["suppressor-design", "--command-weight", "-1"], "'command_weight': -1 is outside"),
])
def test_impossible_requests_are_one_line(args: list[str], needle: str) -> None:
    code, err = run_cli(*args)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.integration
def test_recording_onto_a_read_only_disk_is_one_line(tmp_path: Path) -> None:
    with small_disk(tmp_path, "64k") as disk:
        subprocess.run(["mount", "-o", "remount,ro", str(disk)], check=True)
        code, err = run_cli("record", "-o", str(disk / "bag"))
        assert code == 2 and "Read-only file system" in err and list(disk.iterdir()) == []


@pytest.mark.integration
def test_a_failed_write_leaves_no_partial_file(tmp_path: Path) -> None:
    with small_disk(tmp_path, "64k") as disk:
        code, err = run_cli("simulate", "--duration", "2", "--out", str(disk / "run.npz"))
        assert code == 2 and "No space left" in err
        assert list(disk.iterdir()) == []


@pytest.mark.integration
@pytest.mark.parametrize(("param", "needle"), [
    ("airspeed_mps:=abc", "expected a number"),
    ("rig.real_time_factor:=1e-300", "outside 0 or [0.01, 100]"),
    ("rig.publish_rate_hz:=1e-320", "outside [0.1"),
    ("airspeed:=12.0", "did you mean 'airspeed_mps'"),
    ("airspeed_mps:=12", "write 12.0"),
    ("rig.bag_name:=../../escape", "must be a plain name"),
    ("rig.duration_s:=0.0004", "rig.duration_s = 0.0004 s is shorter than one step"),
])
def test_the_rig_refuses_unusable_parameters_before_it_starts(param: str, needle: str,
                                                              tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim.ros.node", "--ros-args",
                          "--params-file", str(REPO / "config/rig.yaml"), "-p", param,
                          "-p", f"rig.bag_dir:={tmp_path}", "-p", "rig.record:=true"],
                         capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and not any(tmp_path.iterdir())


@pytest.mark.integration
def test_every_refused_command_is_counted_and_the_rig_keeps_running() -> None:
    """Bad commands at a rate the rig takes, sent in bursts (as after a stall): every one is
    refused and counted, none accepted, and the rig keeps publishing. What a flood costs is
    measured in benches/bench_node.py --flood (wall time: not for a test).

    The rig takes commands best effort (so that every publisher matches). Discovery is not
    symmetric: the probe's publisher can see the rig's subscription before the subscription
    knows the publisher, and a best-effort reader drops what an unknown writer sends (seen in
    CI: exactly the first burst of 100 lost). So single commands go first until the rig has
    counted one, and the bursts are counted from where that count settles. A loaded machine
    may still drop a few in transport; each count is read once it has stood still for a
    second."""
    import math as m

    from std_msgs.msg import Float64

    from tests.rig_harness import rig

    with rig("rig.qos:=reliable") as (proc, probe):
        pub = probe.publisher(Float64, "/pitch_command")
        bad = Float64(data=m.nan)

        def rejected_now() -> int | None:
            return (int(probe.diagnostics[-1]["commands_rejected"]) if probe.diagnostics
                    else None)

        def one_taken() -> bool:
            pub.publish(bad)
            probe.spin_for(0.05)
            return (rejected_now() or 0) >= 1

        assert probe.spin_until(one_taken, 30), "the rig never counted a refused command"
        before: list[int] = []

        def quiet() -> bool:  # two reports in a row with the same count
            now = rejected_now()
            if now is not None and (not before or before[-1] != now):
                before.append(now)
                probe.diagnostics.clear()
                return False
            return now is not None

        assert probe.spin_until(quiet, 30), before
        base = before[-1]
        for _ in range(30):
            for _ in range(100):  # a burst of 100, then 100 ms for the rig to take them
                pub.publish(bad)
            probe.spin_for(0.1)
        counts: list[int] = []

        def settled() -> bool:
            if probe.diagnostics:  # one diagnostics message a second
                rejected = int(probe.diagnostics[-1]["commands_rejected"]) - base
                if not counts or counts[-1] != rejected:
                    counts.append(rejected)
                    probe.diagnostics.clear()
                    return rejected == 3000
                return True
            return False

        assert probe.spin_until(settled, 30), counts
        assert 0.97 * 3000 <= counts[-1] <= 3000, counts
        assert probe.latest_diag()["commands_accepted"] == "0"
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n + 200, 10)
        assert proc.poll() is None
