"""``rig_node``: the wind-tunnel rig on ROS 2 — the model stepped in real-time-scaled sim time.

Topics (all stamped with the same sim time = step count × dt):

=====================  ==========================  =============================================
``/joint_states``      sensor_msgs/JointState      joints ``flap``, ``pitch``: position β, φ [rad],
                                                   velocity β', φ' [rad/s], effort: aerodynamic
                                                   flap and pitch moments over I_β [1/s²]
``/aero/coefficients`` sensor_msgs/JointState      names ``strip_1..N``, ``section``: position α
                                                   [rad] (section: span mean), velocity C_l,
                                                   effort C_m (about ¼ chord)
``/pitch/applied``     sensor_msgs/JointState      name ``theta_con``: θ_con [rad], θ_con'
                                                   [rad/s], θ_con'' [rad/s²] as applied
``/clock``             rosgraph_msgs/Clock         sim time, for ``use_sim_time`` nodes
``/diagnostics``       diagnostic_msgs/Diagnostic  ~1 Hz wall: timing, commands, motion state
=====================  ==========================  =============================================

Subscriptions: ``/swashplate`` (std_msgs/Float64MultiArray [θ0 rad, θs rad, Ω rad/s]),
``/pitch_command`` (std_msgs/Float64, θ_cmd rad, through the servo; overrides the swashplate
law while fresh), ``/airspeed`` (std_msgs/Float64, m/s). Services: ``~/reset`` (Trigger),
``~/pause`` (SetBool), ``~/step`` (Trigger: ``rig.step_count`` steps while paused).
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from blade_rig_sim import kernel, messages
from blade_rig_sim.actuator import Servo, ServoSpec
from blade_rig_sim.bagio import CONFIG_METADATA, CONFIG_TOPIC, BagWriter
from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.pacing import Pacer
from blade_rig_sim.params import PARAMETERS, ParamSpec, ParamValue, config_from_values
from blade_rig_sim.qos import COMMANDS, LATCHED, RELIABLE_STREAM
from blade_rig_sim.spinning import run_node
from blade_rig_sim.stepper import Stepper

NODE_NAME = "rig_node"


def _spec(key: str, default: ParamValue, doc: str, **kw: Any) -> ParamSpec:
    return ParamSpec(key=key, default=default, doc=doc, **kw)


#: The node's own parameters (the model's are :data:`blade_rig_sim.params.PARAMETERS`).
NODE_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        _spec("rig.real_time_factor", 1.0, "sim seconds per wall second (0 = as fast as possible)",
              lo=0.0, hi=1000.0, runtime=True),
        _spec("rig.publish_rate_hz", 1000.0, "publish rate in sim time (capped at 1/dt)",
              unit="Hz", lo=0.0, hi=1e6, lo_open=True, runtime=True),
        _spec("rig.max_catchup_steps", 200, "steps one tick may take to catch up after a stall",
              lo=1, hi=100000),
        _spec("rig.on_divergence", "stop", "what a diverged run does",
              choices=("stop", "reset", "hold")),
        _spec("rig.command_timeout_s", 0.1, "sim time after which a pitch command is stale",
              unit="s", lo=0.0, hi=60.0, lo_open=True),
        _spec("rig.qos", "sensor_data", "QoS of the high-rate streams",
              choices=("sensor_data", "reliable")),
        _spec("rig.start_paused", False, "start paused (for lockstep use)"),
        _spec("rig.step_count", 1, "steps one ~/step call takes", lo=1, hi=1000000, runtime=True),
        _spec("rig.servo.bandwidth_hz", 40.0, "pitch servo natural frequency", unit="Hz",
              lo=0.0, hi=1000.0, lo_open=True),
        _spec("rig.servo.damping", 0.7, "pitch servo damping ratio", lo=0.0, hi=10.0,
              lo_open=True),
        _spec("rig.servo.rate_limit_radps", 10.0, "pitch servo rate limit", unit="rad/s",
              lo=0.0, hi=1000.0, lo_open=True),
        _spec("rig.servo.position_limit_deg", 20.0, "pitch servo position limit", unit="deg",
              lo=0.0, hi=90.0, lo_open=True),
        _spec("rig.lockstep", False, "wait for a pitch command after every publish (HIL lockstep)"),
        _spec("rig.lockstep_timeout_s", 1.0, "wall time a lockstep rig waits for a command",
              unit="s", lo=0.0, hi=600.0, lo_open=True),
        _spec("rig.record", False, "record what the rig publishes and accepts into a bag"),
        _spec("rig.bag_dir", "bags", "directory of the rig's bags"),
        _spec("rig.bag_name", "", "bag name (default rig-<UTC timestamp>); never overwritten"),
        _spec("rig.flush_interval_s", 1.0, "longest stretch of data a crash may lose",
              unit="s", lo=0.0, hi=60.0, lo_open=True),
        _spec("rig.duration_s", 0.0, "stop (and close the bag) after this sim time; 0 = never",
              unit="s", lo=0.0, hi=1e7),
    )
}
ALL_PARAMETERS = {**PARAMETERS, **NODE_PARAMETERS}
#: What the rig records of itself (published streams and accepted commands).
RECORDED_TOPICS = {
    "/joint_states": messages.JOINT_STATE, "/aero/coefficients": messages.JOINT_STATE,
    "/pitch/applied": messages.JOINT_STATE, "/clock": messages.CLOCK,
    "/swashplate": messages.FLOAT64_ARRAY, "/pitch_command": messages.FLOAT64,
    "/airspeed": messages.FLOAT64,
}
_MOTION_STATIC_PTP_RAD = 1e-6


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    unit = f" [{spec.unit}]" if spec.unit else ""
    desc = ParameterDescriptor(description=f"{spec.doc}{unit}", read_only=not spec.runtime)
    if spec.kind is float and math.isfinite(spec.lo) and math.isfinite(spec.hi):
        desc.floating_point_range = [FloatingPointRange(from_value=spec.lo, to_value=spec.hi)]
    elif spec.kind is int and math.isfinite(spec.lo) and math.isfinite(spec.hi):
        desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    if spec.choices:
        desc.additional_constraints = "one of " + ", ".join(spec.choices)
    return desc


class RigNode(Node):
    """The rig: one :class:`Stepper` paced against the wall clock, commanded over topics."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for key, spec in ALL_PARAMETERS.items():
            try:
                self.declare_parameter(key, spec.default, _descriptor(spec))
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                raise SystemExit(f"rig_node: parameter '{key}': {exc} "
                                 f"(allowed: {spec.range_text()})") from None
        values = {k: self.get_parameter(k).value for k in ALL_PARAMETERS}
        try:
            for key, value in values.items():
                ALL_PARAMETERS[key].validate(value)
            self.config = config_from_values(values)
        except BladeRigError as exc:
            raise SystemExit(f"rig_node: {exc}") from None
        self.values = values
        self.dt = self.config.dt_s
        self.stepper = Stepper(self.config)
        self.n_strips = self.config.model.n_strips
        self.servo = Servo(
            ServoSpec(
                bandwidth_hz=float(values["rig.servo.bandwidth_hz"]),
                damping=float(values["rig.servo.damping"]),
                rate_limit_radps=float(values["rig.servo.rate_limit_radps"]),
                position_limit_rad=math.radians(float(values["rig.servo.position_limit_deg"])),
            ),
            self.dt,
        )
        self.pacer = Pacer(
            dt=self.dt, real_time_factor=float(values["rig.real_time_factor"]),
            max_catchup_steps=int(values["rig.max_catchup_steps"]),
        )
        self.publish_every = self._publish_every(float(values["rig.publish_rate_hz"]))
        self._dt_ns = round(self.dt * 1e9)
        self.duration_steps = round(float(values["rig.duration_s"]) / self.dt)
        self.paused = bool(values["rig.start_paused"])
        self.halted = False  # diverged and stopped/held
        self.swashplate = tuple(self.stepper.u[kernel.U_THETA0:kernel.U_OMEGA + 1])
        self.external = False
        self.last_command_step = -1
        self.counts = {"accepted": 0, "rejected": 0, "fallbacks": 0, "divergences": 0,
                       "lockstep_timeouts": 0}
        self._last_good: list[Any] | None = None
        self._diag_window = [math.inf, -math.inf]
        self._diag_last = (time.monotonic(), 0)

        stream_qos = (qos_profile_sensor_data if values["rig.qos"] == "sensor_data"
                      else RELIABLE_STREAM)
        command_qos = COMMANDS
        self.pub_joints = self.create_publisher(JointState, "joint_states", stream_qos)
        self.pub_aero = self.create_publisher(JointState, "aero/coefficients", stream_qos)
        self.pub_pitch = self.create_publisher(JointState, "pitch/applied", stream_qos)
        self.pub_clock = self.create_publisher(Clock, "/clock", stream_qos)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_config = self.create_publisher(String, CONFIG_TOPIC, LATCHED)
        self.pub_config.publish(String(data=json.dumps(values, sort_keys=True)))
        self.create_subscription(Float64MultiArray, "swashplate", self._on_swashplate, command_qos)
        self.create_subscription(Float64, "pitch_command", self._on_pitch_command, command_qos)
        self.create_subscription(Float64, "airspeed", self._on_airspeed, command_qos)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self._msgs = self._make_messages()
        self.bag: BagWriter | None = self._open_bag() if values["rig.record"] else None
        self.finished = False
        self.lockstep = bool(values["rig.lockstep"])
        self._awaiting_command = self.lockstep  # the t = 0 sample below awaits its answer
        self._ever_commanded = False
        self._last_publish_wall = time.monotonic()
        self._latency: list[float] = []
        self.timer = self.create_timer(self._tick_period(), self._on_tick)
        self.create_timer(1.0, self._on_diagnostics)
        self._publish()  # the initial state, at t = 0

    # --- set-up helpers ----------------------------------------------------------------------
    def _publish_every(self, rate_hz: float) -> int:
        return max(1, round(1.0 / (rate_hz * self.dt)))

    def _tick_period(self) -> float:
        per = self.pacer.wall_per_step
        return 5e-4 if per == 0 else max(per, 1e-3)

    def _make_messages(self) -> list[Any]:
        joints = JointState(name=["flap", "pitch"])
        aero = JointState(name=[f"strip_{i + 1}" for i in range(self.n_strips)] + ["section"])
        pitch = JointState(name=["theta_con"])
        return [joints, aero, pitch, Clock()]

    def _open_bag(self) -> BagWriter:
        name = str(self.values["rig.bag_name"]) or time.strftime("rig-%Y%m%d-%H%M%S", time.gmtime())
        path = Path(str(self.values["rig.bag_dir"])) / name
        try:
            bag = BagWriter(path, flush_interval_s=float(self.values["rig.flush_interval_s"]))
        except BladeRigError as exc:
            raise SystemExit(f"rig_node: cannot record: {exc}") from None
        for topic, msgtype in RECORDED_TOPICS.items():
            bag.add_topic(topic, msgtype)
        bag.add_metadata(CONFIG_METADATA, {"values": json.dumps(self.values, sort_keys=True)})
        self.get_logger().info(f"recording to {path}")
        return bag

    def close(self) -> None:
        """Finalise the bag (file and metadata.yaml); safe to call twice."""
        if self.bag is not None and not self.bag.closed:
            self.bag.close()
            counts = ", ".join(f"{k} {v}" for k, v in self.bag.counts.items())
            print(f"rig_node: bag {self.bag.path} closed: {counts}", file=sys.stderr)

    def _record(self, topic: str, data: bytes) -> None:
        if self.bag is not None:
            self.bag.write(topic, self.stepper.step_count * self._dt_ns, data)

    # --- the loop ----------------------------------------------------------------------------
    def _on_tick(self) -> None:
        if self.lockstep:
            self._lockstep_tick()
            return
        if self.halted and self.values["rig.on_divergence"] == "hold":
            with self._unless_shutting_down():
                self._republish_last()  # consumers keep seeing the last finite sample
            return
        if self.paused or self.halted or self.finished:
            return
        due = self.pacer.due(time.monotonic(), self.stepper.step_count)
        if self.duration_steps:
            due = min(due, self.duration_steps - self.stepper.step_count)
        with self._unless_shutting_down():
            self._advance(due)
        if self.duration_steps and self.stepper.step_count >= self.duration_steps:
            self.finished = True  # main() ends the run and closes the bag

    def _lockstep_tick(self) -> None:
        """Lockstep: time only moves when the controller has answered the last publish.

        Until a first command ever arrives the last sample is re-published (a late controller
        still gets it); after that a silent controller times out, the swashplate law takes the
        period, and the timeout is counted."""
        if self.paused or self.halted or self.finished:
            return
        if not self._awaiting_command:
            self._lockstep_advance()
            return
        waited = time.monotonic() - self._last_publish_wall
        if not self._ever_commanded:
            if waited > 0.1:
                with self._unless_shutting_down():
                    self._republish_last()
                self._last_publish_wall = time.monotonic()
            return
        if waited > float(self.values["rig.lockstep_timeout_s"]):
            self.counts["lockstep_timeouts"] += 1
            self.get_logger().warn(f"lockstep: no command for {waited:.3f} s; the swashplate "
                                   "law takes this period", throttle_duration_sec=1.0)
            self._fall_back()
            self._lockstep_advance()

    def _lockstep_advance(self) -> None:
        self._awaiting_command = True
        with self._unless_shutting_down():
            self._advance(self.publish_every)
        if self.duration_steps and self.stepper.step_count >= self.duration_steps:
            self.finished = True

    @contextmanager
    def _unless_shutting_down(self) -> Iterator[None]:
        """A signal shuts the context down under a running callback; its publishes then fail.
        That is the end of the run, not an error: anything else still raises."""
        try:
            yield
        except Exception:
            if self.context.ok():
                raise

    def _advance(self, steps: int) -> None:
        """Take ``steps`` steps, publishing on the publish schedule. Between two publishes
        under the swashplate law the inputs are constant, so those steps go in one call."""
        end = self.stepper.step_count + steps
        while self.stepper.step_count < end:
            self._apply_command_source()
            if self.external:
                ok = self.stepper.step()
                self.servo.step()
            else:
                to_publish = self.publish_every - self.stepper.step_count % self.publish_every
                ok = self.stepper.advance(min(to_publish, end - self.stepper.step_count))
            if not ok:
                self._on_diverged()
                return
            if self.stepper.step_count % self.publish_every == 0:
                self._publish()

    def _apply_command_source(self) -> None:
        """External command while fresh (through the servo); else the swashplate law."""
        if self.external:
            age = (self.stepper.step_count - self.last_command_step) * self.dt
            if age > float(self.values["rig.command_timeout_s"]) and not self.lockstep:
                self._fall_back()
                self.get_logger().warn(
                    f"pitch command stale for {age:.3f} s: back to the swashplate law")
                return
            self.stepper.set_external(*self.servo.output())

    def _fall_back(self) -> None:
        """Back to the swashplate law, counted as a fallback."""
        if self.external:
            self.counts["fallbacks"] += 1
        self.external = False
        self.stepper.set_swashplate(*self.swashplate)
        self.stepper.set_external(0.0)

    def _publish(self) -> None:
        self._last_publish_wall = time.monotonic()
        out = self.stepper.outputs()
        q = self.stepper.q
        n = self.n_strips
        if not (np.all(np.isfinite(out)) and np.all(np.isfinite(q))):
            return  # never publish a non-finite value
        t_ns = self.stepper.step_count * self._dt_ns
        sec, nsec = divmod(t_ns, 1_000_000_000)
        joints, aero, pitch, clock = self._msgs
        for msg in (joints, aero, pitch):
            msg.header.stamp.sec = sec
            msg.header.stamp.nanosec = nsec
        clock.clock.sec = sec
        clock.clock.nanosec = nsec
        o = 3 * n
        joints.position = [float(q[1]), float(q[3])]
        joints.velocity = [float(q[0]), float(q[2])]
        joints.effort = [float(out[o + kernel.O_FLAP_MOMENT]),
                         float(out[o + kernel.O_PITCH_MOMENT])]
        alpha = out[:n]
        aero.position = [*map(float, alpha), float(alpha.mean())]
        aero.velocity = [*map(float, out[n:2 * n]), float(out[o + kernel.O_CL])]
        aero.effort = [*map(float, out[2 * n:3 * n]), float(out[o + kernel.O_CM])]
        pitch.position = [float(out[o + kernel.O_THETA_CON])]
        pitch.velocity = [float(out[o + kernel.O_THETA_CON_D])]
        pitch.effort = [float(out[o + kernel.O_THETA_CON_DD])]
        self.pub_joints.publish(joints)
        self.pub_aero.publish(aero)
        self.pub_pitch.publish(pitch)
        self.pub_clock.publish(clock)
        if self.bag is not None:
            self._record("/joint_states", messages.joint_state(
                sec, nsec, joints.name, joints.position, joints.velocity, joints.effort))
            self._record("/aero/coefficients", messages.joint_state(
                sec, nsec, aero.name, aero.position, aero.velocity, aero.effort))
            self._record("/pitch/applied", messages.joint_state(
                sec, nsec, pitch.name, pitch.position, pitch.velocity, pitch.effort))
            self._record("/clock", messages.clock(sec, nsec))
        self._diag_window[0] = min(self._diag_window[0], float(q[3]))
        self._diag_window[1] = max(self._diag_window[1], float(q[3]))

    def _republish_last(self) -> None:
        joints, aero, pitch, _clock = self._msgs
        self.pub_joints.publish(joints)
        self.pub_aero.publish(aero)
        self.pub_pitch.publish(pitch)

    def _on_diverged(self) -> None:
        self.counts["divergences"] += 1
        policy = self.values["rig.on_divergence"]
        self.get_logger().error(
            f"run diverged at t = {self.stepper.time:.3f} s (|φ| or |β| beyond its limit); "
            f"on_divergence = {policy}")
        if self.bag is not None:
            self.bag.add_metadata("blade_rig_events", {"diverged_at_s": f"{self.stepper.time:.6f}"})
        if policy == "reset":
            self._reset()
        else:
            self.halted = True
        self._publish_diagnostics()

    def _reset(self) -> None:
        self.stepper.reset()
        self.external = False
        self.stepper.set_swashplate(*self.swashplate)
        self.stepper.set_external(0.0)
        self.halted = False
        self.pacer.anchor(time.monotonic(), 0)
        self._publish()

    # --- commands ----------------------------------------------------------------------------
    def _reject(self, what: str, why: str) -> None:
        self.counts["rejected"] += 1
        self.get_logger().warn(f"rejected {what}: {why}", throttle_duration_sec=1.0)

    def _on_swashplate(self, msg: Float64MultiArray) -> None:
        data = list(msg.data)
        if len(data) != 3:
            self._reject("swashplate command", f"expected 3 values [θ0, θs, Ω], got {len(data)}")
            return
        try:
            self.stepper.set_swashplate(*data)
        except BladeRigError as exc:
            self._reject("swashplate command", str(exc))
            return
        self.swashplate = (data[0], data[1], data[2])
        self._record("/swashplate", messages.float64_array(data))
        if self.external:  # the law applies again after the external command goes stale
            self.stepper.set_swashplate(0.0, 0.0, 0.0)
        self.counts["accepted"] += 1

    def _on_pitch_command(self, msg: Float64) -> None:
        theta = float(msg.data)
        limit = self.servo.spec.position_limit_rad
        if not math.isfinite(theta) or abs(theta) > limit:
            self._reject("pitch command", f"θ_cmd must be finite and within ±{limit:.4g} rad")
            return
        if not self.external:
            out = self.stepper.outputs()
            o = 3 * self.n_strips
            self.servo.reset(float(out[o + kernel.O_THETA_CON]),
                             float(out[o + kernel.O_THETA_CON_D]))
            self.stepper.set_swashplate(0.0, 0.0, 0.0)
            self.external = True
        self.servo.set_command(theta)
        self.last_command_step = self.stepper.step_count
        self._latency.append(time.monotonic() - self._last_publish_wall)
        self._record("/pitch_command", messages.float64(theta))
        self._ever_commanded = True
        if self.lockstep and self._awaiting_command:
            self._awaiting_command = False  # answered: the next period runs at once
            if not (self.paused or self.halted or self.finished):
                self._lockstep_advance()
        self.counts["accepted"] += 1

    def _on_airspeed(self, msg: Float64) -> None:
        try:
            self.stepper.set_airspeed(float(msg.data))
        except BladeRigError as exc:
            self._reject("airspeed", str(exc))
            return
        self._record("/airspeed", messages.float64(msg.data))
        self.counts["accepted"] += 1

    # --- services ----------------------------------------------------------------------------
    def _on_reset(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        self._reset()
        res.success, res.message = True, "reset to the configured initial conditions"
        return res

    def _on_pause(self, req: SetBool.Request, res: SetBool.Response) -> SetBool.Response:
        self.paused = bool(req.data)
        if not self.paused:
            self.pacer.anchor(time.monotonic(), self.stepper.step_count)
        res.success, res.message = True, "paused" if self.paused else "running"
        return res

    def _on_step(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        if not self.paused:
            res.success, res.message = False, "step works only while paused"
            return res
        if self.halted:
            res.success, res.message = False, "the run diverged; reset first"
            return res
        before = self.stepper.step_count
        self._advance(int(self.values["rig.step_count"]))
        res.success = True
        res.message = f"stepped {self.stepper.step_count - before}, t = {self.stepper.time:.6f} s"
        return res

    # --- parameters --------------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        updates: dict[str, ParamValue] = {}
        for p in params:
            spec = ALL_PARAMETERS.get(p.name)
            if spec is None:
                continue  # use_sim_time and other rclpy parameters
            try:
                updates[p.name] = spec.validate(p.value)
            except BladeRigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            if not spec.runtime:
                return SetParametersResult(successful=False, reason=f"{p.name} is read-only")
        merged = {**self.values, **updates}
        try:
            if "airspeed_mps" in updates:
                self.stepper.set_airspeed(float(merged["airspeed_mps"]))
            if {"theta0_deg", "theta_s_deg", "freq_hz"} & updates.keys():
                law = (math.radians(float(merged["theta0_deg"])),
                       math.radians(float(merged["theta_s_deg"])),
                       2 * math.pi * float(merged["freq_hz"]))
                if not self.external:
                    self.stepper.set_swashplate(*law)
                self.swashplate = law
        except BladeRigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if "rig.real_time_factor" in updates:
            self.pacer.set_real_time_factor(float(merged["rig.real_time_factor"]),
                                            time.monotonic(), self.stepper.step_count)
            self.timer.timer_period_ns = int(self._tick_period() * 1e9)
        if "rig.publish_rate_hz" in updates:
            self.publish_every = self._publish_every(float(merged["rig.publish_rate_hz"]))
        self.values = merged
        return SetParametersResult(successful=True)

    # --- diagnostics -------------------------------------------------------------------------
    def motion_state(self) -> str:
        if self.halted or self.stepper.diverged:
            return "diverged"
        lo, hi = self._diag_window
        if not math.isfinite(lo):
            return "unknown"
        return "static" if hi - lo < _MOTION_STATIC_PTP_RAD else "oscillating"

    def _on_diagnostics(self) -> None:
        with self._unless_shutting_down():
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        wall0, steps0 = self._diag_last
        steps = self.stepper.step_count
        achieved = (steps - steps0) * self.dt / max(now - wall0, 1e-9)
        self._diag_last = (now, steps)
        p50, p99, worst = self.pacer.lateness_stats()
        lat = np.asarray(self._latency) if self._latency else np.zeros(1)
        lat50, lat99 = float(np.percentile(lat, 50)), float(np.percentile(lat, 99))
        self._latency.clear()
        motion = self.motion_state()
        self._diag_window = [math.inf, -math.inf]
        status = DiagnosticStatus(name="blade_rig: physics", hardware_id="blade_rig_sim")
        if motion == "diverged":
            status.level, status.message = DiagnosticStatus.ERROR, "run diverged"
        elif self.pacer.reanchors and self.pacer.lost_s > 0:
            status.level = DiagnosticStatus.WARN
            status.message = f"lost {self.pacer.lost_s:.3f} s of real time to stalls"
        else:
            status.level = DiagnosticStatus.OK
            status.message = "paused" if self.paused else "running"
        values = {
            "sim_time_s": f"{self.stepper.time:.6f}",
            "real_time_factor_set": f"{self.pacer.real_time_factor:g}",
            "real_time_factor_achieved": f"{achieved:.4f}",
            "lateness_p50_ms": f"{p50 * 1e3:.3f}",
            "lateness_p99_ms": f"{p99 * 1e3:.3f}",
            "lateness_max_ms": f"{worst * 1e3:.3f}",
            "catchup_steps": str(self.pacer.catchup_steps),
            "reanchors": str(self.pacer.reanchors),
            "real_time_lost_s": f"{self.pacer.lost_s:.6f}",
            "commands_accepted": str(self.counts["accepted"]),
            "commands_rejected": str(self.counts["rejected"]),
            "command_fallbacks": str(self.counts["fallbacks"]),
            "command_source": "external" if self.external else "swashplate",
            "motion": motion,
            "paused": str(self.paused).lower(),
            "airspeed_mps": f"{self.stepper.u[kernel.U_AIRSPEED]:g}",
            "recorded_messages": str(sum(self.bag.counts.values())) if self.bag else "0",
            "lockstep": str(self.lockstep).lower(),
            "lockstep_timeouts": str(self.counts["lockstep_timeouts"]),
            "command_latency_p50_ms": f"{lat50 * 1e3:.3f}",
            "command_latency_p99_ms": f"{lat99 * 1e3:.3f}",
        }
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(arr)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point of ``rig_node`` (``ros2 run blade_rig_sim rig_node`` or ``blade-rig node``)."""
    return run_node(sys.argv if args is None else args, RigNode,
                    done=lambda node: node.finished, on_exit=RigNode.close)


if __name__ == "__main__":
    sys.exit(main())
