"""``blade-rig replay``: republish a bag's raw CDR with its original timing scaled by a rate.

The bag is streamed chunk by chunk (memory does not grow with its length) and
``--start-offset`` seeks through the chunk index, so the last second of an hour starts at
once. Each topic is offered with the QoS its publishers offered when it was recorded
(latched topics latched again), reliable.

Message i is due at wall time t_wall0 + (t_i − t_0 − offset)/rate. A timer on the shared spin
loop (:func:`~blade_rig_sim.ros.spinning.run_node`) publishes, at each tick, every message that
is due: never early, at most a tick late, and after a stall it catches up without dropping
anything. ``--clock`` publishes ``/clock`` from the bag's log time (instead of any recorded
``/clock``), so that ``use_sim_time`` nodes follow the replay.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.exceptions import InvalidNamespaceException, InvalidTopicNameException
from rclpy.node import Node
from rclpy.validate_topic_name import validate_topic_name
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from blade_rig_sim import protocol
from blade_rig_sim.bags.metadata import QosDict
from blade_rig_sim.bags.reader import Bag, BagMessage
from blade_rig_sim.errors import BagError, BladeRigError, InputError
from blade_rig_sim.protocol import CONFIG_METADATA, CONFIG_TOPIC
from blade_rig_sim.ros.interfaces import message_class
from blade_rig_sim.ros.qos import LATCHED, RECORDING_DEPTH, from_metadata
from blade_rig_sim.ros.spinning import run_node

__all__ = ["NODE_NAME", "TICK_S", "ReplayOptions", "Replayer", "main", "parse_remaps", "plan"]


NODE_NAME = "blade_rig_replay"
#: How often the replay looks for due messages [s of wall time].
TICK_S = 0.001


@dataclass(frozen=True, kw_only=True)
class ReplayOptions:
    """How ``blade-rig replay`` plays a bag: rate, loop, clock, topics, remaps, start offset [s]."""

    rate: float = 1.0
    loop: bool = False
    clock: bool = False
    topics: tuple[str, ...] = ()
    remap: tuple[tuple[str, str], ...] = ()
    start_offset_s: float = 0.0
    wait_for_subscribers_s: float = 2.0


def parse_remaps(items: Sequence[str]) -> tuple[tuple[str, str], ...]:
    """``FROM:=TO`` remaps as pairs; anything else is refused with one line.

    Parameters
    ----------
    items : sequence of str
        The remaps.
    """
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


@dataclass(frozen=True)
class _Plan:
    """What is replayed: topics (name → type, recorded QoS) and the log time it starts at."""

    topics: dict[str, tuple[str, tuple[QosDict, ...]]]
    start_ns: int
    end_ns: int


def plan(bag: Bag, opts: ReplayOptions) -> _Plan:
    """The topics with messages and the start, from the summaries alone.

    The topics are those of ``opts.topics``, without ``/clock`` when the replay makes its own.

    Parameters
    ----------
    bag : Bag
        The open bag.
    opts : ReplayOptions
        How to replay it.
    """
    chosen = {t.name: t for t in bag.topics.values() if t.count
              and (not opts.topics or t.name in opts.topics)
              and not (opts.clock and t.name == protocol.CLOCK.name)}
    if not chosen:
        raise BagError("nothing to replay: no message on the selected topics")
    firsts = [t.first_ns for t in chosen.values() if t.first_ns is not None]
    lasts = [t.last_ns for t in chosen.values() if t.last_ns is not None]
    if not firsts or not lasts:
        raise BagError("nothing to replay: the summary gives the selected topics no log "
                       f"times (damaged indexes; try 'blade-rig bag repair {bag.path}')")
    first, last = min(firsts), max(lasts)
    start = first + int(opts.start_offset_s * 1e9)
    if start > last:
        raise BagError(f"--start-offset {opts.start_offset_s} s is past the end of the bag "
                       f"({(last - first) * 1e-9:.3f} s)")
    return _Plan({n: (t.type, t.qos) for n, t in chosen.items()}, start, last)


class Replayer(Node):
    """Publishes the bag's messages on their schedule, streamed from the files.

    It starts once subscribers are matched, or after ``wait_for_subscribers_s``.

    Parameters
    ----------
    bag : Bag
        The open bag.
    opts : ReplayOptions
        How to replay it.
    """

    def __init__(self, bag: Bag, opts: ReplayOptions) -> None:
        super().__init__(NODE_NAME)
        self.bag, self.opts = bag, opts
        self.plan = plan(bag, opts)
        remap = dict(opts.remap)
        config = bag.mcap_metadata().get(CONFIG_METADATA, {}).get("values")
        if config is not None:  # announce the run's parameters, as the rig does
            self.create_publisher(String, CONFIG_TOPIC, LATCHED).publish(String(data=config))
        self.pubs: dict[str, Any] = {}
        for topic, (msgtype, qos) in self.plan.topics.items():
            target = remap.get(topic, topic)
            try:
                self.pubs[topic] = self.create_publisher(
                    message_class(msgtype), target, from_metadata(qos, RECORDING_DEPTH))
            except BladeRigError as exc:  # a type we cannot publish: the rest still plays
                self.get_logger().warn(f"not replaying {topic}: {exc}")
            except (InvalidTopicNameException, InvalidNamespaceException) as exc:
                why = str(exc).splitlines()[0].rstrip(":")
                raise InputError(f"cannot publish on {target!r}: {why}") from None
        if not self.pubs:
            raise BagError("nothing to replay: no topic of the bag has a type that is installed")
        self.clock_pub = (self.create_publisher(Clock, protocol.CLOCK.name, 10) if opts.clock
                          else None)
        self.start_deadline = time.monotonic() + opts.wait_for_subscribers_s
        self.wall_start: float | None = None
        self.wall_end = 0.0
        self._stream = self._messages()
        self._next: BagMessage | None = next(self._stream, None)
        self.first_read = time.monotonic()  # the seek is done
        self.t0 = self._next.log_time_ns if self._next is not None else self.plan.start_ns
        self.first_out: float | None = None
        self.published = 0
        self.lag_max = 0.0
        self.finished = False
        self.create_timer(TICK_S, self._tick)

    def _messages(self) -> Iterator[BagMessage]:
        return self.bag.messages(topics=list(self.pubs), start_ns=self.plan.start_ns)

    def _tick(self) -> None:
        now = time.monotonic()
        if self.wall_start is None:
            if now < self.start_deadline and not all(
                    p.get_subscription_count() for p in self.pubs.values()):
                return
            self.wall_start = now
        while self._next is not None:
            m = self._next
            due = self.wall_start + (m.log_time_ns - self.t0) * 1e-9 / self.opts.rate
            if due > now:
                return
            self.lag_max = max(self.lag_max, now - due)
            if self.clock_pub is not None:
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = divmod(m.log_time_ns, 1_000_000_000)
                self.clock_pub.publish(msg)
            self.pubs[m.topic].publish(m.data)
            self.published += 1
            if self.first_out is None:
                self.first_out = now
            self._next = next(self._stream, None)
        self.wall_end = now
        if self.opts.loop:
            self._stream = self._messages()
            self._next = next(self._stream, None)
            self.wall_start = now
        else:
            self.finished = True

    def report(self, bag: Path, started: float) -> dict[str, object]:
        """What was published, how late, and how long the start took.

        From the process's start to the first message read, and to it published.

        Parameters
        ----------
        bag : Path
            The bag's path, as the report names it.
        started : float
            Wall time [s] the replay was asked for.
        """
        span = (self.plan.end_ns - self.t0) * 1e-9
        return {"bag": str(bag), "published": self.published, "bag_span_s": span,
                "ideal_wall_s": span / self.opts.rate,
                "wall_s": self.wall_end - (self.wall_start or self.wall_end),
                "first_message_read_s": self.first_read - started,
                "first_message_out_s": None if self.first_out is None
                else self.first_out - started,
                "max_lag_s": self.lag_max}


def main(bag: Path, opts: ReplayOptions) -> int:
    """Replay ``bag`` as ``opts`` says; a JSON line on what was published.

    Parameters
    ----------
    bag : Path
        The bag directory or ``.mcap`` file.
    opts : ReplayOptions
        How to replay it.
    """
    if not opts.rate > 0:
        raise InputError(f"--rate must be positive, got {opts.rate}")
    started = time.monotonic()
    source = Bag(bag)
    plan(source, opts)  # nothing to replay is one line before ROS starts
    return run_node(NODE_NAME, [NODE_NAME], lambda: Replayer(source, opts),
                    done=lambda node: node.finished,
                    on_exit=lambda node: print(json.dumps(node.report(bag, started))))
