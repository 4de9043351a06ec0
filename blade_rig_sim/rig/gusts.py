"""The gust models: discrete gusts and Dryden turbulence, on U and on the vertical gust w.

Each is a fault kind's ``gust`` effect (:mod:`.faults`): given the fault, the sim time, the set
point U and its own state between calls, the gust's value [m/s] now.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from blade_rig_sim.faces import with_parameters
from blade_rig_sim.rig.sensor_errors import Fields

__all__ = ["GustFields", "GustModel", "cs25", "dryden_u", "dryden_w", "one_minus_cos", "step"]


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


@_gust_model
def dryden_w(f: GustFields, t_s: float, u_set: float, state: dict[str, Any]) -> float:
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
