"""atan, atan2, sin/cos and exp in plain arithmetic, so that a loop over trajectories vectorises.

The kernel's only transcendental functions are the inflow angle (eq. 13), the swashplate
law's sin Ωt (eq. 10) and the exponential branch of the static lift curve (eq. 23). libm's
versions are opaque calls that stop LLVM's loop vectoriser, and the PyPI llvmlite is not
built with Intel's SVML patch (``numba -s``: "llvmlite Using SVML Patched LLVM: False"), so
there is no vector libm to call. These use only +, −, ×, ÷, floor and comparisons (which
become selects), and every path of the kernel calls them, so the single-trajectory and the
batched steppers agree bit for bit.

Accuracy against libm (``tests/test_kernel_lanes.py``): atan and atan2 within 2 ulp, sin and
cos within 2 ulp of max(``|x|``, 1) over ``|x|`` ≤ 1e5, :func:`exp_small` within 5 ulp on its domain
``|x|`` ≤ 2.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["EXP_SMALL_DOMAIN", "atan", "atan2", "exp_small", "sincos"]


# Cephes atan.c (S. L. Moshier): x + x³ P(x²)/Q(x²) on |x| ≤ tan(π/8) after range reduction.
_P0, _P1, _P2, _P3, _P4 = (
    -8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
    -1.228866684490136173410e2, -6.485021904942025371773e1,
)
_Q0, _Q1, _Q2, _Q3, _Q4 = (
    2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
    4.853903996359136964868e2, 1.945506571482613964425e2,
)
_TAN_3PI_8 = 2.41421356237309504880
_MOREBITS = 6.123233995736765886130e-17  # π/2 − fl(π/2)

# Cephes sin.c: π/2 in three parts whose products with an integer below 2^29 are exact.
_PIO2_1, _PIO2_2, _PIO2_3 = (
    1.57079625129699707031e0, 7.54978941586159635336e-8, 5.39030285815811905290e-15,
)
#: (−1)^k / (2k + 1)! and (−1)^k / (2k)! for k = 8 … 0: Taylor series of sin and cos on
#: |r| ≤ π/4, remainders below 1e-19
#: (arrays, not tuples: numba indexes a tuple through a switch, which stops the vectoriser)
_SIN_COEFFS = np.array([(-1.0) ** k / math.factorial(2 * k + 1) for k in range(8, -1, -1)])
_COS_COEFFS = np.array([(-1.0) ** k / math.factorial(2 * k) for k in range(9, -1, -1)])

#: ``|x|`` for which :func:`exp_small` is accurate: the lift curve's argument stays within
#: −0.01 (180 − 15.6) ≥ −1.65 and, where it is evaluated but not used, ≤ 0.156.
EXP_SMALL_DOMAIN = 2.0
#: 1/k! for k = 18 … 0: the Taylor series of e^y on |y| ≤ 1 to a remainder below 1e-17 e^−1
_EXP_COEFFS = np.array([1.0 / math.factorial(k) for k in range(18, -1, -1)])


@numba.njit(cache=True, inline="always", error_model="numpy")
def atan(x: float) -> float:
    """Arctan x [rad], odd, within 2 ulp of libm."""
    a = abs(x)
    big = a > _TAN_3PI_8
    mid = a > 0.66
    # the reduced argument: −1/a above tan(3π/8), (a − 1)/(a + 1) above 0.66, else a
    num = -1.0 if big else (a - 1.0 if mid else a)
    den = a if big else (a + 1.0 if mid else 1.0)
    r = num / den
    base = math.pi / 2 if big else (math.pi / 4 if mid else 0.0)
    extra = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = r * r
    p = (((_P0 * z + _P1) * z + _P2) * z + _P3) * z + _P4
    q = ((((z + _Q0) * z + _Q1) * z + _Q2) * z + _Q3) * z + _Q4
    y = base + ((r * (z * p / q) + r) + extra)
    return y if x >= 0.0 else -y


@numba.njit(cache=True, inline="always", error_model="numpy")
def atan2(y: float, x: float) -> float:
    """The angle of (x, y) in (−π, π], as libm's atan2 for finite non-zero arguments."""
    a = atan(y / x)
    if x < 0.0:
        a = a + math.pi if y >= 0.0 else a - math.pi
    return a


@numba.njit(cache=True, inline="always", error_model="numpy")
def exp_small(x: float) -> float:
    """e^x for ``|x|`` ≤ :data:`EXP_SMALL_DOMAIN`: (e^(x/2))², the inner by its Taylor series."""
    y = 0.5 * x
    s = 0.0
    for i in range(_EXP_COEFFS.size):
        s = s * y + _EXP_COEFFS[i]
    return s * s


@numba.njit(cache=True, inline="always", error_model="numpy")
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x), by range reduction and two short polynomials.

    x reduced by the nearest multiple k of π/2 (Cody–Waite), the quadrant k mod 4 picking among ±sin
    r, ±cos r.
    """
    k = math.floor(x * (2.0 / math.pi) + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = 0.0
    for i in range(_SIN_COEFFS.size):
        s = s * z + _SIN_COEFFS[i]
    s = s * r
    c = 0.0
    for i in range(_COS_COEFFS.size):
        c = c * z + _COS_COEFFS[i]
    quadrant = k - 4.0 * math.floor(0.25 * k)
    if quadrant == 0.0:
        return s, c
    if quadrant == 1.0:
        return c, -s
    if quadrant == 2.0:
        return -s, -c
    return -c, s
