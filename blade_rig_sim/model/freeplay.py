"""Freeplay analysis (MODEL.md §5): static equilibria, describing functions, Fig. 2 curves.

The restoring moment itself is the kernel's :func:`~blade_rig_sim.model.freeplay.restoring_moment`;
this module only analyses it.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.model import kernel
from blade_rig_sim.model.params import Model

__all__ = ["FloatArray", "aero_stiffness", "biased_describing_function", "describing_function",
           "mean_balance", "net_static_moment", "restoring_moment", "static_equilibria"]


FloatArray = npt.NDArray[np.float64]
_QUADRATURE_POINTS = 512
_BISECTIONS = 40


def aero_stiffness(model: Model, airspeed_mps: float) -> float:
    """Q(U) = −ȳ_ac γ c̄ U²/(2R²) [1/s²], the quasi-steady aerodynamic pitch stiffness (17).

    Parameters
    ----------
    model : Model
        The model.
    airspeed_mps : float
        The airspeed U [m/s].
    """
    s = model.structure
    return -s.y_ac_bar * s.lock_number * s.c_bar * airspeed_mps**2 / (2.0 * s.radius_m**2)


@numba.njit(cache=True, error_model="numpy")
def _moment_curve(phi: FloatArray, p: FloatArray) -> FloatArray:
    out = np.empty_like(phi)
    for i in range(phi.size):
        out[i] = kernel.restoring_moment(
            phi[i], p[kernel.P_PHIC], p[kernel.P_PHIA], p[kernel.P_KPHI], p[kernel.P_M0])
    return out


def restoring_moment(model: Model, phi: npt.ArrayLike) -> FloatArray:
    """M_s(φ)/I_β [1/s²] of the model's structure (freeplay for cases A, C; linear for B).

    It is evaluated by the kernel's own :func:`~blade_rig_sim.model.kernel.restoring_moment`.

    Parameters
    ----------
    model : Model
        The model (its structure).
    phi : array_like
        The pitch angles φ [rad].
    """
    p = kernel.pack(model, phi_max_rad=math.inf, beta_max_rad=math.inf)
    arr = np.asarray(phi, dtype=np.float64)
    return _moment_curve(np.ascontiguousarray(arr.ravel()), p).reshape(arr.shape)


def net_static_moment(
    model: Model, phi: npt.ArrayLike, airspeed_mps: float, theta0_rad: float
) -> FloatArray:
    """Fig. 2: M_net(φ) = M_s(φ) − Q(U)(θ0 + φ); its zeros are the static equilibria.

    Parameters
    ----------
    model : Model
        The model.
    phi : array_like
        The pitch angles φ [rad].
    airspeed_mps : float
        The airspeed U [m/s].
    theta0_rad : float
        The collective pitch θ0 [rad].
    """
    phi = np.asarray(phi, dtype=np.float64)
    return restoring_moment(model, phi) - aero_stiffness(model, airspeed_mps) * (theta0_rad + phi)


def static_equilibria(model: Model, airspeed_mps: float, theta0_rad: float) -> list[float]:
    """The static equilibria φ_p+, φ_p−, φ_0 that exist (eqs. 16, 17; §5.2), ascending.

    Uses the quasi-steady stiffness Q; the flap equation decouples statically.

    Parameters
    ----------
    model : Model
        The model.
    airspeed_mps : float
        The airspeed U [m/s].
    theta0_rad : float
        The collective pitch θ0 [rad].
    """
    k = model.structure.K_phi
    q = aero_stiffness(model, airspeed_mps)
    fp = model.freeplay
    phi_a = fp.phi_a_rad if model.has_freeplay else 0.0
    if phi_a == 0.0:
        return [q * theta0_rad / (k - q)] if k != q else []
    c = fp.phi_c_rad
    out = []
    ratio = q / (k - q)
    plus = (theta0_rad + c + phi_a) * ratio + c + phi_a
    minus = (theta0_rad + c - phi_a) * ratio + c - phi_a
    if plus - c > phi_a:
        out.append(plus)
    if minus - c < -phi_a:
        out.append(minus)
    if abs(theta0_rad + c) <= phi_a and fp.preload_moment == 0.0:
        out.append(-theta0_rad)
    return sorted(out)


def describing_function(mu: npt.ArrayLike) -> FloatArray:
    """δ(μ) = K_φeq/K_φ of symmetric freeplay at amplitude μ = A/φ_a (§5.3, eq. 18).

    Parameters
    ----------
    mu : array_like
        The amplitude ratios μ = A/φ_a.
    """
    m = np.asarray(mu, dtype=np.float64)
    inv = 1.0 / np.maximum(m, 1.0)
    delta = 1.0 - (2.0 / np.pi) * (np.arcsin(inv) + inv * np.sqrt(1.0 - inv * inv))
    return np.where(m <= 1.0, 0.0, delta)


def biased_describing_function(
    model: Model, phi0: npt.ArrayLike, amplitude: npt.ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """(N0, N1) of φ = φ0 + A sin ψ by quadrature (§5.3).

    They are the mean moment and the equivalent stiffness, both over I_β [1/s²]. ``phi0`` and
    ``amplitude`` [rad] broadcast; N1 is 0 where A = 0.

    Parameters
    ----------
    model : Model
        The model (its freeplay).
    phi0 : array_like
        The mean φ0 [rad].
    amplitude : array_like
        The amplitude A [rad].
    """
    phi0, amp = np.broadcast_arrays(np.asarray(phi0, np.float64), np.asarray(amplitude, np.float64))
    psi = np.linspace(0.0, 2.0 * np.pi, _QUADRATURE_POINTS, endpoint=False)
    m = restoring_moment(model, phi0[..., None] + amp[..., None] * np.sin(psi))
    n0 = m.mean(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        n1 = np.where(amp > 0, 2.0 * np.mean(m * np.sin(psi), axis=-1) / amp, 0.0)
    return n0, n1


def mean_balance(
    model: Model, theta0_rad: float, amplitude: npt.ArrayLike, airspeed_mps: npt.ArrayLike,
    *, phi_max_rad: float = 1.0,
) -> FloatArray:
    """φ0 with N0(φ0, A) = Q(U)(θ0 + φ0), §6.4 (i): the mean of an oscillation φ0 + A sin ψ.

    The root taken is the one on θ0's side, between −θ0 and ±``phi_max_rad`` (for θ0 = 0, the
    symmetric φ0 = 0); nan where there is none (past divergence, Q ≥ K_φ). Bisection, so that
    ``amplitude`` and ``airspeed_mps`` may be arrays of any (broadcast) shape.

    Parameters
    ----------
    model : Model
        The model.
    theta0_rad : float
        The collective pitch θ0 [rad].
    amplitude : array_like
        The amplitude A [rad].
    airspeed_mps : array_like
        The airspeed U [m/s].
    phi_max_rad : float, optional
        The bound of the search for φ0 [rad].
    """
    amp, u = np.broadcast_arrays(np.asarray(amplitude, np.float64),
                                 np.asarray(airspeed_mps, np.float64))
    sign = 1.0 if theta0_rad >= 0.0 else -1.0
    q = aero_stiffness(model, 1.0) * u**2

    def g(phi0: FloatArray) -> FloatArray:  # rises through the root on θ0's side
        return sign * (biased_describing_function(model, phi0, amp)[0] - q * (theta0_rad + phi0))

    lo = np.full(amp.shape, -theta0_rad)
    hi = np.full(amp.shape, sign * phi_max_rad)
    found = g(hi) > 0.0
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        up = g(mid) > 0.0
        hi = np.where(up, mid, hi)
        lo = np.where(up, lo, mid)
    return np.where(found, 0.5 * (lo + hi), np.nan)
