"""Faults and disturbances, scheduled in sim time: the kinds as data, a schedule of them.

``rig.faults`` is a JSON list of objects, each ``{"kind": …, "at_s": …, "for_s": …, …}``:
the kind (:data:`KINDS`), when it starts [s of sim time; absent: when the list is set, 0 at
start-up], how long it lasts [s; absent: to the end of the run] and the kind's own fields.
A run sheet or the bench may give the list itself; ROS takes the JSON text, at start-up or at
run time (a new list replaces the old: what was active ends). :mod:`.disturbances` says which
faults start and end as sim time goes (its :class:`~.disturbances.Schedule`) and applies them.
"""

from __future__ import annotations

import difflib
import functools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.parameter_table import ParamSpec, ParamValue
from blade_rig_sim.protocol import JOINTS
from blade_rig_sim.rig import gusts, sensor_errors, transport

__all__ = ["KINDS", "MAX_FAULTS", "MAX_TEXT", "TIMING", "Fault", "FaultKind", "GustEffect",
           "Onset", "Reading", "SensorEffect", "ServoEffect", "Target", "parse",
           "text_of"]


#: What a kind acts on: the published measurement, its way to ``/joint_states``, the servo, the
#: airspeed U, the vertical gust w, the model.
Target = Literal["sensor", "transport", "servo", "airspeed", "vertical", "model"]


@dataclass
class Reading:
    """One publish's ``/joint_states``: its stamp [ns], angles [rad] and rates [rad/s].

    The sensor faults acting change it in turn, in the list's order; ``lost``: not sent.
    """

    stamp_ns: int
    angles: list[float]
    rates: list[float]
    lost: bool = False


@dataclass(frozen=True)
class Onset:
    """What a fault may take hold of when it starts: the last reading, the servo's position."""

    last: Reading | None
    servo_rad: float


#: A sensor fault's effect: ``(fault, its onset value, the reading, the loss RNG)`` → None.
SensorEffect = Callable[["Fault", Any, Reading, np.random.Generator], None]
#: A gust's value [m/s]: ``(fault, sim time [s], set point U [m/s], its own state)``.
GustEffect = Callable[["Fault", float, float, dict[str, Any]], float]


@dataclass(frozen=True)
class ServoEffect:
    """A servo fault's effect: the :meth:`~.servo.Servo.impair` argument it sets, and its value.

    ``combine`` takes the values of several acting at once to one (the worst of them).
    """

    argument: str
    value: Callable[[Fault, Any], float]
    combine: Callable[[list[float]], float]


@dataclass(frozen=True)
class FaultKind:
    """One kind of fault or disturbance: what it does, on what, with which fields.

    A field is a :class:`ParamSpec` (its default gives its type, its range or choices bound
    it); those in ``optional`` may be left out. Its effect is data too, the one for its
    ``target``: ``measure`` (sensor), ``transport`` (each copy's delay,
    :mod:`.transport`), ``servo``, ``gust`` (airspeed, vertical) or ``grows`` (model: the field
    that is dφ_a/dt [deg/s]); ``onset`` takes what it holds when it starts.
    """

    name: str
    target: Target
    doc: str
    fields: tuple[ParamSpec, ...] = ()
    optional: tuple[str, ...] = ()
    needs_length: bool = False  # for_s is required and positive
    onset: Callable[[Fault, Onset], Any] | None = None
    measure: SensorEffect | None = None
    transport: transport.TransportEffect | None = None
    servo: ServoEffect | None = None
    gust: GustEffect | None = None
    grows: str = ""


def _channel(f: Fault) -> int:
    return JOINTS.index(f.get("channel"))


def _hold(r: Reading, i: int, value: float) -> None:
    """Angle ``i`` reads ``value``, and its rate 0 while it is held away from the truth."""
    if value != r.angles[i]:
        r.angles[i], r.rates[i] = value, 0.0


def _saturate(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    limit = f.get("limit_rad")
    i = _channel(f)
    _hold(r, i, min(max(r.angles[i], -limit), limit))


def _lose(f: Fault, _onset: Any, r: Reading, rng: np.random.Generator) -> None:
    r.lost = r.lost or float(rng.random()) < f.get("probability")  # one draw while not lost


def _scale(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    i, gain = _channel(f), 1.0 + f.get("error")
    r.angles[i] *= gain
    r.rates[i] *= gain


def _couple(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    i = _channel(f)
    j, k = 1 - i, f.get("coefficient")  # the other channel's reading leaks into this one
    r.angles[i] += k * r.angles[j]
    r.rates[i] += k * r.rates[j]


def _bias(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    r.angles[_channel(f)] += f.get("bias_rad")


def _field(name: str) -> Callable[[Fault, Any], float]:
    return lambda f, _onset: float(f.get(name))


_CHANNEL = ParamSpec("channel", "pitch", "the angle's joint", choices=JOINTS)
_ANGLE = math.pi
_SEED = ParamSpec("seed", 0, "its random seed", lo=0, hi=2**31 - 1)


def _turbulence(sigma: str, scale: str, most: float) -> tuple[ParamSpec, ...]:
    """A turbulence model's fields: its intensity, its length scale and its seed."""
    return (ParamSpec("intensity_mps", 0.0, sigma, unit="m/s", lo=0.0, hi=most),
            ParamSpec("scale_m", 0.0, f"the length scale {scale}", unit="m", lo=0.0, hi=1e4,
                      lo_open=True), _SEED)


_CHANCE = ParamSpec("probability", 0.0, "the chance for each message", lo=0.0, hi=1.0)
#: Every kind, by name: the table the docs print, :func:`parse` checks against and
#: :class:`~.disturbances.Disturbances` applies.
KINDS: dict[str, FaultKind] = {k.name: k for k in (
    FaultKind("dropout", "sensor", "no `/joint_states` messages at all while it lasts",
              measure=lambda f, o, r, rng: setattr(r, "lost", True)),
    FaultKind("packet_loss", "sensor", "each `/joint_states` message lost with a probability "
              "(drawn from `rig.sensors.seed`)",
              (ParamSpec("probability", 0.0, "the chance a message is lost", lo=0.0, hi=1.0),),
              measure=_lose),
    FaultKind("burst_loss", "sensor", "`/joint_states` messages lost in bursts: a "
              "Gilbert–Elliott channel, a two-state Markov chain (good, bad) moved once a "
              "message, each state losing with its own probability (drawn from "
              "`rig.sensors.seed`); bursts in the bad state last 1/p_bad_good messages on "
              "average, and p_good_bad/(p_good_bad + p_bad_good) of the time is bad",
              (ParamSpec("p_good_bad", 0.0, "the chance a message moves the chain from good to "
                         "bad", lo=0.0, hi=1.0),
               ParamSpec("p_bad_good", 1.0, "the chance a message moves it from bad to good",
                         lo=0.0, hi=1.0, lo_open=True),
               ParamSpec("loss_good", 0.0, "the loss probability in the good state", lo=0.0,
                         hi=1.0),
               ParamSpec("loss_bad", 1.0, "the loss probability in the bad state", lo=0.0,
                         hi=1.0)), ("p_bad_good", "loss_good", "loss_bad"),
              onset=lambda f, o: {"bad": False}, measure=sensor_errors.burst_loss),
    FaultKind("frozen_stamp", "sensor", "`/joint_states` keeps the header stamp it had when "
              "the fault began; the values go on",
              onset=lambda f, o: o.last.stamp_ns if o.last is not None else 0,
              measure=lambda f, onset, r, rng: setattr(r, "stamp_ns", onset)),
    FaultKind("clock_jitter", "sensor", "the sensors' sample clock jitters: each reading is "
              "taken ε early or late, ε Gaussian with σ (drawn from `rig.sensors.seed`), and "
              "stamped at its nominal instant: each angle reads x + x' ε",
              (ParamSpec("sigma_us", 0.0, "σ of ε", unit="µs", lo=0.0, hi=1e5),),
              measure=sensor_errors.clock_jitter),
    FaultKind("duplicate", "transport", "each `/joint_states` message sent twice, back to "
              "back, with a probability (drawn from `rig.sensors.seed`)", (_CHANCE,),
              transport=transport.duplicate),
    FaultKind("reorder", "transport", "each `/joint_states` message held back one publish "
              "period, behind the next one, with a probability", (_CHANCE,),
              transport=transport.reorder),
    FaultKind("delay_jitter", "transport", "each `/joint_states` message delayed by a further "
              "0 to `max_periods` publish periods, uniformly (its stamp as sampled): unequal "
              "delays reorder messages as on a real bus",
              (ParamSpec("max_periods", 1, "the longest extra delay [publish periods]", lo=1,
                         hi=1000),),
              transport=transport.delay_jitter),
    FaultKind("stuck", "sensor", "one angle reads a constant and its rate 0",
              (_CHANNEL, ParamSpec("value_rad", 0.0, "the value read (absent: the reading at "
                                   "onset)", unit="rad", lo=-_ANGLE, hi=_ANGLE)), ("value_rad",),
              onset=lambda f, o: f.get("value_rad", o.last.angles[_channel(f)]
                                       if o.last is not None else 0.0),
              measure=lambda f, onset, r, rng: _hold(r, _channel(f), onset)),
    FaultKind("saturated", "sensor", "one angle reads at most ±limit (its rate 0 while "
              "clipped)", (_CHANNEL, ParamSpec("limit_rad", 0.0, "the reading's bound",
                                               unit="rad", lo=0.0, hi=_ANGLE, lo_open=True)),
              measure=_saturate),
    FaultKind("bias_step", "sensor", "one angle reads a constant offset more from its start "
              "(its rate as it was)",
              (_CHANNEL, ParamSpec("bias_rad", 0.0, "the offset", unit="rad", lo=-_ANGLE,
                                   hi=_ANGLE)),
              measure=_bias),
    FaultKind("bias_walk", "sensor", "one angle's bias random-walks from 0: between two "
              "readings Δt apart it moves by σ √Δt times a unit Gaussian (drawn from "
              "`rig.sensors.seed`; its rate as it was)",
              (_CHANNEL, ParamSpec("sigma_radps", 0.0, "the walk's intensity σ",
                                   unit="rad/√s", lo=0.0, hi=1.0)),
              onset=lambda f, o: {}, measure=sensor_errors.bias_walk),
    FaultKind("nonlinearity", "sensor", "one angle reads x + k x³ (a cubic nonlinearity; its "
              "rate through the slope)",
              (_CHANNEL, ParamSpec("cubic_per_rad2", 0.0, "k", unit="1/rad²", lo=-100.0,
                                   hi=100.0)),
              measure=sensor_errors.cubic),
    FaultKind("missed_counts", "sensor", "one angle's encoder misses counts: at each reading "
              "while the angle moves, with a probability, one count of the motion is not "
              "counted, and the reading stays that much behind (drawn from `rig.sensors.seed`)",
              (_CHANNEL, ParamSpec("probability", 0.0, "the chance a reading misses a count",
                                   lo=0.0, hi=1.0),
               ParamSpec("count_rad", 0.0, "one count (2π / counts a revolution)", unit="rad",
                         lo=0.0, hi=0.1, lo_open=True)),
              onset=lambda f, o: {}, measure=sensor_errors.missed_counts),
    FaultKind("flicker_noise", "sensor", "1/f noise on one angle: one-sided S(f) = level / f "
              "[rad²/Hz at f in Hz] from f_min to 500 Hz, a sum of first-order processes two "
              "a decade (drawn from `rig.sensors.seed`)",
              (_CHANNEL, ParamSpec("level_rad2_per_hz", 0.0, "S(1 Hz)", unit="rad²/Hz",
                                   lo=0.0, hi=1e-2),
               ParamSpec("f_min_hz", 0.01, "the lowest corner", unit="Hz", lo=1e-4, hi=10.0)),
              ("f_min_hz",), onset=lambda f, o: {}, measure=sensor_errors.flicker),
    FaultKind("scale_factor", "sensor", "one angle (and its rate) reads (1 + error) times what "
              "it should", (_CHANNEL, ParamSpec("error", 0.0, "the scale error (0.01: 1 % "
                                                "high)", lo=-0.5, hi=0.5)),
              measure=_scale),
    FaultKind("cross_coupling", "sensor", "one angle (and its rate) reads a share of the other "
              "channel's reading besides its own",
              (_CHANNEL, ParamSpec("coefficient", 0.0, "the share of the other channel",
                                   lo=-0.5, hi=0.5)),
              measure=_couple),
    FaultKind("backlash", "sensor", "one angle reads through a play of a width (hysteresis: "
              "the reading stays put, its rate 0, until the angle has moved half the width "
              "the other way)",
              (_CHANNEL, ParamSpec("width_rad", 0.0, "the play's width", unit="rad", lo=0.0,
                                   hi=0.1)),
              onset=lambda f, o: {}, measure=sensor_errors.backlash),
    FaultKind("servo_stuck", "servo", "the pitch servo holds a position whatever it is "
              "commanded", (ParamSpec("position_rad", 0.0, "where (absent: where it is at "
                                      "onset)", unit="rad", lo=-_ANGLE, hi=_ANGLE),),
              ("position_rad",), onset=lambda f, o: f.get("position_rad", o.servo_rad),
              servo=ServoEffect("stuck_at", lambda f, onset: float(onset),
                                lambda values: values[-1])),
    FaultKind("servo_rate_limit", "servo", "the servo's rate limit lowered",
              (ParamSpec("rate_limit_radps", 0.0, "the new rate limit", unit="rad/s", lo=0.0,
                         hi=1e3, lo_open=True),),
              servo=ServoEffect("rate_limit_radps", _field("rate_limit_radps"), min)),
    FaultKind("servo_bandwidth", "servo", "the servo's bandwidth dropped",
              (ParamSpec("bandwidth_hz", 0.0, "the new natural frequency", unit="Hz", lo=0.0,
                         hi=1e3, lo_open=True),),
              servo=ServoEffect("bandwidth_hz", _field("bandwidth_hz"), min)),
    FaultKind("servo_dead_band", "servo", "the servo ignores an error below half the band "
              "and follows the rest", (ParamSpec("width_rad", 0.0, "the band's width",
                                                 unit="rad", lo=0.0, hi=1.0),),
              servo=ServoEffect("dead_band_rad", _field("width_rad"), max)),
    FaultKind("gust_step", "airspeed", "U steps by an amount",
              (ParamSpec("amplitude_mps", 0.0, "the step", unit="m/s", lo=-50.0, hi=50.0),),
              gust=gusts.step),
    FaultKind("gust_1cos", "airspeed", "U + A/2 (1 − cos 2π(t − at_s)/for_s): a discrete gust "
              "of peak A lasting `for_s` (required)",
              (ParamSpec("amplitude_mps", 0.0, "the peak A", unit="m/s", lo=-50.0, hi=50.0),),
              needs_length=True, gust=gusts.one_minus_cos),
    FaultKind("dryden", "airspeed", "Dryden longitudinal turbulence u_g: first-order "
              "Gauss–Markov with σ_u and time constant L_u/U (spectrum σ_u² 2L_u/(πU) / "
              "(1 + (L_u ω/U)²)), one-sided",
              _turbulence("σ_u", "L_u", 20.0), ("seed",), gust=gusts.dryden_u),
    FaultKind("gust_w_step", "vertical", "the vertical gust w steps by an amount (up positive)",
              (ParamSpec("amplitude_mps", 0.0, "the step", unit="m/s", lo=-50.0, hi=50.0),),
              gust=gusts.step),
    FaultKind("gust_w_1cos", "vertical", "CS-25's discrete vertical gust: w = U_ds/2 (1 − "
              "cos(π s/H)) over the distance s = U (t − at_s) from 0 to 2H, 0 after",
              (ParamSpec("amplitude_mps", 0.0, "the design gust velocity U_ds", unit="m/s",
                         lo=-50.0, hi=50.0),
               ParamSpec("gradient_m", 0.0, "the gradient distance H (CS-25: 9 to 107 m)",
                         unit="m", lo=0.0, hi=1e4, lo_open=True)),
              gust=gusts.cs25),
    FaultKind("dryden_w", "vertical", "Dryden vertical turbulence w_g: spectrum σ_w² (L_w/(πU)) "
              "(1 + 3 (L_w ω/U)²) / (1 + (L_w ω/U)²)², one-sided in ω; sampled exactly (no "
              "discretisation error) at every publish and held between",
              _turbulence("σ_w", "L_w", 10.0), ("seed",), gust=gusts.dryden_w),
    FaultKind("von_karman", "airspeed", "von Kármán longitudinal turbulence u_g: spectrum σ_u² "
              "(2L_u/(πU)) / (1 + (1.339 L_u ω/U)²)^(5/6), one-sided in ω, through MIL-HDBK-1797's "
              "second-order approximation (within 3 % up to L_u ω/U = 10; variance 0.97 σ_u²); "
              "sampled exactly at every publish",
              _turbulence("σ_u", "L_u", 20.0), ("seed",), gust=gusts.von_karman_u),
    FaultKind("von_karman_w", "vertical", "von Kármán vertical turbulence w_g: spectrum σ_w² "
              "(L_w/(πU)) (1 + (8/3)(1.339 L_w ω/U)²) / (1 + (1.339 L_w ω/U)²)^(11/6), one-sided "
              "in ω, through MIL-HDBK-1797's third-order approximation (within 3 % up to "
              "L_w ω/U = 10; variance 0.96 σ_w²); sampled exactly at every publish",
              _turbulence("σ_w", "L_w", 10.0), ("seed",), gust=gusts.von_karman_w),
    FaultKind("freeplay_growth", "model", "the freeplay half-width φ_a grows at a rate while "
              "it lasts, and stays grown (cases A and C)",
              (ParamSpec("rate_degps", 0.0, "dφ_a/dt", unit="deg/s", lo=-10.0, hi=10.0),),
              grows="rate_degps"),
)}
#: When a fault starts and how long it lasts, checked as every field is (the longest run's
#: length bounds both, so that no time overflows the nanosecond grid).
TIMING = {f.key: f for f in (
    ParamSpec("at_s", 0.0, "when it starts (absent: when the list is set)", unit="s", lo=0.0,
              hi=1e7),
    ParamSpec("for_s", 0.0, "how long it lasts (absent: to the end of the run)", unit="s",
              lo=0.0, hi=1e7))}
_COMMON = {"kind", *TIMING}
#: The most faults one list may hold, and the longest text of one [characters].
MAX_FAULTS = 64
MAX_TEXT = 65_536


@dataclass(frozen=True)
class Fault:
    """One scheduled fault: its kind, start and length [s of sim time], and its fields."""

    kind: str
    at_s: float
    for_s: float  # inf: to the end of the run
    values: tuple[tuple[str, ParamValue], ...] = ()

    def get(self, name: str, default: ParamValue | None = None) -> Any:
        """A field's value (``default`` when it was not given).

        Parameters
        ----------
        name : str
            The field's name.
        default : ParamValue or None, optional
            Its value when it was not given.
        """
        return self.fields.get(name, default)

    @functools.cached_property
    def fields(self) -> dict[str, ParamValue]:
        """Its fields by name, made once (a fault is read at every step while it acts)."""
        return dict(self.values)

    @property
    def target(self) -> Target:
        """What it acts on."""
        return KINDS[self.kind].target

    @property
    def end_s(self) -> float:
        """When it ends [s of sim time]."""
        return self.at_s + self.for_s

    @functools.cached_property
    def span_ns(self) -> tuple[int, float]:
        """When it starts and ends [ns of sim time; inf: never], exact on the step grid."""
        start = round(self.at_s * 1e9)
        return start, start + round(self.for_s * 1e9) if math.isfinite(self.for_s) else math.inf

    def as_dict(self) -> dict[str, Any]:
        """The fault as its JSON object (``for_s`` absent when it lasts to the end)."""
        head: dict[str, Any] = {"kind": self.kind, "at_s": self.at_s}
        if math.isfinite(self.for_s):
            head["for_s"] = self.for_s
        return {**head, **dict(self.values)}


def _timing(item: dict[str, Any], key: str, where: str, default: float) -> float:
    if key not in item:
        return default
    try:
        return float(TIMING[key].validate(item[key]))
    except ConfigError as exc:
        raise InputError(f"{where}: {key}: {exc.problem}") from None


def _names(keys: Sequence[object]) -> str:
    """Some of a peer's field names, each cut short: never a megabyte echoed back."""
    shown = [repr(k)[:40] for k in keys[:3]]
    return ", ".join(shown) + (f" and {len(keys) - 3} more" if len(keys) > 3 else "")


def parse(text: str, now_s: float = 0.0) -> tuple[Fault, ...]:
    """The faults of a ``rig.faults`` JSON text; InputError (one line) for anything amiss.

    A fault without ``at_s`` starts at ``now_s`` (when the list is set).

    Parameters
    ----------
    text : str
        The JSON text.
    now_s : float, optional
        Sim time now [s]: the list's times count from it.
    """
    if len(text) > MAX_TEXT:
        raise InputError(f"rig.faults is {len(text)} characters long; at most {MAX_TEXT}")
    if not text.strip():
        return ()
    try:
        doc = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"rig.faults is not JSON ({exc})") from None
    if not isinstance(doc, list):
        raise InputError("rig.faults must be a JSON list of fault objects")
    if len(doc) > MAX_FAULTS:  # each is checked at every step: a peer may not flood the loop
        raise InputError(f"rig.faults lists {len(doc)} faults; at most {MAX_FAULTS}")
    return tuple(_fault(item, f"rig.faults[{i}]", now_s) for i, item in enumerate(doc))


def _fault(item: object, where: str, now_s: float) -> Fault:
    if not isinstance(item, dict):
        raise InputError(f"{where} must be an object with a kind")
    name = item.get("kind")
    kind = KINDS.get(name) if isinstance(name, str) else None
    if kind is None:
        close = difflib.get_close_matches(name, KINDS, n=1) if isinstance(name, str) else []
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise InputError(f"{where}: kind must be one of the {len(KINDS)} kinds of the HIL "
                         f"reference ({hint}{', '.join(list(KINDS)[:4])} …)")
    where = f"{where} ({kind.name})"
    known = _COMMON | {f.key for f in kind.fields}
    unknown = [k for k in item if k not in known]
    if unknown:
        raise InputError(f"{where}: unknown field(s) {_names(unknown)}")
    at = _timing(item, "at_s", where, now_s)
    length = _timing(item, "for_s", where, math.inf)
    if kind.needs_length and not (math.isfinite(length) and length > 0):
        raise InputError(f"{where}: needs a positive for_s")
    values = []
    for f in kind.fields:
        if f.key in item:
            try:
                values.append((f.key, f.validate(item[f.key])))
            except ConfigError as exc:
                raise InputError(f"{where}: {f.key}: {exc.problem}") from None
        elif f.key not in kind.optional:
            raise InputError(f"{where}: needs {f.key} ({f.doc})")
    return Fault(kind.name, at, length, tuple(values))


def text_of(faults: Sequence[dict[str, Any]] | str) -> str:
    """``rig.faults`` as ROS takes it: a list (a run sheet's, the bench's) as JSON text.

    Parameters
    ----------
    faults : sequence of dict or str
        The list, or already its JSON text.
    """
    return faults if isinstance(faults, str) else json.dumps(list(faults))
