"""Linearised flutter analysis of case A (MODEL.md §6): eigenvalues, U_F, U_D, eq. (20), DF μ.

The quasi-steady 2-DOF system M x'' + C x' + K x = 0, x = (β, φ), is linearised about
β = φ = 0 with the pitch spring replaced by an equivalent stiffness K_eq (a describing function
for freeplay, §5.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from blade_rig_sim.model.freeplay import (
    aero_stiffness,
    biased_describing_function,
    describing_function,
    mean_balance,
)
from blade_rig_sim.model.params import Model

__all__ = ["SCAN_MAX_MPS", "SCAN_STEP_MPS", "BiasedBalance", "DescribingFunctionCurve",
           "FloatArray", "LinearSystem", "biased_balance", "describing_function_curve",
           "divergence_speed", "eq20_coefficients", "eq20_flutter_speed", "flutter_speed",
           "lco_amplitude", "linear_system", "natural_frequencies_hz", "strip_sums"]


FloatArray = npt.NDArray[np.float64]

#: Airspeed scan for flutter onset (§6.1: 0.05 m/s steps, then bisection).
SCAN_STEP_MPS = 0.05
SCAN_MAX_MPS = 100.0
_SCAN_CHUNK = 100  # speeds whose eigenvalues one LAPACK call takes (the scan stops early)
_REFINE, _REFINE_ROUNDS = 32, 8  # 32⁸ = 2⁴⁰: the bracket to 0.05 m/s / 2⁴⁰ ≈ 5e-14 m/s
_OSCILLATORY = 1e-6  # |Im λ| above which an eigenvalue is oscillatory [1/s]


@dataclass(frozen=True, kw_only=True)
class LinearSystem:
    """M, C, K of the linearised quasi-steady system (§6.1), M x'' + C x' + K x = 0.

    They are 2 × 2 at one airspeed; over an array of airspeeds C and K are stacked
    (..., 2, 2) and M, which does not depend on the airspeed, stays 2 × 2.
    """

    M: FloatArray
    C: FloatArray
    K: FloatArray

    def state_matrix(self) -> FloatArray:
        """A = [[0, I], [−M⁻¹K, −M⁻¹C]] for the state (β, φ, β', φ') (4 × 4, or stacked)."""
        minv = np.linalg.inv(self.M)
        lower = np.concatenate([-minv @ self.K, -minv @ self.C], axis=-1)
        top = np.broadcast_to(np.hstack([np.zeros((2, 2)), np.eye(2)]), lower.shape)
        return np.concatenate([top, lower], axis=-2)

    def eigenvalues(self) -> npt.NDArray[np.complex128]:
        """The four eigenvalues λ [1/s] of the state matrix (stacked like C and K)."""
        return np.linalg.eigvals(self.state_matrix()).astype(np.complex128)


def _matrix(a11: object, a12: object, a21: object, a22: object) -> FloatArray:
    """[[a11, a12], [a21, a22]] from scalars or same-shaped arrays: (..., 2, 2)."""
    entries = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in (a11, a12, a21, a22)))
    return np.stack(entries, axis=-1).reshape(*entries[0].shape, 2, 2)


def strip_sums(model: Model, *, exact: bool = False) -> tuple[float, float, float]:
    """S0 = ΣΔ_i, S1 = ΣΔ_i r̄_i, S2 = ΣΔ_i r̄_i² (§1.1), or the exact integrals 1, 1/2, 1/3.

    Parameters
    ----------
    model : Model
        The model (its strips).
    exact : bool, optional
        The exact integrals instead.
    """
    if exact:
        return 1.0, 0.5, 1.0 / 3.0
    n = model.n_strips
    rbar = (np.arange(n) + 0.5) / n
    return 1.0, float(np.sum(rbar) / n), float(np.sum(rbar**2) / n)


def linear_system(
    model: Model, airspeed_mps: float | FloatArray, k_eq: float, *,
    appendix_literal: bool = False, exact_integrals: bool = False,
) -> LinearSystem:
    """Build the §6.1 matrices at one airspeed, or stacked over an array of airspeeds.

    ``appendix_literal`` uses exact integrals and drops the −ȳ_ac s_l term of M21, as the
    paper's appendix does (only for reproducing eq. 20).

    Parameters
    ----------
    model : Model
        The model.
    airspeed_mps : float or numpy.ndarray
        The airspeed [m/s], or an array of them.
    k_eq : float
        The equivalent pitch stiffness [1/s²].
    appendix_literal : bool, optional
        The appendix's matrices as printed (D7), not the corrected ones.
    exact_integrals : bool, optional
        The span integrals exactly, not as strip sums.
    """
    s, o, a = model.structure, model.onera, model.airfoil
    s0, s1, s2 = strip_sums(model, exact=exact_integrals or appendix_literal)
    cf = s.lock_number / (2.0 * a.a0l * s.radius_m**2)
    b, r, cbar, yac = s.semi_chord_m, s.radius_m, s.c_bar, s.y_ac_bar
    u = np.asarray(airspeed_mps, np.float64)
    sm_eff = o.s_m if appendix_literal else o.s_m - yac * o.s_l
    m = _matrix(
        1.0 + cf * o.s_l * b * r * s2, -s.Iy_bar - cf * b * b * o.kv_l * s1,
        -s.Iy_bar + cf * cbar * b * r * s1 * sm_eff,
        s.If_bar - cf * cbar * b * b * (o.kv_m - yac * o.kv_l) * s0,
    )
    c = _matrix(
        cf * a.a0l * r * s2 * u, -cf * b * o.s_l * s1 * u,
        -cf * cbar * yac * a.a0l * r * s1 * u, -cf * cbar * b * (o.s_m - yac * o.s_l) * s0 * u,
    )
    k = _matrix(s.omega_beta**2, -cf * a.a0l * s1 * u * u,
                0.0, k_eq + cf * cbar * yac * a.a0l * s0 * u * u)
    return LinearSystem(M=m, C=c, K=k)


def natural_frequencies_hz(
    model: Model, airspeed_mps: float, k_eq: float | None = None
) -> FloatArray:
    """The damped natural frequencies ``|Im λ|``/2π [Hz], ascending, of the linear system.

    Parameters
    ----------
    model : Model
        The model.
    airspeed_mps : float
        The airspeed [m/s].
    k_eq : float or None, optional
        The equivalent pitch stiffness [1/s²]; None: the linear spring's.
    """
    k = model.structure.K_phi if k_eq is None else k_eq
    lam = linear_system(model, airspeed_mps, k).eigenvalues()
    return np.sort(np.abs(lam.imag[lam.imag > 0])) / (2 * math.pi)


def _unstable(model: Model, u: float | FloatArray, k_eq: float,
              **kw: bool) -> npt.NDArray[np.bool_]:
    """Whether an oscillatory mode has Re λ ≥ 0, at each airspeed of ``u``."""
    lam = linear_system(model, u, k_eq, **kw).eigenvalues()
    unstable: npt.NDArray[np.bool_] = np.any(
        (np.abs(lam.imag) > _OSCILLATORY) & (lam.real >= 0.0), axis=-1)
    return unstable


def flutter_speed(
    model: Model, k_eq: float | None = None, *, u_max: float = SCAN_MAX_MPS, **kw: bool
) -> float:
    """U_F(K_eq): the first airspeed at which an oscillatory mode loses stability (§6.1).

    A scan in 0.05 m/s steps, then bisection.

    Parameters
    ----------
    model : Model
        The blade (its structure, airfoil and ONERA constants).
    k_eq : float, optional
        The pitch stiffness K_eq over I_β [1/s²]; default the spring's K_φ.
    u_max : float
        The highest airspeed scanned [m/s].
    **kw : bool
        ``exact_integrals``, ``appendix_literal``: the variants of :func:`linear_system`.

    Returns
    -------
    float
        U_F [m/s]; inf when there is none below ``u_max``.

    Examples
    --------
    >>> from blade_rig_sim.model.presets import preset
    >>> model = preset("A").model
    >>> round(flutter_speed(model), 2), round(flutter_speed(model, appendix_literal=True), 2)
    (24.72, 24.52)
    """
    k = model.structure.K_phi if k_eq is None else k_eq
    grid = np.arange(SCAN_STEP_MPS, u_max + SCAN_STEP_MPS, SCAN_STEP_MPS)
    for start in range(0, grid.size, _SCAN_CHUNK):  # the scan, a chunk of speeds at a time
        unstable = _unstable(model, grid[start:start + _SCAN_CHUNK], k, **kw)
        if not unstable.any():
            continue
        i = start + int(np.argmax(unstable))
        if i == 0:
            return float(grid[0])
        lo, hi = float(grid[i - 1]), float(grid[i])
        for _ in range(_REFINE_ROUNDS):  # the bracket cut into _REFINE parts per round
            edges = np.linspace(lo, hi, _REFINE + 1)
            flags = np.append(_unstable(model, edges[1:-1], k, **kw), True)
            j = int(np.argmax(flags))
            lo, hi = float(edges[j]), float(edges[j + 1])
        return hi
    return math.inf


def divergence_speed(model: Model, k_eq: float | None = None) -> float:
    """U_D(K_eq) = √(K_eq/Q(1)): where the static pitch stiffness K_eq − Q(U) vanishes (§6.1).

    Parameters
    ----------
    model : Model
        The model.
    k_eq : float or None, optional
        The equivalent pitch stiffness [1/s²]; None: the linear spring's.
    """
    k = model.structure.K_phi if k_eq is None else k_eq
    return math.sqrt(k / aero_stiffness(model, 1.0))


def eq20_coefficients(model: Model) -> tuple[float, float, float, float, float, float]:
    """f1…f6 of the reconstructed eq. (20) (§6.2, D7), from the appendix-literal matrices.

    Parameters
    ----------
    model : Model
        The model.
    """
    sysm = linear_system(model, 1.0, 0.0, appendix_literal=True)
    (a11, a12), (a21, a22) = sysm.M
    (b11, b12), (b21, b22) = sysm.C  # C/U at U = 1
    c11 = sysm.K[0, 0]
    c12 = sysm.K[0, 1]  # K12/U² at U = 1
    c22 = sysm.K[1, 1]  # K22 = K_eq + c22 U² with K_eq = 0, U = 1
    d0 = a11 * b22 + b11 * a22 - a12 * b21 - a21 * b12
    d1 = (b11 * c22 - b21 * c12) / d0
    d2 = b22 * c11 / d0
    d3 = b11 / d0
    d4 = a11 * a22 - a12 * a21
    d5 = a11 * c22 + b11 * b22 - a21 * c12 - b21 * b12
    f1 = d1 * d1 * d4 - d1 * d5
    f2 = 2 * d1 * d3 * d4 - a11 * d1 - d3 * d5
    f3 = 2 * d1 * d2 * d4 + c11 * c22 - a22 * c11 * d1 - d2 * d5
    f4 = d3 * d3 * d4 - a11 * d3
    f5 = 2 * d2 * d3 * d4 + c11 - a22 * c11 * d3 - a11 * d2
    f6 = d2 * d2 * d4 - a22 * c11 * d2
    return f1, f2, f3, f4, f5, f6


def eq20_flutter_speed(model: Model, k_eq: float | None = None) -> float:
    """Solve eq. (20) for its smallest positive root U [m/s] at K_eq [1/s²].

    The root is a candidate: cross-check it with :func:`flutter_speed`, since H3 = 0 is
    necessary, not sufficient.

    Parameters
    ----------
    model : Model
        The model.
    k_eq : float or None, optional
        The equivalent pitch stiffness [1/s²]; None: the linear spring's.
    """
    k = model.structure.K_phi if k_eq is None else k_eq
    f1, f2, f3, f4, f5, f6 = eq20_coefficients(model)
    roots = np.roots([f1, f2 * k + f3, f4 * k * k + f5 * k + f6])
    u2 = sorted(r.real for r in roots if abs(r.imag) < 1e-9 * max(1.0, abs(r)) and r.real > 0)
    return math.sqrt(u2[0]) if u2 else math.inf


@dataclass(frozen=True, kw_only=True)
class DescribingFunctionCurve:
    """Fig. 3: U_F(μ) and U_D(μ) by describing function, θ0 = 0."""

    mu: FloatArray
    flutter_mps: FloatArray
    divergence_mps: FloatArray

    @property
    def fold(self) -> tuple[float, float]:
        """(μ, U_F) at the minimum of U_F(μ): point "o", the DF estimate of the fold."""
        i = int(np.argmin(self.flutter_mps))
        return float(self.mu[i]), float(self.flutter_mps[i])

    def stable_lco(self, airspeed_mps: npt.ArrayLike) -> FloatArray:
        """μ of the stable LCO (the branch beyond the fold, dU_F/dμ > 0) at each airspeed.

        Interpolated on the curve's μ grid; nan outside the branch.

        Parameters
        ----------
        airspeed_mps : array_like
            The airspeeds [m/s].
        """
        i = int(np.argmin(self.flutter_mps))
        u, mu = self.flutter_mps[i:], self.mu[i:]
        return np.interp(np.asarray(airspeed_mps, np.float64), u, mu, left=np.nan, right=np.nan)


def describing_function_curve(model: Model, mu: npt.ArrayLike) -> DescribingFunctionCurve:
    """Fig. 3's curves: U_F and U_D [m/s] at each amplitude ratio μ, K_eq = δ(μ) K_φ (§6.3).

    Parameters
    ----------
    model : Model
        The model.
    mu : array_like
        The amplitude ratios μ = A/φ_a.
    """
    mu = np.asarray(mu, dtype=np.float64)
    k = describing_function(mu) * model.structure.K_phi
    return DescribingFunctionCurve(
        mu=mu,
        flutter_mps=np.array([flutter_speed(model, float(ki)) for ki in k]),
        divergence_mps=np.array([divergence_speed(model, float(ki)) for ki in k]),
    )


def lco_amplitude(model: Model, airspeed_mps: float, *, mu_max: float = 50.0) -> float:
    """μ of the stable LCO predicted by describing function at U (branch dU_F/dμ > 0, §6.3).

    Parameters
    ----------
    model : Model
        The blade, with freeplay.
    airspeed_mps : float
        U [m/s].
    mu_max : float
        The largest amplitude ratio searched.

    Returns
    -------
    float
        μ = max ``|φ|`` / φ_a; nan when U is below the DF fold (no LCO) or above the branch's range.

    Examples
    --------
    >>> from blade_rig_sim.model.presets import preset
    >>> round(lco_amplitude(preset("A").model, 10.0), 2)  # the paper's 1.979
    1.98
    """
    k_phi = model.structure.K_phi

    def uf(mu: float) -> float:
        return flutter_speed(model, float(describing_function(mu)) * k_phi) - airspeed_mps

    grid = np.geomspace(1.02, mu_max, 60)
    values = np.array([uf(m) for m in grid])
    fold = int(np.argmin(values))
    for i in range(fold, grid.size - 1):
        if values[i] <= 0.0 < values[i + 1]:
            return float(brentq(uf, grid[i], grid[i + 1], xtol=1e-6))
    return math.nan


@dataclass(frozen=True, kw_only=True)
class BiasedBalance:
    """Fig. 5: harmonic balance with bias θ0 (§6.4).

    Each solution is an oscillation φ0 + A sin ψ whose mean balances (N0 = Q(θ0 + φ0)) and
    whose equivalent stiffness N1 puts the flutter boundary exactly at U: U_F(N1) = U.
    μ = (``|φ0|`` + A)/φ_a.
    """

    theta0_rad: float
    airspeed_mps: FloatArray
    amplitude_rad: FloatArray
    phi0_rad: FloatArray
    mu: FloatArray


def biased_balance(
    model: Model, theta0_rad: float, amplitudes_rad: npt.ArrayLike, speeds_mps: npt.ArrayLike,
    *, stiffness_points: int = 121,
) -> BiasedBalance:
    """Solve §6.4 (i) and (ii) for every amplitude.

    The solutions are the airspeeds at which U_F(N1) − U changes sign on ``speeds_mps``,
    refined linearly between grid points.

    U_F(K_eq) depends on K_eq alone, so it is tabulated once on ``stiffness_points`` values
    of K_eq ∈ [0, K_φ], denser at small K_eq where it varies fastest, and interpolated.
    (With bias there is no divergence boundary to balance: the mean deflection φ0 grows
    without bound as U → U_D of the linear spring.)

    Parameters
    ----------
    model : Model
        The model.
    theta0_rad : float
        The collective pitch θ0 [rad].
    amplitudes_rad : array_like
        The oscillation amplitudes A [rad].
    speeds_mps : array_like
        The airspeed grid the balance is searched on [m/s].
    stiffness_points : int, optional
        How many values of K_eq U_F is tabulated on.
    """
    amps = np.asarray(amplitudes_rad, np.float64)
    speeds = np.asarray(speeds_mps, np.float64)
    k_table = model.structure.K_phi * np.linspace(0.0, 1.0, stiffness_points) ** 2
    uf_table = np.array([min(flutter_speed(model, float(k)), SCAN_MAX_MPS) for k in k_table])
    aa, uu = np.meshgrid(amps, speeds, indexing="ij")
    phi0 = mean_balance(model, theta0_rad, aa, uu)
    _, n1 = biased_describing_function(model, np.nan_to_num(phi0), aa)
    h = np.where(np.isfinite(phi0), np.interp(n1, k_table, uf_table) - uu, np.nan)
    i, j = np.nonzero(np.sign(h[:, :-1]) * np.sign(h[:, 1:]) < 0)
    s = h[i, j] / (h[i, j] - h[i, j + 1])
    p0 = phi0[i, j] + s * (phi0[i, j + 1] - phi0[i, j])
    u = speeds[j] + s * (speeds[j + 1] - speeds[j])
    return BiasedBalance(theta0_rad=theta0_rad, airspeed_mps=u, amplitude_rad=amps[i], phi0_rad=p0,
                         mu=(np.abs(p0) + amps[i]) / model.freeplay.phi_a_rad)
