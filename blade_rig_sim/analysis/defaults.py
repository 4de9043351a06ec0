"""The analysis defaults of MODEL.md §5.4 and §7.3, in one place.

Every analysis function takes its thresholds and windows from :data:`DEFAULTS` unless told
otherwise; windows are given in seconds or as fractions of a run and turned into samples from
the run's own time step, never assumed to be 1 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["DEFAULTS", "AnalysisDefaults"]


@dataclass(frozen=True, kw_only=True)
class AnalysisDefaults:
    """Thresholds and windows of the amplitude measures and the motion classes."""

    #: Sim time discarded before sections and classification [s] (§7.3).
    transient_s: float = 10.0
    #: Fraction of a run, at its end, over which μ and μ_pp are measured (§5.4).
    window_fraction: float = 0.3
    #: The φ that μ is relative to when a model has no freeplay (φ_a = 0) [rad].
    reference_phi_rad: float = math.radians(1.0)
    #: A run is static when the standard deviation of φ after the transient is below this [rad].
    static_std_rad: float = 1e-6
    #: Section points repeat after m when they agree within this share of their spread (§7.3).
    period_tolerance: float = 1e-3
    #: The largest period m looked for (§7.3).
    max_period: int = 32
    #: A run is classified only with at least this many section points after its transient
    #: (2·max_period + 2: enough to test every period m ≤ max_period twice over); a shorter
    #: one is ``unresolved``, so that a class never depends on how long a bag happens to be.
    min_section_points: int = 66
    #: Grid of the distinct-points count [rad, rad/s].
    distinct_resolution: float = 1e-3
    #: Without λ1: chaotic when more than this share of the section points are distinct.
    chaos_distinct_fraction: float = 0.2
    #: Without λ1, fewer section points cannot tell chaos from a long period: unresolved.
    min_proxy_points: int = 200
    #: Chaotic when not periodic and λ1 exceeds this [1/s] (§7.3).
    lyapunov_threshold_per_s: float = 0.05
    #: Benettin's companion starts this far from the trajectory (full state norm).
    lyapunov_offset: float = 1e-8
    #: Renormalisations that are averaged; 1/F as many more come first to align the offset.
    lyapunov_periods: int = 500
    lyapunov_settle_fraction: int = 5
    #: Renormalisation interval when there is no forcing period [s].
    unforced_renorm_s: float = 0.1
    #: A run oscillates (is "unstable" on a stability map) when its μ_pp exceeds this.
    moving_mu_pp: float = 0.05
    #: A bounded oscillation counts as a limit cycle (in sweeps and searches) above this μ_pp.
    lco_mu_pp: float = 0.5
    #: Bisections that locate a crossing on the Hermite interpolant (to ~1e-15 of a step).
    root_bisections: int = 50

    def lyapunov_renormalisations(self) -> int:
        """All renormalisations of one estimate: the averaged ones and the settling ones."""
        return self.lyapunov_periods + self.lyapunov_periods // self.lyapunov_settle_fraction


#: The analysis' defaults, which every consumer reads.
DEFAULTS = AnalysisDefaults()
