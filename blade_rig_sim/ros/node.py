"""``rig_node``: the wind-tunnel rig on ROS 2 — the model stepped in real-time-scaled sim time.

Its topics, services, QoS, joints and diagnostics are :mod:`blade_rig_sim.protocol` (the
user guide's generated tables): the three JointState streams and ``/clock`` stamped with the same
sim time (step count × dt), ``/diagnostics``, ``/blade_rig/config`` (latched, again to each new
subscriber and after every change) and ``/blade_rig/events``; it takes ``/swashplate``,
``/pitch_command``, ``/pitch_command_stamped`` (raw, bounded before it is decoded) and
``/airspeed``; services ``~/reset``, ``~/pause``, ``~/step`` and ``~/record``. Every parameter
change, from ROS or the live view, goes through :meth:`RigNode.apply_parameters`'s one path.
With ``rig.wait_for_controller_s`` a free-running rig holds sim time at 0 until a peer
publishes pitch commands (a controller that is ready).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from blade_rig_sim import protocol
from blade_rig_sim.errors import BladeRigError, ConfigError
from blade_rig_sim.model.params import ParamSpec
from blade_rig_sim.network import is_loopback
from blade_rig_sim.rig.arguments import check_ros_arguments
from blade_rig_sim.rig.changes import ParameterPlan
from blade_rig_sim.rig.diagnostics import Diagnostics, run_summary, typed
from blade_rig_sim.rig.outputs import Level, Outcome
from blade_rig_sim.rig.parameters import ALL_PARAMETERS
from blade_rig_sim.rig.samples import RigSample
from blade_rig_sim.rig.session import RigSession
from blade_rig_sim.ros.interfaces import message_class
from blade_rig_sim.ros.qos import COMMANDS, profile
from blade_rig_sim.ros.spinning import run_node

if TYPE_CHECKING:
    from blade_rig_sim.live.server import LiveView

__all__ = ["NODE_NAME", "RigNode", "main"]


NODE_NAME = protocol.NODE_NAME
_LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
           "error": DiagnosticStatus.ERROR}


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The parameter's documentation for ROS tools.

    The constraints are stated, not enforced by rclpy: every change, of any type, reaches the
    session, which validates it (one message for ROS, the live view and the command line) and counts
    what it refuses.
    """
    unit = f" [{spec.unit}]" if spec.unit else ""
    access = "" if spec.runtime else " (read-only: set at start-up)"
    return ParameterDescriptor(description=f"{spec.doc}{unit}{access}", dynamic_typing=True,
                               additional_constraints=f"{spec.kind.__name__}, "
                                                      f"{spec.range_text()}")


class RigNode(Node):
    """The rig: a session wired to parameters, topics, services and a timer.

    The session is a :class:`~blade_rig_sim.rig.session.RigSession`; this node only wires it.

    Parameters
    ----------
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        # --- parameters: declared from the one table, validated by the session
        for key, spec in ALL_PARAMETERS.items():
            try:
                self.declare_parameter(key, spec.default, _descriptor(spec))
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                raise ConfigError(key, f"{exc} (allowed: {spec.range_text()})") from None
        values = {k: self.get_parameter(k).value for k in ALL_PARAMETERS}
        self.live: LiveView | None = None
        self.session = RigSession(values, self)
        self._plan: ParameterPlan | None = None  # checked in on-set, applied in post-set
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        if values["rig.live"]:
            try:
                self.live = self._start_live(values)
            except BaseException:
                self.session.close()  # a bag already opened keeps what it has, valid
                raise

        # --- topics
        self._stream_qos = profile(protocol.STREAM_QOS[str(values["rig.qos"])])
        self._pub_events = self._qos_events(PublisherEventCallbacks)
        sub_events = self._qos_events(SubscriptionEventCallbacks)
        #: The sample streams' publishers by topic (the truth's made with its first sample).
        self.streams = {topic: self._stream(topic) for topic in protocol.SAMPLE_TOPICS}
        self.pub_diag = self._publisher(protocol.DIAGNOSTICS)
        # latched, and again for every new subscriber: one with the tutorials' volatile QoS
        # gets it too (it would wait forever for a latched message it cannot see)
        self._config_again = 0  # reports at which the configuration is sent again
        self.pub_config = self._publisher(
            protocol.CONFIG,
            event_callbacks=PublisherEventCallbacks(matched=self._on_config_matched))
        self.pub_events = self._publisher(protocol.EVENTS)
        self.pub_config.publish(String(data=self.session.config_json))
        s = self.session
        for topic, callback, raw in (
                (protocol.SWASHPLATE, self._on_swashplate, False),
                (protocol.PITCH_COMMAND, self._on_pitch_command, False),
                (protocol.STAMPED_COMMAND, self._on_stamped_command, True),
                (protocol.AIRSPEED, self._on_airspeed, False)):
            self.create_subscription(message_class(topic.type), topic.name, callback, COMMANDS,
                                     raw=raw, event_callbacks=sub_events(topic.name))

        # --- services: the protocol's, each answered by the session's method it names
        for service in protocol.SERVICES:
            self.create_service(SetBool if service.takes_flag else Trigger, service.name,
                                self._service(getattr(s, service.action), service.takes_flag))

        # --- the loop
        self.timer = self.create_timer(s.tick_period_s, self._tick)
        self.create_timer(1.0, self._report)
        s.start()

    def _stream(self, topic: str) -> Any:
        """A sample's topic's publisher, of its type, at ``rig.qos`` (a stream) or its own QoS."""
        spec = protocol.BY_NAME[topic]
        qos = self._stream_qos if spec.qos == "stream" else profile(spec.qos)
        return self.create_publisher(message_class(spec.type), topic, qos,
                                     event_callbacks=self._pub_events(topic))

    def _publisher(self, topic: protocol.Topic, **kwargs: Any) -> Any:
        """A publisher of one of the protocol's topics, of its type, with its QoS."""
        assert isinstance(topic.qos, protocol.Qos)  # the streams' is rig.qos: _stream
        return self.create_publisher(message_class(topic.type), topic.name,
                                     profile(topic.qos), **kwargs)

    def _service(self, method: Any, takes_flag: bool) -> Any:
        """A service callback: the session's ``method`` (given the request's flag), answered."""
        if takes_flag:
            return lambda req, res: self._answer(method(bool(req.data)), res)
        return lambda _req, res: self._answer(method(), res)

    def _report(self) -> None:
        """The once-a-second diagnostics: the window's report, then a new window.

        With ``rig.progress``, the sim time on stderr too (:data:`protocol.PROGRESS_PREFIX`).
        """
        self.diagnostics(self.session.diagnostics())
        self.session.roll()
        if self._config_again:
            self._config_again -= 1
            self.config(self.session.config_json)
        if self.session.loop.settings.progress:
            print(f"{protocol.PROGRESS_PREFIX.decode()}{self.session.stepper.time:.3f} s",
                  file=sys.stderr, flush=True)

    @property
    def finished(self) -> bool:
        """Whether the run has ended by itself (:data:`~blade_rig_sim.protocol.ENDINGS`)."""
        return self.session.loop.finished

    def exit_status(self) -> int:
        """The process's exit status: how the run ended (0 while it runs, after a signal)."""
        ending = self.session.loop.ending
        return 0 if ending is None else ending.status

    def _start_live(self, values: dict[str, Any]) -> LiveView:
        from blade_rig_sim.live.server import LiveView

        host = str(values["rig.live_host"])
        if not is_loopback(host):
            self.get_logger().warn(f"the live view listens on {host}, not on loopback: anyone "
                                   "who can reach it can steer the rig")
        live = LiveView(self.session, self.apply_parameters, host=host,
                        port=int(values["rig.live_port"]),
                        http_port=int(values["rig.live_http_port"]),
                        rate_hz=float(values["rig.live_rate_hz"]),
                        allowed=str(values["rig.live_allowed_origins"]))
        page, ws = live.urls
        print(f"rig_node: live view at {page} (Foxglove: {ws})", file=sys.stderr, flush=True)
        return live

    def _tick(self) -> None:
        if self.live is not None:
            self.live.serve()
        if self.session.loop.waiting_for_controller:
            self.session.controller_present(any(
                self.count_publishers(topic.name) for topic in (protocol.PITCH_COMMAND,
                                                                protocol.STAMPED_COMMAND)))
        self.session.tick()

    def close(self) -> None:
        """Stop the live view and finalise the bag; safe to call twice."""
        if self.live is not None:
            self.live.stop()
            self.live = None
        report = self.session.diagnostics(whole_run=True)  # the final one: the run's figures
        if self.context.ok():
            self.diagnostics(report)
        for text in run_summary(report.values):
            print(f"rig_node: {text}", file=sys.stderr)
        print(f"rig_node: final diagnostics {json.dumps(typed(report.values))}", file=sys.stderr)
        closed = self.session.close()
        if closed is not None:
            print(f"rig_node: {closed}", file=sys.stderr)

    def _on_swashplate(self, msg: Float64MultiArray) -> None:
        self.session.intake.swashplate(list(msg.data))

    def _on_pitch_command(self, msg: Float64) -> None:
        self.session.intake.pitch_command(float(msg.data))

    def _on_stamped_command(self, data: bytes) -> None:
        self.session.intake.pitch_cdr(data)

    def _qos_events(self, kind: Any) -> Any:
        """Event callbacks for an endpoint on a topic.

        A peer whose QoS cannot match goes into the session's diagnostics (rclpy's incompatible-QoS
        events).
        """
        def make(topic: str) -> Any:
            def on_incompatible(info: Any) -> None:
                policy = getattr(info.last_policy_kind, "name", str(info.last_policy_kind))
                self.session.qos_incompatible(topic, policy)
            return kind(incompatible_qos=on_incompatible)
        return make

    def _on_airspeed(self, msg: Float64) -> None:
        self.session.intake.airspeed(float(msg.data))

    @staticmethod
    def _answer(outcome: Outcome, response: Any) -> Any:
        response.success, response.message = outcome.ok, outcome.message
        return response

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """The on-set callback of rclpy: validate and plan, change nothing."""
        plan = self.session.plan_parameters({p.name: p.value for p in params})
        if isinstance(plan, Outcome):
            self._plan = None
            return SetParametersResult(successful=False, reason=plan.message)
        self._plan = plan
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, _params: list[Parameter]) -> None:
        """The post-set callback of rclpy: the values are stored; apply the plan made for them."""
        plan, self._plan = self._plan, None
        if plan is None:
            return
        self.session.apply_parameters(plan)
        period_ns = int(self.session.tick_period_s * 1e9)
        if period_ns != self.timer.timer_period_ns:
            self.timer.timer_period_ns = period_ns
            self.timer.reset()  # from now, not after the old period

    # --- RigOutputs ----------------------------------------------------------------------------
    def publish(self, sample: RigSample, *, fresh: bool) -> None:
        """Publish a step's sample (one offered again holds no clock and no section point).

        Parameters
        ----------
        sample : RigSample
            The step's sample.
        fresh : bool
            Whether sim time moved since the last publish (the live view is fed then).
        """
        for topic, data in sample.messages:  # the session's CDR, as it records it
            publisher = self.streams.get(topic)
            if publisher is None:
                publisher = self.streams[topic] = self._stream(topic)
            publisher.publish(data)
        if fresh and self.live is not None:
            self.live.offer(sample)

    def diagnostics(self, report: Diagnostics) -> None:
        """Publish a diagnostics report on ``/diagnostics``.

        Parameters
        ----------
        report : Diagnostics
            The report.
        """
        status = DiagnosticStatus(name=protocol.STATUS_NAME, hardware_id=protocol.HARDWARE_ID,
                                  level=_LEVELS[report.level], message=report.message)
        status.values = [KeyValue(key=k, value=v) for k, v in report.values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)
        if self.live is not None:
            self.live.diagnostics(report)

    def event(self, text: str) -> None:
        """Publish an event line on the events topic.

        Parameters
        ----------
        text : str
            The event, one JSON line.
        """
        self.pub_events.publish(String(data=text))

    def config(self, text: str) -> None:
        """Publish the run's parameters (JSON) and tell the live view.

        Parameters
        ----------
        text : str
            The parameters, as JSON.
        """
        self.pub_config.publish(String(data=text))
        if self.live is not None:
            self.live.config_changed()

    def _on_config_matched(self, info: Any) -> None:
        """A new subscriber of the configuration: sent to it now, and at the next two reports.

        A volatile subscriber (the tutorials' QoS) gets only what is sent once its side has
        matched too, which on a loaded machine can come after this side's event: the sends a
        second later reach it whatever the order.
        """
        if info.current_count_change > 0:
            self.config(self.session.config_json)
            self._config_again = 2

    def apply_parameters(self, changes: dict[str, object]) -> Outcome:
        """The one path of a parameter change from any door (ROS, the live view).

        Through rclpy's store, so that GetParameters says what the rig runs, into the session, which
        validates and announces it, and the timer's period. A value is typed as its parameter is
        declared first (a JSON 14 is the float 14.0 for a float parameter).

        Parameters
        ----------
        changes : dict
            New values by parameter name.
        """
        params = []
        for key, value in changes.items():
            spec = ALL_PARAMETERS.get(key)
            if spec is None:
                return Outcome(False, f"parameter '{key}': unknown parameter")
            try:
                params.append(Parameter(key, value=spec.validate(value)))
            except BladeRigError:
                return self.session.set_parameters({key: value})  # refused and counted there
        result = self.set_parameters_atomically(params)
        return Outcome(result.successful, result.reason)

    def log(self, level: Level, text: str) -> None:
        """Log ``text`` at ``level`` on the node's logger.

        Parameters
        ----------
        level : {"info", "warn", "error"}
            ``info``, ``warn`` or ``error``.
        text : str
            The line.
        """
        logger = self.get_logger()
        if level == "error":
            logger.error(text)
        elif level == "warn":  # the session rate-limits its warnings itself, cheaply
            logger.warn(text)
        else:
            logger.info(text)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``rig_node`` (``ros2 run blade_rig_sim rig_node`` or ``blade-rig node``).

    The command line's parameters are checked before rclpy starts: a value the rig cannot use
    is one line and exit status 2, before anything runs.

    Parameters
    ----------
    args : sequence of str or None, optional
        ROS arguments; None: the process's.
    """
    argv = sys.argv if args is None else args
    try:
        check_ros_arguments(argv, NODE_NAME)
    except BladeRigError as exc:
        print(f"{NODE_NAME}: {exc}", file=sys.stderr)
        return 2
    return run_node(NODE_NAME, argv, RigNode, done=lambda node: node.finished,
                    on_exit=RigNode.close, status=RigNode.exit_status)


if __name__ == "__main__":
    sys.exit(main())
