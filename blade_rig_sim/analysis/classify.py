"""The one motion classifier of MODEL.md §7.3, for recorded runs, sweeps and the report alike.

Classes: ``divergent``; ``static`` (the standard deviation of φ after the transient is below
``static_std_rad``); ``periodic-m`` (forced: the external-clock section repeats after m points;
autonomous: the φ-maxima section collapses to m ≤ ``max_period`` clusters); otherwise
``chaotic`` when λ1 > ``lyapunov_threshold_per_s`` and ``quasi-periodic`` when not; without λ1,
the distinct-points proxy (``chaotic`` when more than ``chaos_distinct_fraction`` of the points
are distinct), ``unresolved`` when there are fewer than ``min_proxy_points`` points to judge.
A run with fewer than ``min_section_points`` section points after its transient is
``unresolved`` whatever it looks like: its class would depend on its length.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.sections import distinct_points, period_order

__all__ = ["Classification", "Clock", "Evidence", "FloatArray", "classify_motion"]


FloatArray = npt.NDArray[np.float64]
Clock = Literal["external", "maxima", "none"]
_CLOCK_TEXT = {"external": "external", "maxima": "internal (φ' = 0 maxima)", "none": "none"}


@dataclass(frozen=True, kw_only=True)
class Evidence:
    """What a class was decided on."""

    phi_std_rad: float | None = None
    clock: str | None = None
    section_points: int | None = None
    distinct_points: int | None = None
    lyapunov_per_s: float | None = None
    basis: str | None = None  # what decided between chaotic and quasi-periodic
    note: str | None = None

    def as_dict(self) -> dict[str, object]:
        """The evidence that was gathered, as JSON takes it (what was not is left out)."""
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass(frozen=True)
class Classification:
    """A run's §7.3 class (``motion``) and the evidence it was decided on."""

    motion: str
    evidence: Evidence


def classify_motion(
    *, diverged: bool, phi_std_rad: float, clock: Clock, section_phi: FloatArray,
    section_phi_dot: FloatArray, lyapunov: Callable[[], float] | None = None,
    note: str | None = None,
) -> Classification:
    """The class of one run from its evidence (MODEL.md §7.3).

    ``lyapunov`` is called only when periodicity does not decide (it may re-simulate), and
    may return nan when λ1 cannot be had.

    Parameters
    ----------
    diverged : bool
        Whether the run diverged.
    phi_std_rad : float
        The standard deviation of φ over the steady window [rad]: static below a threshold.
    clock : str
        The section's clock: ``external`` (sin Ωt = 0) or ``maxima`` (the maxima of φ).
    section_phi : numpy.ndarray
        φ at the section's points [rad].
    section_phi_dot : numpy.ndarray
        φ' at them [rad/s].
    lyapunov : callable, optional
        λ1 [1/s] when periodicity does not decide.
    note : str, optional
        Why λ1 was not computed, said in the evidence.
    """
    if diverged:
        return Classification("divergent", Evidence())
    ev = Evidence(phi_std_rad=None if math.isnan(phi_std_rad) else float(phi_std_rad),
                  note=note)
    if phi_std_rad < DEFAULTS.static_std_rad:
        return Classification("static", ev)
    n = int(section_phi.size)
    distinct = distinct_points(section_phi, section_phi_dot)
    ev = replace(ev, clock=_CLOCK_TEXT[clock], section_points=n, distinct_points=distinct)
    if n < DEFAULTS.min_section_points:
        return Classification("unresolved", replace(
            ev, basis=f"too short: {n} section points after the transient, "
                      f"{DEFAULTS.min_section_points} needed"))
    if clock == "external":
        m = period_order(section_phi)
    else:  # autonomous: the section collapses to at most max_period clusters (§7.3)
        m = distinct if 0 < distinct <= DEFAULTS.max_period else None
    if m is not None:
        return Classification(f"periodic-{m}", ev)
    lam = lyapunov() if lyapunov is not None else math.nan
    if not math.isnan(lam):
        motion = "chaotic" if lam > DEFAULTS.lyapunov_threshold_per_s else "quasi-periodic"
        return Classification(motion, replace(ev, lyapunov_per_s=lam,
                                              basis="largest Lyapunov exponent"))
    ev = replace(ev, basis="distinct section points (no λ1)")
    if n < DEFAULTS.min_proxy_points:
        return Classification("unresolved", ev)
    diffuse = distinct > DEFAULTS.chaos_distinct_fraction * n
    return Classification("chaotic" if diffuse else "quasi-periodic", ev)
