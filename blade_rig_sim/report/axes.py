"""The parameters a bifurcation diagram runs along, as data (light: the command line reads it).

Each :class:`Axis` names the sweep row it sets, its unit and the scale from that unit to the
row's (degrees to radians, hertz to rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from blade_rig_sim.errors import InputError

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

__all__ = ["AXES", "FINE_STEP", "MAX_DURATION_S", "MAX_VALUES", "Axis", "check_span",
           "default_count", "diagram_values"]


#: The default spacing, in the parameter's unit: a window 0.05 wide (m/s, °, Hz) holds two values.
FINE_STEP = 0.025
#: The most values one diagram takes (a 0.025 spacing over 250 units).
MAX_VALUES = 10_001


@dataclass(frozen=True)
class Axis:
    """A parameter a diagram can run along: its sweep row, unit and scale."""

    name: str
    row: str  # the sweep row it sets (an input or an initial-state key of a sweep)
    unit: str
    scale: float  # the row's value per unit of the parameter
    label: str
    initial: bool  # an initial-condition coordinate: continuation would overwrite it


#: Every parameter a diagram can run along, by name.
AXES = {a.name: a for a in (
    Axis("U", "airspeed_mps", "m/s", 1.0, "U [m/s]", False),
    Axis("theta0", "theta0_rad", "deg", math.pi / 180.0, "θ0 [deg]", False),
    Axis("theta_s", "theta_s_rad", "deg", math.pi / 180.0, "θs [deg]", False),
    Axis("freq", "omega_radps", "Hz", 2.0 * math.pi, "forcing frequency [Hz]", False),
    Axis("phi0", "phi", "rad", 1.0, "φ(0) [rad]", True),
    Axis("phid0", "phi_dot", "rad/s", 1.0, "φ'(0) [rad/s]", True),
    Axis("beta0", "beta", "rad", 1.0, "β(0) [rad]", True),
    Axis("betad0", "beta_dot", "rad/s", 1.0, "β'(0) [rad/s]", True),
)}


def default_count(lo: float, hi: float, step: float = FINE_STEP) -> float:
    """How many values from ``lo`` to ``hi`` at most ``step`` apart (default :data:`FINE_STEP`).

    A float, so that a range too wide for any diagram is a large number to refuse, not an
    overflow: :func:`diagram_values` checks it before anything is allocated.

    Parameters
    ----------
    lo : float
        The range's start, in the parameter's unit.
    hi : float
        Its end.
    step : float
        The largest spacing allowed.
    """
    return math.ceil((hi - lo) / step - 1e-9) + 1.0 if math.isfinite(hi - lo) else math.inf


def diagram_values(lo: float, hi: float, n: int | None = None, *,
                   step: float = FINE_STEP) -> npt.NDArray[np.float64]:
    """The values of a diagram from ``lo`` to ``hi``: ``n`` of them, or :func:`default_count`.

    Parameters
    ----------
    lo, hi : float
        The range's ends, finite, ``lo`` below ``hi``, in the parameter's unit.
    n : int, optional
        How many values, 2 to :data:`MAX_VALUES`; default at most ``step`` apart.
    step : float
        The widest spacing when ``n`` is not given.

    Returns
    -------
    numpy.ndarray
        Evenly spaced and rounded to 9 decimals, checked before one is made.

    Raises
    ------
    InputError
        For a range that is not finite and increasing, or a count outside 2 to MAX_VALUES.
    """
    import numpy as np


    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise InputError(f"--from must be below --to, both finite; got {lo}, {hi}")
    count = default_count(lo, hi, step) if n is None else n
    if not 2 <= count <= MAX_VALUES:
        spaced = f" at {step:g} apart" if n is None else ""
        raise InputError(f"a diagram takes 2 to {MAX_VALUES} values; {lo:g} to {hi:g}{spaced} "
                         f"would be {count:.4g}")
    return np.round(np.linspace(lo, hi, int(count)), 9)


#: The longest trajectory a sweep runs [s of sim time] (the paper's runs are 110 s).
MAX_DURATION_S = 1e5


def check_span(duration_s: float, transient_s: float) -> None:
    """Refuse a run length a sweep cannot take, before anything is allocated.

    Parameters
    ----------
    duration_s : float
        Each run's length [s]: above the transient, at most :data:`MAX_DURATION_S`.
    transient_s : float
        The part of each run before its window [s], at least 0.

    Raises
    ------
    InputError
        Naming both values (NaN and infinities fail too).
    """
    if not 0.0 <= transient_s < duration_s <= MAX_DURATION_S:
        raise InputError(f"need 0 <= transient < duration <= {MAX_DURATION_S:g} s, got "
                         f"{transient_s}, {duration_s}")
