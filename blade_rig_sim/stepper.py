"""Stepping interfaces over the compiled kernel: one trajectory, a batch, a whole run.

:class:`Stepper` is what the rig drives: ``step()`` once per physics tick, inputs changeable
between steps, outputs on demand. :class:`BatchStepper` advances M trajectories at once, each with
its own initial state and inputs, for sweeps and maps. :func:`simulate` runs one configuration
for a duration and returns a :class:`Trajectory`.

Sim time is always ``step_count × dt``, never accumulated, so that the same steps give the same
state whoever drives them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from blade_rig_sim import kernel
from blade_rig_sim.errors import InputError
from blade_rig_sim.params import PARAMETERS, SimConfig, config_from_values

FloatArray = npt.NDArray[np.float64]
Method = Literal["rk4", "fine", "event"]

#: Fraction of a run, at its end, over which amplitudes are measured (MODEL.md §5.4).
STEADY_WINDOW = 0.3
#: Sub-steps per dt in the "fine" verification method (dt = 2.5e-4 s at the default, §8).
FINE_SUBSTEPS = 4
_BISECTIONS = 50


def initial_state(config: SimConfig) -> FloatArray:
    """The state vector of eq. (21) at t = 0: prescribed structural values, zero aero states."""
    q = np.zeros(config.model.n_states)
    ic = config.initial
    q[:4] = (ic.beta_dot, ic.beta, ic.phi_dot, ic.phi)
    return q


def operating_inputs(config: SimConfig) -> FloatArray:
    """The kernel input vector for the configured operating point (no external command)."""
    u = np.zeros(kernel.N_INPUTS)
    op = config.operating
    u[kernel.U_AIRSPEED] = op.airspeed_mps
    u[kernel.U_THETA0] = op.theta0_rad
    u[kernel.U_THETA_S] = op.theta_s_rad
    u[kernel.U_OMEGA] = op.omega_radps
    return u


def packed_parameters(config: SimConfig) -> FloatArray:
    return kernel.pack(
        config.model, phi_max_rad=config.phi_max_rad, beta_max_rad=config.beta_max_rad
    )


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite, got {value!r}")
    return value


class Stepper:
    """One trajectory of the blade, stepped one fixed RK4 step at a time.

    The constructor compiles (or loads from cache) and runs the kernel once, so that no cold
    compile can land inside a real-time loop.
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.dt = config.dt_s
        self.p = packed_parameters(config)
        n = config.model.n_states
        self._k = np.empty((5, n))
        self._w = np.empty(kernel.scratch_size(config.model.n_strips))
        self._dq = np.empty(n)
        self._out = np.empty(kernel.n_outputs(config.model.n_strips))
        self.u = operating_inputs(config)
        self.q = initial_state(config)
        self.step_count = 0
        self.diverged_at: int | None = None
        self._warm_up()

    def _warm_up(self) -> None:
        q = self.q.copy()
        kernel.rk4_step(0.0, self.dt, q, self.p, self.u, self._k, self._w)
        kernel.advance(0, self.dt, 1, q, self.p, self.u, self._k, self._w)
        kernel.outputs(0.0, self.q, self.p, self.u, self._dq, self._w, self._out)

    # --- time and state ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Sim time [s] = step count × dt."""
        return self.step_count * self.dt

    @property
    def diverged(self) -> bool:
        return self.diverged_at is not None

    def reset(self, state: npt.ArrayLike | None = None) -> None:
        """Back to t = 0, at the configured initial state or at ``state``."""
        q = initial_state(self.config) if state is None else self._checked_state(state)
        self.q[:] = q
        self.step_count = 0
        self.diverged_at = None

    def _checked_state(self, state: npt.ArrayLike) -> FloatArray:
        q = np.asarray(state, dtype=np.float64)
        if q.shape != self.q.shape:
            raise InputError(f"state must have shape {self.q.shape}, got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("state must be finite")
        return q

    # --- inputs ------------------------------------------------------------------------------
    def set_airspeed(self, airspeed_mps: float) -> None:
        """Change U; it takes effect at the next step. Validated like ``airspeed_mps``."""
        self.u[kernel.U_AIRSPEED] = PARAMETERS["airspeed_mps"].validate(float(airspeed_mps))

    def set_swashplate(self, theta0_rad: float, theta_s_rad: float, omega_radps: float) -> None:
        """The swashplate law θ_con = θ0 + θs sin Ωt (10), from the next step on; validated
        like ``theta0_deg``, ``theta_s_deg`` and ``freq_hz``."""
        PARAMETERS["theta0_deg"].validate(math.degrees(theta0_rad))
        PARAMETERS["theta_s_deg"].validate(math.degrees(theta_s_rad))
        PARAMETERS["freq_hz"].validate(omega_radps / (2 * math.pi))
        self.u[kernel.U_THETA0] = theta0_rad
        self.u[kernel.U_THETA_S] = theta_s_rad
        self.u[kernel.U_OMEGA] = omega_radps

    def set_external(self, theta: float, theta_dot: float = 0.0, theta_ddot: float = 0.0) -> None:
        """An external pitch command, added to the swashplate law and extrapolated over the
        next step as θ + θ'τ + θ''τ²/2 (so that θ_con' and θ_con'' exist, §1.4)."""
        self.u[kernel.U_EXT_P] = _finite("theta", theta)
        self.u[kernel.U_EXT_V] = _finite("theta_dot", theta_dot)
        self.u[kernel.U_EXT_A] = _finite("theta_ddot", theta_ddot)

    # --- stepping ----------------------------------------------------------------------------
    def step(self) -> bool:
        """Advance one step of dt. Returns False (and stays put) once the run has diverged."""
        if self.diverged_at is not None:
            return False
        status = kernel.rk4_step(self.time, self.dt, self.q, self.p, self.u, self._k, self._w)
        self.step_count += 1
        if status != kernel.OK:
            self.diverged_at = self.step_count
            return False
        return True

    def advance(self, nsteps: int) -> bool:
        """Advance ``nsteps`` steps in one compiled call (inputs held); False if it diverged."""
        if self.diverged_at is not None:
            return False
        taken = kernel.advance(self.step_count, self.dt, nsteps, self.q, self.p, self.u,
                               self._k, self._w)
        self.step_count += taken
        if taken < nsteps or kernel.check_state(self.q, self.p) != kernel.OK:
            self.diverged_at = self.step_count
            return False
        return True

    def outputs(self) -> FloatArray:
        """α_i, C_l,i, C_m,i, then section C_l, C_m, aero flap and pitch moments [1/s²], θ_con,
        θ_con', θ_con'' at the current state (see :func:`kernel.output_labels`). A view,
        overwritten by the next call."""
        kernel.outputs(self.time, self.q, self.p, self.u, self._dq, self._w, self._out)
        return self._out

    def derivative(self) -> FloatArray:
        """q' at the current state (valid after :meth:`outputs`)."""
        return self._dq


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """A recorded run: time, states, their derivatives and the per-step outputs."""

    t: FloatArray
    states: FloatArray
    derivs: FloatArray
    outputs: FloatArray
    state_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    config: SimConfig
    diverged_at: float | None = None
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def beta(self) -> FloatArray:
        return self.states[:, 1]

    @property
    def phi(self) -> FloatArray:
        return self.states[:, 3]

    @property
    def phi_dot(self) -> FloatArray:
        return self.states[:, 2]

    def output(self, label: str) -> FloatArray:
        return self.outputs[:, self.output_labels.index(label)]

    def window(self, fraction: float = STEADY_WINDOW) -> slice:
        n = self.t.size
        return slice(int(n * (1.0 - fraction)), n)

    def mu(self, fraction: float = STEADY_WINDOW) -> float:
        """μ = max|φ|/φ_a over the last ``fraction`` of the run (§5.4); inf if it diverged."""
        if self.diverged_at is not None:
            return math.inf
        phi_a = self.config.model.freeplay.phi_a_rad
        return float(np.max(np.abs(self.phi[self.window(fraction)])) / phi_a)

    def mu_pp(self, fraction: float = STEADY_WINDOW) -> float:
        """μ_pp = ½(max − min)φ/φ_a over the same window (§5.4)."""
        if self.diverged_at is not None:
            return math.inf
        phi = self.phi[self.window(fraction)]
        return float(0.5 * (phi.max() - phi.min()) / self.config.model.freeplay.phi_a_rad)

    def summary(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return round(x, 6) if math.isfinite(x) else None

        return {
            "case": self.config.model.case,
            "airspeed_mps": self.config.operating.airspeed_mps,
            "duration_s": float(self.t[-1]),
            "mu": num(self.mu()),
            "mu_pp": num(self.mu_pp()),
            "diverged": self.diverged_at is not None,
            "t_diverged": self.diverged_at,
        }

    def save_npz(self, path: str | Path) -> Path:
        """Write time, all states, derivatives, outputs (α, C_l, C_m …) and the parameters."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        cols: dict[str, object] = {"t": self.t}
        cols.update({name: self.states[:, i] for i, name in enumerate(self.state_labels)})
        cols.update({name: self.outputs[:, i] for i, name in enumerate(self.output_labels)})
        np.savez_compressed(
            path,
            **cols,  # type: ignore[arg-type]
            states=self.states,
            derivs=self.derivs,
            outputs=self.outputs,
            state_labels=np.array(self.state_labels),
            output_labels=np.array(self.output_labels),
            parameters=np.array(_json(dict(self.config.values))),
            diverged_at=np.array(np.nan if self.diverged_at is None else self.diverged_at),
        )
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        import json

        with np.load(path, allow_pickle=False) as z:
            config = config_from_values(json.loads(str(z["parameters"])))
            div = float(z["diverged_at"])
            return cls(
                t=z["t"], states=z["states"], derivs=z["derivs"], outputs=z["outputs"],
                state_labels=tuple(str(s) for s in z["state_labels"]),
                output_labels=tuple(str(s) for s in z["output_labels"]),
                config=config, diverged_at=None if math.isnan(div) else div,
            )


def _json(obj: object) -> str:
    import json

    return json.dumps(obj, sort_keys=True)


def scipy_rhs(config: SimConfig) -> Callable[[float, FloatArray], FloatArray]:
    """f(t, q) of the configured operating point (swashplate law, no external command) as a
    plain function, for scipy's integrators: cross-checks and benchmark baselines."""
    p, u = packed_parameters(config), operating_inputs(config)
    w, out = np.empty(kernel.scratch_size(config.model.n_strips)), np.empty(0)

    def f(t: float, q: FloatArray) -> FloatArray:
        dq = np.empty_like(q)
        kernel.eval_rhs(t, 0.0, q, p, u, dq, w, out, False)
        return dq

    return f


def simulate(config: SimConfig, duration_s: float, *, method: Method = "rk4") -> Trajectory:
    """Run ``config`` for ``duration_s`` with the swashplate law, recording every dt step.

    ``method``: ``"rk4"`` (the production integrator), ``"fine"`` (RK4 with dt/4 sub-steps) or
    ``"event"`` (RK4 with freeplay crossings located by bisection and stepped to exactly),
    the two verification modes of MODEL.md §8.
    """
    duration = _finite("duration", duration_s)
    if duration <= 0:
        raise InputError(f"duration must be positive, got {duration:g} s")
    dt = config.dt_s
    nsteps = round(duration / dt)
    model = config.model
    n = model.n_states
    states = np.zeros((nsteps + 1, n))
    derivs = np.zeros((nsteps + 1, n))
    outs = np.zeros((nsteps + 1, kernel.n_outputs(model.n_strips)))
    q = initial_state(config)
    p = packed_parameters(config)
    u = operating_inputs(config)
    if method == "rk4":
        taken = kernel.run(0, dt, nsteps, q, p, u, states, derivs, outs)
    elif method in ("fine", "event"):
        taken = _run_verified(method, dt, nsteps, q, p, u, states, derivs, outs)
    else:
        raise InputError(f"unknown method {method!r}; expected rk4, fine or event")
    end = taken + 1
    diverged = taken < nsteps or kernel.check_state(states[taken], p) != kernel.OK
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
    k = np.empty((5, q.size))
    w = np.empty(kernel.scratch_size(int(p[kernel.P_NSTRIP])))
    states[0] = q
    kernel.outputs(0.0, q, p, u, derivs[0], w, outs[0])
    for i in range(nsteps):
        t = i * dt
        if method == "fine":
            h = dt / FINE_SUBSTEPS
            status = kernel.OK
            for j in range(FINE_SUBSTEPS):
                status = kernel.rk4_step(t + j * h, h, q, p, u, k, w)
        else:
            status = _event_step(t, dt, q, p, u, k, w)
        states[i + 1] = q
        if status != kernel.OK:
            return i + 1
        kernel.outputs((i + 1) * dt, q, p, u, derivs[i + 1], w, outs[i + 1])
    return nsteps


def _gap(q: FloatArray, p: FloatArray) -> float:
    """Signed distance of φ from the freeplay edges: negative inside the gap."""
    return float(abs(q[3] - p[kernel.P_PHIC]) - p[kernel.P_PHIA])


def _event_step(
    t: float, dt: float, q: FloatArray, p: FloatArray, u: FloatArray, k: FloatArray, w: FloatArray
) -> int:
    """One dt step that lands exactly on a freeplay crossing inside it, then finishes the step."""
    q0 = q.copy()
    status = kernel.rk4_step(t, dt, q, p, u, k, w)
    g0 = _gap(q0, p)
    if status != kernel.OK or p[kernel.P_PHIA] == 0.0 or (g0 < 0) == (_gap(q, p) < 0):
        return status
    lo, hi = 0.0, dt
    trial = np.empty_like(q)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        trial[:] = q0
        kernel.rk4_step(t, mid, trial, p, u, k, w)
        if (_gap(trial, p) < 0) == (g0 < 0):
            lo = mid
        else:
            hi = mid
    q[:] = q0
    kernel.rk4_step(t, hi, q, p, u, k, w)
    # re-anchor the external command polynomial at the crossing for the rest of the step
    u2 = u.copy()
    u2[kernel.U_EXT_P] += hi * (u[kernel.U_EXT_V] + 0.5 * hi * u[kernel.U_EXT_A])
    u2[kernel.U_EXT_V] += hi * u[kernel.U_EXT_A]
    return kernel.rk4_step(t + hi, dt - hi, q, p, u2, k, w)


class BatchStepper:
    """M trajectories of one model, each with its own initial state and inputs (U, θ0, θs, Ω).

    Rows that diverge are frozen and marked with the step after which they did (``div_step``,
    −1 while alive). Advancing is parallel over rows on all local cores.
    """

    def __init__(self, config: SimConfig, m: int) -> None:
        if m < 1:
            raise InputError(f"batch size must be at least 1, got {m}")
        self.config = config
        self.dt = config.dt_s
        self.p = packed_parameters(config)
        self.q = np.tile(initial_state(config), (m, 1))
        self.u = np.tile(operating_inputs(config), (m, 1))
        self.div_step = np.full(m, -1, dtype=np.int64)
        self.step_count = 0

    @property
    def size(self) -> int:
        return int(self.q.shape[0])

    @property
    def time(self) -> float:
        return self.step_count * self.dt

    def set_initial(
        self, *, beta: npt.ArrayLike | None = None, beta_dot: npt.ArrayLike | None = None,
        phi: npt.ArrayLike | None = None, phi_dot: npt.ArrayLike | None = None,
    ) -> None:
        """Set structural initial states per row (scalars broadcast); only before stepping."""
        if self.step_count:
            raise InputError("initial states can only be set before the first step")
        for col, values in ((0, beta_dot), (1, beta), (2, phi_dot), (3, phi)):
            if values is not None:
                self.q[:, col] = self._column(values)

    def set_inputs(
        self, *, airspeed_mps: npt.ArrayLike | None = None,
        theta0_rad: npt.ArrayLike | None = None, theta_s_rad: npt.ArrayLike | None = None,
        omega_radps: npt.ArrayLike | None = None,
    ) -> None:
        """Set the operating point per row (scalars broadcast); takes effect at the next step."""
        for col, values in (
            (kernel.U_AIRSPEED, airspeed_mps), (kernel.U_THETA0, theta0_rad),
            (kernel.U_THETA_S, theta_s_rad), (kernel.U_OMEGA, omega_radps),
        ):
            if values is not None:
                column = self._column(values)
                if col == kernel.U_AIRSPEED and np.any(column <= 0):
                    raise InputError("airspeed must be positive")
                self.u[:, col] = column

    def _column(self, values: npt.ArrayLike) -> FloatArray:
        arr = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.size,))
        if not np.all(np.isfinite(arr)):
            raise InputError("batch inputs must be finite")
        return arr

    def advance(self, nsteps: int) -> None:
        kernel.advance_batch(
            self.step_count, self.dt, nsteps, self.q, self.p, self.u, self.div_step
        )
        self.step_count += nsteps

    @property
    def alive(self) -> npt.NDArray[np.bool_]:
        return self.div_step < 0
