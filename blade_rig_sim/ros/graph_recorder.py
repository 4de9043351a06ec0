"""``blade-rig record``: topics of the ROS graph into a rosbag2 MCAP bag.

Record topics of the ROS graph into a rosbag2 MCAP bag, as ``ros2 bag record`` does.

Raw subscriptions (``raw=True``) hand over the exact CDR bytes that arrived, so the bag holds
precisely what was on the wire, external commands included. Every topic is recorded unless
topics or ``--regex`` choose some (``--exclude`` drops any), new ones as they appear. Log time
is the receive time on the recorder's clock: wall time, or ``/clock`` with ``--use-sim-time``.

QoS is adapted as rosbag2 adapts it: a topic is subscribed reliable when every publisher
offers reliable (best effort otherwise) and transient-local when every publisher offers it,
so that a latched topic published before the recorder started is recorded; the profiles the
publishers offered go into the bag (per channel and in ``metadata.yaml``) for a player to
offer again. A type the rosbags store does not know is described by its publisher's
``~/get_type_description`` service (Jazzy) and recorded with that definition; a type that
cannot be subscribed or described is skipped with one warning naming topic and type. A peer
never ends the recording. SIGINT or SIGTERM ends it after what is queued for the recorder: every
message sent or received before the signal is written (:meth:`Recorder.stop_at`), later ones
are not. The run's parameters, announced on the latched
``/blade_rig/config`` by the rig (or by a replay), are stored as bag metadata.
"""

from __future__ import annotations

import functools
import json
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import String
from type_description_interfaces.srv import GetTypeDescription

from blade_rig_sim.bags.metadata import QosDict
from blade_rig_sim.bags.writer import BagWriter, type_definition
from blade_rig_sim.errors import BladeRigError, InputError
from blade_rig_sim.protocol import CONFIG_METADATA, CONFIG_TOPIC
from blade_rig_sim.ros.interfaces import message_class
from blade_rig_sim.ros.qos import LATCHED, RECORDING_DEPTH, as_metadata, subscription_qos
from blade_rig_sim.ros.spinning import run_node

__all__ = ["DESCRIBE_TIMEOUT_S", "DISCOVERY_PERIOD_S", "MAX_DEFINITION_BYTES", "SKIP",
           "TAKE_BATCH", "TYPE_NAME", "RecordOptions", "Recorder", "definition_from_sources",
           "main"]


SKIP = frozenset({"/rosout", "/parameter_events", CONFIG_TOPIC})  # the config is metadata
DISCOVERY_PERIOD_S = 0.5
#: How long a publisher's type description may take before its topic is skipped [s].
DESCRIBE_TIMEOUT_S = 3.0
#: Messages taken from one subscription per round of the drain after SIGINT.
TAKE_BATCH = 10_000


@dataclass(frozen=True, kw_only=True)
class RecordOptions:
    """What ``blade-rig record`` records, and how it splits and compresses the bag."""

    topics: tuple[str, ...] = ()
    regex: str = ""
    exclude: str = ""
    use_sim_time: bool = False
    max_bag_duration_s: float = 0.0
    max_bag_size: int = 0
    compression: str = "zstd"
    flush_interval_s: float = 1.0

    def pattern(self, text: str, option: str) -> re.Pattern[str] | None:
        """``text`` compiled, or None when empty; a bad expression names ``option``.

        Parameters
        ----------
        text : str
            The regular expression (empty: none).
        option : str
            The option it came from, for the error message.
        """
        try:
            return re.compile(text) if text else None
        except re.error as exc:
            raise InputError(f"{option} {text!r} is not a regular expression: {exc}") from None


#: The largest type description kept as a schema (JointState's is 2 KB) [bytes].
MAX_DEFINITION_BYTES = 64 << 10
#: A ROS message type name: ``package/msg/Type``.
TYPE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*/msg/[A-Za-z][A-Za-z0-9_]*")
#: Lines that separate the types of a ros2msg schema: a peer's text may not forge them.
_SEPARATOR = re.compile(r"^(={80}|MSG:)", re.MULTILINE)


def definition_from_sources(response: Any, msgtype: str) -> str | None:
    """The ros2msg schema text from a type description's ``.msg`` sources.

    The type, then each referenced type after a line of ``=`` and ``MSG: name``; None without
    sources. A description of another type, with a name that is not a ROS type name, a forged
    separator or over :data:`MAX_DEFINITION_BYTES` is refused with
    :class:`~blade_rig_sim.errors.InputError`.

    Parameters
    ----------
    response : object
        A ``GetTypeDescription`` response.
    msgtype : str
        The type, as ``pkg/msg/Type``.
    """
    sources = {s.type_name: s.raw_file_contents for s in response.type_sources
               if s.encoding == "msg"}
    main = response.type_description.type_description.type_name
    refs = [d.type_name for d in response.type_description.referenced_type_descriptions]
    if main != msgtype:
        raise InputError(f"it describes {main!r}, not {msgtype}")
    bad = next((n for n in (main, *refs) if not TYPE_NAME.fullmatch(n)), None)
    if bad is not None:
        raise InputError(f"{bad[:80]!r} is not a ROS message type name")
    if main not in sources or any(r not in sources for r in refs):
        return None
    if any(_SEPARATOR.search(sources[n]) for n in (main, *refs)):
        raise InputError("a source holds a line that separates types (MSG: or ====)")
    parts = [sources[main].rstrip("\n")]
    parts += [f"{'=' * 80}\nMSG: {r}\n{sources[r].rstrip()}" for r in refs]
    text = "\n".join(parts) + "\n"
    if len(text.encode()) > MAX_DEFINITION_BYTES:
        raise InputError(f"its {len(text.encode())} bytes exceed the "
                         f"{MAX_DEFINITION_BYTES >> 10} KiB a schema may have")
    return text


class Recorder(Node):
    """The recording node: subscribes to matching topics as they appear and writes what arrives.

    Parameters
    ----------
    bag : BagWriter
        The bag it writes.
    opts : RecordOptions
        What to record.
    """

    def __init__(self, bag: BagWriter, opts: RecordOptions) -> None:
        super().__init__("blade_rig_recorder", parameter_overrides=[
            Parameter("use_sim_time", value=opts.use_sim_time)])
        self.bag, self.opts = bag, opts
        self.wanted = {t if t.startswith("/") else f"/{t}" for t in opts.topics}
        self.regex = opts.pattern(opts.regex, "--regex")
        self.exclude = opts.pattern(opts.exclude, "--exclude")
        self.received: dict[str, int] = {}
        self.skipped: dict[str, str] = {}  # topic → why it is not recorded
        self._subs: dict[str, Any] = {}
        #: topic → (client, its future, deadline, type) of a pending type description
        self._describing: dict[str, tuple[Any, Any, float, str]] = {}
        self._config_done = False
        self.create_subscription(String, CONFIG_TOPIC, self._on_config, LATCHED)
        self._discover()
        # discovery runs on the steady clock: with use_sim_time, sim time may not move yet
        self._discovery = self.create_timer(DISCOVERY_PERIOD_S, self._discover,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _selected(self, topic: str) -> bool:
        if topic in SKIP or (self.exclude is not None and self.exclude.search(topic)):
            return False
        if not self.wanted and self.regex is None:
            return True
        return topic in self.wanted or bool(self.regex and self.regex.search(topic))

    def _skip(self, topic: str, msgtype: str, why: str) -> None:
        self._subs[topic] = None
        self.skipped[topic] = f"{msgtype}: {why}"
        self.get_logger().warn(f"not recording {topic} [{msgtype}]: {why}")

    def _discover(self) -> None:
        self._check_descriptions()
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._describing or not types:
                continue
            if not self._selected(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:  # QoS is decided on what publishers offer: wait for one
                continue
            msgtype = types[0]
            try:
                message_class(msgtype)
            except BladeRigError as exc:  # not subscribable here: a peer never ends a run
                self._skip(topic, msgtype, str(exc))
                continue
            try:
                definition = type_definition(msgtype)
            except BladeRigError:
                self._describe(topic, msgtype, publishers[0])
                continue
            self._start(topic, msgtype, definition, publishers)

    def _describe(self, topic: str, msgtype: str, publisher: Any) -> None:
        """Ask the publisher's node for the type's description (answered on the spin loop)."""
        ns = publisher.node_namespace.rstrip("/")
        client = self.create_client(GetTypeDescription,
                                    f"{ns}/{publisher.node_name}/get_type_description")
        request = GetTypeDescription.Request(type_name=msgtype,
                                             type_hash=str(publisher.topic_type_hash),
                                             include_type_sources=True)
        future = client.call_async(request)
        self._describing[topic] = (client, future, time.monotonic() + DESCRIBE_TIMEOUT_S,
                                   msgtype)

    def _check_descriptions(self) -> None:
        for topic, (client, future, deadline, msgtype) in list(self._describing.items()):
            if not future.done():
                if time.monotonic() > deadline:
                    del self._describing[topic]
                    self.destroy_client(client)
                    self._skip(topic, msgtype, "not in the rosbags type store, and its "
                               "publisher did not describe it")
                continue
            del self._describing[topic]
            self.destroy_client(client)
            response = future.result()
            try:
                definition = (definition_from_sources(response, msgtype)
                              if response is not None and response.successful else None)
            except InputError as exc:
                self._skip(topic, msgtype, f"its publisher's type description is refused: {exc}")
                continue
            if definition is None:
                why = response.failure_reason if response is not None else "no answer"
                self._skip(topic, msgtype, f"its publisher's type description failed ({why})")
                continue
            self._start(topic, msgtype, definition, self.get_publishers_info_by_topic(topic))

    def _start(self, topic: str, msgtype: str, definition: str, publishers: list[Any]) -> None:
        profiles: list[QosDict] = [as_metadata(p.qos_profile) for p in publishers]
        try:
            self.bag.add_topic(topic, msgtype, qos=profiles, definition=definition)
        except BladeRigError as exc:
            peers = ", ".join(f"{p.node_namespace.rstrip('/')}/{p.node_name}"
                              for p in publishers)
            self._skip(topic, msgtype, f"{exc} (published by {peers or 'no one now'})")
            return
        self.received[topic] = 0
        self._subs[topic] = self.create_subscription(
            message_class(msgtype), topic, functools.partial(self._on_message, topic),
            subscription_qos(profiles, RECORDING_DEPTH), raw=True)
        self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _on_config(self, msg: String) -> None:
        if not self._config_done:
            self._config_done = True
            self.bag.add_metadata(CONFIG_METADATA, {"values": msg.data})
            self.get_logger().info("stored the rig's parameters in the bag")

    def stop_at(self, stop_ns: int) -> Callable[[], tuple[int, bool]]:
        """End the recording at wall time ``stop_ns`` [ns]: no new topics.

        Returns :meth:`take_queued` at that time, for the drain after the signal.

        Parameters
        ----------
        stop_ns : int
            Wall time the recording ends [ns].
        """
        self._discovery.cancel()
        self._past_stop: set[str] = set()
        return functools.partial(self.take_queued, stop_ns)

    def take_queued(self, stop_ns: int) -> tuple[int, bool]:
        """Write what is queued on every subscription now.

        At most TAKE_BATCH each, and only what was sent or received before ``stop_ns``.

        Parameters
        ----------
        stop_ns : int
            The signal's wall time [ns].

        Returns
        -------
        tuple of int and bool
            How many were written, and whether everything sent before ``stop_ns`` is in: every
            topic with a live publisher has delivered a sample sent after it. Reliable samples
            of a writer arrive in order, so none of that writer's from before can still come
            (exact for one publisher a topic; with several, the first to speak settles it). A
            publisher that says nothing more keeps the drain to its limit: no pause in what
            arrives tells a silent writer from one whose lost sample is being repaired.
        """
        kept = 0
        for topic, sub in self._subs.items():
            if sub is None:  # skipped
                continue
            for _ in range(TAKE_BATCH):
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is None:
                    break
                data, info = taken
                if min(info["source_timestamp"], info["received_timestamp"]) <= stop_ns:
                    self._on_message(topic, data)
                    kept += 1
                else:
                    self._past_stop.add(topic)
        settled = all(topic in self._past_stop or not self.count_publishers(topic)
                      for topic, sub in self._subs.items() if sub is not None)
        return kept, settled

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1
        if not self.bag.closed:
            self.bag.write(topic, self.get_clock().now().nanoseconds, bytes(data))

    def report(self) -> dict[str, dict[str, Any]]:
        """Per topic: received and written, or skipped and why."""
        written = self.bag.counts
        report: dict[str, dict[str, Any]] = {
            t: {"received": n, "written": written.get(t, 0)} for t, n in self.received.items()}
        report.update({t: {"skipped": why} for t, why in self.skipped.items()})
        return report


def main(out: Path, opts: RecordOptions) -> int:
    """Record until interrupted; one line on what the bag holds.

    Parameters
    ----------
    out : Path
        The bag directory to create.
    opts : RecordOptions
        What to record.
    """
    for text, option in ((opts.regex, "--regex"), (opts.exclude, "--exclude")):
        opts.pattern(text, option)  # a bad pattern is one line before anything starts
    bag = BagWriter(out, flush_interval_s=opts.flush_interval_s, compression=opts.compression,
                    max_file_bytes=opts.max_bag_size,
                    max_file_duration_s=opts.max_bag_duration_s)

    def finish(node: Recorder) -> None:
        bag.close()
        print(json.dumps({"bag": str(out), "files": [p.name for p in bag.files],
                          "topics": node.report()}))

    try:
        return run_node("blade_rig_recorder", ["blade_rig_recorder"], lambda: Recorder(bag, opts),
                        on_exit=finish, drain=Recorder.stop_at)
    finally:
        bag.close()  # also when the node could not be built (closing twice is harmless)
