"""Freeplay analysis (MODEL.md §5): static equilibria, describing functions, Fig. 2 curves.

The restoring moment itself is the kernel's :func:`~blade_rig_sim.kernel.restoring_moment`;
this module only analyses it.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from blade_rig_sim import kernel
from blade_rig_sim.params import Model

FloatArray = npt.NDArray[np.float64]
_QUADRATURE_POINTS = 2048


def aero_stiffness(model: Model, airspeed_mps: float) -> float:
    """Q(U) = −ȳ_ac γ c̄ U²/(2R²) [1/s²], the quasi-steady aerodynamic pitch stiffness (17)."""
    s = model.structure
    return -s.y_ac_bar * s.lock_number * s.c_bar * airspeed_mps**2 / (2.0 * s.radius_m**2)


def restoring_moment(model: Model, phi: npt.ArrayLike) -> FloatArray:
    """M_s(φ)/I_β of the model's structure (freeplay for cases A, C; linear for B)."""
    p = kernel.pack(model, phi_max_rad=math.inf, beta_max_rad=math.inf)
    arr = np.asarray(phi, dtype=np.float64)
    return kernel.restoring_moment_curve(np.ascontiguousarray(arr.ravel()), p).reshape(arr.shape)


def net_static_moment(
    model: Model, phi: npt.ArrayLike, airspeed_mps: float, theta0_rad: float
) -> FloatArray:
    """Fig. 2: M_net(φ) = M_s(φ) − Q(U)(θ0 + φ); its zeros are the static equilibria."""
    phi = np.asarray(phi, dtype=np.float64)
    return restoring_moment(model, phi) - aero_stiffness(model, airspeed_mps) * (theta0_rad + phi)


def static_equilibria(model: Model, airspeed_mps: float, theta0_rad: float) -> list[float]:
    """The static equilibria φ_p+, φ_p−, φ_0 that exist (eqs. 16, 17; §5.2), ascending.

    Uses the quasi-steady stiffness Q; the flap equation decouples statically.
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
    """δ(μ) = K_φeq/K_φ of symmetric freeplay at amplitude μ = A/φ_a (§5.3, eq. 18)."""
    m = np.asarray(mu, dtype=np.float64)
    inv = 1.0 / np.maximum(m, 1.0)
    delta = 1.0 - (2.0 / np.pi) * (np.arcsin(inv) + inv * np.sqrt(1.0 - inv * inv))
    return np.where(m <= 1.0, 0.0, delta)


def biased_describing_function(
    model: Model, phi0: float, amplitude: float
) -> tuple[float, float]:
    """(N0, N1) of φ = φ0 + A sin ψ by quadrature (§5.3): the mean moment and the equivalent
    stiffness, both over I_β."""
    psi = np.linspace(0.0, 2.0 * np.pi, _QUADRATURE_POINTS, endpoint=False)
    m = restoring_moment(model, phi0 + amplitude * np.sin(psi))
    n0 = float(m.mean())
    n1 = float(2.0 * np.mean(m * np.sin(psi)) / amplitude) if amplitude > 0 else 0.0
    return n0, n1
