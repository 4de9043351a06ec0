"""The rig linearised at an operating point, servo included: a labelled state-space model.

The plant is the one compiled RHS (``eval_rhs`` of :func:`~blade_rig_sim.model.codegen.compiled`)
driven as the rig drives it under an external command: the swashplate law off, θ_con, θ_con',
θ_con'' from the pitch servo

    θ_con'' = ω_n² (θ_cmd − θ_con) − 2 ζ ω_n θ_con'          (rig/servo.py, limits inactive)

so the state is the model's (β', β, φ', φ and, with ONERA, six aerodynamic states per strip)
followed by (θ_con, θ_con'); the input is θ_cmd [rad]; the outputs are β, φ, β', φ'.

The equilibrium is the model's own: the state where the RHS vanishes with θ_cmd held at the
operating point's collective θ0 (for case A at θ0 = 0, β = φ = 0, as the flutter analysis of
MODEL.md §6 takes it). The Jacobians are central differences of the RHS (steps of 1e-7).

**Freeplay.** The pitch spring is piecewise linear (MODEL.md §5.1), so a linear model holds on
one side of a kink only. By default the side is where the equilibrium is: inside the freeplay
(``|φ* − φ_c|`` < φ_a) the spring contributes nothing to small motions (K = 0); outside it, its
slope K_φ. ``side="outside"`` gives the stiff model about an equilibrium inside the gap (the
spring's slope K_φ about φ*: the linear system of the flutter analysis, U_F = 24.7 m/s for
case A), which motion beyond φ_a follows; ``side="equivalent"`` replaces the spring by its
describing-function stiffness δ(μ) K_φ at the limit-cycle amplitude μ that the DF analysis
predicts at this U (§5.3, §6.3: μ = 2.11, δ = 0.42 at 11 m/s): the linear model of the cycle,
which crosses the gap. ``side="inside"`` is refused for an equilibrium outside the gap, where
it describes nothing.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from scipy.optimize import root

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import atomic_output
from blade_rig_sim.model import codegen, flutter, kernel
from blade_rig_sim.model.freeplay import describing_function
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.rig.servo import ServoSpec
from blade_rig_sim.stepping.packing import kernel_inputs, packed_parameters

__all__ = ["DEFAULT_SERVO", "INPUTS", "KINK_TOL_RAD", "OUTPUTS", "RESIDUAL", "SERVO_STATES",
           "STEP", "FloatArray", "LinearModel", "Side", "equilibrium", "linearize"]


FloatArray = npt.NDArray[np.float64]
Side = Literal["auto", "inside", "outside", "equivalent"]
OUTPUTS = ("beta", "phi", "beta_dot", "phi_dot")
SERVO_STATES = ("theta_con", "theta_con_dot")
INPUTS = ("theta_cmd",)
#: Central-difference step of the Jacobians.
STEP = 1e-7
#: The largest RHS component at an accepted equilibrium.
RESIDUAL = 1e-9
#: An equilibrium this near the freeplay's edge (``|φ* − φ_c|`` = φ_a) is on the kink: the
#: Jacobian's central differences would mix the slopes of both sides, a model of neither; ten
#: times the difference step [rad].
KINK_TOL_RAD = 10 * STEP
DEFAULT_SERVO = ServoSpec()


@dataclass(frozen=True, kw_only=True)
class LinearModel:
    """x' = A x + B u, y = C x + D u about (x_eq, u_eq); x, u, y are deviations."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    states: tuple[str, ...]
    inputs: tuple[str, ...] = INPUTS
    outputs: tuple[str, ...] = OUTPUTS
    x_eq: FloatArray
    u_eq: float
    operating_point: dict[str, Any] = field(default_factory=dict)

    def eigenvalues(self) -> npt.NDArray[np.complex128]:
        """The poles of the open loop, eigenvalues of A [1/s]."""
        return np.linalg.eigvals(self.A).astype(np.complex128)

    def to_statespace(self) -> Any:
        """The python-control ``StateSpace``, with its signals named."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states),
                          inputs=list(self.inputs), outputs=list(self.outputs),
                          name=f"blade_rig_{self.operating_point.get('case', '')}")

    def as_dict(self) -> dict[str, Any]:
        """The model as JSON takes it: what ``blade-rig linearize --out`` writes."""
        return {
            "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
            "D": self.D.tolist(), "states": list(self.states), "inputs": list(self.inputs),
            "outputs": list(self.outputs), "x_eq": self.x_eq.tolist(), "u_eq": self.u_eq,
            "operating_point": self.operating_point,
            "eigenvalues": [[z.real, z.imag] for z in self.eigenvalues()],
        }

    def save(self, path: Path) -> Path:
        """As JSON (``.json``) or numpy arrays (``.npz``).

        Parameters
        ----------
        path : Path
            A ``.json`` or ``.npz`` file.
        """
        if path.suffix not in (".json", ".npz"):
            raise InputError(f"{path}: the model is written as .json or .npz")
        with atomic_output(path) as tmp:
            if path.suffix == ".json":
                tmp.write_text(json.dumps(self.as_dict(), indent=2))
            else:
                with tmp.open("wb") as f:
                    np.savez(f, A=self.A, B=self.B, C=self.C, D=self.D, x_eq=self.x_eq,
                             u_eq=self.u_eq, states=np.array(self.states),
                             inputs=np.array(self.inputs), outputs=np.array(self.outputs),
                             operating_point=json.dumps(self.operating_point))
        return path


def _inputs(airspeed: float, theta: float, theta_dot: float, theta_ddot: float) -> FloatArray:
    """The kernel inputs under an external command: the swashplate law off."""
    return kernel_inputs(airspeed, external=(theta, theta_dot, theta_ddot))


def _rhs(p: FloatArray) -> Callable[[FloatArray, FloatArray], FloatArray]:
    kern, out = codegen.compiled_for(p), np.empty(0)

    def f(q: FloatArray, u: FloatArray) -> FloatArray:
        dq = np.empty_like(q)
        kern.eval_rhs(0.0, 0.0, q, p, u, dq, out, False)
        return dq

    return f


def equilibrium(config: SimConfig, theta_cmd: float) -> FloatArray:
    """The state where the RHS vanishes with θ_con held at ``theta_cmd``.

    Parameters
    ----------
    config : SimConfig
        The model and its operating point.
    theta_cmd : float
        The pitch command held [rad].
    """
    p = packed_parameters(config)
    f = _rhs(p)
    u = _inputs(config.operating.airspeed_mps, theta_cmd, 0.0, 0.0)
    n = len(kernel.state_labels(config.model))
    fp = config.model.freeplay
    starts = [0.0]  # φ from rest, then either side of the freeplay (the spring is kinked)
    if config.model.has_freeplay:
        starts += [fp.phi_c_rad + 2 * fp.phi_a_rad, fp.phi_c_rad - 2 * fp.phi_a_rad]
    message = ""
    for phi in starts:
        q0 = np.zeros(n)
        q0[3] = phi
        sol = root(lambda q: f(q, u), q0, method="hybr", tol=1e-13)
        residual = np.max(np.abs(f(sol.x, u))) if np.all(np.isfinite(sol.x)) else math.inf
        if residual < RESIDUAL:  # (hybr may report no progress at a converged root)
            return np.asarray(sol.x, dtype=np.float64)
        message = str(sol.message)
    raise InputError(f"no static equilibrium at U = {config.operating.airspeed_mps} m/s and "
                     f"θ_cmd = {math.degrees(theta_cmd):g}° ({message})")


def _jacobian(f: Callable[[FloatArray], FloatArray], x: FloatArray, n: int) -> FloatArray:
    cols = []
    for i in range(x.size):
        h = np.zeros(x.size)
        h[i] = STEP * max(1.0, abs(x[i]))
        cols.append((f(x + h) - f(x - h)) / (2 * h[i]))
    jac: FloatArray = np.column_stack(cols).reshape(n, x.size)
    return jac


def linearize(config: SimConfig, *, servo: ServoSpec = DEFAULT_SERVO, side: Side = "auto"
              ) -> LinearModel:
    """The rig at ``config``'s case, U and θ0, linearised with its servo.

    Parameters
    ----------
    config : SimConfig
        The model and operating point; θs and Ω are not used (the swashplate law is off).
    servo : ServoSpec
        The pitch servo whose states (θ_con, θ_con') end the state vector.
    side : {"auto", "inside", "outside", "equivalent"}
        Which linear model of the freeplay spring (see the module docstring); ``"auto"`` is
        the side the equilibrium is on.

    Returns
    -------
    LinearModel
        x' = A x + B u, y = C x + D u in deviations from the equilibrium (x_eq, u_eq), with
        labelled states, input θ_cmd [rad] and outputs β, φ, β', φ'.

    Raises
    ------
    InputError
        When there is no static equilibrium, when it lies on the freeplay's edge (a
        Jacobian there is a model of neither side), or when ``side`` does not apply.
    """
    model = config.model
    u_eq = config.operating.theta0_rad
    x_eq = equilibrium(config, u_eq)
    p = packed_parameters(config)
    natural = "none"
    if model.has_freeplay:
        offset = abs(x_eq[3] - p[kernel.P_PHIC])
        edge = p[kernel.P_PHIA] > 0 and (  # no gap: a linear spring, no kink
            abs(offset - p[kernel.P_PHIA]) <= KINK_TOL_RAD * max(1.0, abs(x_eq[3])))
        inside = offset < p[kernel.P_PHIA] and not edge
        natural = "edge" if edge else "inside" if inside else "outside"
        if edge and side == "auto":
            raise InputError(
                f"the equilibrium φ* = {math.degrees(x_eq[3]):.4f}° is on the freeplay's edge "
                f"(|φ − φ_c| = φ_a = {math.degrees(p[kernel.P_PHIA]):g}°), where the spring's "
                "slope is 0 on one side and K_φ on the other: choose --side inside, outside or "
                "equivalent (side= in Python)")
        if side == "inside" and not (inside or edge):
            raise InputError(f"the equilibrium φ* = {math.degrees(x_eq[3]):.4f}° is outside "
                             "the freeplay: 'inside' does not apply")
        if side == "inside" and edge:  # no spring force for small motions into the gap
            p = p.copy()
            p[kernel.P_KPHI] = 0.0
        if side == "outside" and natural != "outside":  # the spring's slope K_φ about φ*
            p = p.copy()
            p[kernel.P_PHIA], p[kernel.P_PHIC] = 0.0, x_eq[3]
        if side == "equivalent":  # its describing function at the predicted cycle (§5.3)
            mu = flutter.lco_amplitude(model, config.operating.airspeed_mps)
            if not math.isfinite(mu):
                raise InputError(f"the describing function predicts no limit cycle at U = "
                                 f"{config.operating.airspeed_mps} m/s: 'equivalent' does "
                                 "not apply")
            p = p.copy()
            p[kernel.P_PHIA], p[kernel.P_PHIC] = 0.0, x_eq[3]
            p[kernel.P_KPHI] *= float(describing_function(mu))
    elif side != "auto":
        raise InputError(f"case {model.case} has no freeplay: --side does not apply")
    f = _rhs(p)
    n = x_eq.size
    airspeed = config.operating.airspeed_mps

    def of_state(x: FloatArray) -> FloatArray:
        return f(x, _inputs(airspeed, u_eq, 0.0, 0.0))

    def of_servo(s: FloatArray) -> FloatArray:
        return f(x_eq, _inputs(airspeed, u_eq + s[0], s[1], s[2]))

    jx = _jacobian(of_state, x_eq, n)
    ju = _jacobian(of_servo, np.zeros(3), n)  # ∂f/∂(θ_con, θ_con', θ_con'')
    wn = 2 * math.pi * servo.bandwidth_hz
    zeta = servo.damping
    servo_a = np.array([[0.0, 1.0], [-wn * wn, -2 * zeta * wn]])
    servo_b = np.array([0.0, wn * wn])
    # θ_con'' = servo_a[1] · (θ_con, θ_con') + ω_n² θ_cmd enters the model through ju[:, 2]
    a = np.zeros((n + 2, n + 2))
    a[:n, :n] = jx
    a[:n, n:] = ju[:, :2] + np.outer(ju[:, 2], servo_a[1])
    a[n:, n:] = servo_a
    b = np.zeros((n + 2, 1))
    b[:n, 0] = ju[:, 2] * servo_b[1]
    b[n:, 0] = servo_b
    labels = kernel.state_labels(model)
    c = np.zeros((4, n + 2))
    for row, name in enumerate(OUTPUTS):
        c[row, labels.index(name)] = 1.0
    used = natural if side == "auto" else side
    return LinearModel(
        A=a, B=b, C=c, D=np.zeros((4, 1)), states=(*labels, *SERVO_STATES),
        x_eq=np.concatenate([x_eq, [u_eq, 0.0]]), u_eq=u_eq,
        operating_point={
            "case": model.case, "airspeed_mps": airspeed, "theta0_deg": math.degrees(u_eq),
            "phi_eq_deg": math.degrees(x_eq[3]), "beta_eq_deg": math.degrees(x_eq[1]),
            "freeplay_side": used,
            "why": _why(used, natural),
            "servo": {"bandwidth_hz": servo.bandwidth_hz, "damping": servo.damping}})


def _why(used: str, natural: str) -> str:
    if used == "equivalent":
        return ("the spring's describing-function stiffness δ(μ)·K_φ at the limit cycle's "
                "amplitude μ predicted by the DF analysis (§5.3, §6.3): the linear model of the "
                "cycle that crosses the gap")
    if used == "none":
        return "no freeplay: the spring is linear"
    if used == "inside" and natural == "edge":
        return ("asked for the inside of the freeplay at its edge: small motions into the gap "
                "feel no pitch spring (K = 0)")
    if used == natural == "inside":
        return ("the equilibrium is inside the freeplay: small motions about it feel no pitch "
                "spring (K = 0)")
    if used == natural == "outside":
        return "the equilibrium is outside the freeplay: the spring's slope K_φ applies"
    return ("asked for the stiff side: the spring's slope K_φ about the equilibrium, which "
            "motion beyond φ_a follows (the flutter analysis's linear system)")
