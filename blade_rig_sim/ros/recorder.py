"""``blade-rig record``: record topics of the ROS graph into a rosbag2 MCAP bag.

Raw subscriptions (``raw=True``) hand over the exact CDR bytes that arrived, so the bag holds
precisely what was on the wire, external commands included. Log time is the wall-clock receive
time, as ``ros2 bag record`` does. Without topic names every topic of the graph is recorded,
new ones as they appear. The run's parameters, announced on the latched ``/blade_rig/config`` by
the rig (or by a replay), are stored as bag metadata so that the run can be re-simulated.
"""

from __future__ import annotations

import functools
import importlib
import json
import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.node import Node
from std_msgs.msg import String

from blade_rig_sim.bags.writer import CONFIG_METADATA, CONFIG_TOPIC, BagWriter
from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.ros.qos import ANY_STREAM, LATCHED
from blade_rig_sim.ros.spinning import run_node

SKIP = frozenset({"/rosout", "/parameter_events", CONFIG_TOPIC})  # the config is metadata
DISCOVERY_PERIOD_S = 0.5


#: The interface packages whose message classes a name from a bag or a peer may select; a name
#: never makes the process import anything else.
INTERFACE_PACKAGES = frozenset({
    "action_msgs", "actionlib_msgs", "builtin_interfaces", "diagnostic_msgs",
    "geometry_msgs", "lifecycle_msgs", "nav_msgs", "rcl_interfaces", "rosgraph_msgs",
    "sensor_msgs", "service_msgs", "shape_msgs", "statistics_msgs", "std_msgs", "std_srvs",
    "stereo_msgs", "trajectory_msgs", "type_description_interfaces", "unique_identifier_msgs",
    "visualization_msgs",
})
_TYPE_NAME = re.compile(r"([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)")


def message_class(msgtype: str) -> Any:
    """``pkg/msg/Type`` → the rclpy message class, for the interface packages installed with
    ROS only (:data:`INTERFACE_PACKAGES`)."""
    match = _TYPE_NAME.fullmatch(msgtype)
    if match is None or match.group(1) not in INTERFACE_PACKAGES:
        raise BladeRigError(f"message type {msgtype!r} is not one of the installed "
                            "interface packages")
    try:
        return getattr(importlib.import_module(f"{match.group(1)}.msg"), match.group(2))
    except (ImportError, AttributeError):
        raise BladeRigError(f"message type {msgtype!r} is not installed") from None


class Recorder(Node):
    def __init__(self, bag: BagWriter, topics: Sequence[str]) -> None:
        super().__init__("blade_rig_recorder")
        self.bag = bag
        self.wanted = [t if t.startswith("/") else f"/{t}" for t in topics]
        self.received: dict[str, int] = {}
        self.skipped: dict[str, str] = {}  # topic → why it is not recorded
        self._subs: dict[str, Any] = {}
        self._qos = ANY_STREAM
        self._config_done = False
        self.create_subscription(String, CONFIG_TOPIC, self._on_config, LATCHED)
        self._discover()
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in SKIP or not types:
                continue
            if self.wanted and topic not in self.wanted:
                continue
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
                self.bag.add_topic(topic, msgtype)
            except BladeRigError as exc:  # a peer's type never ends the recording
                self._subs[topic] = None
                self.skipped[topic] = str(exc)
                self.get_logger().warn(f"not recording {topic}: {exc}")
                continue
            self.received[topic] = 0
            self._subs[topic] = self.create_subscription(
                cls, topic, functools.partial(self._on_message, topic), self._qos, raw=True)
            self.get_logger().info(f"recording {topic} [{msgtype}]")

    def _on_config(self, msg: String) -> None:
        if not self._config_done:
            self._config_done = True
            self.bag.add_metadata(CONFIG_METADATA, {"values": msg.data})
            self.get_logger().info("stored the rig's parameters in the bag")

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1
        self.bag.write(topic, time.time_ns(), bytes(data))

    def report(self) -> dict[str, dict[str, Any]]:
        written = self.bag.counts
        report: dict[str, dict[str, Any]] = {
            t: {"received": n, "written": written.get(t, 0)} for t, n in self.received.items()}
        report.update({t: {"skipped": why} for t, why in self.skipped.items()})
        return report


def main(out: Path, topics: Sequence[str], flush_interval_s: float) -> int:
    bag = BagWriter(out, flush_interval_s=flush_interval_s)

    def finish(node: Recorder) -> None:
        bag.close()
        print(json.dumps({"bag": str(out), "topics": node.report()}))

    try:
        return run_node("blade_rig_recorder", ["blade_rig_recorder"], lambda: Recorder(bag, topics),
                        on_exit=finish)
    finally:
        bag.close()  # also when the node could not be built (closing twice is harmless)

