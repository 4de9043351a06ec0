"""What stands between the ideal rig and a real one: its sensors, and the faults of a run.

:class:`Disturbances` is the room the session asks at each publish what the controller
measures (:class:`~.sensors.SensorChain`, then the sensor faults, then the transport faults on
the :class:`~.transport.Wire` to ``/joint_states``), and at each step
which faults start and end (:class:`Schedule`), applying them: the servo's faults to
the servo, the gusts' sum to the kernel's inputs (:class:`~.inputs.KernelInputs`, which adds it
to the set point U), the growing freeplays' sum to the model's φ_a (one number of the kernel's,
not a new configuration). With perfect sensors and no faults it is idle, and the rig is what it is
without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, get_args

import numpy as np

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.params import PARAMETERS
from blade_rig_sim.rig.faults import KINDS, Fault, Onset, Reading, ServoEffect, Target
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.sensors import SensorChain, SensorSpec
from blade_rig_sim.rig.servo import Servo
from blade_rig_sim.rig.transport import Wire

__all__ = ["FREEPLAY_KEY", "Disturbances", "Schedule"]


FREEPLAY_KEY = "freeplay.phi_a_deg"
_FREEPLAY = PARAMETERS[FREEPLAY_KEY]


class Disturbances:
    """The sensors and the scheduled faults of one run, applied to its stepper and servo.

    Parameters
    ----------
    sensors : SensorSpec
        The sensors of each channel.
    faults : sequence of Fault
        The run's fault list.
    inputs : KernelInputs
        The kernel's inputs (gusts and model faults act through them).
    servo : Servo
        The servo (servo faults act on it).
    period_s : float
        The publish period [s] (the sensors sample at it).
    """

    def __init__(self, sensors: SensorSpec, faults: Sequence[Fault], *, inputs: KernelInputs,
                 servo: Servo, period_s: float) -> None:
        self.sensors = sensors
        self.chain = None if sensors.perfect else SensorChain(sensors, period_s)
        self.inputs, self.stepper, self.servo = inputs, inputs.stepper, servo
        self._freeplay0 = float(self.stepper.config.values[FREEPLAY_KEY])
        #: φ_a now [deg]: the configured one, grown by the growing-freeplay faults.
        self.phi_a_deg = self._freeplay0
        self._loss = np.random.default_rng([sensors.seed, 1])
        self.wire = Wire(np.random.default_rng([sensors.seed, 2]))
        self._last: Reading | None = None
        self.schedule = Schedule(())
        self.set_faults(faults, 0.0)

    @property
    def active(self) -> bool:
        """Whether the rig's measurement or its run differs from the ideal one's.

        The true state is then published beside the measured one.
        """
        return self.chain is not None or bool(self.schedule)

    def chain_for(self, period_s: float) -> SensorChain | None:
        """The sensors on a new publish period [s], not yet installed (InputError if they cannot).

        Install it with :meth:`set_chain`: a parameter change checks first, then applies.

        Parameters
        ----------
        period_s : float
            The new publish period [s].
        """
        return None if self.chain is None else SensorChain(self.sensors, period_s)

    def set_chain(self, chain: SensorChain | None) -> None:
        """The sensors start again on the chain :meth:`chain_for` made.

        Parameters
        ----------
        chain : SensorChain or None
            The chain :meth:`chain_for` made; None: no sensors (the truth).
        """
        self.chain = chain

    def check_faults(self, faults: Sequence[Fault]) -> None:
        """InputError, in one line, for a list this run cannot take (before it is set).

        Parameters
        ----------
        faults : sequence of Fault
            The list.
        """
        if any(f.kind == "freeplay_growth" for f in faults) and \
                not self.stepper.config.model.has_freeplay:
            raise InputError("freeplay_growth needs a case with freeplay (A or C)")

    # --- the schedule ------------------------------------------------------------------------
    def set_faults(self, faults: Sequence[Fault], t_s: float) -> list[dict[str, Any]]:
        """A new list from sim time ``t_s``: what was active ends (its events returned).

        Parameters
        ----------
        faults : sequence of Fault
            The new list.
        t_s : float
            Sim time now [s] (the list's times count from it).
        """
        self.check_faults(faults)
        events = [self._event("end", f, t_s) for f in self.schedule.active]
        self._grown_deg = self.phi_a_deg - self._freeplay0  # a new list keeps what grew
        self.schedule = Schedule(faults)
        self._sort_acting()
        # by the fault's identity: two equal entries of a list are two faults, each its own
        self._onset: dict[int, Any] = {}  # what a fault holds from its onset
        self._state: dict[int, dict[str, Any]] = {}  # a gust's own (Dryden's filter)
        self._apply_servo()
        self._apply_airspeed(t_s)
        return events

    def add_faults(self, faults: Sequence[Fault]) -> None:
        """Faults added to the list (their times absolute); the others go on.

        Their start and end events come as they start and end (:meth:`update`).

        Parameters
        ----------
        faults : sequence of Fault
            The faults, checked (:meth:`check_faults`).
        """
        self.schedule.extend(faults)

    def update(self, t_ns: int) -> list[dict[str, Any]]:
        """The faults that start and end at sim time ``t_ns`` [ns] (their events), applied.

        The gusts and the growing freeplay are brought up to it.

        Parameters
        ----------
        t_ns : int
            Sim time now [ns].
        """
        if not self.schedule:
            return []
        t_s = t_ns * 1e-9
        started, ended = self.schedule.advance(t_ns)
        if started or ended:
            self._sort_acting()
        for f in started:
            self._onset[id(f)] = self._onset_value(f)
        for f in ended:
            if f.kind == "freeplay_growth":  # grown to its end (within range), and stays so
                self._grown_deg = min(max(self._grown_deg + f.get(KINDS[f.kind].grows) * f.for_s,
                                          _FREEPLAY.lo - self._freeplay0),
                                      _FREEPLAY.hi - self._freeplay0)
            self._onset.pop(id(f), None)
            self._state.pop(id(f), None)
        if any(f.target == "servo" for f in (*started, *ended)):
            self._apply_servo()
        self._apply_airspeed(t_s)
        self._apply_freeplay(t_s)
        return [*(self._event("end", f, t_s) for f in ended),
                *(self._event("start", f, t_s) for f in started)]

    def restart(self) -> None:
        """Sim time starts again at 0: the schedule from its first fault, the sensors afresh.

        The freeplay back to its configured width.
        """
        self.schedule.restart()
        self._sort_acting()
        self._onset.clear()
        self._state.clear()
        if self.chain is not None:
            self.chain.reset()
        self.wire.restart()
        self._apply_servo()
        self._apply_airspeed(0.0)
        self._grown_deg = 0.0
        self._apply_freeplay(0.0)

    def _sort_acting(self) -> None:
        """The acting faults by what they act on, sorted once each time one starts or ends."""
        self._acting: dict[str, tuple[Fault, ...]] = {
            target: tuple(f for f in self.schedule.active if f.target == target)
            for target in get_args(Target)}
        rates = [(f.get(KINDS[f.kind].grows), f.at_s) for f in self._acting["model"]]
        #: The growing freeplays' Σ rate [deg/s] and Σ rate · start [deg]: φ_a grows by
        #: Σ rate (t − start) = t Σ rate − Σ rate · start, two numbers a step however many.
        self._growth = (sum(r for r, _ in rates), sum(r * at for r, at in rates))

    @staticmethod
    def _event(phase: str, fault: Fault, t_s: float) -> dict[str, Any]:
        return {"event": "fault", "phase": phase, "t_s": round(t_s, 9), **fault.as_dict()}

    def _onset_value(self, f: Fault) -> Any:
        """What a fault holds from its onset (its kind's ``onset``): a reading, a position."""
        take = KINDS[f.kind].onset
        return None if take is None else take(f, Onset(self._last, self.servo.theta))

    # --- the servo, the airspeed, the freeplay -----------------------------------------------
    def _apply_servo(self) -> None:
        """The acting servo faults, the worst of each kind's values, on the servo."""
        values: dict[str, list[float]] = {}
        effects: dict[str, ServoEffect] = {}
        for f in self._acting["servo"]:
            effect = KINDS[f.kind].servo
            assert effect is not None
            values.setdefault(effect.argument, []).append(effect.value(f, self._onset.get(id(f))))
            effects[effect.argument] = effect
        self.servo.impair(**{arg: effects[arg].combine(v) for arg, v in values.items()})

    def gust_mps(self, t_s: float, target: Target = "airspeed") -> float:
        """The sum of the active gusts at sim time ``t_s`` [m/s] (each its kind's ``gust``).

        Parameters
        ----------
        t_s : float
            Sim time [s].
        target : {"airspeed", "vertical"}, optional
            The gusts on U, or the vertical gusts w.
        """
        total = 0.0
        for f in self._acting[target]:
            gust = KINDS[f.kind].gust
            assert gust is not None
            total += gust(f, t_s, self.inputs.airspeed_set, self._state.setdefault(id(f), {}))
        return total

    def _apply_airspeed(self, t_s: float) -> None:
        self.inputs.set_gust(self.gust_mps(t_s))
        self.inputs.set_gust_w(self.gust_mps(t_s, "vertical"))

    def _apply_freeplay(self, t_s: float) -> None:
        """φ_a at ``t_s``: the configured width, what ended faults grew, what active ones grow.

        One write of one kernel number, however many faults grow it (within its range).
        """
        rate, offset = self._growth
        growing = rate * t_s - offset
        width = min(max(self._freeplay0 + self._grown_deg + growing, _FREEPLAY.lo), _FREEPLAY.hi)
        if width != self.phi_a_deg:
            self.phi_a_deg = width
            self.stepper.set_scalar(FREEPLAY_KEY, width)

    # --- the measurement ---------------------------------------------------------------------
    def measure(self, stamp_ns: int, angles: list[float], rates: list[float]) -> list[Reading]:
        """What ``/joint_states`` carries at this publish: none, one or more readings.

        The sensors' reading, then each acting sensor fault's ``measure`` in the list's order,
        then the transport faults' ``transport``: what arrives now, in the order it arrives.

        Parameters
        ----------
        stamp_ns : int
            The publish's sim time [ns].
        angles : list of float
            The true (β, φ) [rad].
        rates : list of float
            The true (β', φ') [rad/s].
        """
        if self.chain is not None:
            angles, rates, sampled = self.chain.measure(stamp_ns, angles, rates)
            if self.sensors.stamp == "sample":
                stamp_ns = sampled[0]
        reading = Reading(stamp_ns, list(angles), list(rates))
        for f in self._acting["sensor"]:
            effect = KINDS[f.kind].measure
            assert effect is not None
            effect(f, self._onset.get(id(f)), reading, self._loss)
        self._last = reading
        acting = [(f, KINDS[f.kind].transport) for f in self._acting["transport"]]
        return self.wire.pass_on(None if reading.lost else reading,
                                 [(f, e) for f, e in acting if e is not None])

    def read_instruments(self, airspeed_mps: float, theta_con_rad: float) -> list[float]:
        """What the pitot and the servo's position sensor read: [U m/s, θ_con rad].

        The truth when the sensors are perfect (:mod:`.instruments`).

        Parameters
        ----------
        airspeed_mps : float
            The airspeed the blade sees [m/s].
        theta_con_rad : float
            The servo's position θ_con [rad].
        """
        if self.chain is None:
            return [airspeed_mps, theta_con_rad]
        return self.chain.instruments.read(airspeed_mps, theta_con_rad)


class Schedule:
    """Which faults of a list are active as sim time goes, and when each starts and ends.

    Checked at each publish: a fault shorter than a publish period may be passed over.

    Parameters
    ----------
    faults : sequence of Fault, optional
        The list.
    """

    def __init__(self, faults: Sequence[Fault] = ()) -> None:
        self.faults = tuple(faults)
        self._state = ["pending"] * len(self.faults)
        #: The faults acting now, in the list's order (remade only when one starts or ends).
        self.active: tuple[Fault, ...] = ()
        self._next_ns: float = 0  # the earliest start or end to come: no scan before it

    def __bool__(self) -> bool:
        """Whether the list has any fault."""
        return bool(self.faults)

    def advance(self, t_ns: int) -> tuple[list[Fault], list[Fault]]:
        """The faults that start and those that end at sim time ``t_ns`` [ns].

        Parameters
        ----------
        t_ns : int
            Sim time now [ns].
        """
        started: list[Fault] = []
        ended: list[Fault] = []
        if t_ns < self._next_ns:
            return started, ended
        for i, f in enumerate(self.faults):
            start, end = f.span_ns
            if self._state[i] == "active" and t_ns >= end:
                self._state[i] = "done"
                ended.append(f)
            elif self._state[i] == "pending" and t_ns >= start:
                self._state[i] = "active" if t_ns < end else "done"
                if t_ns < end:
                    started.append(f)
        if started or ended:
            self.active = tuple(f for f, s in zip(self.faults, self._state, strict=True)
                                if s == "active")
        self._next_ns = min((f.span_ns[0] if s == "pending" else f.span_ns[1]
                             for f, s in zip(self.faults, self._state, strict=True)
                             if s != "done"), default=math.inf)
        return started, ended

    def extend(self, faults: Sequence[Fault]) -> None:
        """More faults, pending until their start.

        Parameters
        ----------
        faults : sequence of Fault
            The faults added.
        """
        self.faults += tuple(faults)
        self._state += ["pending"] * len(faults)
        self._next_ns = 0

    def restart(self) -> None:
        """Sim time starts again at 0 (a reset): the faults run again, from the first."""
        self._state = ["pending"] * len(self.faults)
        self.active = ()
        self._next_ns = 0
