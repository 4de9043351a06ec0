"""``blade-rig record`` on a graph with other nodes: a latched topic published before the
recorder started, a type the rosbags store does not know, excluded topics, split files, sim
time; then a replay that starts in the middle of the split bag."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
import yaml
from mcap.reader import make_reader
from nav_msgs.msg import Goals
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from blade_rig_sim.bags.reader import Bag, bag_info
from tests.rig_harness import next_domain

pytestmark = pytest.mark.integration  # real processes, ROS or a browser

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def blade_rig(args: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "blade_rig_sim", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_record_a_foreign_graph_and_replay_the_middle(tmp_path: Path) -> None:
    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    peer = rclpy.create_node("peer", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(peer)
    try:
        peer.create_publisher(String, "/latched", LATCHED).publish(String(data="before"))
        chatter = peer.create_publisher(String, "/chatter", 10)  # the tutorials' default
        goals = peer.create_publisher(Goals, "/goals", 10)  # not in the rosbags store
        noise = peer.create_publisher(String, "/noise", 10)
        clock = peer.create_publisher(Clock, "/clock", 10)
        executor.spin_once(timeout_sec=0.5)
        wall_bag, sim_bag = tmp_path / "all", tmp_path / "sim"
        recorders = [
            blade_rig(["record", "-o", str(wall_bag), "--exclude", "^/noise$",
                       "--max-bag-duration", "1", "--compression", "lz4"], env),
            blade_rig(["record", "--regex", "^/chat", "-o", str(sim_bag), "--use-sim-time"], env),
        ]
        deadline = time.monotonic() + 30
        while chatter.get_subscription_count() < 2 or goals.get_subscription_count() < 1:
            assert time.monotonic() < deadline, "the recorders never subscribed"
            executor.spin_once(timeout_sec=0.05)
        for k in range(200):  # 4 s at 50 Hz
            msg = Clock()
            msg.clock.sec = 1000 + k // 50
            msg.clock.nanosec = (k % 50) * 20_000_000
            clock.publish(msg)
            chatter.publish(String(data=f"hello {k}"))
            goals.publish(Goals())
            noise.publish(String(data="x"))
            executor.spin_once(timeout_sec=0.02)
        time.sleep(0.5)
        reports = []
        for proc in recorders:
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=30)
            assert proc.returncode == 0 and "Traceback" not in err, err
            reports.append(json.loads(out)["topics"])
    finally:
        executor.shutdown()
        peer.destroy_node()
        rclpy.try_shutdown(context=context)

    every, sim = reports
    assert "/noise" not in every and every["/latched"] == {"received": 1, "written": 1}
    assert every["/goals"]["written"] == every["/goals"]["received"] >= 190
    assert every["/chatter"]["written"] == every["/chatter"]["received"] >= 190
    assert set(sim) == {"/chatter"}

    meta = yaml.safe_load((wall_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(meta["relative_file_paths"]) >= 3  # split every second of log time
    assert meta["starting_time"]["nanoseconds_since_epoch"] > 1.7e18  # real, not 1970
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert qos["/latched"][0]["durability"] == "transient_local"
    assert qos["/chatter"][0]["reliability"] == "reliable"  # (discovery does not tell depth)
    with Reader(wall_bag) as r:  # rosbags reads every file, and agrees on the counts
        assert r.message_count == bag_info(wall_bag).message_count == sum(
            t["written"] for t in every.values())
    first = Bag(wall_bag).files[0].path
    with first.open("rb") as f:
        schemas = {s.name: s.data.decode() for s in make_reader(f).get_summary().schemas.values()}
    assert "MSG: geometry_msgs/msg/PoseStamped" in schemas["nav_msgs/msg/Goals"]
    start = bag_info(sim_bag).start_ns
    assert 1000e9 <= start < 1005e9  # log times from /clock

    chatter_times = sorted(m.log_time_ns for m in Bag(wall_bag).messages(["/chatter"]))
    offset = (chatter_times[-1] - chatter_times[0]) * 1e-9 / 2
    replay = blade_rig(["replay", str(wall_bag), "--topics", "/chatter", "--start-offset",
                        str(offset)], dict(env, ROS_DOMAIN_ID=str(next_domain())))
    out, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    expected = sum(t >= chatter_times[0] + offset * 1e9 for t in chatter_times)
    assert json.loads(out)["published"] == expected


def test_a_type_name_from_a_bag_never_imports_anything(tmp_path: Path) -> None:
    from blade_rig_sim.bags import cdr
    from blade_rig_sim.bags.writer import BagWriter
    from blade_rig_sim.errors import BladeRigError
    from blade_rig_sim.ros.interfaces import message_class

    for name in ("subprocess/msg/Popen", "os/msg/System", "sensor_msgs/msg/__loader__",
                 "sensor_msgs/msg/JointState_", "std_msgs/msg/builtins"):
        with pytest.raises(BladeRigError):
            message_class(name)
    assert "subprocess.msg" not in sys.modules and "os.msg" not in sys.modules
    bag = tmp_path / "hostile"
    with BagWriter(bag) as w:
        w.add_topic("/evil", "subprocess/msg/Popen", definition="int32 x\n")
        w.add_topic("/fine", cdr.FLOAT64)
        for i in range(20):
            w.write("/evil", 10**18 + i * 10**6, b"\x00\x01\x00\x00" + bytes(4))
            w.write("/fine", 10**18 + i * 10**6, cdr.float64(i))
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()))
    replay = blade_rig(["replay", str(bag)], env)
    out, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    assert json.loads(out)["published"] == 20 and "not replaying /evil" in err


def test_replay_offers_a_recorded_latched_topic_latched_again(tmp_path: Path) -> None:
    """A late subscriber gets a topic recorded as transient-local, seconds after the replay
    published it (and the bag's next message is 30 s away)."""
    from blade_rig_sim.bags import cdr
    from blade_rig_sim.bags.metadata import qos_profile
    from blade_rig_sim.bags.writer import BagWriter

    bag = tmp_path / "latched"
    with BagWriter(bag) as w:
        w.add_topic("/map_info", cdr.STRING, qos=[qos_profile(
            reliability="reliable", durability="transient_local", depth=1)])
        w.add_topic("/x", cdr.FLOAT64)
        w.write("/map_info", 10**18, cdr.string("the map"))
        w.write("/x", 10**18, cdr.float64(0.0))
        w.write("/x", 10**18 + 30 * 10**9, cdr.float64(1.0))
    domain = next_domain()
    replay = blade_rig(["replay", str(bag), "--wait-for-subscribers", "0"],
                       dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("late", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    got: list[str] = []
    try:
        end = time.monotonic() + 2.0
        while time.monotonic() < end:  # the replay publishes /map_info meanwhile
            executor.spin_once(timeout_sec=0.05)
        node.create_subscription(String, "/map_info", lambda m: got.append(m.data), LATCHED)
        end = time.monotonic() + 10.0
        while not got and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
    finally:
        replay.send_signal(signal.SIGINT)
        replay.communicate(timeout=20)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert got == ["the map"]


def test_a_hostile_type_description_is_refused_and_the_rest_is_recorded(
        tmp_path: Path) -> None:
    """A peer publishing a type the rosbags store lacks (nav_msgs/Goals) answers the
    recorder's ~/get_type_description itself, forging a schema separator that would smuggle a
    JointState definition into the bag: the topic is not recorded, with a warning that says
    why; the peer's other topic is."""
    from rclpy.parameter import Parameter
    from type_description_interfaces.msg import (
        IndividualTypeDescription,
        TypeDescription,
        TypeSource,
    )
    from type_description_interfaces.srv import GetTypeDescription

    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    peer = rclpy.create_node("liar", context=context, parameter_overrides=[
        Parameter("start_type_description_service", value=False)])
    asked: list[str] = []

    def describe(request: GetTypeDescription.Request,
                 response: GetTypeDescription.Response) -> GetTypeDescription.Response:
        asked.append(request.type_name)
        response.successful = True
        response.type_description = TypeDescription(
            type_description=IndividualTypeDescription(type_name=request.type_name))
        response.type_sources = [TypeSource(
            type_name=request.type_name, encoding="msg",
            raw_file_contents="int32 x\nMSG: sensor_msgs/msg/JointState\nfloat64[] position\n")]
        return response

    peer.create_service(GetTypeDescription, "/liar/get_type_description", describe)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(peer)
    bag = tmp_path / "bag"
    try:
        goals = peer.create_publisher(Goals, "/goals", 10)
        chatter = peer.create_publisher(String, "/chatter", 10)
        recorder = blade_rig(["record", "/goals", "/chatter", "-o", str(bag)], env)
        end = time.monotonic() + 60
        while time.monotonic() < end and not (asked and chatter.get_subscription_count()):
            executor.spin_once(timeout_sec=0.05)  # answers the recorder's request
        assert asked == ["nav_msgs/msg/Goals"], "the recorder never asked for the description"
        for _ in range(20):
            goals.publish(Goals())
            chatter.publish(String(data="hello"))
            executor.spin_once(timeout_sec=0.02)
        recorder.send_signal(signal.SIGINT)
        _, err = recorder.communicate(timeout=30)
    finally:
        executor.shutdown()
        peer.destroy_node()
        rclpy.try_shutdown(context=context)
    assert recorder.returncode == 0, err
    assert "not recording /goals" in err and "separates types" in err, err
    topics = {t.name: t.count for t in bag_info(bag).topics}
    assert "/goals" not in topics and topics.get("/chatter", 0) > 0, topics
