"""The rig session: everything the rig decides, with no ROS in it.

A :class:`RigSession` owns the stepper, the pacer, the pitch servo and the bag. It decides how
many steps are due at each tick (pacing, bounded catch-up), which pitch law acts (the swashplate
law, or an external command while it is fresh, through the servo), when a lockstep rig may move
on, what a divergence does, what gets recorded and what the diagnostics say. The ROS node is
wiring: it calls :meth:`RigSession.tick` from a timer, hands over commands, services and
parameter changes, and implements :class:`RigOutputs` to put samples and diagnostics on
topics. Tests drive a session with a fake wall clock and fake outputs.
"""

from __future__ import annotations

import json
import math
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from blade_rig_sim.bags import cdr
from blade_rig_sim.errors import BladeRigError, InputError
from blade_rig_sim.model.params import (
    OperatingPoint,
    ParamValue,
    config_from_values,
    whole_steps,
)
from blade_rig_sim.protocol import (
    AIRSPEED,
    ENDINGS,
    EVENTS_TOPIC,
    PITCH_COMMAND,
    SECTION_JOINT,
    STAMPED_COMMAND_TOPIC,
    STAMPED_JOINTS,
    SWASHPLATE,
    Ending,
    strip_joints,
)
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.commands import (
    REFUSALS,
    DelayLine,
    StampRules,
    stamped_from_cdr,
    stamped_from_joint_state,
)
from blade_rig_sim.rig.diagnostics import Counters, Diagnostics, RunState, Warnings, Window, report
from blade_rig_sim.rig.disturbances import Disturbances
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.pacing import Pacer
from blade_rig_sim.rig.parameters import (
    ALL_PARAMETERS,
    RigSettings,
    check_rig_values,
    publish_every,
)
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.recording import SelfRecording
from blade_rig_sim.rig.samples import RigSample, SampleEncoder
from blade_rig_sim.rig.sensors import SensorChain, SensorSpec
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.stepping.stepper import Stepper, checked_inputs

__all__ = ["FAST_TICK_S", "LOCKSTEP_HELLO_S", "MAX_TICK_S", "MIN_TICK_S", "RECENT_PUBLISHES",
           "Level", "Outcome", "ParameterPlan", "RigOutputs", "RigSession"]


#: What the rig records of itself (published streams and accepted commands).
#: Stamped commands remembered for their latency (4 s at 1 kHz).
RECENT_PUBLISHES = 4096
#: Until a lockstep controller first answers, the last sample is re-published this often [s].
LOCKSTEP_HELLO_S = 0.1
#: Tick period when running as fast as possible, the shortest one otherwise, and the longest,
#: so that a slow real-time factor never freezes the loop past a change [s of wall time].
FAST_TICK_S = 5e-4
MIN_TICK_S = 1e-3
MAX_TICK_S = 0.02

Level = Literal["info", "warn", "error"]
class RigOutputs(Protocol):
    """Where a session's results go (the ROS node, or a test's collector)."""

    def publish(self, sample: RigSample, *, fresh: bool) -> None:
        """A sample: ``fresh`` at a new step, else the last one again (hold, lockstep)."""

    def diagnostics(self, report: Diagnostics) -> None:
        """Publish a diagnostics report."""

    def log(self, level: Level, text: str) -> None:
        """Log ``text`` at ``level``."""

    def event(self, text: str) -> None:
        """An event of the run (JSON), for :data:`~blade_rig_sim.bags.writer.EVENTS_TOPIC`."""

    def config(self, text: str) -> None:
        """The run's parameters (JSON) after a change: every door announces through it.

        Published on :data:`~blade_rig_sim.bags.writer.CONFIG_TOPIC`.
        """


@dataclass(frozen=True)
class ParameterPlan:
    """A parameter change, checked: the new values and what they make, ready to apply."""

    updates: dict[str, ParamValue]
    merged: dict[str, ParamValue]
    settings: RigSettings
    schedule: tuple[faults.Fault, ...] | None  # a new fault list, or None: the list kept
    publish_every: int
    chain: SensorChain | None  # the sensors on the (new) publish period


@dataclass(frozen=True)
class Outcome:
    """The answer to a request (a service call, a parameter change)."""

    ok: bool
    message: str


def _stamp(t_ns: int) -> tuple[int, int]:
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return sec, nsec


@dataclass
class _Lockstep:
    awaiting: bool = False  # a published sample awaits its command
    #: The last publish's /joint_states went out with its own stamp (not lost, not frozen).
    answerable: bool = True
    ever_commanded: bool = False
    last_publish_wall: float = 0.0
    #: Wall time of each recent publish by stamp: a stamped command's command-to-state latency.
    published: OrderedDict[int, float] = field(default_factory=OrderedDict)


class RigSession:
    """One run of the rig: validated parameters in, samples, bag and diagnostics out."""

    def __init__(self, values: Mapping[str, ParamValue], outputs: RigOutputs, *,
                 wall: Callable[[], float] = time.monotonic,
                 epoch_ns: Callable[[], int] = time.time_ns) -> None:
        check_rig_values(values)
        self.values = dict(values)
        self.config = config_from_values(self.values)
        self.outputs = outputs
        self.wall = wall
        self.dt = self.config.dt_s
        self._dt_ns = round(self.dt * 1e9)
        self.stepper = Stepper(self.config)
        self.aero_names = (*strip_joints(self.config.model.n_strips), SECTION_JOINT)
        self.encoder = SampleEncoder(self.stepper.output_index, self.stepper.state_labels,
                                     self.aero_names, self._dt_ns)
        self.servo = Servo(ServoSpec.from_values(self.values), self.dt)
        self._pitch_limit = self.servo.spec.position_limit_rad
        self._pitch_refusal = "θ_cmd must be a finite number [rad]"
        self.settings = s = RigSettings.from_values(self.values)
        self.pacer = Pacer(dt=self.dt, real_time_factor=s.real_time_factor,
                           max_catchup_steps=s.max_catchup_steps)
        self.publish_every = publish_every(s.publish_rate_hz, self.dt)
        self.duration_steps = whole_steps(s.duration_s, self.dt,
                                          "rig.duration_s")
        self.paused = s.start_paused
        self.lockstep = s.lockstep
        #: The stamp rules, and the answers waiting for their step (rig.command_delay_ms).
        self.stamps = StampRules(self._dt_ns, self.lockstep)
        self.delay = DelayLine(round(s.command_delay_ms * 1e-3 / self.dt),
                               self._dt_ns)
        wait = s.wait_for_controller_s
        #: While sim time is held at 0 for a controller: the wall time the wait ends.
        self._controller_deadline = (self.wall() + wait if wait > 0 and not self.lockstep
                                     else None)
        self.halted = False  # diverged and stopped or held
        #: How the run ended (None while it runs), and at what sim time [s].
        self.ending: Ending | None = None
        self.ended_at_s = 0.0
        timeout = s.first_answer_timeout_s
        #: Until a controller first answers (or appears, free-running): the wall time the
        #: run ends without one.
        self._answer_deadline = (self.wall() + timeout if timeout > 0 and
                                 (self.lockstep or wait > 0) else None)
        #: The one writer of the stepper's inputs: U + the gusts, the law, the servo's pitch.
        self.inputs = KernelInputs(self.stepper, airspeed_mps=self.config.operating.airspeed_mps,
                                   law=self.config.operating.law, on_held=self._airspeed_held)
        self.pitch = PitchSource(self.inputs, self.servo)
        #: The sensors and the faults of the run (idle with perfect sensors and no faults).
        self.disturb = Disturbances(SensorSpec.from_values(self.values), faults.parse(s.faults),
                                    inputs=self.inputs, servo=self.servo,
                                    period_s=self.publish_every * self.dt)
        self.counts = Counters()
        self._step = _Lockstep(awaiting=self.lockstep)  # the t = 0 sample awaits its answer
        self.window = Window(self.wall())
        self._run_wall0 = self.wall()
        self._run_steps = 0  # steps taken in all (a reset does not undo them)
        self._warn = Warnings(self.wall, lambda text: self.outputs.log("warn", text)).warn
        self.last_sample: RigSample | None = None
        self._last_qos_problem = ""
        self.recorder = SelfRecording(s, self._dt_ns,
                                      lambda text: self.outputs.log("info", text), epoch_ns)
        if s.record:
            self.recorder.start(0, self.config_json)

    @property
    def tick_period_s(self) -> float:
        """How often the node should call :meth:`tick` [s of wall time]."""
        per = self.pacer.wall_per_step
        return FAST_TICK_S if per == 0 else min(max(per, MIN_TICK_S), MAX_TICK_S)

    @property
    def config_json(self) -> str:
        """The run's parameters, as announced on the latched config topic and recorded."""
        return json.dumps(self.values, sort_keys=True)

    # --- recording (the room: :class:`~blade_rig_sim.rig.recording.SelfRecording`) ---------
    def _record(self, topic: str, data: bytes) -> None:
        if not self.recorder.write(topic, self.stepper.step_count, data):
            self._recording_stopped()

    def _record_sample(self, s: RigSample) -> None:
        if not self.recorder.write_sample(self.stepper.step_count, s.messages):
            self._recording_stopped()

    def _recording_stopped(self) -> None:
        self.outputs.log("error", f"recording stopped: {self.recorder.error}; the rig keeps "
                         "running")
        self.outputs.diagnostics(self.diagnostics())

    @property
    def recording(self) -> bool:
        """Whether the rig records a bag now."""
        return self.recorder.active

    def set_recording(self, on: bool) -> Outcome:
        """Start recording into a new bag, or close the current one."""
        if on == self.recording:
            return Outcome(False, "recording already" if on else "not recording")
        if not on:
            return Outcome(True, self.close() or "")
        try:
            path = self.recorder.start(self.stepper.step_count, self.config_json)
        except BladeRigError as exc:
            return Outcome(False, str(exc))
        return Outcome(True, f"recording to {path}")

    def close(self) -> str | None:
        """Finalise the bag (file and metadata.yaml).

        A line saying what it holds, or None without a bag. Safe to call twice.
        """
        return self.recorder.close()

    # --- the loop ----------------------------------------------------------------------------
    def start(self) -> None:
        """Publish the initial state, at t = 0 (the faults due at 0 acting)."""
        self._disturb()
        self._publish()

    @property
    def finished(self) -> bool:
        """Whether the run has ended by itself (:attr:`ending` says how)."""
        return self.ending is not None

    def _end(self, name: str, why: str) -> None:
        """The run ends by itself, as :data:`~blade_rig_sim.protocol.ENDINGS` ``[name]``."""
        self.ending = ENDINGS[name]
        self.ended_at_s = self.stepper.time
        self.outputs.log("info" if self.ending.status == 0 else "error",
                         f"the run ends ({name}) at t = {self.ended_at_s:.3f} s: {why}")

    def tick(self) -> None:
        """One timer tick: the steps that are due (or, in lockstep, the next period)."""
        if self.finished:
            return
        if self._answer_deadline is not None and self.wall() > self._answer_deadline:
            self._end("no_answer", "no controller answered within rig.first_answer_timeout_s "
                      f"= {self.settings.first_answer_timeout_s:g} s of wall time")
            return
        if self.lockstep:
            self._lockstep_tick()
            return
        if self.halted and self.settings.on_divergence == "hold":
            self._republish()  # consumers keep seeing the last finite sample
            return
        if self.paused or self.halted or self.finished or self.waiting_for_controller:
            return
        due = self.pacer.due(self.wall(), self.stepper.step_count)
        if self.duration_steps:
            due = min(due, self.duration_steps - self.stepper.step_count)
        self._advance(due)
        self._check_finished()

    def _check_finished(self) -> None:
        if self.duration_steps and self.stepper.step_count >= self.duration_steps \
                and not self.finished:
            self._end("duration", f"rig.duration_s = {self.settings.duration_s:g} s reached")

    def _lockstep_tick(self) -> None:
        """Lockstep: time only moves when the controller has answered the last publish.

        Until a first command ever arrives the last sample is re-published (a late controller
        still gets it); after that a silent controller times out, the swashplate law takes the
        period, and the timeout is counted.
        """
        if self.paused or self.halted:
            return
        if self._step.awaiting and not self._step.answerable:
            self._step.awaiting = False  # its state never reached the controller: not awaited
            self.counts.unanswerable_states += 1
        if not self._step.awaiting:
            self._lockstep_advance()  # an answered period, held until the clock allows it
            return
        waited = self.wall() - self._step.last_publish_wall
        if not self._step.ever_commanded:
            if waited > LOCKSTEP_HELLO_S:
                self._republish()
                self._step.last_publish_wall = self.wall()
            return
        if waited > self.settings.lockstep_timeout_s:
            self.counts.lockstep_timeouts += 1
            self._warn("lockstep", f"lockstep: no command for {waited:.3f} s; the "
                       "swashplate law takes this period")
            self._fall_back()
            self._lockstep_advance()

    def _lockstep_advance(self) -> None:
        """The next period, once answered and once ``rig.real_time_factor`` allows it.

        Sim time never runs ahead of the scaled wall clock (0: as fast as the answers come).
        """
        if self.pacer.ahead(self.wall(), self.stepper.step_count + self.publish_every):
            return
        self._step.awaiting = True
        self._advance(self.publish_every)
        self._check_finished()

    def _advance(self, steps: int) -> None:
        """Take ``steps`` steps, publishing on the publish schedule.

        Between two publishes under the swashplate law the inputs are constant, so those steps go in
        one call.
        """
        stepper = self.stepper
        end = stepper.step_count + steps
        delay = self.delay
        while stepper.step_count < end:
            before = stepper.step_count
            for theta in delay.release(before):
                self._take_pitch(theta)
            self._apply_command_source()
            if self.pitch.external:
                ok = self.pitch.step()
            else:
                steps = min(self.publish_every - before % self.publish_every, end - before)
                due = delay.next_step()
                if due is not None:  # stop where the first delayed command takes effect
                    steps = min(steps, due - before)
                ok = stepper.advance(steps)
            self._run_steps += stepper.step_count - before
            if not ok:
                self._on_diverged()
                return
            if self.disturb.active:  # the faults due now act on this publish and the next step
                self._disturb()
            if stepper.step_count % self.publish_every == 0:
                self._publish()

    def _apply_command_source(self) -> None:
        """External command while fresh (through the servo); else the swashplate law."""
        if not self.pitch.external:
            return
        age = self.pitch.age_s()
        if age > self.settings.command_timeout_s and not self.lockstep:
            self._fall_back()
            self._warn("stale", f"pitch command stale for {age:.3f} s: back to the "
                       "swashplate law")
            return
        self.pitch.drive()

    def _fall_back(self) -> None:
        """Back to the swashplate law, counted as a fallback."""
        if self.pitch.fall_back():
            self.counts.fallbacks += 1

    @property
    def external(self) -> bool:
        """An external command acts (through the servo), not the swashplate law."""
        return self.pitch.external

    @property
    def swashplate(self) -> tuple[float, float, float]:
        """The swashplate law (θ0 [rad], θs [rad], Ω [rad/s]), acting or waiting."""
        return self.pitch.law

    def _sample(self) -> tuple[RigSample, bool] | None:
        """The step's sample (None if not finite), and whether a controller can answer it.

        It cannot when the bench lost its ``/joint_states`` or froze its stamp.
        """
        sample = self.encoder.sample(self.stepper.step_count,
                                     self.stepper.current_state().tolist(),
                                     self.stepper.outputs().tolist())
        if sample is None or not self.disturb.active:
            return None if sample is None else (sample, True)
        j = sample.joints
        m = self.disturb.measure(sample.stamp_ns, j.position, j.velocity)
        measured = self.encoder.measured(
            sample, None if m is None else m.stamp_ns,
            *((m.angles, m.rates) if m is not None else ([], [])),
            self.stepper.input("airspeed_mps"))
        return measured, m is not None and m.stamp_ns == sample.stamp_ns

    def _disturb(self) -> None:
        """The faults that start and end now, applied; their events sent and recorded."""
        for event in self.disturb.update(self.stepper.step_count * self._dt_ns):
            self._event(event)

    def _event(self, event: dict[str, Any]) -> None:
        """An event of the run: on the events topic, and recorded where it happens."""
        text = json.dumps(event)
        self.outputs.event(text)
        self._record(EVENTS_TOPIC, cdr.string(text))

    def _publish(self) -> None:
        self._step.last_publish_wall = self.wall()
        made = self._sample()
        if made is None:
            return
        sample, self._step.answerable = made
        self.last_sample = sample
        published = self._step.published
        published[sample.stamp_ns] = self._step.last_publish_wall
        if len(published) > RECENT_PUBLISHES:
            published.popitem(last=False)
        self.outputs.publish(sample, fresh=True)
        self._record_sample(sample)
        self.window.note_phi(sample.joints.position[1])

    def _republish(self) -> None:
        if self.last_sample is not None:
            self.outputs.publish(self.last_sample, fresh=False)

    def _airspeed_held(self, held: bool, wanted_mps: float, seen: float) -> None:
        """U + gust went beyond the airspeed the blade is stepped at, or came back: said."""
        if held:
            self._warn("airspeed held", f"U + gust = {wanted_mps:.4g} m/s is held at "
                       f"{seen:.4g} m/s while it lasts")
        self._event({"event": "airspeed_held", "phase": "start" if held else "end",
                     "t_s": round(self.stepper.time, 9), "wanted_mps": round(wanted_mps, 9),
                     "seen_mps": round(seen, 9)})

    def _on_diverged(self) -> None:
        self.counts.divergences += 1
        policy = self.settings.on_divergence
        self.outputs.log("error", f"run diverged at t = {self.stepper.time:.3f} s (|φ| or |β| "
                         f"beyond its limit); on_divergence = {policy}")
        self.recorder.diverged(self.stepper.time)
        if policy == "reset":
            self.reset()
        else:
            self.halted = True
            if self.duration_steps:  # a run with a duration ends here, whatever the policy
                self._end("diverged", "|φ| or |β| beyond its limit")
        self.outputs.diagnostics(self.diagnostics())

    # --- commands ----------------------------------------------------------------------------
    def _reject(self, what: str, why: str) -> None:
        self.counts.rejected += 1
        self._warn(what, f"rejected {what}: ", why)

    def command_swashplate(self, data: Sequence[float]) -> None:
        """A swashplate command [θ0 rad, θs rad, Ω rad/s].

        The law from now on (after an external command while that is fresh).
        """
        values = list(data)
        if len(values) != 3:
            self._reject("swashplate command", f"expected 3 values [θ0, θs, Ω], got {len(values)}")
            return
        try:
            checked_inputs({"theta0_rad": values[0], "theta_s_rad": values[1],
                            "omega_radps": values[2]})
        except InputError as exc:
            self._reject("swashplate command", str(exc))
            return
        self.pitch.set_law((values[0], values[1], values[2]))
        self._record(SWASHPLATE.name, cdr.float64_array(values))
        self.counts.accepted += 1

    def command_pitch(self, theta: float) -> None:
        """θ_cmd [rad], absolute, through the servo, free-running.

        An unstamped command cannot answer a lockstep state: it is counted and ignored there.
        """
        if self.lockstep:
            self.counts.unstamped_in_lockstep += 1
            self._warn("unstamped", "lockstep: an unstamped pitch command cannot answer a "
                       f"state; answer on {STAMPED_COMMAND_TOPIC} with the state's stamp")
            return
        if not math.isfinite(theta):
            self._reject("pitch command", self._pitch_refusal)
            return
        theta = self._saturated(theta)
        self._latency(self.wall() - self._step.last_publish_wall)
        self._take_pitch(theta)
        self._record(PITCH_COMMAND.name, cdr.float64(theta))

    def command_pitch_stamped(self, theta: float, stamp_ns: int) -> None:
        """θ_cmd [rad] answering the state stamped ``stamp_ns``.

        In lockstep only the state the rig waits for (the last published); free-running any state
        not older than the last one answered. Stale, duplicate and future stamps are counted and
        ignored.
        """
        last = self.last_sample.stamp_ns if self.last_sample is not None else 0
        verdict = self.stamps.judge(stamp_ns, last)
        if verdict == "off_grid":
            self._reject("stamped pitch command", f"stamp {stamp_ns} ns is the stamp of no "
                         f"state (they are multiples of dt = {self._dt_ns} ns)")
            return
        if verdict == "future":
            self.counts.future_commands += 1
            self._warn("future", f"ignored a pitch command stamped {stamp_ns * 1e-9:.6f} s: "
                       f"the last state published is {last * 1e-9:.6f} s")
            return
        if verdict == "duplicate":
            self.counts.duplicate_commands += 1
            return
        if verdict == "stale":
            self.counts.stale_commands += 1
            self._warn("stale stamp", f"ignored a stale pitch command (stamp "
                       f"{stamp_ns * 1e-9:.6f} s, the rig is at {last * 1e-9:.6f} s)")
            return
        self.stamps.taken(stamp_ns)
        if not math.isfinite(theta):  # refused; in lockstep the period runs, the last held
            self._reject("pitch command", self._pitch_refusal)
            self._first_answer()
        else:
            theta = self._saturated(theta)
            published = self._step.published.get(stamp_ns)
            if published is not None:
                self._latency(self.wall() - published)
            self._take_stamped(theta, stamp_ns)
            sec, nsec = _stamp(stamp_ns)
            self._record(STAMPED_COMMAND_TOPIC, cdr.joint_state(sec, nsec, STAMPED_JOINTS,
                                                                [theta], [], []))
        if self.lockstep and self._step.awaiting:
            self._step.awaiting = False  # answered: the next period runs at once
            if not (self.paused or self.halted or self.finished):
                self._lockstep_advance()

    def command_pitch_cdr(self, data: bytes) -> None:
        """A stamped command as it arrives on the wire: :func:`stamped_from_cdr`."""
        self._command_stamped(stamped_from_cdr, data)

    def command_pitch_joint_state(self, names: Sequence[str], positions: Sequence[float],
                                  sec: int, nanosec: int) -> None:
        """A stamped command as a JointState's fields: :func:`stamped_from_joint_state`."""
        self._command_stamped(stamped_from_joint_state, names, positions, sec, nanosec)

    def _command_stamped(self, decode: Callable[..., tuple[float, int]], *args: Any) -> None:
        try:
            theta, stamp_ns = decode(*args)
        except REFUSALS as exc:
            self._reject("stamped pitch command", str(exc))
            return
        self.command_pitch_stamped(theta, stamp_ns)

    def _take_stamped(self, theta: float, stamp_ns: int) -> None:
        """With ``rig.command_delay_ms``, θ_cmd waits until its state's step + the delay.

        Free-running, one that comes later acts at once, counted; lockstep moves on only after
        the answer, so it is never late: a fixed loop delay that no machine's speed changes.
        Without a delay it acts now.
        """
        if not self.delay.delay_steps:
            self._take_pitch(theta)
            return
        step = self.delay.due_step(stamp_ns)
        if step > self.stepper.step_count:
            self.delay.hold(step, theta)
            return
        self.counts.late_commands += 1
        self._take_pitch(theta)

    def _latency(self, seconds: float) -> None:
        self.window.note_latency(seconds)

    def qos_incompatible(self, topic: str, policy: str) -> None:
        """A peer's endpoint on ``topic`` cannot match the rig's (``policy`` is why)."""
        self.counts.qos_incompatible += 1
        self._last_qos_problem = f"{topic}: {policy}"
        self._warn("qos", f"a peer's QoS on {topic} is incompatible with the rig's ({policy})")

    def _saturated(self, theta: float) -> float:
        """A finite θ_cmd [rad] within the servo's position limit, as its stop would hold it.

        Beyond the limit it is counted (``commands_saturated``) and acted on at the limit: a
        lockstep answer still answers its state.
        """
        limit = self._pitch_limit
        if -limit <= theta <= limit:
            return theta
        self.counts.saturated += 1
        self._warn("saturated", f"pitch command {theta:.4g} rad beyond ±{limit:.4g} rad: "
                   "acted on at the limit")
        return max(-limit, min(limit, theta))

    def _first_answer(self) -> None:
        """A controller has answered: the deadline is met; in lockstep the clock starts now."""
        if self._step.ever_commanded:
            return
        if self.lockstep:
            self.pacer.anchor(self.wall(), self.stepper.step_count)
        self._step.ever_commanded = True
        self._answer_deadline = None

    def _take_pitch(self, theta: float) -> None:
        self.pitch.take(theta)
        self._first_answer()
        self.counts.accepted += 1

    def command_airspeed(self, airspeed_mps: float) -> None:
        """Set U [m/s] from the airspeed topic; a bad value is refused and counted.

        Gusts ride on it from the next step, and do so already in the steps left of this one.
        """
        try:
            self.inputs.set_airspeed(airspeed_mps)
        except InputError as exc:
            self._reject("airspeed", str(exc))
            return
        self._record(AIRSPEED.name, cdr.float64(airspeed_mps))
        self.counts.accepted += 1

    # --- requests ----------------------------------------------------------------------------
    def reset(self) -> Outcome:
        """Back to the configured initial state, running the swashplate law."""
        before = self.stepper.time
        self._step.published.clear()
        self.stamps.restart()
        self.delay.clear()
        self.stepper.reinit()
        self.pitch.fall_back()
        self.disturb.restart()
        self.halted = False
        self.pacer.anchor(self.wall(), 0)
        self._mark_reset(before)
        self._disturb()
        self._publish()
        return Outcome(True, "reset to the configured initial conditions")

    def _mark_reset(self, t_before: float) -> None:
        """Sim time starts again at 0.

        The event goes out on ROS and, when recording, into the bag (a message and a metadata
        record) at a log time after everything before it, where the new segment's log times begin.
        """
        event = json.dumps({"event": "reset", "t_before_s": round(t_before, 9)})
        self.outputs.event(event)
        self.recorder.new_segment(event, t_before)

    @property
    def waiting_for_controller(self) -> bool:
        """Sim time is held at 0 until a controller publishes (``rig.wait_for_controller_s``)."""
        return self._controller_deadline is not None

    def controller_present(self, present: bool) -> None:
        """While waiting for a controller: whether a peer publishes pitch commands now.

        The clock starts when one does, or when the wait is over (without one, said as a warning);
        the bag's log times start then too.
        """
        if self._controller_deadline is None:
            return
        if present:
            self.outputs.log("info", "a controller publishes pitch commands: the clock starts")
            self._answer_deadline = None
        elif self.wall() >= self._controller_deadline:
            self.outputs.log("warn", "no controller after rig.wait_for_controller_s = "
                             f"{self.settings.wait_for_controller_s:g} s: the clock "
                             "starts without one")
        else:
            return
        self._controller_deadline = None
        self.pacer.anchor(self.wall(), self.stepper.step_count)
        self._run_wall0 = self.wall()  # the run's real-time factor counts from here
        self.recorder.clock_starts()

    def pause(self, paused: bool) -> Outcome:
        """Pause or resume stepping; on resume the pacing starts again from now."""
        self.paused = paused
        if not paused:
            self.pacer.anchor(self.wall(), self.stepper.step_count)
        return Outcome(True, "paused" if paused else "running")

    def step_paused(self) -> Outcome:
        """``rig.step_count`` steps, only while paused."""
        if not self.paused:
            return Outcome(False, "step works only while paused")
        if self.halted:
            return Outcome(False, "the run diverged; reset first")
        before = self.stepper.step_count
        self._advance(self.settings.step_count)
        return Outcome(True, f"stepped {self.stepper.step_count - before}, "
                       f"t = {self.stepper.time:.6f} s")

    def set_parameters(self, changes: Mapping[str, object]) -> Outcome:
        """Validate and apply runtime parameters, all or none.

        :meth:`plan_parameters`, then :meth:`apply_parameters`. Unknown keys are ignored (they
        belong to rclpy).
        """
        plan = self.plan_parameters(changes)
        if isinstance(plan, Outcome):
            return plan
        self.apply_parameters(plan)
        return Outcome(True, "")

    def plan_parameters(self, changes: Mapping[str, object]) -> ParameterPlan | Outcome:
        """Everything a change needs, checked, and nothing changed yet.

        The ROS node calls this from rclpy's on-set callback and :meth:`apply_parameters` from
        its post-set one, so that nothing is applied that rclpy does not store.

        Parameters
        ----------
        changes : mapping
            Parameter names and values, as a door gives them; unknown names are ignored.

        Returns
        -------
        ParameterPlan or Outcome
            The plan to apply, or the refusal (counted), in one line.
        """
        updates: dict[str, ParamValue] = {}
        for key, value in changes.items():
            spec = ALL_PARAMETERS.get(key)
            if spec is None:
                continue
            try:
                updates[key] = spec.validate(value)
            except BladeRigError as exc:
                self.counts.parameter_refusals += 1
                return Outcome(False, str(exc))
            if not spec.runtime:
                self.counts.parameter_refusals += 1
                return Outcome(False, f"{key} is read-only")
        merged = {**self.values, **updates}
        settings = RigSettings.from_values(merged)
        try:
            schedule = (faults.parse(settings.faults, self.stepper.time)
                        if "rig.faults" in updates else None)
            if schedule is not None:
                self.disturb.check_faults(schedule)
            every = publish_every(settings.publish_rate_hz, self.dt)
            chain = (self.disturb.chain_for(every * self.dt)
                     if "rig.publish_rate_hz" in updates else self.disturb.chain)
        except InputError as exc:
            self.counts.parameter_refusals += 1
            return Outcome(False, str(exc))
        return ParameterPlan(updates, merged, settings, schedule, every, chain)

    def apply_parameters(self, plan: ParameterPlan) -> None:
        """Apply a :meth:`plan_parameters` plan: it was checked, so nothing here refuses."""
        updates, merged, settings = plan.updates, plan.merged, plan.settings
        self.disturb.set_chain(plan.chain)
        operating = OperatingPoint.from_values(merged)  # the one conversion of the units
        if "airspeed_mps" in updates:  # the model's runtime keys are the operating point's
            self.inputs.set_airspeed(operating.airspeed_mps)
        if {"theta0_deg", "theta_s_deg", "freq_hz"} & updates.keys():
            self.inputs.set_law(operating.law)
        if "rig.real_time_factor" in updates:
            self.pacer.set_real_time_factor(settings.real_time_factor, self.wall(),
                                            self.stepper.step_count)
        self.publish_every = plan.publish_every
        changed = {k: v for k, v in updates.items() if self.values.get(k) != v}
        self.values, self.settings = merged, settings
        if changed:
            self._announce(changed)
        if plan.schedule is not None:
            for event in self.disturb.set_faults(plan.schedule, self.stepper.time):
                self._event(event)
            self._disturb()

    def _announce(self, changes: Mapping[str, ParamValue]) -> None:
        """A parameter change, from any door, in the step it takes effect.

        The configuration (the law with it) re-published, and a ``parameters`` event, recorded where
        it acts.
        """
        self.outputs.config(self.config_json)
        self._event({"event": "parameters", "t_s": round(self.stepper.time, 9),
                     "changes": dict(changes)})

    # --- diagnostics -------------------------------------------------------------------------
    def motion_state(self) -> str:
        """The motion seen in the current window: static, oscillating, diverged or unknown."""
        return self.window.motion(self.halted or self.stepper.diverged)

    def roll(self) -> None:
        """Start a new diagnostics window.

        The node's report does this once a second, after reading :meth:`diagnostics` (which itself
        changes nothing).
        """
        self.window.roll(self.wall(), self.stepper.step_count, self.pacer.lost_s)
        self.pacer.forget_lateness()

    def diagnostics(self, *, whole_run: bool = False) -> Diagnostics:
        """The report over the current window, since the last :meth:`roll`.

        With ``whole_run``, the run's real-time factor and latency. :func:`report` reads and changes
        nothing, so an error path may report without shortening the next report's window.
        """
        state = RunState(
            now=self.wall(), dt=self.dt, steps=self.stepper.step_count,
            sim_time_s=self.stepper.time, run_steps=self._run_steps, run_wall0=self._run_wall0,
            airspeed_mps=self.stepper.input("airspeed_mps"), paused=self.paused,
            halted=self.halted, finished=self.finished,
            ended=self.ending.name if self.ending else "", ended_at_s=self.ended_at_s,
            lockstep=self.lockstep,
            waiting_for_controller=self.waiting_for_controller, external=self.external,
            motion=self.motion_state(), recording=self.recording,
            recorded_messages=self.recorder.messages, recording_error=self.recorder.error,
            last_qos_problem=self._last_qos_problem)
        return report(state, self.pacer, self.window, self.counts, whole_run=whole_run)
