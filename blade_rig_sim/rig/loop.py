"""The run's loop: what each tick does, and how the run ends.

:class:`Loop` takes the steps that are due at a tick (pacing against the wall clock, with a
bounded catch-up), or in lockstep the next publish period once :mod:`.turns` says so. Between
two publishes it steps in one call while the inputs are constant (the swashplate law, no
delayed answer due), and step by step through the servo while an external command acts. At
each publish the faults due act (:mod:`.disturbances`) and the sample goes out and into the
bag (:mod:`.broadcast`). A divergence stops, holds or resets the run
(``rig.on_divergence``); with ``rig.duration_s`` the run ends there, at its duration, or when
no controller answers in time, as :data:`~blade_rig_sim.protocol.ENDINGS` names it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from blade_rig_sim.protocol import ENDINGS, Ending
from blade_rig_sim.rig.broadcast import Broadcast
from blade_rig_sim.rig.commands import Judge
from blade_rig_sim.rig.diagnostics import Diagnostics, Window
from blade_rig_sim.rig.disturbances import Disturbances
from blade_rig_sim.rig.findings import Tally
from blade_rig_sim.rig.intake import Intake
from blade_rig_sim.rig.outputs import Outcome, RigOutputs
from blade_rig_sim.rig.pacing import Pacer
from blade_rig_sim.rig.parameters import RigSettings
from blade_rig_sim.rig.pictures import Pictures
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.samples import RigSample, SampleEncoder
from blade_rig_sim.rig.turns import Turns
from blade_rig_sim.stepping.stepper import Stepper

__all__ = ["Loop"]


@dataclass(eq=False)
class Loop:
    """The loop of one run, over the parts its :class:`~blade_rig_sim.rig.session.RigSession` wires.

    ``settings`` and ``publish_every`` are the session's to change (a parameter change); the
    rest of the state (paused, halted, how the run ended) is the loop's own.
    """

    stepper: Stepper
    pacer: Pacer
    turns: Turns
    judge: Judge
    intake: Intake
    pitch: PitchSource
    disturb: Disturbances
    encoder: SampleEncoder
    pictures: Pictures
    broadcast: Broadcast
    window: Window
    tally: Tally
    outputs: RigOutputs
    settings: RigSettings
    #: Steps between two publishes.
    publish_every: int
    #: The run's length in steps (0: it runs until stopped).
    duration_steps: int
    wall: Callable[[], float]
    #: The diagnostics now (sent after a divergence).
    report: Callable[[], Diagnostics]
    dt_ns: int
    paused: bool = False
    halted: bool = False  # diverged and stopped or held
    #: How the run ended (None while it runs), and at what sim time [s].
    ending: Ending | None = None
    ended_at_s: float = 0.0
    run_steps: int = 0  # steps taken in all (a reset does not undo them)

    @property
    def lockstep(self) -> bool:
        """Whether time waits for each state's answer."""
        return self.turns.lockstep

    @property
    def waiting_for_controller(self) -> bool:
        """Sim time is held at 0 until a controller publishes (``rig.wait_for_controller_s``)."""
        return self.turns.controller_deadline is not None

    def start(self) -> None:
        """Publish the initial state, at t = 0 (the faults due at 0 acting)."""
        self.apply_faults()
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
        if self.turns.overdue(self.wall()):
            self._end("no_answer", "no controller answered within rig.first_answer_timeout_s "
                      f"= {self.settings.first_answer_timeout_s:g} s of wall time")
            return
        if self.lockstep:
            self._lockstep_tick()
            return
        if self.halted and self.settings.on_divergence == "hold":
            self.broadcast.again()  # consumers keep seeing the last finite sample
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

        :meth:`Turns.next <blade_rig_sim.rig.turns.Turns.next>` says what this tick does.
        """
        if self.paused or self.halted:
            return
        move = self.turns.next(self.wall(), self.settings.lockstep_timeout_s)
        if move == "hello":
            self.broadcast.again()
        if move in ("wait", "hello"):
            return
        if move != "advance":
            self.tally.note(move, waited=self.turns.waited(self.wall()))
        if move == "lockstep_timeout":
            self._fall_back()
        self._lockstep_advance()

    def _lockstep_advance(self) -> None:
        """The next period, once answered and once ``rig.real_time_factor`` allows it.

        Sim time never runs ahead of the scaled wall clock (0: as fast as the answers come).
        """
        if self.pacer.ahead(self.wall(), self.stepper.step_count + self.publish_every):
            return
        self.turns.period_runs()
        self._advance(self.publish_every)
        self._check_finished()

    def _advance(self, steps: int) -> None:
        """Take ``steps`` steps, publishing on the publish schedule.

        Between two publishes under the swashplate law the inputs are constant, so those steps go in
        one call.
        """
        stepper = self.stepper
        end = stepper.step_count + steps
        delay = self.judge.delay
        while stepper.step_count < end:
            before = stepper.step_count
            for theta in delay.release(before):
                self.intake.take(theta)
            self._apply_command_source()
            if self.pitch.external:
                ok = self.pitch.step()
            else:
                steps = min(self.publish_every - before % self.publish_every, end - before)
                due = delay.next_step()
                if due is not None:  # stop where the first delayed command takes effect
                    steps = min(steps, due - before)
                ok = stepper.advance(steps)
            self.run_steps += stepper.step_count - before
            if not ok:
                self._on_diverged()
                return
            if self.disturb.active:  # the faults due now act on this publish and the next step
                self.apply_faults()
            if stepper.step_count % self.publish_every == 0:
                self._publish()

    def _apply_command_source(self) -> None:
        """External command while fresh (through the servo); else the swashplate law."""
        if not self.pitch.external:
            return
        age = self.pitch.age_s()
        if age > self.settings.command_timeout_s and not self.lockstep:
            self._fall_back()
            self.tally.note("command_stale", age=age)
            return
        self.pitch.drive()

    def _fall_back(self) -> None:
        """Back to the swashplate law, counted as a fallback."""
        if self.pitch.fall_back():
            self.tally.note("fallback")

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
        readings = self.disturb.measure(sample.stamp_ns, j.position, j.velocity)
        airspeed = self.stepper.input("airspeed_mps")
        measured = self.encoder.measured(
            sample, readings, airspeed, self.stepper.input("gust_w_mps"),
            math.radians(self.disturb.phi_a_deg),
            self.disturb.read_instruments(airspeed, sample.pitch.position[0]))
        return measured, any(r.stamp_ns == sample.stamp_ns for r in readings)

    def apply_faults(self) -> None:
        """The faults that start and end now, applied; their events sent and recorded."""
        for event in self.disturb.update(self.stepper.step_count * self.dt_ns):
            self.broadcast.event(event)

    def _publish(self) -> None:
        made = self._sample()
        if made is None:
            self.turns.published_state(None, self.wall(), False)
            return
        sample, answerable = made
        sample = self.pictures.draw(sample, self.stepper.input("airspeed_mps"),
                                    self.stepper.input("gust_w_mps"))
        self.turns.published_state(sample.stamp_ns, self.wall(), answerable)
        self.broadcast.sample(sample)
        self.window.note_phi(sample.joints.position[1])

    def _on_diverged(self) -> None:
        self.tally.note("divergence")
        policy = self.settings.on_divergence
        self.outputs.log("error", f"run diverged at t = {self.stepper.time:.3f} s (|φ| or |β| "
                         f"beyond its limit); on_divergence = {policy}")
        self.broadcast.recorder.diverged(self.stepper.time)
        if policy == "reset":
            self.reset()
        else:
            self.halted = True
            if self.duration_steps:  # a run with a duration ends here, whatever the policy
                self._end("diverged", "|φ| or |β| beyond its limit")
        self.outputs.diagnostics(self.report())

    def first_answer(self) -> None:
        """A controller has answered: the deadline is met; in lockstep the clock starts now."""
        if self.turns.first_answer() and self.lockstep:
            self.pacer.anchor(self.wall(), self.stepper.step_count)

    def answered(self) -> None:
        """The lockstep state awaited is answered: the next period runs at once."""
        if not (self.paused or self.halted or self.finished):
            self._lockstep_advance()

    def reset(self) -> Outcome:
        """Back to the configured initial state, running the swashplate law."""
        before = self.stepper.time
        self.turns.restart()
        self.judge.restart()
        self.stepper.reinit()
        self.pitch.fall_back()
        self.disturb.restart()
        self.pictures.section.restart()
        self.halted = False
        self.pacer.anchor(self.wall(), 0)
        self.broadcast.reset(before)
        self.apply_faults()
        self._publish()
        return Outcome(True, "reset to the configured initial conditions")

    def pause(self, paused: bool) -> Outcome:
        """Pause or resume stepping; on resume the pacing starts again from now.

        Parameters
        ----------
        paused : bool
            Pause (true) or resume (false).
        """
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
