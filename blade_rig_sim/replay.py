"""``blade-rig replay``: republish a bag's raw CDR with its original timing scaled by a rate.

Message i is published at wall time t_wall0 + (t_i − t_0 − offset)/rate, never earlier; after a
stall it catches up without dropping anything. ``--clock`` publishes ``/clock`` from the bag's
log time (instead of any recorded ``/clock``), so that ``use_sim_time`` nodes follow the replay.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from blade_rig_sim.bagio import CONFIG_METADATA, CONFIG_TOPIC, BagError, BagMessage, read_bag
from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.qos import LATCHED, RELIABLE_STREAM
from blade_rig_sim.recorder import message_class

_SLEEP_SLACK_S = 0.0005


@dataclass(frozen=True, kw_only=True)
class ReplayOptions:
    rate: float = 1.0
    loop: bool = False
    clock: bool = False
    topics: tuple[str, ...] = ()
    remap: tuple[tuple[str, str], ...] = ()
    start_offset_s: float = 0.0
    wait_for_subscribers_s: float = 2.0


def parse_remaps(items: Sequence[str]) -> tuple[tuple[str, str], ...]:
    pairs = []
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise BladeRigError(f"--remap expects FROM:=TO, got {item!r}")
        pairs.append((src, dst))
    return tuple(pairs)


def select(messages: list[BagMessage], opts: ReplayOptions) -> list[BagMessage]:
    chosen = [m for m in messages if not opts.topics or m.topic in opts.topics]
    if opts.clock:
        chosen = [m for m in chosen if m.topic != "/clock"]
    if not chosen:
        raise BagError("nothing to replay: no message on the selected topics")
    chosen.sort(key=lambda m: m.log_time_ns)
    start = chosen[0].log_time_ns + int(opts.start_offset_s * 1e9)
    chosen = [m for m in chosen if m.log_time_ns >= start]
    if not chosen:
        raise BagError(f"--start-offset {opts.start_offset_s} s is past the end of the bag")
    return chosen


def replay(bag: Path, opts: ReplayOptions) -> dict[str, object]:
    if not opts.rate > 0:
        raise BladeRigError(f"--rate must be positive, got {opts.rate}")
    contents = read_bag(bag)
    msgs = select(contents.messages, opts)
    remap = dict(opts.remap)
    rclpy.init(args=["blade_rig_replay"])
    node = Node("blade_rig_replay")
    qos = RELIABLE_STREAM
    config = contents.metadata.get(CONFIG_METADATA, {}).get("values")
    if config is not None:  # announce the run's parameters, as the rig does
        node.create_publisher(String, CONFIG_TOPIC, LATCHED).publish(String(data=config))
    pubs = {}
    for m in msgs:
        if m.topic not in pubs:
            pubs[m.topic] = node.create_publisher(message_class(m.msgtype),
                                                  remap.get(m.topic, m.topic), qos)
    clock_pub = node.create_publisher(Clock, "/clock", 10) if opts.clock else None
    published = 0
    lag_max = 0.0
    wall_start = wall_end = 0.0
    try:
        deadline = time.monotonic() + opts.wait_for_subscribers_s
        while time.monotonic() < deadline and not all(
                p.get_subscription_count() for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.01)
        while True:
            wall_start = time.monotonic()
            t0 = msgs[0].log_time_ns
            for m in msgs:
                due = wall_start + (m.log_time_ns - t0) * 1e-9 / opts.rate
                now = time.monotonic()
                if due - now > _SLEEP_SLACK_S:
                    time.sleep(due - now - _SLEEP_SLACK_S)
                while time.monotonic() < due:
                    pass
                lag_max = max(lag_max, time.monotonic() - due)
                if clock_pub is not None:
                    msg = Clock()
                    msg.clock.sec, msg.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
                    clock_pub.publish(msg)
                pubs[m.topic].publish(m.data)
                published += 1
            wall_end = time.monotonic()
            if not opts.loop or not rclpy.ok():
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    span = (msgs[-1].log_time_ns - msgs[0].log_time_ns) * 1e-9
    return {"bag": str(bag), "published": published, "bag_span_s": span,
            "ideal_wall_s": span / opts.rate, "wall_s": wall_end - wall_start,
            "max_lag_s": lag_max}


def main(bag: Path, opts: ReplayOptions) -> int:
    print(json.dumps(replay(bag, opts)))
    return 0
