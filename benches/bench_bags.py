"""A long recording through the bag tools: a generated 1-hour, 1 kHz rig bag.

Generates the bag (the default case-C run, three JointState topics as the rig records them,
real log times) with the compiled stepper, then runs each tool in a child process and prints
its wall time and peak RSS against the goals of issue #11: ``bag info`` (≤ 2 s, ≤ 150 MB),
``replay --start-offset`` to the last second (first message out ≤ 1 s), a streaming replay of
the whole hour for a while (≤ 300 MB), and ``analyze`` (≤ 30 s, ≤ 2 GB). Also prints the
rig-side recording cost: the in-process serialisation of one step's messages.

    python benches/bench_bags.py [--hours 1.0] [--keep DIR] [--reuse BAG]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from blade_rig_sim.bags import cdr as messages
from blade_rig_sim.bags.cdr import joint_state_layout
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.model.presets import load_config
from blade_rig_sim.protocol import CONFIG_METADATA
from blade_rig_sim.stepping.stepper import Stepper
from blade_rig_sim.stepping.trajectory import Trajectory

CHUNK = 100_000


CHILD_RSS = ("import resource, subprocess, sys, time; t = time.perf_counter(); "
             "r = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
             "print('MEASURED', time.perf_counter() - t, "
             "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, r.returncode); "
             "print(r.stdout); print(r.stderr, file=sys.stderr)")


def measure(args: list[str], env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Wall time [s], peak RSS [MB] and stdout of one child process."""
    res = subprocess.run([sys.executable, "-c", CHILD_RSS, *args], capture_output=True,
                         text=True, check=True, env=env)
    line, _, out = res.stdout.partition("\n")
    _, seconds, rss_kb, code = line.split()
    if code != "0":
        raise SystemExit(f"{args} failed: {res.stderr}")
    return float(seconds), int(rss_kb) / 1e3, out


def template(names: list[str]) -> tuple[np.ndarray, tuple[int, tuple[int, int, int]]]:
    k = len(names)
    data = messages.joint_state(0, 0, names, [0.0] * k, [0.0] * k, [0.0] * k)
    layout = joint_state_layout(data)
    assert layout is not None
    return np.frombuffer(data, dtype=np.uint8), (k, layout.offsets)


def generate(path: Path, hours: float) -> int:
    import json

    cfg = load_config()
    stepper = Stepper(cfg)
    n_total = round(hours * 3600 / cfg.dt_s)
    n = cfg.model.n_strips
    topics = {
        "/joint_states": ["flap", "pitch"],
        "/aero/coefficients": [f"strip_{i + 1}" for i in range(n)] + ["section"],
        "/pitch/applied": ["theta_con"],
    }
    temps = {t: template(names) for t, names in topics.items()}
    written = 0
    base = time.time_ns()  # log times are real, as the rig writes them
    with BagWriter(path) as bag:
        for t in topics:
            bag.add_topic(t, messages.JOINT_STATE)
        bag.add_metadata(CONFIG_METADATA, {"values": json.dumps(dict(cfg.values))})
        step = 0
        while step < n_total:
            m = min(CHUNK, n_total - step)
            run = stepper.record(m)
            rows = slice(1, m + 1) if step else slice(0, m + 1)
            idx = np.arange(step + (1 if step else 0), step + m + 1)

            def col(*labels: str, run: Trajectory = run, rows: slice = rows) -> np.ndarray:
                return np.column_stack([run.output(x)[rows] if x in run.output_labels
                                        else run.state(x)[rows] for x in labels])

            alpha = col(*(f"alpha_{i + 1}" for i in range(n)))
            fields = {
                "/joint_states": (col("beta", "phi"), col("beta_dot", "phi_dot"),
                                  col("flap_moment", "pitch_moment")),
                "/aero/coefficients": (
                    np.column_stack([alpha, alpha.mean(axis=1)]),
                    col(*(f"cl_{i + 1}" for i in range(n)), "cl_section"),
                    col(*(f"cm_{i + 1}" for i in range(n)), "cm_section")),
                "/pitch/applied": (col("theta_con"), col("theta_con_dot"),
                                   col("theta_con_ddot")),
            }
            t_ns = idx * round(cfg.dt_s * 1e9)
            for topic, (pos, vel, eff) in fields.items():
                tmpl, (k, offs) = temps[topic]
                block = np.tile(tmpl, (idx.size, 1))
                stamp = np.column_stack([t_ns // 10**9, t_ns % 10**9]).astype("<u4")
                block[:, 4:12] = stamp.view(np.uint8).reshape(idx.size, 8)
                for off, arr in zip(offs, (pos, vel, eff), strict=True):
                    block[:, off:off + 8 * k] = np.ascontiguousarray(arr, "<f8").view(
                        np.uint8).reshape(idx.size, 8 * k)
                for row, tn in zip(block, t_ns, strict=True):
                    bag.write(topic, base + int(tn), row.tobytes())
                    written += 1
            step += m
    return written


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--keep", type=Path, help="keep the generated bag here")
    ap.add_argument("--reuse", type=Path, help="analyse this bag instead of generating one")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp())
    if args.reuse:
        bag = args.reuse
        info = yaml.safe_load((bag / "metadata.yaml").read_text())
        count = int(info["rosbag2_bagfile_information"]["message_count"])
    else:
        bag = tmp / "long"
        t0 = time.perf_counter()
        count = generate(bag, args.hours)
        gen = time.perf_counter() - t0
        size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
        print(f"generated {count:,} messages ({args.hours:g} h at 1 kHz), {size:.0f} MB, "
              f"in {gen:.0f} s")

    cli = [sys.executable, "-m", "blade_rig_sim"]
    seconds, rss, _ = measure([*cli, "bag", "info", "--json", str(bag)])
    print(f"bag info: {seconds:.2f} s wall (goal ≤ 2 s), peak RSS {rss:.0f} MB (goal ≤ 150 MB)")

    env = dict(os.environ, ROS_DOMAIN_ID=str(50 + os.getpid() % 40),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_LOG_DIR", str(tmp / "ros"))
    last = args.hours * 3600 - 1.0
    seconds, rss, out = measure([*cli, "replay", str(bag), "--start-offset", str(last),
                                 "--wait-for-subscribers", "0"], env)
    report = json.loads(out)
    print(f"replay of the last second: first message read {report['first_message_read_s']:.2f}"
          f" s and out {report['first_message_out_s']:.2f} s after the start (goal ≤ 1 s), "
          f"{report['published']:,} messages, {seconds:.1f} s wall, peak RSS {rss:.0f} MB")
    timed = ("import subprocess, sys, signal; p = subprocess.Popen(sys.argv[1:]); "
             "import time; time.sleep(20); p.send_signal(signal.SIGINT); sys.exit(p.wait())")
    seconds, rss, out = measure([sys.executable, "-c", timed, *cli, "replay", str(bag),
                                 "--rate", "100"], env)
    print(f"replay of the whole hour at ×100, stopped after 20 s: peak RSS {rss:.0f} MB "
          f"(goal ≤ 300 MB, whatever the length); {json.loads(out)['published']:,} published")

    seconds, rss, _ = measure([*cli, "analyze", str(bag), "--out", str(tmp / "out")])
    print(f"analyze: {seconds:.1f} s wall (goal ≤ 30 s), peak RSS {rss / 1e3:.2f} GB "
          f"(goal ≤ 2 GB), {count / seconds:,.0f} messages/s")

    # the rig's own encoding cost per step: 3 JointStates + Clock, packed as the rig packs them
    t0 = time.perf_counter()
    for i in range(2000):
        messages.joint_state(0, i, ["flap", "pitch"], [0.1, 0.2], [0.0, 1.0], [2.0, 3.0])
        messages.joint_state(0, i, ["s1", "s2", "s3", "s4", "section"], [0.1] * 5, [0.2] * 5,
                             [0.3] * 5)
        messages.joint_state(0, i, ["theta_con"], [0.1], [0.2], [0.3])
        messages.clock(0, i)
    per_step = (time.perf_counter() - t0) / 2000 * 1e6
    print(f"rig recording: {per_step:.1f} µs of encoding per 1 kHz step "
          f"({per_step / 10:.1f} % of a core at 1 kHz)")
    if args.keep and not args.reuse:
        shutil.move(str(bag), args.keep)
    shutil.rmtree(tmp, ignore_errors=True)
    print("peak RSS of this process (generation):",
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB")


if __name__ == "__main__":
    main()
