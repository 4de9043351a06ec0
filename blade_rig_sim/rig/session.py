"""The rig session: everything the rig decides, with no ROS in it.

A :class:`RigSession` coordinates the parts of one run: the stepper and the one writer of its
inputs (:mod:`.inputs`), the pacer, the pitch servo, the sensors and faults, the judging of
commands (:mod:`.commands`), whose turn it is in lockstep (:mod:`.turns`), parameter changes
(:mod:`.changes`), the counters and warnings (:mod:`.findings`) and the bag. It decides how many
steps are due at each tick (pacing, bounded catch-up), what a divergence does and how the run
ends. The ROS node is wiring: it calls :meth:`RigSession.tick` from a timer, hands over
commands, services and parameter changes, and implements
:class:`~blade_rig_sim.rig.outputs.RigOutputs` to put samples and diagnostics on topics. Tests
drive a session with a fake wall clock and fake outputs.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping

from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.model.params import (
    OperatingPoint,
    ParamValue,
    config_from_values,
    whole_steps,
)
from blade_rig_sim.protocol import (
    SECTION_JOINT,
    strip_joints,
)
from blade_rig_sim.rig import changes as parameter_changes
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.broadcast import Broadcast
from blade_rig_sim.rig.changes import ParameterPlan
from blade_rig_sim.rig.commands import Judge
from blade_rig_sim.rig.diagnostics import Diagnostics, RunState, Window, report
from blade_rig_sim.rig.disturbances import Disturbances
from blade_rig_sim.rig.findings import Tally
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.intake import Intake
from blade_rig_sim.rig.loop import Loop
from blade_rig_sim.rig.outputs import Outcome, RigOutputs
from blade_rig_sim.rig.own_bag import SelfRecording
from blade_rig_sim.rig.pacing import Pacer
from blade_rig_sim.rig.parameters import RigSettings, check_rig_values, publish_every
from blade_rig_sim.rig.pictures import Pictures, scene_every
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.samples import SampleEncoder
from blade_rig_sim.rig.sensors import SensorSpec
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.rig.turns import Turns
from blade_rig_sim.stepping.stepper import Stepper

__all__ = ["FAST_TICK_S", "MAX_TICK_S", "MIN_TICK_S", "RigSession"]


#: Tick period when running as fast as possible, the shortest one otherwise, and the longest,
#: so that a slow real-time factor never freezes the loop past a change [s of wall time].
FAST_TICK_S = 5e-4
MIN_TICK_S = 1e-3
MAX_TICK_S = 0.02


class RigSession:
    """One run of the rig: validated parameters in, samples, bag and diagnostics out.

    Parameters
    ----------
    values : mapping
        Validated values of every parameter.
    outputs : RigOutputs
        Where samples, events and diagnostics go (the node's publishers, the live view).
    wall : callable, optional
        The wall clock [s].
    epoch_ns : callable, optional
        The clock bag log times start from [ns].
    """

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
        encoder = SampleEncoder(self.stepper.output_index, self.stepper.state_labels,
                                self.aero_names, self._dt_ns)
        self.servo = Servo(ServoSpec.from_values(self.values), self.dt)
        s = RigSettings.from_values(self.values)
        self.pacer = Pacer(dt=self.dt, real_time_factor=s.real_time_factor,
                           max_catchup_steps=s.max_catchup_steps)
        every = publish_every(s.publish_rate_hz, self.dt)
        #: What is counted and warned about, and the judge of every command.
        self.tally = Tally(wall, lambda text: self.outputs.log("warn", text))
        self.judge = Judge(self.tally, dt_ns=self._dt_ns, lockstep=s.lockstep,
                           limit_rad=self.servo.spec.position_limit_rad,
                           delay_steps=round(s.command_delay_ms * 1e-3 / self.dt))
        self.turns = Turns.of(s, self.wall())  # the t = 0 sample awaits its answer
        #: The one writer of the stepper's inputs: U + the gusts, the law, the servo's pitch.
        self.inputs = KernelInputs(self.stepper, airspeed_mps=self.config.operating.airspeed_mps,
                                   law=self.config.operating.law, on_held=self._airspeed_held)
        self.pitch = PitchSource(self.inputs, self.servo)
        #: The sensors and the faults of the run (idle with perfect sensors and no faults).
        self.disturb = Disturbances(SensorSpec.from_values(self.values), faults.parse(s.faults),
                                    inputs=self.inputs, servo=self.servo,
                                    period_s=every * self.dt)
        self.window = Window(self.wall())
        self._run_wall0 = self.wall()
        self._last_qos_problem = ""
        self.recorder = SelfRecording(s, self._dt_ns,
                                      lambda text: self.outputs.log("info", text), epoch_ns)
        #: Where samples, events and the configuration go: the outputs and the bag together.
        self.broadcast = Broadcast(outputs, self.recorder, step=lambda: self.stepper.step_count,
                                   report=self.diagnostics)
        #: The command topics' doors.
        self.intake = Intake(judge=self.judge, turns=self.turns, pitch=self.pitch,
                             inputs=self.inputs, broadcast=self.broadcast, window=self.window,
                             wall=wall, step=lambda: self.stepper.step_count,
                             # the loop is made next: these find it when they are called
                             on_first_answer=lambda: self.loop.first_answer(),  # noqa: PLW0108
                             on_answered=lambda: self.loop.answered())  # noqa: PLW0108
        #: The loop: what each tick does, and how the run ends. It holds the settings now.
        #: The section points and the 3D scene of the samples.
        self.pictures = Pictures(self.config.model,
                                 scene_every(s.scene_rate_hz, 1.0 / (every * self.dt)),
                                 omega=lambda: self.pitch.law[2],
                                 phi_a_rad=lambda: math.radians(self.disturb.phi_a_deg))
        self.loop = Loop(stepper=self.stepper, pacer=self.pacer, turns=self.turns,
                         judge=self.judge, intake=self.intake, pitch=self.pitch,
                         disturb=self.disturb, encoder=encoder, pictures=self.pictures,
                         broadcast=self.broadcast,
                         window=self.window, tally=self.tally, outputs=outputs, settings=s,
                         publish_every=every,
                         duration_steps=whole_steps(s.duration_s, self.dt, "rig.duration_s"),
                         wall=wall, report=self.diagnostics, dt_ns=self._dt_ns,
                         paused=s.start_paused)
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

    @property
    def recording(self) -> bool:
        """Whether the rig records a bag now."""
        return self.recorder.active

    def set_recording(self, on: bool) -> Outcome:
        """Start recording into a new bag, or close the current one.

        Parameters
        ----------
        on : bool
            Start (True) or stop recording.
        """
        return self.broadcast.set_recording(on, self.config_json)

    def close(self) -> str | None:
        """Finalise the bag (file and metadata.yaml).

        A line saying what it holds, or None without a bag. Safe to call twice.
        """
        return self.recorder.close()

    def _airspeed_held(self, held: bool, wanted_mps: float, seen: float) -> None:
        """U + gust went beyond the airspeed the blade is stepped at, or came back: said."""
        if held:
            self.tally.note("airspeed_held", wanted=wanted_mps, seen=seen)
        self.broadcast.event({"event": "airspeed_held", "phase": "start" if held else "end",
                              "t_s": round(self.stepper.time, 9),
                              "wanted_mps": round(wanted_mps, 9), "seen_mps": round(seen, 9)})

    # --- commands: the doors are :attr:`intake` ----------------------------------------------
    def qos_incompatible(self, topic: str, policy: str) -> None:
        """A peer's endpoint on ``topic`` cannot match the rig's (``policy`` is why).

        Parameters
        ----------
        topic : str
            The topic.
        policy : str
            The QoS policy that does not match.
        """
        self._last_qos_problem = f"{topic}: {policy}"
        self.tally.note("qos", topic=topic, policy=policy)

    # --- requests ----------------------------------------------------------------------------
    def tick(self) -> None:
        """One timer tick: :meth:`Loop.tick <blade_rig_sim.rig.loop.Loop.tick>`."""
        self.loop.tick()

    def start(self) -> None:
        """Publish the initial state, at t = 0 (the faults due at 0 acting)."""
        self.loop.start()

    def reset(self) -> Outcome:
        """Back to the configured initial state, running the swashplate law."""
        return self.loop.reset()

    def pause(self, paused: bool) -> Outcome:
        """Pause or resume stepping; on resume the pacing starts again from now.

        Parameters
        ----------
        paused : bool
            Pause (True) or resume.
        """
        return self.loop.pause(paused)

    def step_paused(self) -> Outcome:
        """``rig.step_count`` steps, only while paused."""
        return self.loop.step_paused()

    def controller_present(self, present: bool) -> None:
        """While waiting for a controller: whether a peer publishes pitch commands now.

        The clock starts when one does, or when the wait is over (without one, said as a warning);
        the bag's log times start then too.

        Parameters
        ----------
        present : bool
            Whether a peer publishes pitch commands.
        """
        verdict = self.turns.controller(present, self.wall())
        if not verdict:
            return
        if verdict == "appeared":
            self.outputs.log("info", "a controller publishes pitch commands: the clock starts")
        else:
            self.outputs.log("warn", "no controller after rig.wait_for_controller_s = "
                             f"{self.loop.settings.wait_for_controller_s:g} s: the clock "
                             "starts without one")
        self.pacer.anchor(self.wall(), self.stepper.step_count)
        self._run_wall0 = self.wall()  # the run's real-time factor counts from here
        self.recorder.clock_starts()

    def set_parameters(self, changes: Mapping[str, object]) -> Outcome:
        """Validate and apply runtime parameters, all or none.

        :meth:`plan_parameters`, then :meth:`apply_parameters`. Unknown keys are ignored (they
        belong to rclpy).

        Parameters
        ----------
        changes : mapping
            New values by parameter name.
        """
        planned = self.plan_parameters(changes)
        if isinstance(planned, Outcome):
            return planned
        self.apply_parameters(planned)
        return Outcome(True, "")

    def plan_parameters(self, changes: Mapping[str, object]) -> ParameterPlan | Outcome:
        """Everything a change needs, checked, and nothing changed yet.

        :func:`~blade_rig_sim.rig.changes.plan`, with a refusal counted.

        Parameters
        ----------
        changes : mapping
            Parameter names and values, as a door gives them; unknown names are ignored.

        Returns
        -------
        ParameterPlan or Outcome
            The plan to apply, or the refusal (counted), in one line.
        """
        try:
            return parameter_changes.plan(self.values, changes, disturb=self.disturb,
                                          time_s=self.stepper.time, dt_s=self.dt)
        except BladeRigError as exc:
            self.tally.note("parameter_refused")
            return Outcome(False, str(exc))

    def apply_parameters(self, plan: ParameterPlan) -> None:
        """Apply a :meth:`plan_parameters` plan: it was checked, so nothing here refuses.

        Parameters
        ----------
        plan : ParameterPlan
            The plan.
        """
        updates, merged, settings = plan.updates, plan.merged, plan.settings
        self.disturb.set_chain(plan.chain)
        operating = OperatingPoint.from_values(merged)  # the one conversion of the units
        if "airspeed_mps" in updates:  # the model's runtime keys are the operating point's
            self.inputs.set_airspeed(operating.airspeed_mps)
        if "gust_w_mps" in updates:
            self.inputs.set_vertical(operating.gust_w_mps)
        if {"theta0_deg", "theta_s_deg", "freq_hz"} & updates.keys():
            self.inputs.set_law(operating.law)
        if "rig.real_time_factor" in updates:
            self.pacer.set_real_time_factor(settings.real_time_factor, self.wall(),
                                            self.stepper.step_count)
        self.loop.publish_every, self.loop.settings = plan.publish_every, settings
        self.pictures.every = scene_every(settings.scene_rate_hz,
                                          1.0 / (plan.publish_every * self.dt))
        changed = {k: v for k, v in updates.items() if self.values.get(k) != v}
        self.values = merged
        if changed:
            self._announce(changed)
        if plan.schedule is not None:
            for event in self.disturb.set_faults(plan.schedule, self.stepper.time):
                self.broadcast.event(event)
        if plan.added:
            self.disturb.add_faults(plan.added)
        if plan.schedule is not None or plan.added:
            self.loop.apply_faults()

    def _announce(self, changes: Mapping[str, ParamValue]) -> None:
        """A parameter change, from any door, in the step it takes effect.

        The configuration (the law with it) re-published, and a ``parameters`` event, recorded where
        it acts.
        """
        self.outputs.config(self.config_json)
        self.broadcast.event({"event": "parameters", "t_s": round(self.stepper.time, 9),
                              "changes": dict(changes)})

    # --- diagnostics -------------------------------------------------------------------------
    def motion_state(self) -> str:
        """The motion seen in the current window: static, oscillating, diverged or unknown."""
        return self.window.motion(self.loop.halted or self.stepper.diverged)

    def roll(self) -> None:
        """Start a new diagnostics window.

        The node's report does this once a second, after reading :meth:`diagnostics` (which itself
        changes nothing).
        """
        self.window.roll(self.wall(), self.stepper.step_count, self.pacer.lost_s)
        self.pacer.forget_lateness()

    def diagnostics(self, *, whole_run: bool = False) -> Diagnostics:
        """The report over the current window, since the last :meth:`roll`.

        With ``whole_run``, the run's real-time factor and latency.
        :func:`~blade_rig_sim.rig.diagnostics.report` reads and changes nothing, so an error path
        may report without shortening the next report's window.

        Parameters
        ----------
        whole_run : bool, optional
            Over the whole run rather than the window.
        """
        loop = self.loop
        state = RunState(
            now=self.wall(), dt=self.dt, steps=self.stepper.step_count,
            sim_time_s=self.stepper.time, run_steps=loop.run_steps, run_wall0=self._run_wall0,
            airspeed_mps=self.stepper.input("airspeed_mps"), paused=loop.paused,
            halted=loop.halted, finished=loop.finished,
            ended=loop.ending.name if loop.ending else "", ended_at_s=loop.ended_at_s,
            lockstep=loop.lockstep, waiting_for_controller=loop.waiting_for_controller,
            external=self.pitch.external,
            motion=self.motion_state(), recording=self.recording,
            recorded_messages=self.recorder.messages, recording_error=self.recorder.error,
            last_qos_problem=self._last_qos_problem)
        return report(state, self.pacer, self.window, self.tally.counts, whole_run=whole_run)
