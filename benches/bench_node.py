"""rig_node timing: real-time running and the highest real-time factor, from its diagnostics.

Starts ``rig_node`` in a child process on a private domain and reads its ``/diagnostics``:

* real_time_factor 1, 1 kHz physics, 1 kHz publishing for ``--seconds`` (default 60):
  sim/wall ratio, step lateness p50/p99/max, real time lost to stalls, CPU of the node;
* as fast as possible (real_time_factor 0), publishing every step and at 100 Hz of sim time:
  the achieved real-time factor;
* real time with the live view on, without and with a Foxglove client subscribed to every
  channel, the 3D scene's or not (``--live``): sim/wall, lateness, CPU, and the messages the
  client got;
* the ROS scene's cost a step, as fast as possible at three scene rates (``--scene``);
* real time with 64 faults of one kind acting at once, kind by kind, beside a run without
  faults, and the cost of them a step as fast as possible (``--faults``).

    python benches/bench_node.py [--seconds 60] [--live | --scene | --faults [KIND ...]]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import psutil
import rclpy
import websockets
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from blade_rig_sim.protocol import LIVE_SCENE, LIVE_TRANSFORMS
from blade_rig_sim.testing.domains import lease
from blade_rig_sim.tools.processes import ros_value

REPO = Path(__file__).resolve().parent.parent


class LiveClient(threading.Thread):
    """A Foxglove WebSocket client subscribed to every channel (but ``without``), counting what it
    gets."""

    def __init__(self, port: int, without: frozenset[str] = frozenset()) -> None:
        super().__init__(daemon=True)
        self.port, self.received, self.done = port, 0, threading.Event()
        self.without = without

    def run(self) -> None:
        asyncio.run(self._session())

    async def _session(self) -> None:
        for _ in range(100):  # the rig may still be starting
            try:
                ws = await websockets.connect(f"ws://127.0.0.1:{self.port}",
                                              subprotocols=["foxglove.sdk.v1"])
                break
            except OSError:
                await asyncio.sleep(0.1)
        async with ws:
            while not self.done.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] == "advertise":
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": c["id"], "channelId": c["id"]} for c in msg["channels"]
                            if c["topic"] not in self.without]}))
                else:
                    self.received += 1


def run(seconds: float, *params: str, client_port: int | None = None,
        client_without: frozenset[str] = frozenset(), flood_hz: float = 0.0,
        flood_value: float = math.nan, joint_subscriber: Any = None) -> dict[str, float]:
    held = lease()
    domain = held.domain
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
    received = [0]
    if joint_subscriber is not None:  # a subscriber of that QoS on /joint_states
        node.create_subscription(JointState, "/joint_states",
                                 lambda _m: received.__setitem__(0, received[0] + 1),
                                 joint_subscriber)
    client = LiveClient(client_port, client_without) if client_port is not None else None
    if client is not None:
        client.start()
    stop_flood = threading.Event()
    if flood_hz > 0:
        pub = node.create_publisher(Float64, "/pitch_command", 10)

        def flood() -> None:
            msg, t0, sent = Float64(data=flood_value), time.monotonic(), 0
            while not stop_flood.is_set():
                due = int((time.monotonic() - t0) * flood_hz)
                for _ in range(due - sent):
                    pub.publish(msg)
                sent = max(sent, due)
                time.sleep(0.001)

        threading.Thread(target=flood, daemon=True).start()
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
    stop_flood.set()
    if client is not None:
        client.done.set()
        client.join(timeout=5)
    child.send_signal(signal.SIGINT)
    child.wait(timeout=10)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    held.release()
    return {
        "sim_over_wall": (float(last["sim_time_s"]) - sim0) / (wall1 - wall0),
        "lateness_p50_ms": max(float(d["lateness_p50_ms"]) for d in window),
        "lateness_p99_ms": max(float(d["lateness_p99_ms"]) for d in window),
        "lateness_max_ms": max(float(d["lateness_max_ms"]) for d in window),
        "real_time_lost_s": float(last["real_time_lost_s"]),
        "catchup_steps": float(last["catchup_steps"]),
        "cpu_percent": 100 * ((cpu1.user + cpu1.system) - (cpu0.user + cpu0.system))
        / (wall1 - wall0),
        "live_messages_per_s": client.received / (wall1 - wall0) if client else 0.0,
        "commands_rejected": float(last["commands_rejected"]),
        "commands_accepted": float(last["commands_accepted"]),
        "joint_states_received_per_s": received[0] / (wall1 - wall0),
    }


#: One fault of each kind the ``--faults`` runs repeat 64 times, all acting from the start.
MAX_FAULT_LISTS: dict[str, dict[str, Any]] = {
    "freeplay_growth": {"kind": "freeplay_growth", "rate_degps": 0.0001},
    "dryden": {"kind": "dryden", "intensity_mps": 0.01, "scale_m": 10.0},
    "gust_1cos": {"kind": "gust_1cos", "amplitude_mps": 0.01, "for_s": 1e6},
    "servo_rate_limit": {"kind": "servo_rate_limit", "rate_limit_radps": 5.0},
    "packet_loss": {"kind": "packet_loss", "probability": 0.001},
    "stuck": {"kind": "stuck", "channel": "flap"},
    "von_karman_w": {"kind": "von_karman_w", "intensity_mps": 0.01, "scale_m": 10.0},
    "flicker_noise": {"kind": "flicker_noise", "channel": "pitch", "level_rad2_per_hz": 1e-12},
    "backlash": {"kind": "backlash", "channel": "pitch", "width_rad": 0.001},
    "delay_jitter": {"kind": "delay_jitter", "max_periods": 2},
}


def faults_table(seconds: float, kinds: list[str]) -> None:
    """64 faults of each of ``kinds`` at once: real time kept, and their cost a step."""
    base = ("case:=A", "rig.publish_rate_hz:=1000.0")
    plain_rt = run(seconds, *base, "rig.real_time_factor:=1.0")
    plain_fast = run(seconds / 2, *base, "rig.real_time_factor:=0.0")
    print(f"no faults: real time sim/wall {plain_rt['sim_over_wall']:.4f}, lateness p99 "
          f"{plain_rt['lateness_p99_ms']:.2f} ms; as fast as possible RTF "
          f"{plain_fast['sim_over_wall']:.2f}")
    for kind in kinds:
        listed = f"rig.faults:={ros_value(json.dumps([MAX_FAULT_LISTS[kind]] * 64))}"
        rt = run(seconds, *base, "rig.real_time_factor:=1.0", listed)
        fast = run(seconds / 2, *base, "rig.real_time_factor:=0.0", listed)
        cost_us = 1e3 / fast["sim_over_wall"] - 1e3 / plain_fast["sim_over_wall"]
        print(f"64 x {kind}: real time sim/wall {rt['sim_over_wall']:.4f} "
              f"({rt['sim_over_wall'] / plain_rt['sim_over_wall']:.4f} of no faults), lateness "
              f"p99 {rt['lateness_p99_ms']:.2f} ms; as fast as possible RTF "
              f"{fast['sim_over_wall']:.2f}: {cost_us:.0f} us a step for the 64", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--live", action="store_true", help="only the live-view runs")
    ap.add_argument("--qos", action="store_true",
                    help="only the stream QoS compared at 1 kHz: reliable with a tutorial-"
                         "default subscriber, sensor_data with a sensor-data one")
    ap.add_argument("--flood", action="store_true",
                    help="only real time under a 20 kHz flood of NaN, then of valid commands")
    ap.add_argument("--scene", action="store_true",
                    help="the cost of the 3D scene on ROS, as fast as possible")
    ap.add_argument("--faults", nargs="*", choices=sorted(MAX_FAULT_LISTS), default=None,
                    metavar="KIND", help="only real time with 64 faults of each kind acting at "
                    "once (of these kinds; all when none is named)")
    ns = ap.parse_args()
    if ns.faults is not None:
        faults_table(ns.seconds, ns.faults or list(MAX_FAULT_LISTS))
        return
    if ns.flood:
        for label, value in (("NaN", math.nan), ("valid", 0.0)):
            res = run(ns.seconds, "rig.real_time_factor:=1.0", flood_hz=20000.0,
                      flood_value=value)
            print(f"20 kHz flood of {label} commands, {ns.seconds:g} s: " + ", ".join(
                f"{k} {v:.3f}" for k, v in res.items() if not k.startswith("live")))
        return
    if ns.qos:
        for qos, subscriber in (("reliable", 10), ("sensor_data", qos_profile_sensor_data)):
            rt = run(ns.seconds, "rig.real_time_factor:=1.0", f"rig.qos:={qos}",
                     joint_subscriber=subscriber)
            fast = run(max(10.0, ns.seconds / 4), "rig.real_time_factor:=0.0",
                       f"rig.qos:={qos}", joint_subscriber=subscriber)
            per_step = 1e6 / (fast["sim_over_wall"] * 1000.0)
            print(f"rig.qos {qos}: real time sim/wall {rt['sim_over_wall']:.4f}, CPU "
                  f"{rt['cpu_percent']:.0f} %, lateness p99 {rt['lateness_p99_ms']:.2f} ms, "
                  f"subscriber got {rt['joint_states_received_per_s']:.0f}/s; as fast as "
                  f"possible: real-time factor {fast['sim_over_wall']:.1f} = {per_step:.0f} µs "
                  f"a step (4 publishes)")
        return
    if ns.live:
        live = ("rig.real_time_factor:=1.0", "rig.live:=true", "rig.live_port:=18901",
                "rig.live_http_port:=18902")
        scene = frozenset({LIVE_SCENE, LIVE_TRANSFORMS})
        for label, port, without in (
                ("live view on, no client", None, frozenset()),
                ("live view, one client of every channel but the 3D scene's", 18901, scene),
                ("live view, one client of every channel", 18901, frozenset())):
            res = run(ns.seconds, *live, client_port=port, client_without=without)
            print(f"{label}, {ns.seconds:g} s: " + ", ".join(
                f"{k} {v:.3f}" for k, v in res.items()))
        return
    if ns.scene:  # the ROS scene's cost a step: as fast as possible, with and without it
        for rate in ("0.0", "30.0", "1000.0"):
            res = run(ns.seconds, "rig.real_time_factor:=0.0", f"rig.scene_rate_hz:={rate}")
            print(f"rig.scene_rate_hz {rate}: real-time factor {res['sim_over_wall']:.2f} = "
                  f"{1e3 / res['sim_over_wall']:.1f} µs a step (1 kHz publishing), CPU "
                  f"{res['cpu_percent']:.0f} %")
        return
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
