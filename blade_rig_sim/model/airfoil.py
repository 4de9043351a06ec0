"""Static NACA 0012 curves (eqs. 23, 24, Table 2) and their stall deficits (MODEL.md §3).

The scalar functions are numba-compiled so that the right-hand side kernel calls them inline;
:func:`static_curves` is their vectorised front for analysis and plots. Angles are in radians
here; the paper's polynomials take degrees internally. The curves are odd in α (D5).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.elementary import exp_small
from blade_rig_sim.model.params import PARAMETERS, Airfoil

__all__ = ["A0", "A1", "A2", "A3", "A4", "A5", "B3", "B4", "B5", "B6", "DEG_PER_RAD",
           "LIFT_EXP_RATE_PER_DEG", "LIFT_EXP_SCALE", "LIFT_EXP_START_DEG", "LIFT_POLY_START_DEG",
           "MOMENT_BREAK_DEG", "StaticCurves", "lift_deficit", "moment_deficit", "static_curves",
           "table_airfoil"]


DEG_PER_RAD = 180.0 / math.pi

# Table 2, lift polynomial on 10° <= α < 15.6° in powers of (α − 10°).
A0, A1, A2, A3, A4, A5 = 1.0, 0.1, 0.017872506, -0.01257894, 0.0011938905, 0.85338033e-5
LIFT_POLY_START_DEG = 10.0
LIFT_EXP_START_DEG = 15.6
LIFT_EXP_SCALE = 1.13255
LIFT_EXP_RATE_PER_DEG = 0.01
# Table 2, moment: zero below 13°, cubic on [13°, 16°) (b1, b2 are parameters, D4), then linear.
MOMENT_BREAK_DEG = 13.0
B3, B4, B5, B6 = -0.0807134, -0.0052712, -0.123103, -0.0095512


@numba.njit(cache=True, inline="always", error_model="numpy")
def lift_deficit(alpha: float, a0l: float) -> tuple[float, float]:
    """ΔC_l(α) = a0l·α − C_ls(α) and ∂ΔC_l/∂α [1/rad] (eq. 23, §3.4); odd in α."""
    x = abs(alpha) * DEG_PER_RAD
    if x < LIFT_POLY_START_DEG:
        return 0.0, 0.0
    if x < LIFT_EXP_START_DEG:
        d = x - LIFT_POLY_START_DEG
        c = A0 + d * (A1 + d * (A2 + d * (A3 + d * (A4 + d * A5))))
        dc = A1 + d * (2.0 * A2 + d * (3.0 * A3 + d * (4.0 * A4 + d * 5.0 * A5)))
    else:
        c = LIFT_EXP_SCALE * exp_small(-LIFT_EXP_RATE_PER_DEG * (x - LIFT_EXP_START_DEG))
        dc = -LIFT_EXP_RATE_PER_DEG * c
    deficit = a0l * abs(alpha) - c
    return (deficit if alpha >= 0.0 else -deficit), a0l - dc * DEG_PER_RAD


@numba.njit(cache=True, inline="always", error_model="numpy")
def moment_deficit(alpha: float, a0m: float, b1: float, b2: float) -> tuple[float, float]:
    """ΔC_m(α) = a0m·α − C_ms(α) and ∂ΔC_m/∂α [1/rad] (eq. 24, §3.3, §3.4); odd in α."""
    x = abs(alpha) * DEG_PER_RAD
    if x < MOMENT_BREAK_DEG:
        c = 0.0
        dc = 0.0
    elif x < 16.0:
        d = x - MOMENT_BREAK_DEG
        c = (b1 + b2 * d) * d * d
        dc = 2.0 * b1 * d + 3.0 * b2 * d * d
    elif x < 24.0:
        c = B3 + B4 * (x - 16.0)
        dc = B4
    else:
        c = B5 + B6 * (x - 24.0)
        dc = B6
    deficit = a0m * abs(alpha) - c
    return (deficit if alpha >= 0.0 else -deficit), a0m - dc * DEG_PER_RAD


class StaticCurves(NamedTuple):
    """Static coefficients, deficits and deficit slopes on an α grid [rad]."""

    alpha: npt.NDArray[np.float64]
    cl: npt.NDArray[np.float64]
    cm: npt.NDArray[np.float64]
    dcl: npt.NDArray[np.float64]
    dcl_alpha: npt.NDArray[np.float64]
    dcm: npt.NDArray[np.float64]
    dcm_alpha: npt.NDArray[np.float64]


@numba.njit(cache=True, error_model="numpy")
def _curves(
    alpha: npt.NDArray[np.float64], a0l: float, a0m: float, b1: float, b2: float,
    out: npt.NDArray[np.float64],
) -> None:
    for i in range(alpha.shape[0]):
        dl, dla = lift_deficit(alpha[i], a0l)
        dm, dma = moment_deficit(alpha[i], a0m, b1, b2)
        out[0, i] = a0l * alpha[i] - dl
        out[1, i] = a0m * alpha[i] - dm
        out[2, i] = dl
        out[3, i] = dla
        out[4, i] = dm
        out[5, i] = dma


def table_airfoil() -> Airfoil:
    """Table 2's constants as the parameter table gives them (``airfoil.*`` defaults)."""
    return Airfoil(**{k.removeprefix("airfoil."): float(s.default)
                      for k, s in PARAMETERS.items() if k.startswith("airfoil.")})


def static_curves(alpha_rad: npt.ArrayLike, airfoil: Airfoil | None = None) -> StaticCurves:
    """C_ls, C_ms, ΔC_l, ΔC_l,α, ΔC_m, ΔC_m,α at ``alpha_rad`` [rad] (any shape).

    The curves are ``airfoil``'s (default: Table 2, :func:`table_airfoil`); the slopes are
    per rad.

    Parameters
    ----------
    alpha_rad : array_like
        Angles of attack [rad], any shape.
    airfoil : Airfoil, optional
        The curves' constants (default: Table 2).
    """
    a = airfoil if airfoil is not None else table_airfoil()
    alpha = np.asarray(alpha_rad, dtype=np.float64)
    flat = np.ascontiguousarray(alpha.ravel())
    out = np.empty((6, flat.size))
    _curves(flat, a.a0l, a.a0m, a.b1, a.b2, out)
    rows = [r.reshape(alpha.shape) for r in out]
    return StaticCurves(alpha, *rows)
