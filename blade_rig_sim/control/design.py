"""The model-based flutter suppressor.

LQR with a Kalman filter on the linearised rig, servo and transport delay modelled (python-control).

Plant: the rig linearised at the operating point with its pitch servo
(:func:`~blade_rig_sim.control.linear.linearize`; for a freeplay case with a limit cycle the
spring's describing-function stiffness at the cycle's predicted amplitude — the linear model
of the motion to be suppressed, which crosses the gap — else its stiff side), discretised
(zero-order hold) at the control period T. The command reaches the servo d periods after the
state it answers (the loop's latency: DDS, the controller, an injected delay), so the design
model carries the d commands in flight as states,

    x_{k+1} = A x_k + B c_{k−d},   c_{k−d} … c_{k−1} known to the controller (it sent them),

and the LQR gain K minimises Σ (q_φ φ² + q_φ' φ'² + q_β β² + r θ_cmd²) on that augmented
system: the delay is in the design, not ignored. The ONERA aerodynamic states (cases B, C)
are not measured; a steady-state Kalman filter on the measured β', β, φ', φ, θ_con, θ_con'
estimates them (for case A every state is measured and the filter follows the measurement).
The command is θ_cmd = law(t) + u with u = −K [x̂ − x_eq; commands in flight].
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim.control.linear import SERVO_STATES, LinearModel, Side, linearize
from blade_rig_sim.errors import InputError
from blade_rig_sim.files import write_text
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.rig.parameters import SUPPRESSOR_PARAMETERS
from blade_rig_sim.rig.servo import ServoSpec

__all__ = ["DEFAULT_SERVO", "DEFAULT_WEIGHTS", "MEASURED", "FloatArray", "Suppressor",
           "SuppressorLaw", "Weights", "delay_margin", "design", "loop_matrix", "spectral_radius",
           "write_design"]


FloatArray = npt.NDArray[np.float64]
#: What the controller measures: /joint_states (β', β, φ', φ) and /pitch/applied (θ_con, θ_con').
MEASURED = ("beta_dot", "beta", "phi_dot", "phi", *SERVO_STATES)
DEFAULT_SERVO = ServoSpec()


@dataclass(frozen=True, kw_only=True)
class Weights:
    """LQR and Kalman weights (deviations in rad, rad/s)."""

    phi: float = 1.0
    phi_dot: float = 1e-4
    beta: float = 0.1
    command: float = float(SUPPRESSOR_PARAMETERS["command_weight"].default)
    process_noise: float = 1e-6
    measurement_noise: float = 1e-10

    def __post_init__(self) -> None:
        """Refuse weights that have no LQR or Kalman solution.

        Each weight must be finite and positive (a NaN or a negative one has none); the command's
        must lie within the suppressor's declared range.
        """
        SUPPRESSOR_PARAMETERS["command_weight"].validate(self.command)
        for name in ("phi", "phi_dot", "beta", "process_noise", "measurement_noise"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"the {name} weight must be finite and positive, got {value}")


DEFAULT_WEIGHTS = Weights()

@dataclass(frozen=True, kw_only=True)
class Suppressor:
    """A discrete LQR + Kalman design: everything a controller node needs to run it."""

    period_s: float
    delay_steps: int
    A: FloatArray  # the discrete plant (no delay states)
    B: FloatArray
    K: FloatArray  # (1, n + d): on [x − x_eq, c_{k−d} … c_{k−1}]
    L: FloatArray  # (n, 6): the Kalman filter gain on the measured states (x̂ += L (y − C x̂⁻))
    states: tuple[str, ...]
    x_eq: FloatArray
    measured: tuple[int, ...]  # indices of MEASURED in the state
    operating_point: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        """The design as its JSON file holds it: period [s], delay, matrices, labels."""
        return {"period_s": self.period_s, "delay_steps": self.delay_steps,
                "A": self.A.tolist(), "B": self.B.tolist(), "K": self.K.tolist(),
                "L": self.L.tolist(), "states": list(self.states), "x_eq": self.x_eq.tolist(),
                "measured": list(self.measured), "operating_point": self.operating_point}


def _augmented(a: FloatArray, b: FloatArray, d: int) -> tuple[FloatArray, FloatArray]:
    """The plant with its d commands in flight as states (the oldest applies now)."""
    n = a.shape[0]
    if d == 0:
        return a, b
    aa = np.zeros((n + d, n + d))
    ba = np.zeros((n + d, 1))
    aa[:n, :n] = a
    aa[:n, n] = b[:, 0]
    for i in range(d - 1):
        aa[n + i, n + i + 1] = 1.0
    ba[-1, 0] = 1.0
    return aa, ba


def design(
    config: SimConfig, *, delay_steps: int, period_s: float | None = None,
    servo: ServoSpec = DEFAULT_SERVO, weights: Weights = DEFAULT_WEIGHTS,
) -> Suppressor:
    """The LQR + Kalman suppressor for ``config``'s operating point.

    Parameters
    ----------
    config : SimConfig
        The rig's model and operating point; the design linearises it with the servo.
    delay_steps : int
        The loop delay the design assumes, in control periods (0–50): a command answers the
        state that many periods old.
    period_s : float, optional
        The control period [s]; default the rig's step dt.
    servo : ServoSpec
        The pitch servo of the plant.
    weights : Weights
        The LQR and Kalman weights.

    Returns
    -------
    Suppressor
        The discrete design: matrices, gains, labels and operating point.

    Raises
    ------
    InputError
        For a delay outside 0–50, or an operating point :func:`~.linear.linearize` refuses.
    """
    import control

    if not 0 <= delay_steps <= 50:
        raise InputError(f"the delay must be 0–50 control periods, got {delay_steps}")
    period = config.dt_s if period_s is None else period_s
    side: Side = "auto"
    if config.model.has_freeplay:  # the cycle's describing function, else the stiff side
        try:
            lm: LinearModel = linearize(config, servo=servo, side="equivalent")
            side = "equivalent"
        except InputError:
            side = "outside"
    if side != "equivalent":
        lm = linearize(config, servo=servo, side=side)
    plant = control.c2d(lm.to_statespace(), period, "zoh")
    a, b = np.asarray(plant.A), np.asarray(plant.B)
    aa, ba = _augmented(a, b, delay_steps)
    idx = {s: i for i, s in enumerate(lm.states)}
    q = np.zeros(aa.shape)
    q[idx["phi"], idx["phi"]] = weights.phi
    q[idx["phi_dot"], idx["phi_dot"]] = weights.phi_dot
    q[idx["beta"], idx["beta"]] = weights.beta
    k, _, _ = control.dlqr(aa, ba, q, np.array([[weights.command]]))
    measured = tuple(idx[s] for s in MEASURED)
    c = np.zeros((len(measured), a.shape[0]))
    for row, i in enumerate(measured):
        c[row, i] = 1.0
    n = a.shape[0]
    qn = weights.process_noise * np.eye(n)
    rn = weights.measurement_noise * np.eye(len(measured))
    _, prior, _ = control.dlqe(a, np.eye(n), c, qn, rn)
    # the filter (current-estimate) gain M = P Cᵀ (C P Cᵀ + R)⁻¹ from the prior covariance P
    lk = prior @ c.T @ np.linalg.inv(c @ prior @ c.T + rn)
    return Suppressor(
        period_s=period, delay_steps=delay_steps, A=a, B=b, K=np.asarray(k),
        L=np.asarray(lk), states=lm.states, x_eq=lm.x_eq, measured=measured,
        operating_point={**lm.operating_point, "weights": weights.__dict__,
                         "design_model_side": side})


class SuppressorLaw:
    """The controller's arithmetic per state.

    A Kalman update, then c = law + u with u = −K [x̂ − x_eq; commands in flight] (deviations from
    the operating point's θ0).

    ``step(y, law)`` takes the measured (β', β, φ', φ, θ_con, θ_con') of one state and the
    swashplate law's deviation from θ0 at its time, and returns the command's deviation from
    θ0 [rad]; it remembers the commands it sent, which are the delay states of the design.
    States it never saw (a controller that fell behind and was handed only the freshest) are
    periods without a measurement and without a new command: ``elapsed`` > 1.

    Parameters
    ----------
    s : Suppressor
        The design (gains, observer, delay).
    limit_rad : float, optional
        The largest command deviation from θ0 sent [rad].
    """

    #: The most unmeasured periods predicted through (1 s at 1 kHz).
    MAX_COAST = 1000

    def __init__(self, s: Suppressor, limit_rad: float = math.radians(10.0)) -> None:
        self.s = s
        self.limit = limit_rad
        n, m = s.x_eq.size, len(s.measured)
        c = np.zeros((m, n))
        for row, i in enumerate(s.measured):
            c[row, i] = 1.0
        # With ξ = x̂ − x_eq, predict then correct is one affine map of (ξ, c_applied, y):
        # ξ⁺ = (I − LC)(A ξ + B c) + L (y − C x_eq): one matrix product a period, since
        # the numpy calls, not the arithmetic, are what a 1 kHz controller pays for.
        correct = np.eye(n) - s.L @ c
        self._update = np.hstack([correct @ s.A, correct @ s.B, s.L,
                                  -(s.L @ c @ s.x_eq)[:, None]])
        self._v = np.zeros(n + 1 + m + 1)  # (ξ, c_applied, y, 1)
        self._v[-1] = 1.0
        self._z = np.zeros(n + s.delay_steps)  # (ξ, c_{k−d} … c_{k−1}): what K acts on
        self._gain = -s.K[0]
        self._applied: float | None = None  # the command the plant gets in this period

    @property
    def estimate(self) -> FloatArray:
        """x̂, the state estimate after the last step."""
        return self.s.x_eq + self._z[:self.s.x_eq.size]

    def step(
        self, y: npt.ArrayLike, law: float = 0.0, *, active: bool = True, elapsed: int = 1
    ) -> float:
        """The command for measurement ``y``, ``elapsed`` periods after the last state.

        With ``active``: law + feedback; else the law alone, as the rig runs it before the
        controller switches on. The ``elapsed − 1`` periods between are predicted with the plant
        holding the last command (as the rig does when no answer comes); after more than
        ``MAX_COAST`` the estimate starts again from the measurement.

        Parameters
        ----------
        y : array_like
            The measured (β', β, φ', φ, θ_con, θ_con') of the state.
        law : float, optional
            The swashplate law's deviation from θ0 at the state's time [rad].
        active : bool, optional
            Add the feedback (else the law alone).
        elapsed : int, optional
            Periods since the last state this law saw (1: none was missed).
        """
        n, v, z = self.s.x_eq.size, self._v, self._z
        if elapsed > self.MAX_COAST:
            self._applied = None
        for _ in range(elapsed - 1 if self._applied is not None else 0):
            self._coast()
        if self._applied is None:  # the first state: take what is measured
            meas = np.asarray(y, dtype=np.float64)
            z[list(self.s.measured)] = meas - self.s.x_eq[list(self.s.measured)]
        else:  # predict with the command the plant had, then correct with the measurement
            v[:n] = z[:n]
            v[n] = self._applied
            v[n + 1:-1] = y
            np.dot(self._update, v, out=z[:n])
        u = min(max(float(self._gain @ z), -self.limit), self.limit)
        command = law + u if active else law
        if self.s.delay_steps:
            self._applied = float(z[n])  # the oldest command in flight reaches the plant
            z[n:-1] = z[n + 1:]
            z[-1] = command
        else:
            self._applied = command
        return command

    def _coast(self) -> None:
        """One period without a state: x̂ predicted, no new command (the last is held)."""
        n, z = self.s.x_eq.size, self._z
        assert self._applied is not None
        z[:n] = self.s.A @ z[:n] + self.s.B[:, 0] * self._applied
        if self.s.delay_steps:
            self._applied = float(z[n])
            z[n:-1] = z[n + 1:]  # z[-1], the last command sent, enters again: held


def write_design(s: Suppressor, path: Path) -> Path:
    """Write the design to ``path`` as JSON, whole or not at all; returns ``path``.

    Parameters
    ----------
    s : Suppressor
        The design.
    path : Path
        The JSON file to write.
    """
    write_text(path, json.dumps(s.as_dict(), indent=2))
    return path


def loop_matrix(s: Suppressor, actual: int) -> FloatArray:
    """The linear loop under a delay other than the design's.

    The plant gets each command ``actual`` periods after its state while the controller assumes
    ``s.delay_steps``; the state is [x; the last m commands].

    Parameters
    ----------
    s : Suppressor
        The design.
    actual : int
        The plant's delay [periods].
    """
    n, d = s.A.shape[0], s.delay_steps
    m = max(actual, d, 1)
    row = np.zeros(n + m)  # the new command from the state and the believed commands in flight
    row[:n] = -s.K[0, :n]
    if d:
        row[n + m - d:] = -s.K[0, n:]
    a = np.zeros((n + m, n + m))
    a[:n, :n] = s.A
    if actual:
        a[:n, n + m - actual] += s.B[:, 0]
    else:
        a[:n, :] += np.outer(s.B[:, 0], row)
    for i in range(m - 1):
        a[n + i, n + i + 1] = 1.0
    a[n + m - 1, :] = row
    return a


def spectral_radius(s: Suppressor, actual: int) -> float:
    """Max ``|z|`` of the loop's poles (< 1: stable) with the plant ``actual`` periods late.

    Parameters
    ----------
    s : Suppressor
        The design.
    actual : int
        The plant's delay [periods].
    """
    return float(np.max(np.abs(np.linalg.eigvals(loop_matrix(s, actual)))))


def delay_margin(s: Suppressor, max_steps: int = 60) -> int:
    """The largest actual delay [periods] the design's gains keep stable.

    Counting up from the design's delay; −1 if the loop is unstable at its own delay.

    Parameters
    ----------
    s : Suppressor
        The design.
    max_steps : int, optional
        The longest delay tried [periods].
    """
    last = -1
    for actual in range(s.delay_steps, max_steps + 1):
        if spectral_radius(s, actual) >= 1.0:
            break
        last = actual
    return last
