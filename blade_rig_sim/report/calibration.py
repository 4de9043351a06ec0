"""Calibration of the ONERA moment constants against claims C1 and C2 (MODEL.md §9.3).

The paper's case-C amplitudes at U = 12 m/s (C1: μ = 1.231 from φ(0) = 0.035 rad, 1.596 from
0.05) depend on ONERA constants it does not give. :func:`calibrate` integrates case C for every
combination of σ_m, α_m and e2 on a grid, measures the C1 amplitudes and the LCO-onset speed
(C2: above case A's), and ranks the variants by their distance to C1 among those that keep C2.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.arithmetic import SWEEP_ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import ParamValue, SimConfig
from blade_rig_sim.model.presets import UNFORCED, preset
from blade_rig_sim.report.sweeps import SweepJob, SweepResult, run

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["C1_AIRSPEED_MPS", "C1_POINTS", "DURATION_S", "KEYS", "ONSET_PHI0_RAD", "TRANSIENT_S",
           "Calibration", "FloatArray", "Variant", "calibrate", "grid", "onset"]


FloatArray = npt.NDArray[np.float64]

#: C1: (φ(0) [rad], the paper's μ) at U = 12 m/s, θ0 = 0.
C1_POINTS = ((0.035, 1.231), (0.05, 1.596))
C1_AIRSPEED_MPS = 12.0
#: The disturbance from which the LCO onset (C2) is found, and the run it is judged on.
ONSET_PHI0_RAD = 0.01
DURATION_S = 40.0
TRANSIENT_S = 30.0
#: The constants a variant sets, in the order of :class:`Variant`'s fields.
KEYS = ("onera.sigma_m", "onera.alpha_m", "onera.e2")


@dataclass(frozen=True)
class Variant:
    """One (σ_m, α_m, e2) of the ONERA calibration and what case C does with it."""

    sigma_m: float
    alpha_m: float
    e2: float
    mu_c1: tuple[float, ...]  # μ from each C1 initial condition
    lco_c1: bool  # every C1 run ends in an LCO, as the paper's do
    onset_mps: float  # lowest grid speed with an LCO from φ(0) = ONSET_PHI0_RAD

    def c1_error(self) -> float:
        """RMS of ln(μ/μ_paper) over the C1 points: 0 is a match, a static result ≈ 0.3."""
        logs = [math.log(m / ref) if math.isfinite(m) else math.inf
                for m, (_, ref) in zip(self.mu_c1, C1_POINTS, strict=True)]
        return math.sqrt(sum(x * x for x in logs) / len(logs))

    def keeps_c2(self, onset_a_mps: float) -> bool:
        """Whether case C's LCO onset stays above case A's ``onset_a_mps`` [m/s] (claim C2).

        Parameters
        ----------
        onset_a_mps : float
            Case A's LCO onset [m/s].
        """
        return self.onset_mps > onset_a_mps


@dataclass(frozen=True)
class Calibration:
    """The calibration's variants, case A's onset [m/s] and the speeds searched [m/s]."""

    variants: list[Variant]
    onset_a_mps: float
    speeds_mps: FloatArray

    def ranked(self) -> list[Variant]:
        """Closest to the paper first.

        Variants that keep C2 before those that do not, then those whose C1 runs are LCOs (the
        paper's are) before static ones, then by C1 error.
        """
        return sorted(self.variants, key=lambda v: (
            not v.keeps_c2(self.onset_a_mps), not v.lco_c1, v.c1_error()))


def onset(result: SweepResult, speeds: FloatArray) -> float:
    """The lowest speed whose row is an LCO.

    By :attr:`~blade_rig_sim.report.sweeps.SweepResult.lco`; infinity when none is.

    Parameters
    ----------
    result : SweepResult
        A sweep over ``speeds``, one row each.
    speeds : numpy.ndarray
        The airspeeds of its rows [m/s].
    """
    return float(speeds[result.lco].min(initial=np.inf))


def _job(config: SimConfig, speeds: FloatArray, arithmetic: Arithmetic) -> SweepJob:
    c1_phi = np.array([phi for phi, _ in C1_POINTS])
    return SweepJob.of(
        config, duration_s=DURATION_S, transient_s=TRANSIENT_S, arithmetic=arithmetic,
        airspeed_mps=np.concatenate([np.full(c1_phi.size, C1_AIRSPEED_MPS), speeds]),
        phi=np.concatenate([c1_phi, np.full(speeds.size, ONSET_PHI0_RAD)]))


def grid(sigma_m: npt.ArrayLike, alpha_m: npt.ArrayLike,
         e2: npt.ArrayLike) -> list[tuple[float, float, float]]:
    """Every (σ_m, α_m, e2) combination of the three axes.

    Parameters
    ----------
    sigma_m : array_like
        The σ_m axis.
    alpha_m : array_like
        The α_m axis.
    e2 : array_like
        The e2 axis.
    """
    axes = (np.atleast_1d(np.asarray(g, np.float64)).tolist() for g in (sigma_m, alpha_m, e2))
    return list(itertools.product(*axes))


def calibrate(
    variants: Sequence[tuple[float, float, float]], speeds_mps: npt.ArrayLike, *,
    base: Mapping[str, ParamValue] | None = None, client: Client | None = None,
    progress: bool = False, arithmetic: Arithmetic = SWEEP_ARITHMETIC,
) -> Calibration:
    """Case C for every (σ_m, α_m, e2) of ``variants``, plus case A's onset, in one batch of jobs.

    ``base`` holds further parameter overrides (flat keys) for every run; ``arithmetic`` is the
    sweeps' (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).

    Parameters
    ----------
    variants : sequence of tuple
        The (σ_m, α_m, e2) of each variant.
    speeds_mps : array_like
        The airspeeds the onsets are searched on [m/s].
    base : mapping or None, optional
        Model values every variant starts from; None: the preset's.
    client : dask.distributed.Client or None, optional
        The workers to run on; None: this process.
    progress : bool, optional
        Show a progress bar.
    arithmetic : {"exact", "fused"}, optional
        ``exact`` or ``fused``.
    """
    common = {**(base or {}), **UNFORCED}
    speeds = np.asarray(speeds_mps, np.float64)
    jobs = [_job(preset("A", **common), speeds, arithmetic)]
    jobs += [_job(preset("C", **{**common, **dict(zip(KEYS, v, strict=True))}), speeds,
                  arithmetic) for v in variants]
    results = run(jobs, client=client, progress=progress)
    n = len(C1_POINTS)
    measured = [Variant(s, a, e, tuple(float(x) for x in res.mu[:n]),
                        bool(np.all(res.lco[:n])),
                        onset(res.select(slice(n, None)), speeds))
                for (s, a, e), res in zip(variants, results[1:], strict=True)]
    return Calibration(measured, onset(results[0].select(slice(n, None)), speeds), speeds)
