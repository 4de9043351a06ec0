"""A minimal external controller for the blade rig, written from the README's protocol alone.

It imports nothing from blade_rig_sim: only rclpy and standard messages, every topic with the
rclpy tutorials' QoS (depth 10). It waits for the rig's configuration (/blade_rig/config: sent
again to every new subscriber and after every parameter change), then answers every
/joint_states message with

    theta_cmd = theta0 + theta_s * sin(Omega * t)  -  (kp * phi + kd * phi_dot)

(the swashplate law, which a command replaces, plus a PD law on the elastic pitch), either
stamped on /pitch_command_stamped (sensor_msgs/JointState, joint "theta_cmd", header stamp =
the stamp of the state it answers: valid free-running and in lockstep) or, with --unstamped,
as a std_msgs/Float64 on /pitch_command (free-running only).

    python examples/minimal_controller.py [--kp 0] [--kd 0.0025] [--start 1.0]
        [--qos default|sensor] [--unstamped] [--count N]

On SIGINT (or after --count answers) it prints one JSON line: states received, answers sent.
"""

import argparse
import json
import math
import signal
import sys

import rclpy
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kp", type=float, default=0.0, help="rad of command per rad of phi")
    ap.add_argument("--kd", type=float, default=0.0025, help="rad per rad/s of phi'")
    ap.add_argument("--start", type=float, default=1.0, help="sim time the feedback starts [s]")
    ap.add_argument("--qos", choices=("default", "sensor"), default="default",
                    help="default: the tutorials' depth 10 (reliable); sensor: sensor data")
    ap.add_argument("--unstamped", action="store_true", help="Float64 on /pitch_command")
    ap.add_argument("--count", type=int, default=0, help="stop after this many answers")
    args = ap.parse_args()

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("minimal_controller")
    qos = 10 if args.qos == "default" else qos_profile_sensor_data
    law = {}  # theta0 [rad], theta_s [rad], Omega [rad/s], from the rig's configuration
    tally = {"states": 0, "answers": 0}

    def on_config(msg: String) -> None:
        values = json.loads(msg.data)
        law.update(theta0=math.radians(values["theta0_deg"]),
                   theta_s=math.radians(values["theta_s_deg"]),
                   omega=2 * math.pi * values["freq_hz"])

    if args.unstamped:
        pub = node.create_publisher(Float64, "/pitch_command", qos)
    else:
        pub = node.create_publisher(JointState, "/pitch_command_stamped", qos)

    def on_state(msg: JointState) -> None:
        tally["states"] += 1
        if not law:  # no answer before the law is known: it would be a different run
            return
        j = msg.name.index("pitch")  # joints are found by name, never by position
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        phi, phi_dot = msg.position[j], msg.velocity[j]
        cmd = law["theta0"] + law["theta_s"] * math.sin(law["omega"] * t)
        if t >= args.start:
            cmd -= args.kp * phi + args.kd * phi_dot
        if args.unstamped:
            pub.publish(Float64(data=cmd))
        else:
            answer = JointState(name=["theta_cmd"], position=[cmd])
            answer.header.stamp = msg.header.stamp
            pub.publish(answer)
        tally["answers"] += 1

    node.create_subscription(String, "/blade_rig/config", on_config, 10)
    node.create_subscription(JointState, "/joint_states", on_state, qos)
    # SIGINT and SIGTERM only ask the loop to stop: ROS is shut down after it, never under a
    # running callback (rclpy's own handlers can interrupt one mid-way)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    while not stop and not (args.count and tally["answers"] >= args.count):
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps(tally), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
