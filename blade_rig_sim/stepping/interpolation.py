"""Between two steps: the cubic Hermite interpolant of a sampled state and its derivative.

The Poincaré sections of a recorded or a stepped run (:mod:`blade_rig_sim.analysis.sections`)
and the rig's own as it runs (:mod:`blade_rig_sim.rig.pictures`) locate their points on it.
"""

from __future__ import annotations

import numba

__all__ = ["hermite"]


# numba's decorators carry no type hints
@numba.vectorize(["float64(float64, float64, float64, float64, float64, float64)"],  # type: ignore[untyped-decorator, no-untyped-call]
                 cache=True)
def hermite(x0: float, d0: float, x1: float, d1: float, s: float, h: float) -> float:
    """The cubic Hermite interpolant of (x0, x0') and (x1, x1') a step ``h`` [s] apart.

    It is evaluated at the fraction ``s`` of the step (a ufunc: arrays in numpy code, scalars
    in compiled code).
    """
    s2 = s * s
    s3 = s2 * s
    return ((2 * s3 - 3 * s2 + 1) * x0 + (s3 - 2 * s2 + s) * h * d0
            + (-2 * s3 + 3 * s2) * x1 + (s3 - s2) * h * d1)
