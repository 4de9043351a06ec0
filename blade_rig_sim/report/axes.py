"""The parameters a bifurcation diagram runs along, as data (light: the command line reads it).

Each :class:`Axis` names the sweep row it sets, its unit and the scale from that unit to the
row's (degrees to radians, hertz to rad/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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


def default_count(lo: float, hi: float, step: float = FINE_STEP) -> int:
    """Values from ``lo`` to ``hi`` at most ``step`` apart (default :data:`FINE_STEP`)."""
    return math.ceil((hi - lo) / step - 1e-9) + 1


