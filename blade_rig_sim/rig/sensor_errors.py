"""The sensor error models with a state of their own: each a fault kind's ``measure`` effect.

Each takes the fault (its fields), its own state (made at its onset), the reading it changes
in place and the sensors' random generator (``rig.sensors.seed``): a Gilbert–Elliott channel,
a play, a random-walk bias, a cubic nonlinearity, missed encoder counts, 1/f noise and a
jittered sample clock.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from blade_rig_sim.faces import with_parameters
from blade_rig_sim.model.parameter_table import ParamValue
from blade_rig_sim.protocol import JOINTS

__all__ = ["FLICKER_TOP_HZ", "Fields", "Readout", "SensorError", "backlash", "bias_walk",
           "burst_loss", "channel", "clock_jitter", "cubic", "flicker", "missed_counts"]


class Fields(Protocol):
    """What a sensor error reads of its fault (:class:`~.faults.Fault` is one)."""

    def get(self, name: str, default: ParamValue | None = None) -> Any:
        """A field's value (``default`` when it was not given).

        Parameters
        ----------
        name : str
            The field's name.
        default : ParamValue or None, optional
            Its value when it was not given.
        """


class Readout(Protocol):
    """The reading a sensor error changes (:class:`~.faults.Reading` is one)."""

    stamp_ns: int
    angles: list[float]
    rates: list[float]
    lost: bool


#: Every sensor error's arguments, as each one's docstring states them.
_PARAMETERS = """
Parameters
----------
f : Fields
    The fault (its fields).
state : object
    What the fault holds from its onset (its own state, or nothing).
r : Readout
    The reading, changed in place.
rng : numpy.random.Generator
    The sensors' random generator (``rig.sensors.seed``).
"""

SensorError = Callable[[Fields, Any, Readout, np.random.Generator], None]
_sensor_error = with_parameters(_PARAMETERS)


def channel(f: Fields) -> int:
    """The index of the angle a fault acts on (its ``channel``: flap 0, pitch 1).

    Parameters
    ----------
    f : Fields
        The fault.
    """
    return JOINTS.index(f.get("channel"))


@_sensor_error
def burst_loss(f: Fields, state: dict[str, bool], r: Readout, rng: np.random.Generator) -> None:
    """One message through the Gilbert–Elliott channel: the state moves, then the state's loss."""
    bad = state["bad"]
    bad = float(rng.random()) >= f.get("p_bad_good", 1.0) if bad else \
        float(rng.random()) < f.get("p_good_bad")
    state["bad"] = bad
    loss = f.get("loss_bad", 1.0) if bad else f.get("loss_good", 0.0)
    r.lost = r.lost or float(rng.random()) < loss


@_sensor_error
def backlash(f: Fields, state: dict[str, float], r: Readout, rng: np.random.Generator) -> None:
    """The play operator: the reading moves only once the input has crossed half the gap."""
    i, half = channel(f), 0.5 * f.get("width_rad")
    x = r.angles[i]
    last = state.get("y", x)
    y = min(max(last, x - half), x + half)
    state["y"] = y
    if y == last:
        r.rates[i] = 0.0
    r.angles[i] = y


@_sensor_error
def bias_walk(f: Fields, state: dict[str, float], r: Readout, rng: np.random.Generator) -> None:
    """A bias that random-walks: b grows by σ √Δt times a unit Gaussian between readings."""
    i = channel(f)
    last = state.get("stamp_ns")
    if last is not None and r.stamp_ns > last:
        state["bias"] += f.get("sigma_radps") * math.sqrt((r.stamp_ns - last) * 1e-9) * float(
            rng.standard_normal())
    state.setdefault("bias", 0.0)
    state["stamp_ns"] = r.stamp_ns
    r.angles[i] += state["bias"]


@_sensor_error
def cubic(f: Fields, state: Any, r: Readout, rng: np.random.Generator) -> None:
    """A cubic nonlinearity: y = x + k x³ (its rate through the slope 1 + 3 k x²)."""
    i, k = channel(f), f.get("cubic_per_rad2")
    x = r.angles[i]
    r.angles[i] = x + k * x**3
    r.rates[i] *= 1.0 + 3.0 * k * x * x


@_sensor_error
def missed_counts(f: Fields, state: dict[str, float], r: Readout,
                   rng: np.random.Generator) -> None:
    """An encoder that misses counts, and the reading drifts behind the motion.

    At each reading, with a probability, one count of the motion is not counted; the offset
    stays.
    """
    i = channel(f)
    if r.rates[i] != 0.0 and float(rng.random()) < f.get("probability"):
        state["offset"] = state.get("offset", 0.0) - math.copysign(f.get("count_rad"), r.rates[i])
    r.angles[i] += state.get("offset", 0.0)


#: 1/f noise: first-order processes of equal variance, two a decade from f_min up to this [Hz].
FLICKER_TOP_HZ = 500.0


@_sensor_error
def flicker(f: Fields, state: dict[str, Any], r: Readout, rng: np.random.Generator) -> None:
    """1/f noise: a sum of Gauss–Markov processes with corners two a decade, equal variances.

    Each component's one-sided spectrum is 4σ²τ / (1 + (2πfτ)²), τ = 1/(2πf_c); with equal σ²
    and log-spaced corners the sum is S(f) ∝ 1/f between the lowest and the highest corner,
    scaled so that S(1 Hz) is the fault's level. Each component steps exactly over the time
    between readings.
    """
    if not state:
        corners = np.logspace(math.log10(f.get("f_min_hz", 0.01)), math.log10(FLICKER_TOP_HZ),
                              int(2 * math.log10(FLICKER_TOP_HZ / f.get("f_min_hz", 0.01))) + 1)
        tau = 1.0 / (2 * math.pi * corners)
        unit = float(np.sum(4 * tau / (1 + (2 * math.pi * tau) ** 2)))  # S(1 Hz) at σ² = 1
        state.update(tau=tau, sigma=math.sqrt(f.get("level_rad2_per_hz") / unit),
                     x=[0.0] * corners.size, stamp_ns=None, dt_ns=None)
    if state["stamp_ns"] is not None and r.stamp_ns > state["stamp_ns"]:
        dt_ns = r.stamp_ns - state["stamp_ns"]
        if dt_ns != state["dt_ns"]:  # the decays once per reading interval (usually one)
            a = np.exp(-dt_ns * 1e-9 / state["tau"])
            state.update(dt_ns=dt_ns, a=a.tolist(),
                         kick=(state["sigma"] * np.sqrt(1 - a * a)).tolist())
        # in scalars, the noise drawn 256 readings at a time: ten components, where numpy's
        # per-call cost was the most of it
        if not state.get("noise"):
            state["noise"] = rng.standard_normal((256, len(state["x"]))).tolist()
        noise = state["noise"].pop()
        state["x"] = [a * x + k * n for a, x, k, n in zip(state["a"], state["x"], state["kick"],
                                                          noise, strict=True)]
    state["stamp_ns"] = r.stamp_ns
    r.angles[channel(f)] += sum(state["x"])


@_sensor_error
def clock_jitter(f: Fields, state: Any, r: Readout, rng: np.random.Generator) -> None:
    """A reading taken ε off its nominal instant: each angle x + x' ε, ε ~ N(0, σ) (no state)."""
    eps = float(rng.standard_normal()) * float(f.get("sigma_us")) * 1e-6
    r.angles = [x + v * eps for x, v in zip(r.angles, r.rates, strict=True)]
