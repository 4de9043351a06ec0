"""The gust models: discrete gusts, Dryden and von Kármán turbulence, on U and on the gust w.

Each is a fault kind's ``gust`` effect (:mod:`.faults`): given the fault, the sim time, the set
point U and its own state between calls, the gust's value [m/s] now.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from operator import mul
from typing import Any, Protocol

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from blade_rig_sim.faces import with_parameters
from blade_rig_sim.rig.sensor_errors import Fields

__all__ = ["DRYDEN_W", "VON_KARMAN_U", "VON_KARMAN_W", "GustFields", "GustModel", "Shaping",
           "cs25", "dryden_u", "dryden_w", "one_minus_cos", "step", "von_karman_u",
           "von_karman_w"]


class GustFields(Fields, Protocol):
    """What a gust model reads of its fault: its fields and its times.

    :class:`~.faults.Fault` is one.
    """

    @property
    def at_s(self) -> float:
        """When it starts [s of sim time]."""

    @property
    def for_s(self) -> float:
        """How long it lasts [s]."""


#: Every gust model's arguments, as each one's docstring states them.
_PARAMETERS = """
Parameters
----------
f : GustFields
    The fault (its fields).
t_s : float
    Sim time [s].
u_set : float
    The set point U [m/s].
state : dict
    The gust's own state between calls (empty at its start).
"""

GustModel = Callable[[GustFields, float, float, dict[str, Any]], float]
_gust_model = with_parameters(_PARAMETERS)


@_gust_model
def step(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """A step of ``amplitude_mps`` [m/s] while it lasts."""
    return float(f.get("amplitude_mps"))


@_gust_model
def one_minus_cos(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """A discrete gust on U: A/2 (1 − cos 2π(t − at_s)/for_s)."""
    peak = float(f.get("amplitude_mps"))
    return 0.5 * peak * (1.0 - math.cos(2 * math.pi * (t_s - f.at_s) / f.for_s))


@_gust_model
def dryden_u(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """The first-order Gauss–Markov form of Dryden's longitudinal filter, exact at any Δt."""
    if not state:
        state.update(u=0.0, t_s=None, rng=np.random.default_rng(int(f.get("seed", 0))))
    if state["t_s"] is not None and t_s > state["t_s"]:
        a = math.exp(-u_set * (t_s - state["t_s"]) / f.get("scale_m"))
        state["u"] = a * state["u"] + f.get("intensity_mps") * math.sqrt(1 - a * a) * float(
            state["rng"].standard_normal())
    state["t_s"] = t_s
    return float(state["u"])


@_gust_model
def cs25(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """CS-25's discrete gust: U_ds/2 (1 − cos(π s/H)) over the distance s = U (t − at_s) ≤ 2H."""
    s = u_set * (t_s - f.at_s)
    h = float(f.get("gradient_m"))
    return 0.5 * float(f.get("amplitude_mps")) * (1.0 - math.cos(math.pi * s / h)) \
        if 0.0 <= s <= 2.0 * h else 0.0


@dataclass(frozen=True)
class Shaping:
    """A rational shaping filter N(T s)/D(T s), T = L/U, that colours white noise into a gust.

    Its coefficients ascend in powers of T s; ``low_frequency`` places its spectrum:
    Φ(0) = low_frequency · σ² L/(πU), one-sided in ω (1 for a vertical spectrum, 2 for a
    longitudinal one).
    """

    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    low_frequency: float


#: Dryden's vertical filter, exact: (1 + √3 T s)/(1 + T s)².
DRYDEN_W = Shaping((1.0, math.sqrt(3.0)), (1.0, 2.0, 1.0), 1.0)
#: von Kármán's longitudinal spectrum through MIL-HDBK-1797's rational approximation (within
#: 3 % of the spectrum up to L ω/U = 10).
VON_KARMAN_U = Shaping((1.0, 0.25), (1.0, 1.357, 0.1987), 2.0)
#: And its vertical spectrum (the same).
VON_KARMAN_W = Shaping((1.0, 2.7478, 0.3398), (1.0, 2.9958, 1.9754, 0.1539), 1.0)


def _sampled(shape: Shaping, f: GustFields, t_s: float, u_set: float,
             state: dict[str, Any]) -> float:
    """The shaped process at ``t_s``, sampled exactly (no discretisation error) at any times.

    The filter in companion form (A, B, C), its gain set by its spectrum at 0; between two
    samples Δt apart its state moves by e^{AΔt} and a Gaussian of covariance
    P − e^{AΔt} P e^{AᵀΔt} (P the stationary covariance, A P + P Aᵀ + B Bᵀ = 0), so that the
    discrete process has the continuous one's statistics at any Δt: its spectrum is the
    filter's (aliased) at any publish rate. The transition is computed once per set point and
    step length (on the nanosecond grid of sim time), the step itself in scalars.
    """
    if not state or state["u_set"] != u_set:
        scale, sigma = float(f.get("scale_m")), float(f.get("intensity_mps"))
        t = scale / u_set
        den = [d * t**k for k, d in enumerate(shape.denominator)]
        num = [c * t**k for k, c in enumerate(shape.numerator)]
        n = len(den) - 1
        a = np.zeros((n, n))
        a[:-1, 1:] = np.eye(n - 1)
        a[-1] = -np.array(den[:-1]) / den[-1]
        b = np.zeros(n)
        b[-1] = 1.0
        p = solve_continuous_lyapunov(a, -np.outer(b, b))
        c = np.array(num + [0.0] * (n - len(num))) / den[-1]
        c *= sigma * math.sqrt(shape.low_frequency * scale / u_set) / (c[0] / -a[-1, 0])
        state.update(a=a, p=p, c=c.tolist(), u_set=u_set, dt_ns=None)
        state.setdefault("x", [0.0] * n)
        state.setdefault("t_s", None)
        state.setdefault("rng", np.random.default_rng(int(f.get("seed", 0))))
        state.setdefault("noise", [])
    if state["t_s"] is not None and t_s > state["t_s"]:
        dt_ns = round((t_s - state["t_s"]) * 1e9)
        if dt_ns != state["dt_ns"]:  # one matrix exponential per step length (usually one)
            phi = expm(state["a"] * (dt_ns * 1e-9))
            q = state["p"] - phi @ state["p"] @ phi.T
            low = np.linalg.cholesky(q + 1e-300 * np.eye(len(q)))
            # x ← e^{AΔt} x + L n, as one row of [e^{AΔt} | L] against [x | n] a state
            state.update(dt_ns=dt_ns, rows=np.hstack([phi, low]).tolist())
        if not state["noise"]:  # drawn a block at a time: the same stream, a fraction of calls
            state["noise"] = state["rng"].standard_normal((256, len(state["x"]))).tolist()[::-1]
        z = state["x"] + state["noise"].pop()
        state["x"] = [sum(map(mul, row, z)) for row in state["rows"]]
    state["t_s"] = t_s
    return float(sum(map(mul, state["c"], state["x"])))


@_gust_model
def dryden_w(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """Dryden's vertical turbulence: the filter :data:`DRYDEN_W`, variance σ_w², exact."""
    return _sampled(DRYDEN_W, f, t_s, u_set, state)


@_gust_model
def von_karman_u(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """Turbulence of von Kármán's longitudinal spectrum, through :data:`VON_KARMAN_U`."""
    return _sampled(VON_KARMAN_U, f, t_s, u_set, state)


@_gust_model
def von_karman_w(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
    """Turbulence of von Kármán's vertical spectrum, through :data:`VON_KARMAN_W`."""
    return _sampled(VON_KARMAN_W, f, t_s, u_set, state)
