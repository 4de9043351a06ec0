"""``flutter_suppressor``: the model-based suppressor as a ROS node.

The model-based suppressor (LQR + Kalman, delay in the design) as a free-running ROS controller.

It waits for the rig's latched ``/blade_rig/config``, designs on the rig's own parameters and
servo (:func:`~blade_rig_sim.control.design.design`, with ``delay_steps`` + ``extra_delay_ms``
periods of loop delay, or the rig's fixed ``rig.command_delay_ms`` if that is longer), and only
then publishes: a rig started with
``rig.wait_for_controller_s`` holds its clock until it sees the publisher. Then for every state
(``/joint_states`` with ``/pitch/applied`` of the same stamp) updates its estimate and answers
on ``/pitch_command_stamped``, stamped with the state it answers, with θ_cmd = the swashplate
law, + feedback from ``start_time_s`` of sim time on: so that a lockstep rig moves on from the
first state. ``extra_delay_ms`` holds each answer that
many control periods before it is sent (an injected delay, for the delay table).
"""

from __future__ import annotations

import collections
import json
import math
import sys
from collections.abc import Sequence
from typing import Any

from rclpy.node import Node
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from blade_rig_sim.bags import cdr
from blade_rig_sim.control.design import SuppressorLaw, Weights, design
from blade_rig_sim.errors import BladeRigError, ConfigError
from blade_rig_sim.model.params import config_from_values
from blade_rig_sim.protocol import CONFIG_TOPIC, STAMPED_COMMAND_TOPIC, STAMPED_JOINTS
from blade_rig_sim.rig.parameters import SUPPRESSOR_PARAMETERS
from blade_rig_sim.rig.servo import ServoSpec
from blade_rig_sim.ros.qos import FRESHEST, LATCHED
from blade_rig_sim.ros.spinning import run_node

__all__ = ["NODE_NAME", "FlutterSuppressor", "main"]


NODE_NAME = "flutter_suppressor"


def _stamp_ns(msg: JointState) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class FlutterSuppressor(Node):
    """The flutter suppressor node: a stored design answering the rig's stamped states.

    Parameters
    ----------
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.opts: dict[str, Any] = {}
        for name, spec in SUPPRESSOR_PARAMETERS.items():
            self.declare_parameter(name, spec.default)
            try:
                self.opts[name] = spec.validate(self.get_parameter(name).value)
            except ConfigError as exc:
                raise BladeRigError(str(exc)) from None
        self.law: SuppressorLaw | None = None
        self.period_ns = 0
        self.hold = 0  # extra_delay_ms in control periods: answers held before they are sent
        self.theta0 = self.theta_s = self.omega = 0.0
        self.joints: dict[int, tuple[float, ...]] = {}
        self.last_ns: int | None = None
        self.held: collections.deque[bytes] = collections.deque()
        self.answers = 0
        self.skipped = 0  # states it was never handed (it fell behind; DDS kept the newest)
        self.pub: Publisher | None = None  # created once designed: the sign of being ready
        self.create_subscription(String, CONFIG_TOPIC, self._on_config, LATCHED)
        self.create_subscription(JointState, "joint_states", self._on_joints, FRESHEST)
        self.create_subscription(JointState, "pitch/applied", self._on_pitch, FRESHEST)

    def _on_config(self, msg: String) -> None:
        if self.law is not None:
            return
        values = json.loads(msg.data)
        config = config_from_values(values)
        period = config.dt_s * max(1, round(1.0 / (float(values["rig.publish_rate_hz"])
                                                   * config.dt_s)))
        # the loop's delay: the measured one and the injected one, or the rig's fixed one
        # (rig.command_delay_ms: each answer acts that long after its state) if longer
        self.hold = round(self.opts["extra_delay_ms"] * 1e-3 / period)
        delay = max(int(self.opts["delay_steps"]) + self.hold,
                    round(float(values.get("rig.command_delay_ms", 0.0)) * 1e-3 / period))
        design_ = design(config, delay_steps=delay, period_s=period,
                         servo=ServoSpec.from_values(values),
                         weights=Weights(command=float(self.opts["command_weight"])))
        self.law = SuppressorLaw(design_, math.radians(self.opts["limit_deg"]))
        self.period_ns = round(period * 1e9)
        op = config.operating
        self.theta0, self.theta_s, self.omega = op.theta0_rad, op.theta_s_rad, op.omega_radps
        self.pub = self.create_publisher(JointState, STAMPED_COMMAND_TOPIC, FRESHEST)
        self.get_logger().info(
            f"designed for case {config.model.case}, U = {op.airspeed_mps:g} m/s, a loop "
            f"delay of {delay} periods of {period * 1e3:g} ms; on at t = "
            f"{self.opts['start_time_s']:g} s")

    def _on_joints(self, msg: JointState) -> None:
        try:
            i, j = msg.name.index("flap"), msg.name.index("pitch")
            self.joints[_stamp_ns(msg)] = (msg.velocity[i], msg.position[i], msg.velocity[j],
                                           msg.position[j])
        except (ValueError, IndexError):
            return
        while len(self.joints) > 64:
            self.joints.pop(next(iter(self.joints)))

    def _on_pitch(self, msg: JointState) -> None:
        stamp = _stamp_ns(msg)
        state = self.joints.pop(stamp, None)
        if (self.law is None or self.pub is None or state is None or len(msg.position) < 1
                or len(msg.velocity) < 1):
            return
        if self.last_ns is not None and stamp <= self.last_ns:
            return  # a repeated (held or lockstep hello) state
        t = stamp * 1e-9
        law = self.theta_s * math.sin(self.omega * t)  # the law's deviation from θ0
        active = t >= self.opts["start_time_s"]  # before: estimating only, the law runs
        elapsed = 1 if self.last_ns is None else round((stamp - self.last_ns) / self.period_ns)
        self.skipped += elapsed - 1
        command = self.law.step((*state, msg.position[0], msg.velocity[0]), law, active=active,
                                elapsed=elapsed)
        self.last_ns = stamp
        self.held.append(cdr.joint_state(  # the answer's CDR, published as it is
            msg.header.stamp.sec, msg.header.stamp.nanosec, STAMPED_JOINTS,
            [self.theta0 + command], [], []))
        while len(self.held) > self.hold:
            self.pub.publish(self.held.popleft())
            self.answers += 1


def main(args: Sequence[str] | None = None) -> int:
    """Run the suppressor node; on exit a JSON line with its answers and skipped states.

    Parameters
    ----------
    args : sequence of str or None, optional
        ROS arguments; None: the process's.
    """
    return run_node(NODE_NAME, sys.argv if args is None else args, FlutterSuppressor,
                    on_exit=lambda node: print(json.dumps(
                        {"answers": node.answers, "states_skipped": node.skipped}), flush=True))


if __name__ == "__main__":
    sys.exit(main())
