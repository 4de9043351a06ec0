"""rig_node timing: real-time running and the highest real-time factor, from its diagnostics.

Starts ``rig_node`` in a child process on a private domain and reads its ``/diagnostics``:

* real_time_factor 1, 1 kHz physics, 1 kHz publishing for ``--seconds`` (default 60):
  sim/wall ratio, step lateness p50/p99/max, real time lost to stalls, CPU of the node;
* as fast as possible (real_time_factor 0), publishing every step and at 100 Hz of sim time:
  the achieved real-time factor.

    python benches/bench_node.py [--seconds 60]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

REPO = Path(__file__).resolve().parent.parent


def run(seconds: float, *params: str) -> dict[str, float]:
    domain = 90 + os.getpid() % 10
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    args = [sys.executable, "-m", "blade_rig_sim.ros.node", "--ros-args", "--params-file",
            str(REPO / "config/rig.yaml")]
    for p in params:
        args += ["-p", p]
    child = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    diags: list[dict[str, str]] = []
    node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.append({kv.key: kv.value for kv in m.status[0].values}), 10)
    while len(diags) < 2:  # skip start-up
        ex.spin_once(timeout_sec=0.1)
    proc = psutil.Process(child.pid)
    cpu0, wall0, sim0 = proc.cpu_times(), time.monotonic(), float(diags[-1]["sim_time_s"])
    start = len(diags)
    while time.monotonic() - wall0 < seconds:
        ex.spin_once(timeout_sec=0.1)
    cpu1, wall1 = proc.cpu_times(), time.monotonic()
    last = diags[-1]
    window = diags[start:]
    child.send_signal(signal.SIGINT)
    child.wait(timeout=10)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    return {
        "sim_over_wall": (float(last["sim_time_s"]) - sim0) / (wall1 - wall0),
        "lateness_p50_ms": max(float(d["lateness_p50_ms"]) for d in window),
        "lateness_p99_ms": max(float(d["lateness_p99_ms"]) for d in window),
        "lateness_max_ms": max(float(d["lateness_max_ms"]) for d in window),
        "real_time_lost_s": float(last["real_time_lost_s"]),
        "catchup_steps": float(last["catchup_steps"]),
        "cpu_percent": 100 * ((cpu1.user + cpu1.system) - (cpu0.user + cpu0.system))
        / (wall1 - wall0),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0)
    ns = ap.parse_args()
    rt = run(ns.seconds, "rig.real_time_factor:=1.0", "rig.publish_rate_hz:=1000.0")
    print(f"real time, 1 kHz physics + publishing, {ns.seconds:g} s:")
    for key, value in rt.items():
        print(f"  {key:<18} {value:10.4f}")
    short = max(10.0, ns.seconds / 4)
    every = run(short, "rig.real_time_factor:=0.0", "rig.publish_rate_hz:=1000.0")
    hundred = run(short, "rig.real_time_factor:=0.0", "rig.publish_rate_hz:=100.0")
    print(f"as fast as possible, publishing every step: real-time factor "
          f"{every['sim_over_wall']:.1f} (CPU {every['cpu_percent']:.0f} %)")
    print(f"as fast as possible, publishing at 100 Hz:  real-time factor "
          f"{hundred['sim_over_wall']:.1f} (CPU {hundred['cpu_percent']:.0f} %)")


if __name__ == "__main__":
    main()
