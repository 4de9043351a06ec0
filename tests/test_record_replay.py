"""`blade-rig record` and `blade-rig replay` across processes, and analysis after a round trip."""

from __future__ import annotations

import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.analysis.summary import summarize
from blade_rig_sim.bags.reader import bag_info, read_bag
from tests.rig_harness import REPO, next_domain

pytestmark = pytest.mark.integration  # real processes, ROS or a browser


def run(args: list[str], env: dict[str, str], **kw: object) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "blade_rig_sim", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)  # type: ignore[call-overload]


def test_replay_at_rate_4_and_re_record(tmp_path: Path) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()))
    original = tmp_path / "original"
    rig = subprocess.run(
        [sys.executable, "-m", "blade_rig_sim.ros.node", "--ros-args", "--params-file",
         str(REPO / "config/rig.yaml"), "-p", "rig.record:=true", "-p", f"rig.bag_dir:={tmp_path}",
         "-p", "rig.bag_name:=original", "-p", "rig.duration_s:=20.0",
         "-p", "rig.real_time_factor:=0.0"], env=env, capture_output=True, text=True, timeout=120,
        check=False)
    assert rig.returncode == 0, rig.stderr

    recorder = run(["record", "/joint_states", "-o", str(tmp_path / "again")], env)
    # the replay starts once the recorder's subscription matches (a condition, not a sleep)
    replay = run(["replay", str(original), "--rate", "4", "--topics", "/joint_states",
                  "--wait-for-subscribers", "60"], env)
    out, err = replay.communicate(timeout=60)
    assert replay.returncode == 0, err
    report = json.loads(out)
    assert report["published"] == 20001 and report["bag_span_s"] == 20.0
    assert report["wall_s"] >= report["ideal_wall_s"] - 0.01  # never ahead of the bag's timing
    recorder.send_signal(signal.SIGINT)  # a trailing recorder takes what is queued for it
    rec_out, rec_err = recorder.communicate(timeout=20)
    assert recorder.returncode == 0 and "Traceback" not in rec_err
    counts = json.loads(rec_out)["topics"]["/joint_states"]
    assert counts["received"] == counts["written"] >= 0.99 * 20001

    again = tmp_path / "again"
    assert bag_info(again).topics[0].count == counts["written"]
    assert read_bag(again).config_values() == read_bag(original).config_values()  # via the latch
    a = summarize(load_recording(original)).as_dict()
    b = summarize(load_recording(again)).as_dict()
    for key in ("mu", "mu_pp", "class", "dominant_hz", "omega_radps"):
        assert a[key] == b[key], key


def test_sigint_writes_what_was_sent_before_it_and_nothing_after(tmp_path: Path) -> None:
    """The recorder is frozen (SIGSTOP) while 200 messages are sent to it, so that all of them
    are still queued when SIGINT comes: every one is in the bag. The publisher goes on at
    ~500 Hz after the signal; the recorder ends within its drain and keeps none of that
    stream beyond the moment it took the signal.

    Over UDP only: a frozen process's datagrams wait in its socket buffer; those that do not
    fit (a loaded machine sends them one by one) are lost and come again by the reliable
    protocol's repair, within the writer's heartbeat period. With Fast DDS's default of 3 s
    that came after the drain's 0.5 s of quiet, and the bag had none of the 200 (1 run in 5
    with two cores busy); the package's profile (config/fastdds_localhost.xml) heartbeats
    every 100 ms."""
    SENT = 200
    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    recorder = run(["record", "/burst", "-o", str(tmp_path / "burst")], env)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("burst", context=context)
    try:
        pub = node.create_publisher(Float64, "/burst", QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        end = time.monotonic() + 30
        while pub.get_subscription_count() == 0 and time.monotonic() < end:
            time.sleep(0.05)
        assert pub.get_subscription_count() > 0, "the recorder never subscribed"
        # the writer matching the reader is half the handshake (a reader that has not matched
        # the writer yet drops what comes from it); a message the recorder has acknowledged
        # shows both halves are done before it is frozen
        pub.publish(Float64(data=-1.0))
        assert pub.wait_for_all_acked(Duration(seconds=30)), "the recorder never acknowledged"
        os.kill(recorder.pid, signal.SIGSTOP)
        for i in range(SENT):
            pub.publish(Float64(data=float(i)))
        recorder.send_signal(signal.SIGINT)
        os.kill(recorder.pid, signal.SIGCONT)
        time.sleep(0.2)
        after = 0
        while after < 1500 and recorder.poll() is None:  # 3 s at most
            pub.publish(Float64(data=1000.0 + after))
            after += 1
            time.sleep(0.002)
        rec_out, rec_err = recorder.communicate(timeout=20)
    finally:
        if recorder.poll() is None:
            recorder.kill()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert recorder.returncode == 0 and "Traceback" not in rec_err, rec_err
    assert after < 1500, "the recorder went on recording after SIGINT"
    values = [struct.unpack_from("<d", m.data, 4)[0]
              for m in read_bag(tmp_path / "burst").messages if m.topic == "/burst"]
    assert values[0] == -1.0  # the handshake's message
    values = values[1:]
    counts = json.loads(rec_out)["topics"]["/burst"]
    assert values[:SENT] == [float(i) for i in range(SENT)], (len(values), counts, rec_err[-1500:])
    late = values[SENT:]  # sent between the signal and the recorder taking it, at most
    assert late == [1000.0 + i for i in range(len(late))] and len(late) < after / 2
    assert counts["received"] == counts["written"] == len(values) + 1


def test_replay_and_record_refuse_bad_input(tmp_path: Path) -> None:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()))
    sample = REPO / "bags/sample"
    cases = [
        (["replay", str(tmp_path / "none")], "no such bag"),
        (["replay", str(sample), "--rate", "0"], "--rate must be a positive number"),
        (["replay", str(sample), "--topics", "/nothing"], "nothing to replay"),
        (["replay", str(sample), "--remap", "oops"], "--remap expects FROM:=TO"),
        (["replay", str(sample), "--start-offset", "99"], "past the end of the bag"),
        (["record", "-o", str(sample)], "exists already"),
    ]
    for args, needle in cases:
        proc = run(args, env)
        _out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, (args, err)
        assert needle in err and "Traceback" not in err, (args, err)


def test_replay_remaps_offsets_and_drives_a_sim_time_node() -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from tests.rig_harness import RELIABLE

    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("follower", context=ctx,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got: list[JointState] = []
    node.create_subscription(JointState, "/replayed", got.append, RELIABLE)
    try:
        replay = run(["replay", str(REPO / "bags/sample"), "--rate", "1", "--clock",
                      "--topics", "/joint_states", "--remap", "/joint_states:=/replayed",
                      "--start-offset", "6"], env)
        while replay.poll() is None:
            ex.spin_once(timeout_sec=0.01)
        # this process's executor may trail the replay on a loaded machine: take what is queued
        # until nothing has come for a second
        quiet_since, seen = time.monotonic(), len(got)
        while len(got) < 4001 and time.monotonic() - quiet_since < 1.0:
            ex.spin_once(timeout_sec=0.01)
            if len(got) != seen:
                quiet_since, seen = time.monotonic(), len(got)
        assert replay.returncode == 0, replay.communicate()[1]
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in got]
        assert len(got) >= 0.99 * 4001 and min(stamps) >= 6.0 - 1e-9  # the last 4 s only
        assert node.get_clock().now().nanoseconds / 1e9 >= 9.9  # /clock from the bag's time
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
