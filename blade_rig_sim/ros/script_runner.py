"""A test's script carried out beside a run: an rclpy node that watches the rig and steers it.

:class:`ScriptRunner` feeds a :class:`~blade_rig_sim.rig.script.Script` the rig's samples (the
truth, ``/blade_rig/truth/joint_states``, when the rig publishes it; else ``/joint_states``) and
its events (``/blade_rig/events``), and carries out each step that comes due by setting the
rig's parameters (``/rig_node/set_parameters``, the one path every door takes: validated, and
recorded where it acts). What the rig answers each step is kept in the script's ``fired``.
"""

from __future__ import annotations

import json
from typing import Any

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from blade_rig_sim import protocol
from blade_rig_sim.rig.parameters import ALL_PARAMETERS
from blade_rig_sim.rig.script import Script, Step
from blade_rig_sim.ros.qos import profile

__all__ = ["ScriptRunner"]


class ScriptRunner(Node):
    """Carries out ``script`` on the rig of this graph.

    Parameters
    ----------
    script : Script
        The steps.
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).
    """

    def __init__(self, script: Script, **kwargs: Any) -> None:
        super().__init__("blade_rig_script", **kwargs)
        self.script = script
        self._truth_seen = False
        stream = profile(protocol.STREAM_QOS["sensor_data"])  # matches either rig.qos
        self.create_subscription(JointState, protocol.JOINT_STATES.name,
                                 lambda m: self._on_state(m, truth=False), stream)
        self.create_subscription(JointState, protocol.TRUTH_JOINT_STATES.name,
                                 lambda m: self._on_state(m, truth=True), stream)
        self.create_subscription(String, protocol.EVENTS_TOPIC, self._on_event,
                                 profile(protocol.EVENT_QOS))
        self._client = self.create_client(
            SetParameters, f"/{protocol.NODE_NAME}/set_parameters")

    def _on_state(self, msg: JointState, *, truth: bool) -> None:
        self._truth_seen = self._truth_seen or truth
        if truth != self._truth_seen or len(msg.position) < 2 or len(msg.velocity) < 2:
            return
        t_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for step in self.script.sample(t_s, msg.position, msg.velocity):
            self._act(step)

    def _on_event(self, msg: String) -> None:
        try:
            event = json.loads(msg.data)
        except ValueError:
            return
        if isinstance(event, dict):
            for step in self.script.event(event):
                self._act(step)

    def _act(self, step: Step) -> None:
        """Ask the rig to take the step's parameters; its answer is recorded when it comes."""
        request = SetParameters.Request()
        request.parameters = [_message(name, value)
                              for name, value in step.action.parameters.items()]
        future = self._client.call_async(request)

        def answered(done: Any) -> None:
            results = done.result().results if done.result() is not None else []
            refused = [r.reason for r in results if not r.successful]
            self.script.record(step, bool(results) and not refused,
                               "; ".join(refused) or "taken")

        future.add_done_callback(answered)


def _message(name: str, value: Any) -> Parameter:
    """``name`` = ``value`` as the rig declares the parameter (a float stays a double)."""
    spec = ALL_PARAMETERS.get(name)
    typed = spec.kind(value) if spec is not None else value
    kind, field = _TYPES[type(typed)]
    return Parameter(name=name, value=ParameterValue(type=kind, **{field: typed}))


_TYPES: dict[type, tuple[int, str]] = {
    bool: (ParameterType.PARAMETER_BOOL, "bool_value"),
    int: (ParameterType.PARAMETER_INTEGER, "integer_value"),
    float: (ParameterType.PARAMETER_DOUBLE, "double_value"),
    str: (ParameterType.PARAMETER_STRING, "string_value")}
