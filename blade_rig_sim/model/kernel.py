"""The compiled hot path: the right-hand side q' = f(t, q, u) of MODEL.md §1 and RK4 (D8).

There is exactly one copy of the physics, :func:`eval_rhs`. The single-trajectory stepper, the
batched stepper and the output evaluation all call it, so they agree bit for bit.

Data layout
-----------
``P``  packed model parameters (:func:`pack`, indices ``P_*``), then the strip centres r̄_i and
       widths Δ_i.
``u``  per-trajectory inputs (indices ``U_*``): airspeed U, the swashplate law θ0 + θs sin Ωt
       and an external pitch command held as a quadratic over the step,
       θ_ext(t_n + τ) = p + v τ + a τ²/2, so that θ_con, θ_con', θ_con'' are all defined (§1.4).
``q``  the state of eq. (21): [β', β, φ', φ, (C_lγ, C_lb, C_lb', C_mγ, C_mb, C_mb')_i].
``out`` per-step outputs (indices ``O_*``): α_i, C_l,i, C_m,i, then section totals.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.airfoil import lift_deficit, moment_deficit
from blade_rig_sim.model.params import Model

FloatArray = npt.NDArray[np.float64]

# --- packed parameter vector -------------------------------------------------------------------
(
    P_R, P_B, P_CBAR, P_YAC, P_IY, P_IF, P_WB2, P_KPHI, P_CF, P_PHIA, P_PHIC, P_M0,
    P_A0L, P_A0M, P_SL, P_KVL, P_LAML, P_ALFL, P_SIGL, P_SM, P_KVM, P_LAMM, P_ALFM, P_SIGM,
    P_SQR0, P_R2, P_AST0, P_AST2, P_E2, P_B1, P_B2, P_ONERA, P_IOTA, P_SPRING, P_PHIMAX,
    P_BETAMAX, P_NSTRIP, P_FIXED,
) = range(38)

# --- inputs ------------------------------------------------------------------------------------
U_AIRSPEED, U_THETA0, U_THETA_S, U_OMEGA, U_EXT_P, U_EXT_V, U_EXT_A, N_INPUTS = range(8)
INPUT_LABELS = (
    "airspeed_mps", "theta0_rad", "theta_s_rad", "omega_radps",
    "ext_theta_rad", "ext_theta_dot_radps", "ext_theta_ddot_radps2",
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
    return 3 * n_strips + N_TOTALS


def state_labels(model: Model) -> tuple[str, ...]:
    labels = list(STATE_LABELS_STRUCT)
    if model.aero == "onera":
        for i in range(model.n_strips):
            labels += [f"{name}_{i + 1}" for name in STATE_LABELS_STRIP]
    return tuple(labels)


def output_labels(n_strips: int) -> tuple[str, ...]:
    strips = [f"{name}_{i + 1}" for name in STRIP_OUTPUTS for i in range(n_strips)]
    return (*strips, *TOTAL_LABELS)


def output_index(n_strips: int) -> dict[str, int | slice]:
    """Where each output is in the output vector: a label of :func:`output_labels` gives its
    index, a per-strip name (``alpha``, ``cl``, ``cm``) the slice of its N strip values."""
    index: dict[str, int | slice] = {
        label: i for i, label in enumerate(output_labels(n_strips))}
    for j, name in enumerate(STRIP_OUTPUTS):
        index[name] = slice(j * n_strips, (j + 1) * n_strips)
    return index


def pack(model: Model, *, phi_max_rad: float, beta_max_rad: float) -> FloatArray:
    """The parameter vector the kernel reads, from a validated :class:`Model`."""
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


#: Scratch floats per strip that :func:`eval_rhs` keeps between its two strip loops.
SCRATCH_PER_STRIP = 9


def scratch_size(n_strips: int) -> int:
    return SCRATCH_PER_STRIP * n_strips


@numba.njit(cache=True, error_model="numpy")
def restoring_moment(phi: float, p: FloatArray) -> float:
    """M_s(φ)/I_β: the freeplay dead zone of §5.1 (a linear spring when φ_a = 0)."""
    x = phi - p[P_PHIC]
    phi_a = p[P_PHIA]
    if x > phi_a:
        return float(p[P_KPHI] * (x - phi_a))
    if x < -phi_a:
        return float(p[P_KPHI] * (x + phi_a))
    return float(p[P_M0])


@numba.njit(cache=True, error_model="numpy")
def eval_rhs(
    t: float, tau: float, q: FloatArray, p: FloatArray, u: FloatArray,
    dq: FloatArray, w: FloatArray, out: FloatArray, want_out: bool,
) -> None:
    """q' = f(t, q, u) into ``dq`` (§1.4, §1.5); the per-step outputs into ``out`` on request.

    ``t`` is absolute sim time (for sin Ωt), ``tau`` the time since the step began (for the
    external command polynomial). ``w`` is scratch of :func:`scratch_size` floats.
    """
    n = int(p[P_NSTRIP])
    onera = p[P_ONERA] > 0.5
    big_u = u[U_AIRSPEED]
    omega = u[U_OMEGA]
    theta_s = u[U_THETA_S]
    s_wt = math.sin(omega * t)
    c_wt = math.cos(omega * t)
    # eq. (10) plus the external command
    th_c = u[U_THETA0] + theta_s * s_wt + u[U_EXT_P] + tau * (u[U_EXT_V] + 0.5 * tau * u[U_EXT_A])
    th_c_d = theta_s * omega * c_wt + u[U_EXT_V] + tau * u[U_EXT_A]
    th_c_dd = -theta_s * omega * omega * s_wt + u[U_EXT_A]

    beta_d = q[0]
    beta = q[1]
    phi_d = q[2]
    phi = q[3]
    theta = th_c + phi
    theta_d = th_c_d + phi_d

    radius = p[P_R]
    t_tau = p[P_B] / big_u
    t_tau2 = t_tau * t_tau
    inv_t_tau = big_u / p[P_B]
    cf = p[P_CF]
    cbar = p[P_CBAR]
    yac = p[P_YAC]
    a0l = p[P_A0L]
    a0m = p[P_A0M]
    s_l = p[P_SL]
    kv_l = p[P_KVL]
    s_m = p[P_SM]
    kv_m = p[P_KVM]
    iota = p[P_IOTA]
    iy = p[P_IY]
    if_ = p[P_IF]
    b1 = p[P_B1]
    b2 = p[P_B2]

    m00 = 1.0
    m01 = -iy
    m10 = -iy
    m11 = if_
    r0 = -p[P_WB2] * beta + iy * iota * th_c_dd
    r1 = (-restoring_moment(phi, p) + p[P_SPRING] * p[P_KPHI] * theta_s * s_wt
          - if_ * iota * th_c_dd)

    for i in range(n):
        rbar = p[P_FIXED + i]
        delta = p[P_FIXED + n + i]
        r_i = radius * rbar
        u_p = theta * big_u - r_i * beta_d                      # (11)
        u_t = big_u + r_i * theta * beta_d                      # (12)
        u2 = u_p * u_p + u_t * u_t
        inv_u2 = 1.0 / u2
        # (13): atan2 for reverse flow only; U_T > 0 in every bounded run, and atan is cheaper
        alpha = math.atan(u_p / u_t) if u_t > 0.0 else math.atan2(u_p, u_t)
        a_i = theta_d * (big_u * u_t - r_i * beta_d * u_p) * inv_u2  # (14): α' = A + B β''
        b_i = -r_i * (u_t + theta * u_p) * inv_u2
        if onera:
            k = 4 + 6 * i
            dcl, dcl_a = lift_deficit(alpha, a0l)
            dcm, dcm_a = moment_deficit(alpha, a0m, b1, b2)
            cl_gb = q[k] + q[k + 1]
            cm_gb = q[k + 3] + q[k + 4]
        else:  # D3: quasi-steady linear aerodynamics
            dcl = dcl_a = dcm = dcm_a = 0.0
            cl_gb = a0l * alpha
            cm_gb = a0m * alpha
        p_l = t_tau * s_l * a_i + t_tau2 * kv_l * th_c_dd + cl_gb   # (5) less the β'', φ'' part
        p_m = t_tau * s_m * a_i + t_tau2 * kv_m * th_c_dd + cm_gb
        w_f = cf * delta * rbar * u2
        w_p = cf * cbar * delta * u2
        m00 -= w_f * t_tau * s_l * b_i
        m01 -= w_f * t_tau2 * kv_l
        m10 -= w_p * t_tau * (s_m - yac * s_l) * b_i
        m11 -= w_p * t_tau2 * (kv_m - yac * kv_l)
        r0 += w_f * p_l
        r1 += w_p * (p_m - yac * p_l)
        j = SCRATCH_PER_STRIP * i
        w[j] = alpha
        w[j + 1] = a_i
        w[j + 2] = b_i
        w[j + 3] = dcl
        w[j + 4] = dcl_a
        w[j + 5] = dcm
        w[j + 6] = dcm_a
        w[j + 7] = p_l
        w[j + 8] = p_m

    det = m00 * m11 - m01 * m10
    beta_dd = (r0 * m11 - m01 * r1) / det
    phi_dd = (m00 * r1 - m10 * r0) / det
    theta_dd = th_c_dd + phi_dd
    dq[0] = beta_dd
    dq[1] = beta_d
    dq[2] = phi_dd
    dq[3] = phi_d

    if onera:
        lam_l = p[P_LAML]
        alf_l = p[P_ALFL]
        sig_l = p[P_SIGL]
        lam_m = p[P_LAMM]
        alf_m = p[P_ALFM]
        sig_m = p[P_SIGM]
        sqr0 = p[P_SQR0]
        r2 = p[P_R2]
        ast0 = p[P_AST0]
        ast2 = p[P_AST2]
        e2 = p[P_E2]
        for i in range(n):
            j = SCRATCH_PER_STRIP * i
            k = 4 + 6 * i
            alpha = w[j]
            alpha_d = w[j + 1] + w[j + 2] * beta_dd
            # (6), circulatory parts
            dq[k] = (-lam_l * q[k] + lam_l * (a0l * alpha + t_tau * sig_l * theta_d)
                     + alf_l * (t_tau * a0l * alpha_d + t_tau2 * sig_l * theta_dd)) * inv_t_tau
            dq[k + 3] = (-lam_m * q[k + 3] + lam_m * (a0m * alpha + t_tau * sig_m * theta_d)
                         + alf_m * (t_tau * a0m * alpha_d + t_tau2 * sig_m * theta_dd)) * inv_t_tau
            # (7), stall parts in Petot form: r = (√r0 + r2 ΔC²)², a = a0 + a2 ΔC², e_P = e2 ΔC²
            for z in range(2):
                dc = w[j + 3 + 2 * z]
                dc_a = w[j + 4 + 2 * z]
                kz = k + 1 + 3 * z
                dc2 = dc * dc
                sr = sqr0 + r2 * dc2
                dq[kz] = q[kz + 1]
                dq[kz + 1] = (-(ast0 + ast2 * dc2) * q[kz + 1]
                              - sr * sr * (q[kz] + dc) * inv_t_tau
                              - e2 * dc2 * dc_a * alpha_d) * inv_t_tau

    if want_out:
        cl_tot = 0.0
        cm_tot = 0.0
        flap = 0.0
        pitch = 0.0
        for i in range(n):
            j = SCRATCH_PER_STRIP * i
            rbar = p[P_FIXED + i]
            delta = p[P_FIXED + n + i]
            b_i = w[j + 2]
            cl = w[j + 7] + t_tau * s_l * b_i * beta_dd + t_tau2 * kv_l * phi_dd
            cm = w[j + 8] + t_tau * s_m * b_i * beta_dd + t_tau2 * kv_m * phi_dd
            r_i = radius * rbar
            u_p = theta * big_u - r_i * beta_d
            u_t = big_u + r_i * theta * beta_d
            u2 = u_p * u_p + u_t * u_t
            out[i] = w[j]
            out[n + i] = cl
            out[2 * n + i] = cm
            cl_tot += delta * cl
            cm_tot += delta * cm
            flap += cf * delta * rbar * u2 * cl
            pitch += cf * cbar * delta * u2 * (cm - yac * cl)
        o = 3 * n
        out[o + O_CL] = cl_tot
        out[o + O_CM] = cm_tot
        out[o + O_FLAP_MOMENT] = flap
        out[o + O_PITCH_MOMENT] = pitch
        out[o + O_THETA_CON] = th_c
        out[o + O_THETA_CON_D] = th_c_d
        out[o + O_THETA_CON_DD] = th_c_dd


@numba.njit(cache=True, error_model="numpy")
def check_state(q: FloatArray, p: FloatArray) -> int:
    """§7.3: DIVERGED when a state is non-finite, |φ| > φ_max or |β| > β_max."""
    for x in q:
        if not math.isfinite(x):
            return DIVERGED
    if abs(q[3]) > p[P_PHIMAX] or abs(q[1]) > p[P_BETAMAX]:
        return DIVERGED
    return OK


@numba.njit(cache=True, error_model="numpy")
def rk4_step(
    t: float, h: float, q: FloatArray, p: FloatArray, u: FloatArray,
    k: FloatArray, w: FloatArray,
) -> int:
    """One classical RK4 step of length ``h`` from time ``t``, in place on ``q``.

    ``k`` is scratch of shape (5, n). Returns :data:`OK` or :data:`DIVERGED` (§7.3).
    """
    n = q.shape[0]
    no_out = k[0, :0]
    k1, k2, k3, k4, y = k[0], k[1], k[2], k[3], k[4]
    half = 0.5 * h
    eval_rhs(t, 0.0, q, p, u, k1, w, no_out, False)
    for j in range(n):
        y[j] = q[j] + half * k1[j]
    eval_rhs(t + half, half, y, p, u, k2, w, no_out, False)
    for j in range(n):
        y[j] = q[j] + half * k2[j]
    eval_rhs(t + half, half, y, p, u, k3, w, no_out, False)
    for j in range(n):
        y[j] = q[j] + h * k3[j]
    eval_rhs(t + h, h, y, p, u, k4, w, no_out, False)
    sixth = h / 6.0
    for j in range(n):
        x = q[j] + sixth * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j])
        if abs(x) < FLUSH_BELOW:  # (NaN passes, to be caught as divergence)
            x = 0.0
        q[j] = x
    return check_state(q, p)


@numba.njit(cache=True, error_model="numpy")
def outputs(
    t: float, q: FloatArray, p: FloatArray, u: FloatArray,
    dq: FloatArray, w: FloatArray, out: FloatArray,
) -> None:
    """The per-step outputs at state ``q`` and time ``t`` (and q' into ``dq``)."""
    eval_rhs(t, 0.0, q, p, u, dq, w, out, True)


@numba.njit(cache=True, error_model="numpy")
def run(
    step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray, u: FloatArray,
    states: FloatArray, derivs: FloatArray, outs: FloatArray,
) -> int:
    """Integrate ``nsteps`` fixed steps with constant inputs, recording every step.

    Row 0 of ``states``, ``derivs`` and ``outs`` is the start; row i is after step i. Returns
    the number of steps taken (fewer than ``nsteps`` if the run diverged; the rows after the
    last are left untouched).
    """
    n = q.shape[0]
    k = np.empty((5, n))
    w = np.empty(SCRATCH_PER_STRIP * int(p[P_NSTRIP]))
    states[0] = q
    outputs(step0 * dt, q, p, u, derivs[0], w, outs[0])
    for i in range(nsteps):
        status = rk4_step((step0 + i) * dt, dt, q, p, u, k, w)
        if status != OK:
            states[i + 1] = q
            return i + 1
        states[i + 1] = q
        outputs((step0 + i + 1) * dt, q, p, u, derivs[i + 1], w, outs[i + 1])
    return nsteps


@numba.njit(cache=True, error_model="numpy")
def advance(
    step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray, u: FloatArray,
    k: FloatArray, w: FloatArray,
) -> int:
    """Advance one trajectory ``nsteps`` steps without recording; returns the steps taken
    (fewer if it diverged, the last one being the diverging step)."""
    for i in range(nsteps):
        if rk4_step((step0 + i) * dt, dt, q, p, u, k, w) != OK:
            return i + 1
    return nsteps


@numba.njit(cache=True, parallel=True, error_model="numpy")
def advance_batch(
    step0: int, dt: float, nsteps: int, q: FloatArray, p: FloatArray, u: FloatArray,
    div_step: npt.NDArray[np.int64], columns: npt.NDArray[np.int64], x: FloatArray,
    dx: FloatArray,
) -> None:
    """Advance every live row of ``q`` (M, n) by ``nsteps`` steps, each with its inputs ``u[m]``.

    A row with ``div_step[m] >= 0`` has diverged and is left alone; a row that diverges now gets
    the step number after which it did. With ``columns`` non-empty, the state columns
    ``columns`` and their time derivatives at the start of step ``step0 + i`` go into
    ``x[m, i]`` and ``dx[m, i]`` (shape (M, ≥ nsteps, len(columns))); the derivative is RK4's
    first stage, so sampling costs no extra evaluation. A row that diverges in step ``i`` has
    ``i`` valid samples.
    """
    m_rows, n = q.shape
    nw = SCRATCH_PER_STRIP * int(p[P_NSTRIP])
    n_cols = columns.size
    for m in numba.prange(m_rows):
        if div_step[m] >= 0:
            continue
        k = np.empty((5, n))
        w = np.empty(nw)
        qm = q[m]
        um = u[m]
        for i in range(nsteps):
            for c in range(n_cols):
                x[m, i, c] = qm[columns[c]]
            status = rk4_step((step0 + i) * dt, dt, qm, p, um, k, w)
            for c in range(n_cols):
                dx[m, i, c] = k[0, columns[c]]
            if status != OK:
                div_step[m] = step0 + i + 1
                break
