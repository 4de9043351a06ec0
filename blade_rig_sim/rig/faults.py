"""Faults and disturbances, scheduled in sim time: the kinds as data, a schedule of them.

``rig.faults`` is a JSON list of objects, each ``{"kind": …, "at_s": …, "for_s": …, …}``:
the kind (:data:`KINDS`), when it starts [s of sim time; absent: when the list is set, 0 at
start-up], how long it lasts [s; absent: to the end of the run] and the kind's own fields.
A run sheet or the bench may give the list itself; ROS takes the JSON text, at start-up or at
run time (a new list replaces the old: what was active ends). :class:`Schedule` says which
faults start and end as sim time goes; :mod:`.disturbances` applies them.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.parameter_table import ParamSpec, ParamValue
from blade_rig_sim.protocol import JOINTS

__all__ = ["KINDS", "MAX_FAULTS", "MAX_TEXT", "TIMING", "Fault", "FaultKind", "GustEffect",
           "Onset", "Reading", "Schedule", "SensorEffect", "ServoEffect", "Target", "parse",
           "text_of"]


#: What a kind acts on: the published measurement, the servo, the airspeed U, the vertical
#: gust w, the model.
Target = Literal["sensor", "servo", "airspeed", "vertical", "model"]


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
    ``target``: ``measure`` (sensor), ``servo``, ``gust`` (airspeed, vertical) or ``grows``
    (model: the field that is dφ_a/dt [deg/s]); ``onset`` takes what it holds when it starts.
    """

    name: str
    target: Target
    doc: str
    fields: tuple[ParamSpec, ...] = ()
    optional: tuple[str, ...] = ()
    needs_length: bool = False  # for_s is required and positive
    onset: Callable[[Fault, Onset], Any] | None = None
    measure: SensorEffect | None = None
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


def _burst_loss(f: Fault, chain: dict[str, bool], r: Reading, rng: np.random.Generator) -> None:
    """One message through the Gilbert–Elliott channel: the chain moves, then the state's loss."""
    bad = chain["bad"]
    bad = float(rng.random()) >= f.get("p_bad_good", 1.0) if bad else \
        float(rng.random()) < f.get("p_good_bad")
    chain["bad"] = bad
    loss = f.get("loss_bad", 1.0) if bad else f.get("loss_good", 0.0)
    r.lost = r.lost or float(rng.random()) < loss


def _scale(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    i, gain = _channel(f), 1.0 + f.get("error")
    r.angles[i] *= gain
    r.rates[i] *= gain


def _couple(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    i = _channel(f)
    j, k = 1 - i, f.get("coefficient")  # the other channel's reading leaks into this one
    r.angles[i] += k * r.angles[j]
    r.rates[i] += k * r.rates[j]


def _backlash(f: Fault, held: dict[str, float], r: Reading, _rng: np.random.Generator) -> None:
    """The play operator: the reading moves only once the input has crossed half the gap."""
    i, half = _channel(f), 0.5 * f.get("width_rad")
    x = r.angles[i]
    last = held.get("y", x)
    y = min(max(last, x - half), x + half)
    held["y"] = y
    if y == last:
        r.rates[i] = 0.0
    r.angles[i] = y


def _bias(f: Fault, _onset: Any, r: Reading, _rng: np.random.Generator) -> None:
    r.angles[_channel(f)] += f.get("bias_rad")


def _one_minus_cos(f: Fault, t_s: float, _u: float, _state: dict[str, Any]) -> float:
    peak = float(f.get("amplitude_mps"))
    return 0.5 * peak * (1.0 - math.cos(2 * math.pi * (t_s - f.at_s) / f.for_s))


def _dryden(f: Fault, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """The first-order Gauss–Markov form of Dryden's longitudinal filter, exact at any Δt."""
    if not state:
        state.update(u=0.0, t_s=None, rng=np.random.default_rng(int(f.get("seed", 0))))
    if state["t_s"] is not None and t_s > state["t_s"]:
        a = math.exp(-u_set * (t_s - state["t_s"]) / f.get("scale_m"))
        state["u"] = a * state["u"] + f.get("intensity_mps") * math.sqrt(1 - a * a) * float(
            state["rng"].standard_normal())
    state["t_s"] = t_s
    return float(state["u"])


def _cs25(f: Fault, t_s: float, u_set: float, _state: dict[str, Any]) -> float:
    """CS-25's discrete gust: U_ds/2 (1 − cos(π s/H)) over the distance s = U (t − at_s) ≤ 2H."""
    s = u_set * (t_s - f.at_s)
    h = float(f.get("gradient_m"))
    return 0.5 * float(f.get("amplitude_mps")) * (1.0 - math.cos(math.pi * s / h)) \
        if 0.0 <= s <= 2.0 * h else 0.0


def _dryden_w(f: Fault, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """Dryden's vertical turbulence, sampled exactly at whatever times it is asked for.

    The shaping filter (1 + √3 T s)/(1 + T s)², T = L_w/U, driven by white noise and scaled
    to variance σ_w²; between two samples Δt apart its state moves by e^{AΔt} and a Gaussian
    of covariance P − e^{AΔt} P e^{AᵀΔt} (P the stationary covariance): the discrete process
    has the continuous one's statistics at any Δt, so its spectrum is Φ_w (aliased) at any
    publish rate. The transition is computed once per set point and step length (on the
    nanosecond grid of sim time), the step itself in scalars.
    """
    if not state or state["u_set"] != u_set:
        t = float(f.get("scale_m")) / u_set
        a = np.array([[0.0, 1.0], [-1.0 / t**2, -2.0 / t]])
        p = solve_continuous_lyapunov(a, -np.array([[0.0, 0.0], [0.0, 1.0]]))
        c = np.array([1.0 / t**2, math.sqrt(3.0) / t])
        c *= float(f.get("intensity_mps")) / math.sqrt(float(c @ p @ c))
        state.update(a=a, p=p, c=(float(c[0]), float(c[1])), u_set=u_set, dt_ns=None)
        state.setdefault("x", (0.0, 0.0))
        state.setdefault("t_s", None)
        state.setdefault("rng", np.random.default_rng(int(f.get("seed", 0))))
    if state["t_s"] is not None and t_s > state["t_s"]:
        dt_ns = round((t_s - state["t_s"]) * 1e9)
        if dt_ns != state["dt_ns"]:  # one matrix exponential per step length (usually one)
            phi = expm(state["a"] * (dt_ns * 1e-9))
            q = state["p"] - phi @ state["p"] @ phi.T
            low = np.linalg.cholesky(q + 1e-300 * np.eye(2))
            state.update(dt_ns=dt_ns, phi=tuple(float(v) for v in phi.ravel()),
                         low=(float(low[0, 0]), float(low[1, 0]), float(low[1, 1])))
        (p00, p01, p10, p11), (l00, l10, l11) = state["phi"], state["low"]
        x0, x1 = state["x"]
        n0, n1 = state["rng"].standard_normal(2).tolist()
        state["x"] = (p00 * x0 + p01 * x1 + l00 * n0, p10 * x0 + p11 * x1 + l10 * n0 + l11 * n1)
    state["t_s"] = t_s
    c0, c1 = state["c"]
    x0, x1 = state["x"]
    return float(c0 * x0 + c1 * x1)


def _field(name: str) -> Callable[[Fault, Any], float]:
    return lambda f, _onset: float(f.get(name))


_CHANNEL = ParamSpec("channel", "pitch", "the angle's joint", choices=JOINTS)
_ANGLE = math.pi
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
              onset=lambda f, o: {"bad": False}, measure=_burst_loss),
    FaultKind("frozen_stamp", "sensor", "`/joint_states` keeps the header stamp it had when "
              "the fault began; the values go on",
              onset=lambda f, o: o.last.stamp_ns if o.last is not None else 0,
              measure=lambda f, onset, r, rng: setattr(r, "stamp_ns", onset)),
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
              onset=lambda f, o: {}, measure=_backlash),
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
              gust=lambda f, t_s, u, state: float(f.get("amplitude_mps"))),
    FaultKind("gust_1cos", "airspeed", "U + A/2 (1 − cos 2π(t − at_s)/for_s): a discrete gust "
              "of peak A lasting `for_s` (required)",
              (ParamSpec("amplitude_mps", 0.0, "the peak A", unit="m/s", lo=-50.0, hi=50.0),),
              needs_length=True, gust=_one_minus_cos),
    FaultKind("dryden", "airspeed", "Dryden longitudinal turbulence u_g: first-order "
              "Gauss–Markov with σ_u and time constant L_u/U (spectrum σ_u² 2L_u/(πU) / "
              "(1 + (L_u ω/U)²)), one-sided",
              (ParamSpec("intensity_mps", 0.0, "σ_u", unit="m/s", lo=0.0, hi=20.0),
               ParamSpec("scale_m", 0.0, "the length scale L_u", unit="m", lo=0.0, hi=1e4,
                         lo_open=True),
               ParamSpec("seed", 0, "its random seed", lo=0, hi=2**31 - 1)), ("seed",),
              gust=_dryden),
    FaultKind("gust_w_step", "vertical", "the vertical gust w steps by an amount (up positive)",
              (ParamSpec("amplitude_mps", 0.0, "the step", unit="m/s", lo=-50.0, hi=50.0),),
              gust=lambda f, t_s, u, state: float(f.get("amplitude_mps"))),
    FaultKind("gust_w_1cos", "vertical", "CS-25's discrete vertical gust: w = U_ds/2 (1 − "
              "cos(π s/H)) over the distance s = U (t − at_s) from 0 to 2H, 0 after",
              (ParamSpec("amplitude_mps", 0.0, "the design gust velocity U_ds", unit="m/s",
                         lo=-50.0, hi=50.0),
               ParamSpec("gradient_m", 0.0, "the gradient distance H (CS-25: 9 to 107 m)",
                         unit="m", lo=0.0, hi=1e4, lo_open=True)),
              gust=_cs25),
    FaultKind("dryden_w", "vertical", "Dryden vertical turbulence w_g: spectrum σ_w² (L_w/(πU)) "
              "(1 + 3 (L_w ω/U)²) / (1 + (L_w ω/U)²)², one-sided in ω; sampled exactly (no "
              "discretisation error) at every publish and held between",
              (ParamSpec("intensity_mps", 0.0, "σ_w", unit="m/s", lo=0.0, hi=10.0),
               ParamSpec("scale_m", 0.0, "the length scale L_w", unit="m", lo=0.0, hi=1e4,
                         lo_open=True),
               ParamSpec("seed", 0, "its random seed", lo=0, hi=2**31 - 1)), ("seed",),
              gust=_dryden_w),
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
        raise InputError(f"{where}: kind must be one of {', '.join(KINDS)}")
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
        started, ended = [], []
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
        return started, ended

    def restart(self) -> None:
        """Sim time starts again at 0 (a reset): the faults run again, from the first."""
        self._state = ["pending"] * len(self.faults)
        self.active = ()
