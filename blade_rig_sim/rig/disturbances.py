"""What stands between the ideal rig and a real one: its sensors, and the faults of a run.

:class:`Disturbances` is the room the session asks at each publish what the controller
measures (:class:`~.sensors.SensorChain`, then the sensor and link faults), and at each step
which faults start and end (:class:`~.faults.Schedule`), applying them: the servo's faults to
the servo, the gusts to the airspeed the blade sees (the set point U plus the gusts), a growing
freeplay to the model. With perfect sensors and no faults it is idle, and the rig is what it is
without it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.params import PARAMETERS
from blade_rig_sim.rig.faults import Fault, Schedule
from blade_rig_sim.rig.sensors import CHANNELS, SensorChain, SensorSpec
from blade_rig_sim.rig.servo import Servo
from blade_rig_sim.stepping.stepper import Stepper

FREEPLAY_KEY = "freeplay.phi_a_deg"
_AIRSPEED = PARAMETERS["airspeed_mps"]


@dataclass(frozen=True)
class Measured:
    """What ``/joint_states`` carries at a publish: its stamp, the angles and their rates."""

    stamp_ns: int
    angles: list[float]
    rates: list[float]


@dataclass
class _Dryden:
    u: float = 0.0
    t_s: float | None = None
    rng: Any = None


class Disturbances:
    """The sensors and the scheduled faults of one run, applied to its stepper and servo."""

    def __init__(self, sensors: SensorSpec, faults: Sequence[Fault], *, stepper: Stepper,
                 servo: Servo, period_s: float) -> None:
        self.sensors = sensors
        self.chain = None if sensors.perfect else SensorChain(sensors, period_s)
        self.stepper, self.servo = stepper, servo
        self.airspeed_set = stepper.input("airspeed_mps")
        self._freeplay0 = float(stepper.config.values[FREEPLAY_KEY])
        self._loss = np.random.default_rng([sensors.seed, 1])
        self._last: Measured | None = None
        self.schedule = Schedule(())
        self.set_faults(faults, 0.0)

    @property
    def active(self) -> bool:
        """Whether the rig's measurement or its run differs from the ideal one's.

        The true state is then published beside the measured one.
        """
        return self.chain is not None or bool(self.schedule)

    def set_period(self, period_s: float) -> None:
        """A new publish period [s]: the sensors start again on it (InputError if they cannot)."""
        if self.chain is not None:
            self.chain = SensorChain(self.sensors, period_s)

    # --- the schedule ------------------------------------------------------------------------
    def set_faults(self, faults: Sequence[Fault], t_s: float) -> list[dict[str, Any]]:
        """A new list from sim time ``t_s``: what was active ends (its events returned)."""
        if any(f.kind == "freeplay_growth" for f in faults) and self.stepper.config.model.case \
                == "B":
            raise InputError("freeplay_growth needs a case with freeplay (A or C)")
        events = [self._event("end", f, t_s) for f in self.schedule.active]
        self.schedule = Schedule(faults)
        self._onset: dict[Fault, Any] = {}
        self._dryden: dict[Fault, _Dryden] = {}
        self._apply_servo()
        self._apply_airspeed(t_s)
        return events

    def update(self, t_ns: int) -> list[dict[str, Any]]:
        """The faults that start and end at sim time ``t_ns`` [ns] (their events), applied.

        The gusts and the growing freeplay are brought up to it.
        """
        if not self.schedule:
            return []
        t_s = t_ns * 1e-9
        started, ended = self.schedule.advance(t_ns)
        for f in started:
            self._onset[f] = self._onset_value(f)
        for f in ended:
            if f.kind == "freeplay_growth":  # grown to its end, and stays so
                self._grow(f, f.end_s)
            self._onset.pop(f, None)
            self._dryden.pop(f, None)
        if any(f.target == "servo" for f in (*started, *ended)):
            self._apply_servo()
        self._apply_airspeed(t_s)
        for f in self.schedule.active:
            if f.kind == "freeplay_growth":
                self._grow(f, t_s)
        return [*(self._event("end", f, t_s) for f in ended),
                *(self._event("start", f, t_s) for f in started)]

    def restart(self) -> None:
        """Sim time starts again at 0: the schedule from its first fault, the sensors afresh.

        The freeplay back to its configured width.
        """
        self.schedule.restart()
        self._onset.clear()
        self._dryden.clear()
        if self.chain is not None:
            self.chain.reset()
        self._apply_servo()
        self._apply_airspeed(0.0)
        if float(self.stepper.config.values[FREEPLAY_KEY]) != self._freeplay0:
            self.stepper.set_parameter(FREEPLAY_KEY, self._freeplay0)

    @staticmethod
    def _event(phase: str, fault: Fault, t_s: float) -> dict[str, Any]:
        return {"event": "fault", "phase": phase, "t_s": round(t_s, 9), **fault.as_dict()}

    def _onset_value(self, f: Fault) -> Any:
        """What a fault holds from its onset: a stuck reading, the servo's position, φ_a."""
        last = self._last
        if f.kind == "stuck":
            i = CHANNELS.index(f.get("channel"))
            return f.get("value_rad", last.angles[i] if last is not None else 0.0)
        if f.kind == "frozen_stamp":
            return last.stamp_ns if last is not None else 0
        if f.kind == "servo_stuck":
            return f.get("position_rad", self.servo.theta)
        if f.kind == "freeplay_growth":
            return float(self.stepper.config.values[FREEPLAY_KEY])
        return None

    # --- the servo, the airspeed, the freeplay -----------------------------------------------
    def _apply_servo(self) -> None:
        active = [f for f in self.schedule.active if f.target == "servo"]

        def least(kind: str, name: str) -> float | None:
            values = [f.get(name) for f in active if f.kind == kind]
            return min(values) if values else None

        stuck = [self._onset[f] for f in active if f.kind == "servo_stuck"]
        self.servo.impair(bandwidth_hz=least("servo_bandwidth", "bandwidth_hz"),
                          rate_limit_radps=least("servo_rate_limit", "rate_limit_radps"),
                          dead_band_rad=max((f.get("width_rad") for f in active
                                             if f.kind == "servo_dead_band"), default=0.0),
                          stuck_at=stuck[-1] if stuck else None)

    def set_airspeed(self, airspeed_mps: float) -> None:
        """A new set point U [m/s] (a command, a parameter): the gusts ride on it."""
        self.airspeed_set = airspeed_mps

    def gust_mps(self, t_s: float) -> float:
        """The sum of the active gusts at sim time ``t_s`` [m/s]."""
        total = 0.0
        for f in self.schedule.active:
            if f.kind == "gust_step":
                total += f.get("amplitude_mps")
            elif f.kind == "gust_1cos":
                total += 0.5 * f.get("amplitude_mps") * (
                    1.0 - math.cos(2 * math.pi * (t_s - f.at_s) / f.for_s))
            elif f.kind == "dryden":
                total += self._dryden_at(f, t_s)
        return total

    def _dryden_at(self, f: Fault, t_s: float) -> float:
        """The first-order Gauss–Markov form of Dryden's longitudinal filter, exact at any Δt."""
        d = self._dryden.get(f)
        if d is None:
            d = self._dryden[f] = _Dryden(rng=np.random.default_rng(int(f.get("seed", 0))))
        if d.t_s is not None and t_s > d.t_s:
            a = math.exp(-max(self.airspeed_set, 0.1) * (t_s - d.t_s) / f.get("scale_m"))
            d.u = a * d.u + f.get("intensity_mps") * math.sqrt(1 - a * a) * float(
                d.rng.standard_normal())
        d.t_s = t_s
        return d.u

    def _apply_airspeed(self, t_s: float) -> None:
        u = min(max(self.airspeed_set + self.gust_mps(t_s), _AIRSPEED.lo), _AIRSPEED.hi)
        if u != self.stepper.input("airspeed_mps"):
            self.stepper.set_inputs(airspeed_mps=u)

    def _grow(self, f: Fault, t_s: float) -> None:
        """φ_a as a growing freeplay has it at ``t_s`` (within the parameter's range)."""
        width = self._onset[f] + f.get("rate_degps") * (t_s - f.at_s)
        spec = PARAMETERS[FREEPLAY_KEY]
        self.stepper.set_parameter(FREEPLAY_KEY, min(max(width, spec.lo), spec.hi))

    # --- the measurement ---------------------------------------------------------------------
    def measure(self, stamp_ns: int, angles: list[float], rates: list[float]) -> Measured | None:
        """What ``/joint_states`` carries at this publish, or None when it carries nothing."""
        if self.chain is not None:
            angles, rates = self.chain.measure(stamp_ns, angles, rates)
        angles, rates = list(angles), list(rates)
        stamp = stamp_ns
        lost = False
        for f in self.schedule.active:
            if f.target != "sensor":
                continue
            if f.kind in ("stuck", "saturated"):
                i = CHANNELS.index(f.get("channel"))
                held = (self._onset[f] if f.kind == "stuck" else
                        min(max(angles[i], -f.get("limit_rad")), f.get("limit_rad")))
                if held != angles[i]:
                    angles[i], rates[i] = held, 0.0
            elif f.kind == "frozen_stamp":
                stamp = self._onset[f]
            elif f.kind == "dropout":
                lost = True
            elif f.kind == "packet_loss":
                lost = lost or float(self._loss.random()) < f.get("probability")
        self._last = Measured(stamp, angles, rates)
        return None if lost else self._last
