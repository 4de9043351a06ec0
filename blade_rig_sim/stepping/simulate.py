"""Whole runs of one configuration.

:func:`simulate` integrates a configuration for a duration and returns a
:class:`~blade_rig_sim.stepping.trajectory.Trajectory`, with the production RK4 (a
:class:`~blade_rig_sim.stepping.stepper.Stepper` recording every step) or one of the two
verification methods of MODEL.md §8.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import check_memory
from blade_rig_sim.model import codegen, kernel
from blade_rig_sim.model.params import SimConfig, whole_steps
from blade_rig_sim.stepping.packing import (
    finite,
    initial_state,
    operating_inputs,
    packed_parameters,
)
from blade_rig_sim.stepping.protocol import FloatArray
from blade_rig_sim.stepping.stepper import Stepper
from blade_rig_sim.stepping.trajectory import Trajectory

__all__ = ["EVENT_BISECTIONS", "FINE_SUBSTEPS", "Method", "scipy_rhs", "simulate"]


Method = Literal["rk4", "fine", "event"]

#: Sub-steps per dt in the "fine" verification method (dt = 2.5e-4 s at the default, §8).
FINE_SUBSTEPS = 4
#: Bisections that locate a freeplay crossing inside a step in the "event" method.
EVENT_BISECTIONS = 50


def scipy_rhs(config: SimConfig) -> Callable[[float, FloatArray], FloatArray]:
    """f(t, q) of the configured operating point as a plain function, for scipy's integrators.

    The swashplate law acts, with no external command: for cross-checks and benchmark
    baselines.

    Parameters
    ----------
    config : SimConfig
        The model and its operating point.
    """
    p, u = packed_parameters(config), operating_inputs(config)
    kern, out = codegen.compiled_for(p), np.empty(0)

    def f(t: float, q: FloatArray) -> FloatArray:
        dq = np.empty_like(q)
        kern.eval_rhs(t, 0.0, q, p, u, dq, out, False)
        return dq

    return f


def simulate(config: SimConfig, duration_s: float, *, method: Method = "rk4") -> Trajectory:
    """Run ``config`` for ``duration_s`` with the swashplate law, recording every dt step.

    Parameters
    ----------
    config : SimConfig
        The run (:func:`~blade_rig_sim.model.presets.preset`,
        :func:`~blade_rig_sim.model.presets.load_config`).
    duration_s : float
        Sim time to run [s]; it is a whole number of steps (``config.dt_s``).
    method : {"rk4", "fine", "event"}
        ``"rk4"`` is the production integrator; ``"fine"`` (RK4 with dt/4 sub-steps) and
        ``"event"`` (RK4 with freeplay crossings located by bisection and stepped to
        exactly) are the verification modes of MODEL.md §8.

    Returns
    -------
    Trajectory
        Every step's time [s], states, derivatives and outputs, labelled; it ends early,
        with ``diverged_at`` set, when the run diverges (MODEL.md §7.3).

    Examples
    --------
    >>> from blade_rig_sim.model.presets import preset
    >>> run = simulate(preset("A", airspeed_mps=14.0, initial__phi_rad=0.1), 1.0)
    >>> float(run.t[-1]), run.states.shape
    (1.0, (1001, 4))
    """
    duration = finite("duration", duration_s)
    if duration <= 0:
        raise InputError(f"duration must be positive, got {duration:g} s")
    dt = config.dt_s
    nsteps = whole_steps(duration, dt, "duration")
    if method == "rk4":
        return Stepper(config).record(nsteps)
    if method not in ("fine", "event"):
        raise InputError(f"unknown method {method!r}; expected rk4, fine or event")
    model = config.model
    n = model.n_states
    check_memory((nsteps + 1) * (2 * n + kernel.n_outputs(model.n_strips)) * 8,
                 f"a {duration:g} s run")
    states = np.zeros((nsteps + 1, n))
    derivs = np.zeros((nsteps + 1, n))
    outs = np.zeros((nsteps + 1, kernel.n_outputs(model.n_strips)))
    q = initial_state(config)
    p = packed_parameters(config)
    u = operating_inputs(config)
    taken = _run_verified(method, dt, nsteps, q, p, u, states, derivs, outs)
    end = taken + 1
    diverged = (taken < nsteps
                or codegen.compiled_for(p).check_state(states[taken], p) != kernel.OK)
    return Trajectory(
        t=np.arange(end, dtype=np.float64) * dt,
        states=states[:end],
        derivs=derivs[:end],
        outputs=outs[:end],
        state_labels=kernel.state_labels(model),
        output_labels=kernel.output_labels(model.n_strips),
        config=config,
        diverged_at=taken * dt if diverged else None,
        meta={"method": method},
    )


def _run_verified(
    method: Method, dt: float, nsteps: int, q: FloatArray, p: FloatArray, u: FloatArray,
    states: FloatArray, derivs: FloatArray, outs: FloatArray,
) -> int:
    kern = codegen.compiled_for(p)
    states[0] = q
    kern.outputs(0.0, q, p, u, derivs[0], outs[0])
    for i in range(nsteps):
        t = i * dt
        if method == "fine":
            h = dt / FINE_SUBSTEPS
            status = kernel.OK
            for j in range(FINE_SUBSTEPS):
                status = kern.rk4_step(t + j * h, h, q, p, u)
        else:
            status = _event_step(kern, t, dt, q, p, u)
        states[i + 1] = q
        if status != kernel.OK:
            return i + 1
        kern.outputs((i + 1) * dt, q, p, u, derivs[i + 1], outs[i + 1])
    return nsteps


def _gap(q: FloatArray, p: FloatArray) -> float:
    """Signed distance of φ from the freeplay edges: negative inside the gap."""
    return float(abs(q[3] - p[kernel.P_PHIC]) - p[kernel.P_PHIA])


def _event_step(
    kern: kernel.Kernel, t: float, dt: float, q: FloatArray, p: FloatArray, u: FloatArray
) -> int:
    """One dt step that lands exactly on a freeplay crossing inside it, then finishes the step."""
    q0 = q.copy()
    status = kern.rk4_step(t, dt, q, p, u)
    g0 = _gap(q0, p)
    if status != kernel.OK or p[kernel.P_PHIA] == 0.0 or (g0 < 0) == (_gap(q, p) < 0):
        return status
    lo, hi = 0.0, dt
    trial = np.empty_like(q)
    for _ in range(EVENT_BISECTIONS):
        mid = 0.5 * (lo + hi)
        trial[:] = q0
        kern.rk4_step(t, mid, trial, p, u)
        if (_gap(trial, p) < 0) == (g0 < 0):
            lo = mid
        else:
            hi = mid
    q[:] = q0
    kern.rk4_step(t, hi, q, p, u)
    # re-anchor the external command polynomial at the crossing for the rest of the step
    u2 = u.copy()
    u2[kernel.U_EXT_P] += hi * (u[kernel.U_EXT_V] + 0.5 * hi * u[kernel.U_EXT_A])
    u2[kernel.U_EXT_V] += hi * u[kernel.U_EXT_A]
    return kern.rk4_step(t + hi, dt - hi, q, p, u2)


