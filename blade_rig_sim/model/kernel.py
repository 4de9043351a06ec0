"""The compiled hot path: its data layout, the pieces its generated module is built from.

The right-hand side q' = f(t, q, u) of MODEL.md §1 and RK4 (D8) are written once, in
:mod:`~blade_rig_sim.model.codegen`, and rendered for a model's strip count and aerodynamics
into a module that :func:`~blade_rig_sim.model.codegen.compiled` writes to the cache and
imports (the :class:`Kernel` protocol lists its entry points). The single-trajectory
stepper, the batched stepper, the output evaluation and the linearisation all run that
module's one rendering of the rates, so they agree bit for bit. The functions here are the
pieces it is built from.

The data layout:

``P``
    packed model parameters (:func:`pack`, indices ``P_*``), then the strip centres r̄_i and
    widths Δ_i.
``u``
    per-trajectory inputs (indices ``U_*``): airspeed U, the swashplate law θ0 + θs sin Ωt
    and an external pitch command held as a quadratic over the step,
    θ_ext(t_n + τ) = p + v τ + a τ²/2, so that θ_con, θ_con', θ_con'' are all defined (§1.4).
``q``
    the state of eq. (21): [β', β, φ', φ, (C_lγ, C_lb, C_lb', C_mγ, C_mb, C_mb')_i].
``out``
    per-step outputs (indices ``O_*``): α_i, C_l,i, C_m,i, then section totals.
"""

from __future__ import annotations

from typing import Protocol

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.params import Model

__all__ = ["DIVERGED", "FLUSH_BELOW", "INPUT_LABELS", "N_INPUTS", "N_TOTALS", "OK", "O_CL", "O_CM",
           "O_FLAP_MOMENT", "O_PITCH_MOMENT", "O_THETA_CON", "O_THETA_CON_D", "O_THETA_CON_DD",
           "P_A0L", "P_A0M", "P_ALFL", "P_ALFM", "P_AST0", "P_AST2", "P_B", "P_B1", "P_B2",
           "P_BETAMAX", "P_CBAR", "P_CF", "P_E2", "P_FIXED", "P_IF", "P_IOTA", "P_IY", "P_KPHI",
           "P_KVL", "P_KVM", "P_LAML", "P_LAMM", "P_M0", "P_NSTRIP", "P_ONERA", "P_PHIA", "P_PHIC",
           "P_PHIMAX", "P_R", "P_R2", "P_SIGL", "P_SIGM", "P_SL", "P_SM", "P_SPRING", "P_SQR0",
           "P_WB2", "P_YAC", "STATE_LABELS_STRIP", "STATE_LABELS_STRUCT", "STRIP_OUTPUTS",
           "TOTAL_LABELS", "U_AIRSPEED", "U_EXT_A", "U_EXT_P", "U_EXT_V", "U_GUST_W", "U_OMEGA",
           "U_THETA0", "U_THETA_S", "FloatArray", "Kernel", "circulatory_rate", "flush",
           "n_outputs", "output_index", "output_labels", "pack", "restoring_moment",
           "stall_rate", "state_labels"]


FloatArray = npt.NDArray[np.float64]

# --- packed parameter vector -------------------------------------------------------------------
(
    P_R, P_B, P_CBAR, P_YAC, P_IY, P_IF, P_WB2, P_KPHI, P_CF, P_PHIA, P_PHIC, P_M0,
    P_A0L, P_A0M, P_SL, P_KVL, P_LAML, P_ALFL, P_SIGL, P_SM, P_KVM, P_LAMM, P_ALFM, P_SIGM,
    P_SQR0, P_R2, P_AST0, P_AST2, P_E2, P_B1, P_B2, P_ONERA, P_IOTA, P_SPRING, P_PHIMAX,
    P_BETAMAX, P_NSTRIP, P_FIXED,
) = range(38)

# --- inputs ------------------------------------------------------------------------------------
(U_AIRSPEED, U_THETA0, U_THETA_S, U_OMEGA, U_EXT_P, U_EXT_V, U_EXT_A, U_GUST_W,
 N_INPUTS) = range(9)
INPUT_LABELS = (
    "airspeed_mps", "theta0_rad", "theta_s_rad", "omega_radps",
    "ext_theta_rad", "ext_theta_dot_radps", "ext_theta_ddot_radps2", "gust_w_mps",
)

# --- outputs, after the 3N strip values (alpha_i, cl_i, cm_i) ------------------------------------
O_CL, O_CM, O_FLAP_MOMENT, O_PITCH_MOMENT, O_THETA_CON, O_THETA_CON_D, O_THETA_CON_DD, N_TOTALS = (
    range(8)
)
TOTAL_LABELS = (
    "cl_section", "cm_section", "flap_moment", "pitch_moment",
    "theta_con", "theta_con_dot", "theta_con_ddot",
)

# status codes returned by the steppers
OK, DIVERGED = 0, 1

#: States smaller than this are set to zero after each step. An unforced aerodynamic state
#: decays freely towards zero and would turn subnormal after ~20 s of sim time, where x86
#: arithmetic is several times slower (a 64 × 64 map ran 4.5× slower from then on).
FLUSH_BELOW = 1e-150

STATE_LABELS_STRUCT = ("beta_dot", "beta", "phi_dot", "phi")
STRIP_OUTPUTS = ("alpha", "cl", "cm")
STATE_LABELS_STRIP = ("cl_gamma", "cl_b", "cl_b_dot", "cm_gamma", "cm_b", "cm_b_dot")


def n_outputs(n_strips: int) -> int:
    """Length of a kernel's output vector: three per strip plus the totals.

    Parameters
    ----------
    n_strips : int
        The number of strips.
    """
    return 3 * n_strips + N_TOTALS


def state_labels(model: Model) -> tuple[str, ...]:
    """The names of ``model``'s state coordinates, in the kernel's order.

    Parameters
    ----------
    model : Model
        The model.
    """
    labels = list(STATE_LABELS_STRUCT)
    if model.aero == "onera":
        for i in range(model.n_strips):
            labels += [f"{name}_{i + 1}" for name in STATE_LABELS_STRIP]
    return tuple(labels)


def output_labels(n_strips: int) -> tuple[str, ...]:
    """The names of the output vector's entries for ``n_strips`` strips.

    Parameters
    ----------
    n_strips : int
        The number of strips.
    """
    strips = [f"{name}_{i + 1}" for name in STRIP_OUTPUTS for i in range(n_strips)]
    return (*strips, *TOTAL_LABELS)


def output_index(n_strips: int) -> dict[str, int | slice]:
    """Where each output is in the output vector.

    A label of :func:`output_labels` gives its index, a per-strip name (``alpha``, ``cl``, ``cm``)
    the slice of its N strip values.

    Parameters
    ----------
    n_strips : int
        The number of strips.
    """
    index: dict[str, int | slice] = {
        label: i for i, label in enumerate(output_labels(n_strips))}
    for j, name in enumerate(STRIP_OUTPUTS):
        index[name] = slice(j * n_strips, (j + 1) * n_strips)
    return index


def pack(model: Model, *, phi_max_rad: float, beta_max_rad: float) -> FloatArray:
    """The parameter vector the kernel reads, from a validated model.

    ``model`` is a :class:`~blade_rig_sim.model.params.Model`.

    Parameters
    ----------
    model : Model
        The validated model.
    phi_max_rad : float
        The absolute φ beyond which a run has diverged [rad].
    beta_max_rad : float
        The absolute β beyond which a run has diverged [rad].
    """
    s, a, o, fp = model.structure, model.airfoil, model.onera, model.freeplay
    n = model.n_strips
    p = np.zeros(P_FIXED + 2 * n)
    p[P_R] = s.radius_m
    p[P_B] = s.semi_chord_m
    p[P_CBAR] = s.c_bar
    p[P_YAC] = s.y_ac_bar
    p[P_IY] = s.Iy_bar
    p[P_IF] = s.If_bar
    p[P_WB2] = s.omega_beta**2
    p[P_KPHI] = s.K_phi
    p[P_CF] = s.lock_number / (2.0 * a.a0l * s.radius_m**2)
    p[P_PHIA] = fp.phi_a_rad if model.has_freeplay else 0.0
    p[P_PHIC] = fp.phi_c_rad
    p[P_M0] = fp.preload_moment if model.has_freeplay else 0.0
    p[P_A0L], p[P_A0M], p[P_B1], p[P_B2] = a.a0l, a.a0m, a.b1, a.b2
    p[P_SL], p[P_KVL], p[P_LAML], p[P_ALFL], p[P_SIGL] = (
        o.s_l, o.kv_l, o.lambda_l, o.alpha_l, o.sigma_l)
    p[P_SM], p[P_KVM], p[P_LAMM], p[P_ALFM], p[P_SIGM] = (
        o.s_m, o.kv_m, o.lambda_m, o.alpha_m, o.sigma_m)
    p[P_SQR0], p[P_R2], p[P_AST0], p[P_AST2], p[P_E2] = o.sqrt_r0, o.r2, o.a0, o.a2, o.e2
    p[P_ONERA] = 1.0 if model.aero == "onera" else 0.0
    p[P_IOTA] = 1.0 if model.forcing == "inertial" else 0.0
    p[P_SPRING] = 1.0 if model.forcing == "spring" else 0.0
    p[P_PHIMAX], p[P_BETAMAX] = phi_max_rad, beta_max_rad
    p[P_NSTRIP] = n
    p[P_FIXED:P_FIXED + n] = (np.arange(n) + 0.5) / n
    p[P_FIXED + n:] = 1.0 / n
    return p



@numba.njit(cache=True, inline="always", error_model="numpy")
def restoring_moment(phi: float, phi_c: float, phi_a: float, k_phi: float, m0: float) -> float:
    """M_s(φ)/I_β: the freeplay dead zone of §5.1 (a linear spring when φ_a = 0)."""
    x = phi - phi_c
    if x > phi_a:
        return k_phi * (x - phi_a)
    if x < -phi_a:
        return k_phi * (x + phi_a)
    return m0


@numba.njit(cache=True, inline="always", error_model="numpy")
def circulatory_rate(
    x: float, lam: float, alf: float, a0: float, sig: float, alpha: float, alpha_d: float,
    theta_d: float, theta_dd: float, t_tau: float, inv_t_tau: float,
) -> float:
    """C_γ' of eq. (6) [1/s] for the lift (λ_l, α_l, a0l, σ_l) or the moment."""
    return (-lam * x + lam * (a0 * alpha + t_tau * sig * theta_d)
            + alf * (t_tau * a0 * alpha_d + t_tau * t_tau * sig * theta_dd)) * inv_t_tau


@numba.njit(cache=True, inline="always", error_model="numpy")
def stall_rate(
    x: float, x_d: float, dc: float, dc_a: float, alpha_d: float, c: tuple[float, ...],
    inv_t_tau: float,
) -> float:
    """C_b'', the stall part of eq. (7), in Petot form.

    With r = (√r0 + r2 ΔC²)², a = a0 + a2 ΔC², e_P = e2 ΔC², for the deficit ΔC, its
    slope ∂ΔC/∂α, and α' (``c`` is the packed parameters).
    """
    dc2 = dc * dc
    sr = c[P_SQR0] + c[P_R2] * dc2
    return (-(c[P_AST0] + c[P_AST2] * dc2) * x_d - sr * sr * (x + dc) * inv_t_tau
            - c[P_E2] * dc2 * dc_a * alpha_d) * inv_t_tau


@numba.njit(cache=True, inline="always", error_model="numpy")
def flush(x: float) -> float:
    """x, or 0 below :data:`FLUSH_BELOW` (NaN passes, to be caught as divergence)."""
    return 0.0 if abs(x) < FLUSH_BELOW else x


class Kernel(Protocol):
    """The entry points of a generated kernel module (one model's strip count and aero).

    Arrays: ``q`` state (n,), ``p`` :func:`pack`, ``u`` inputs (``N_INPUTS``,), ``out``
    :func:`n_outputs`; the batch takes ``q`` (M, n) and ``u`` (M, N_INPUTS).
    """

    def eval_rhs(self, t: float, tau: float, q: FloatArray, p: FloatArray, u: FloatArray,
                 dq: FloatArray, out: FloatArray, want_out: bool) -> None:
        """``dq`` = f(t, q, u); ``t`` [s] absolute, ``tau`` [s] into the step.

        Parameters
        ----------
        t : float
            Absolute time [s].
        tau : float
            Time into the step [s].
        q : numpy.ndarray
            The state.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            The inputs (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).
        dq : numpy.ndarray
            Where the derivative is written.
        out : numpy.ndarray
            Where the outputs are written (with ``want_out``).
        want_out : bool
            Write the outputs too.
        """

    def outputs(self, t: float, q: FloatArray, p: FloatArray, u: FloatArray, dq: FloatArray,
                out: FloatArray) -> None:
        """The outputs ``out`` at (t, q) with derivative ``dq``.

        Parameters
        ----------
        t : float
            Absolute time [s].
        q : numpy.ndarray
            The state.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            The inputs (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).
        dq : numpy.ndarray
            The state's derivative.
        out : numpy.ndarray
            Where the outputs are written.
        """

    def rk4_step(self, t: float, h: float, q: FloatArray, p: FloatArray, u: FloatArray) -> int:
        """One RK4 step of ``h`` [s] from ``t`` [s], in place on ``q``: OK or DIVERGED.

        Parameters
        ----------
        t : float
            Absolute time [s] at the start of the step.
        h : float
            The step [s].
        q : numpy.ndarray
            The state, stepped in place.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            The inputs (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).
        """

    def check_state(self, q: FloatArray, p: FloatArray) -> int:
        """OK, or DIVERGED when ``q`` is not finite, or φ or β is beyond its bound.

        Parameters
        ----------
        q : numpy.ndarray
            The state.
        p : numpy.ndarray
            The packed parameters (their bounds on φ and β).
        """

    def advance(self, step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray,
                u: FloatArray) -> int:
        """``nsteps`` steps of ``dt`` [s] from step ``step0``, in place; the steps taken.

        Parameters
        ----------
        step0 : int
            The index of the first step (time is ``step0 · dt``).
        dt : float
            The step [s].
        nsteps : int
            How many steps.
        q : numpy.ndarray
            The state, stepped in place.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            The inputs (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).
        """

    def run(self, step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray,
            u: FloatArray, states: FloatArray, derivs: FloatArray, outs: FloatArray) -> int:
        """As :meth:`advance`, recording every step's state, derivative and outputs.

        Parameters
        ----------
        step0 : int
            The index of the first step (time is ``step0 · dt``).
        dt : float
            The step [s].
        nsteps : int
            How many steps.
        q : numpy.ndarray
            The state, stepped in place.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            The inputs (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).
        states : numpy.ndarray
            Where each step's state is written (nsteps + 1 rows).
        derivs : numpy.ndarray
            Where each step's derivative is written.
        outs : numpy.ndarray
            Where each step's outputs are written.
        """

    def advance_batch(self, step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray,
                      u: FloatArray, div_step: npt.NDArray[np.int64],
                      columns: npt.NDArray[np.int64], x: FloatArray, dx: FloatArray) -> None:
        """Step a batch (rows of ``q``), marking divergence and keeping the chosen ``columns``.

        Parameters
        ----------
        step0 : int
            The index of the first step (time is ``step0 · dt``).
        dt : float
            The step [s].
        nsteps : int
            How many steps.
        q : numpy.ndarray
            The states, one row per trajectory, stepped in place.
        p : numpy.ndarray
            The packed parameters (:func:`pack`).
        u : numpy.ndarray
            Each row's inputs.
        div_step : numpy.ndarray
            Each row's divergence step (−1: alive); rows that diverge are marked, marked rows
            left alone.
        columns : numpy.ndarray
            The state columns to keep (may be empty).
        x : numpy.ndarray
            Where the kept columns go, row by step.
        dx : numpy.ndarray
            Where their derivatives (RK4's first stage) go.
        """
