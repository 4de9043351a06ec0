"""``blade-rig replay``: republish a bag's raw CDR with its original timing scaled by a rate.

Message i is due at wall time t_wall0 + (t_i − t_0 − offset)/rate. A timer on the shared spin
loop (:func:`~blade_rig_sim.ros.spinning.run_node`) publishes, at each tick, every message that
is due: never early, at most a tick late, and after a stall it catches up without dropping
anything. ``--clock`` publishes ``/clock`` from the bag's log time (instead of any recorded
``/clock``), so that ``use_sim_time`` nodes follow the replay.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.exceptions import InvalidNamespaceException, InvalidTopicNameException
from rclpy.node import Node
from rclpy.validate_topic_name import validate_topic_name
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from blade_rig_sim.bags.reader import BagMessage, read_bag
from blade_rig_sim.bags.writer import CONFIG_METADATA, CONFIG_TOPIC
from blade_rig_sim.errors import BagError, BladeRigError, InputError
from blade_rig_sim.ros.qos import LATCHED, RELIABLE_STREAM
from blade_rig_sim.ros.recorder import message_class
from blade_rig_sim.ros.spinning import run_node

NODE_NAME = "blade_rig_replay"
#: How often the replay looks for due messages [s of wall time].
TICK_S = 0.001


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
            raise InputError(f"--remap expects FROM:=TO, got {item!r}")
        try:
            validate_topic_name(dst)
        except InvalidTopicNameException as exc:
            why = str(exc).splitlines()[0].rstrip(":")
            raise InputError(f"--remap {item!r}: {why}") from None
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


class Replayer(Node):
    """Publishes ``msgs`` on their schedule, once subscribers are matched (or after
    ``wait_for_subscribers_s``)."""

    def __init__(self, msgs: list[BagMessage], opts: ReplayOptions, config: str | None) -> None:
        super().__init__(NODE_NAME)
        self.msgs, self.opts = msgs, opts
        remap = dict(opts.remap)
        if config is not None:  # announce the run's parameters, as the rig does
            self.create_publisher(String, CONFIG_TOPIC, LATCHED).publish(String(data=config))
        self.pubs: dict[str, Any] = {}
        for m in msgs:
            if m.topic in self.pubs:
                continue
            target = remap.get(m.topic, m.topic)
            try:
                self.pubs[m.topic] = self.create_publisher(message_class(m.msgtype), target,
                                                           RELIABLE_STREAM)
            except BladeRigError as exc:  # a type we cannot publish: the rest still plays
                self.pubs[m.topic] = None
                self.get_logger().warn(f"not replaying {m.topic}: {exc}")
            except (InvalidTopicNameException, InvalidNamespaceException) as exc:
                why = str(exc).splitlines()[0].rstrip(":")
                raise InputError(f"cannot publish on {target!r}: {why}") from None
        self.msgs = msgs = [m for m in msgs if self.pubs[m.topic] is not None]
        if not msgs:
            raise BagError("nothing to replay: no topic of the bag has a type that is installed")
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if opts.clock else None
        self.start_deadline = time.monotonic() + opts.wait_for_subscribers_s
        self.wall_start: float | None = None
        self.wall_end = 0.0
        self.index = 0
        self.published = 0
        self.lag_max = 0.0
        self.finished = False
        self.create_timer(TICK_S, self._tick)

    def _tick(self) -> None:
        now = time.monotonic()
        if self.wall_start is None:
            if now < self.start_deadline and not all(
                    p.get_subscription_count() for p in self.pubs.values()):
                return
            self.wall_start = now
        t0 = self.msgs[0].log_time_ns
        while self.index < len(self.msgs):
            m = self.msgs[self.index]
            due = self.wall_start + (m.log_time_ns - t0) * 1e-9 / self.opts.rate
            if due > now:
                return
            self.lag_max = max(self.lag_max, now - due)
            if self.clock_pub is not None:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
                self.clock_pub.publish(msg)
            self.pubs[m.topic].publish(m.data)
            self.published += 1
            self.index += 1
        self.wall_end = now
        if self.opts.loop:
            self.index, self.wall_start = 0, now
        else:
            self.finished = True

    def report(self, bag: Path) -> dict[str, object]:
        span = (self.msgs[-1].log_time_ns - self.msgs[0].log_time_ns) * 1e-9
        return {"bag": str(bag), "published": self.published, "bag_span_s": span,
                "ideal_wall_s": span / self.opts.rate,
                "wall_s": self.wall_end - (self.wall_start or self.wall_end),
                "max_lag_s": self.lag_max}


def main(bag: Path, opts: ReplayOptions) -> int:
    if not opts.rate > 0:
        raise InputError(f"--rate must be positive, got {opts.rate}")
    contents = read_bag(bag)
    msgs = select(contents.messages, opts)
    config = contents.metadata.get(CONFIG_METADATA, {}).get("values")
    return run_node(NODE_NAME, [NODE_NAME], lambda: Replayer(msgs, opts, config),
                    done=lambda node: node.finished,
                    on_exit=lambda node: print(json.dumps(node.report(bag))))
