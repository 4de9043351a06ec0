"""``pitch_controller``: an example external controller closing the loop over topics.

It reads the rig's ``/joint_states`` and answers each with a stamped command on
``/pitch_command_stamped`` (the state's stamp, joint ``theta_cmd``), valid free-running and in
lockstep:

    θ_cmd(t) = θ0 + θs sin Ωt − (k_p φ + k_d φ')      (clipped to ±limit, slew-limited)

that is, a PD law on the elastic pitch superposed on the swashplate law, which it follows from
the rig's latched ``/blade_rig/config`` and from ``/swashplate`` commands. Time is the joint
state's stamp (sim time), so the law is right at any real-time factor. Before ``start_time_s``
and while ``enabled`` is false it sends the swashplate law alone. ``delay_s`` makes it
artificially slow, for lockstep tests.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from blade_rig_sim.errors import ConfigError
from blade_rig_sim.model.params import OperatingPoint
from blade_rig_sim.protocol import CONFIG_TOPIC, STAMPED_COMMAND_TOPIC, STAMPED_JOINTS
from blade_rig_sim.rig.parameters import CONTROLLER_PARAMETERS
from blade_rig_sim.ros.qos import ANY_STREAM, COMMANDS, LATCHED, RELIABLE_STREAM
from blade_rig_sim.ros.spinning import run_node

__all__ = ["DEFAULTS", "PitchController", "StateAnswerer", "main"]


DEFAULTS: dict[str, Any] = {k: s.default for k, s in CONTROLLER_PARAMETERS.items()}


class StateAnswerer(Node):
    """A controller node that answers each stamped state of ``/joint_states`` with θ_cmd.

    It follows the swashplate law from the rig's latched ``/blade_rig/config`` and from
    ``/swashplate`` (:meth:`law_at`); a subclass says what the answer is (:meth:`answer`).

    Parameters
    ----------
    name : str
        The node's name.
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).
    """

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.law = (0.0, 0.0, 0.0)  # θ0, θs, Ω
        self.pub = self.create_publisher(JointState, STAMPED_COMMAND_TOPIC, RELIABLE_STREAM)
        self._answer = JointState(name=list(STAMPED_JOINTS), position=[0.0])
        self.create_subscription(JointState, "joint_states", self._on_state, ANY_STREAM)
        self.create_subscription(String, CONFIG_TOPIC, self._on_config, LATCHED)
        self.create_subscription(Float64MultiArray, "swashplate", self._on_swashplate, COMMANDS)

    def law_at(self, t: float) -> float:
        """The swashplate law's pitch θ0 + θs sin Ωt [rad] at sim time ``t``.

        Parameters
        ----------
        t : float
            Sim time [s].
        """
        theta0, theta_s, omega = self.law
        return theta0 + theta_s * math.sin(omega * t)

    def answer(self, t: float, msg: JointState) -> float | None:
        """θ_cmd [rad] for the state ``msg`` at sim time ``t``; None: no answer.

        Parameters
        ----------
        t : float
            Sim time of the state [s] (its stamp).
        msg : sensor_msgs.msg.JointState
            The state: flap then pitch, positions and velocities.
        """
        raise NotImplementedError

    def _on_config(self, msg: String) -> None:
        values = json.loads(msg.data)
        self.law = OperatingPoint.from_values(values).law

    def _on_swashplate(self, msg: Float64MultiArray) -> None:
        if len(msg.data) == 3 and all(math.isfinite(x) for x in msg.data):
            self.law = (msg.data[0], msg.data[1], msg.data[2])

    def _on_state(self, msg: JointState) -> None:
        if len(msg.position) < 2 or len(msg.velocity) < 2:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        cmd = self.answer(t, msg)
        if cmd is None:
            return
        self._answer.header.stamp = msg.header.stamp
        self._answer.position = [cmd]
        self.pub.publish(self._answer)


class PitchController(StateAnswerer):
    """The example PD pitch controller: answers each stamped state with θ_cmd.

    Parameters
    ----------
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("pitch_controller", **kwargs)
        for name, value in DEFAULTS.items():
            self.declare_parameter(name, value)
        self.gains = {n: self.get_parameter(n).value for n in DEFAULTS}
        self.add_on_set_parameters_callback(self._on_set)
        self.last: tuple[float, float] | None = None  # (t, θ_cmd)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        updates = {}
        for p in params:
            spec = CONTROLLER_PARAMETERS.get(p.name)
            if spec is None:
                continue
            try:
                updates[p.name] = spec.validate(p.value)
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        self.gains.update(updates)
        return SetParametersResult(successful=True)

    def command(self, t: float, phi: float, phi_dot: float) -> float:
        """θ_cmd at sim time ``t`` for the measured φ, φ'.

        Parameters
        ----------
        t : float
            Sim time of the state [s].
        phi : float
            The measured φ [rad].
        phi_dot : float
            The measured φ' [rad/s].
        """
        law = self.law_at(t)
        g = self.gains
        feedback = 0.0
        if g["enabled"] and t >= g["start_time_s"]:
            limit = math.radians(g["limit_deg"])
            feedback = max(-limit, min(limit, -(g["kp"] * phi + g["kd"] * phi_dot)))
        cmd = law + feedback
        if self.last is not None and t > self.last[0]:
            step = g["slew_limit_radps"] * (t - self.last[0])
            cmd = max(self.last[1] - step, min(self.last[1] + step, cmd))
        self.last = (t, cmd)
        return cmd

    def answer(self, t: float, msg: JointState) -> float | None:
        """The PD command for the state (after ``delay_s``, a test's slow controller).

        Parameters
        ----------
        t : float
            Sim time of the state [s].
        msg : sensor_msgs.msg.JointState
            The state.
        """
        cmd = self.command(t, msg.position[1], msg.velocity[1])
        if self.gains["delay_s"] > 0:
            time.sleep(self.gains["delay_s"])
        return cmd


def main(args: Sequence[str] | None = None) -> int:
    """Run the PD controller node until it is interrupted.

    Parameters
    ----------
    args : sequence of str or None, optional
        ROS arguments; None: the process's.
    """
    return run_node("pitch_controller", sys.argv if args is None else args, PitchController)


if __name__ == "__main__":
    sys.exit(main())
