"""Sweeps and initial-condition maps on the batched stepper (no ROS).

Each row of a sweep is one trajectory with its own initial state and operating point; the
compiled :func:`~blade_rig_sim.kernel.sweep_batch` keeps the amplitude statistics and the
external-clock Poincaré section of every row, so that thousands of trajectories are classified
(MODEL.md §7.3, the distinct-points proxy for maps) without storing their histories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from blade_rig_sim import kernel
from blade_rig_sim.analysis import (
    CHAOS_DISTINCT_FRACTION,
    MIN_PROXY_POINTS,
    STATIC_STD_RAD,
    distinct_points,
    period_order,
)
from blade_rig_sim.params import SimConfig
from blade_rig_sim.stepper import BatchStepper

FloatArray = npt.NDArray[np.float64]
CHUNK_STEPS = 2000


@dataclass(frozen=True)
class SweepResult:
    div_step: npt.NDArray[np.int64]
    max_abs_phi: FloatArray
    min_phi: FloatArray
    max_phi: FloatArray
    sec_phi: FloatArray  # (M, max_sections), valid up to sec_n
    sec_phi_dot: FloatArray
    sec_n: npt.NDArray[np.int64]
    phi_a: float

    @property
    def diverged(self) -> npt.NDArray[np.bool_]:
        return self.div_step >= 0

    @property
    def mu(self) -> FloatArray:
        return np.where(self.diverged, np.inf, self.max_abs_phi / self.phi_a)

    @property
    def mu_pp(self) -> FloatArray:
        return np.where(self.diverged, np.inf, 0.5 * (self.max_phi - self.min_phi) / self.phi_a)

    def classify(self) -> list[str]:
        """Per row: divergent, static, oscillating (unforced), periodic-m, chaotic,
        quasi-periodic or unresolved (too few section points)."""
        out = []
        for m in range(self.div_step.size):
            if self.diverged[m]:
                out.append("divergent")
                continue
            if self.max_phi[m] - self.min_phi[m] < 2 * STATIC_STD_RAD:
                out.append("static")
                continue
            n = int(self.sec_n[m])
            if n == 0:
                out.append("oscillating")
                continue
            phi = self.sec_phi[m, :n]
            order = period_order(phi)
            if order is not None:
                out.append(f"periodic-{order}")
            elif n < MIN_PROXY_POINTS:
                out.append("unresolved")
            elif distinct_points(phi, self.sec_phi_dot[m, :n]) > CHAOS_DISTINCT_FRACTION * n:
                out.append("chaotic")
            else:
                out.append("quasi-periodic")
        return out


def sweep(
    config: SimConfig, *, duration_s: float, transient_s: float, max_sections: int = 1200,
    progress: bool = False, **rows: npt.ArrayLike,
) -> SweepResult:
    """Integrate one row per element of the broadcast ``rows`` arrays.

    ``rows`` may hold ``beta``, ``beta_dot``, ``phi``, ``phi_dot`` (initial states),
    ``airspeed_mps``, ``theta0_rad``, ``theta_s_rad`` and ``omega_radps``; anything absent takes
    the configuration's value.
    """
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}
    m = int(np.broadcast_shapes(*(a.shape for a in arrays.values()))[0]) if arrays else 1
    # rows are shuffled so that the cores, which take contiguous blocks, share the early
    # divergers evenly; results come back in the caller's order
    order = np.random.default_rng(0).permutation(m)
    arrays = {k: np.broadcast_to(a, (m,))[order] for k, a in arrays.items()}
    batch = BatchStepper(config, m)
    batch.set_initial(**{k: arrays[k] for k in ("beta", "beta_dot", "phi", "phi_dot")
                         if k in arrays})
    batch.set_inputs(**{k: arrays[k] for k in ("airspeed_mps", "theta0_rad", "theta_s_rad",
                                                 "omega_radps") if k in arrays})
    dt = config.dt_s
    nsteps = round(duration_s / dt)
    window = round(transient_s / dt)
    stats = np.empty((m, 3))
    stats[:, 0] = 0.0
    stats[:, 1] = np.inf
    stats[:, 2] = -np.inf
    sec_phi = np.zeros((m, max_sections))
    sec_phi_dot = np.zeros((m, max_sections))
    sec_n = np.zeros(m, dtype=np.int64)
    pending = np.full((m, 5), -1.0)  # a section awaiting its φ'' at the step end; next k
    chunks = range(0, nsteps, CHUNK_STEPS)
    if progress:
        from tqdm import tqdm

        chunks = tqdm(chunks, desc=f"{m} trajectories", unit="chunk", leave=False)
    for start in chunks:
        n = min(CHUNK_STEPS, nsteps - start)
        kernel.sweep_batch(start, dt, n, batch.q, batch.p, batch.u, batch.div_step, window,
                           stats, sec_phi, sec_phi_dot, sec_n, pending)
    phi_a = config.model.freeplay.phi_a_rad or math.radians(1.0)
    back = np.argsort(order)
    return SweepResult(batch.div_step[back], stats[back, 0], stats[back, 1], stats[back, 2],
                       sec_phi[back], sec_phi_dot[back], sec_n[back], phi_a)
