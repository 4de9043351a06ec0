"""Soak: the rig in real time at 1 kHz for an hour (``--hours``), recording itself, with the
example controller closing the loop free-running and ``blade-rig record`` taking the joint
states and commands; RSS of every process sampled, every step accounted for at the end.

Not part of CI (``make soak``). Prints a table and writes ``soak.json`` into ``--out``.

    python benches/soak.py [--hours 1] [--out DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import psutil

from blade_rig_sim.bags.reader import bag_info, read_metadata
from blade_rig_sim.tools.supervisor import Child, Supervisor

REPO = Path(__file__).resolve().parent.parent
SAMPLE_EVERY_S = 10.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--out", type=Path, default=None)
    ns = ap.parse_args()
    out = ns.out or Path(tempfile.mkdtemp(prefix="blade_rig_soak_"))
    out.mkdir(parents=True, exist_ok=True)
    seconds = ns.hours * 3600
    env = dict(os.environ, ROS_DOMAIN_ID=str(60 + os.getpid() % 30),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_LOG_DIR=str(out / "roslog"))
    with Supervisor(grace_s=30.0) as supervisor:  # stops them all, however the soak ends
        def start(name: str, args: list[str], log: Path) -> Child:
            return supervisor.start(name, [sys.executable, *args], log, env)

        rig = start("the rig", ["-m", "blade_rig_sim.ros.node", "--ros-args", "--params-file",
                                str(REPO / "config/rig.yaml"), "-p", "rig.record:=true",
                                "-p", f"rig.bag_dir:={out}", "-p", "rig.bag_name:=rig",
                                "-p", f"rig.duration_s:={seconds}",
                                "-p", "rig.on_divergence:=reset"], out / "rig.log")
        time.sleep(3.0)
        # the controller follows the swashplate law from the rig's config and adds its PD term
        controller = start("the controller", ["-m", "blade_rig_sim.ros.controller",
                                              "--ros-args", "-p", "kd:=0.0005"],
                           out / "controller.log")
        recorder = start("the recorder", ["-m", "blade_rig_sim", "record", "/joint_states",
                                          "/pitch_command", "-o", str(out / "recorder")],
                         out / "recorder.log")
        procs = {"rig": rig, "controller": controller, "recorder": recorder}
        rss: dict[str, list[float]] = {name: [] for name in procs}
        t0 = time.monotonic()
        while rig.running and time.monotonic() - t0 < seconds + 120:
            for name, p in procs.items():
                with contextlib.suppress(psutil.NoSuchProcess):
                    rss[name].append(psutil.Process(p.process.pid).memory_info().rss / 2**20)
            time.sleep(SAMPLE_EVERY_S)
        wall = time.monotonic() - t0
        rig_exit = supervisor.stop([rig, controller, recorder])[0]

    info = bag_info(out / "rig")
    counts = {t.name: t.count for t in info.topics}
    steps = round(seconds * 1000)
    events = read_metadata(out / "rig").get("blade_rig_events", {})
    recorded = bag_info(out / "recorder")
    report = {
        "hours": ns.hours, "wall_s": wall, "rig_exit": rig_exit,
        "steps_expected": steps + 1, "joint_states_recorded": counts.get("/joint_states", 0),
        "pitch_commands_recorded_by_rig": counts.get("/pitch_command", 0),
        "recorder_joint_states": {t.name: t.count for t in recorded.topics}.get(
            "/joint_states", 0),
        "divergence_events": events,
        "rss_mb": {name: {"first": v[0], "max": max(v), "last": v[-1]} for name, v in rss.items()
                   if v},
    }
    (out / "soak.json").write_text(json.dumps(report, indent=2))
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
