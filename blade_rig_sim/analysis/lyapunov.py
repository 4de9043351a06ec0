"""The largest Lyapunov exponent by Benettin's method (MODEL.md §7.3).

It is one estimator for every use: a row of a sweep or map, or one run (a batch of one).

A companion of each row starts at the end of the transient, offset by
``DEFAULTS.lyapunov_offset`` along a fixed direction, and is stepped beside it. After every
renormalisation interval (a forcing period, or ``unforced_renorm_s``) the log of the growth of
the offset is added up and the companion pulled back to the offset distance; the first
1/(F + 1) of the renormalisations, F = ``lyapunov_settle_fraction``, let the offset align with
the leading direction and are not averaged. λ1 = (sum of the logs) / (averaged time).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.stepping.batch import BatchStepper

__all__ = ["Benettin", "FloatArray", "direction", "largest_lyapunov", "renorm_steps"]


FloatArray = npt.NDArray[np.float64]


def direction(n: int) -> FloatArray:
    """The unit offset of the companions: fixed, so that every run gives the same λ1.

    Parameters
    ----------
    n : int
        The state's dimension.
    """
    d = np.random.default_rng(0).standard_normal(n)
    return d / np.linalg.norm(d)


def renorm_steps(config: SimConfig) -> int:
    """Steps between renormalisations: one forcing period, or ``unforced_renorm_s``.

    Parameters
    ----------
    config : SimConfig
        The run's configuration (its forcing frequency and step).
    """
    omega = config.operating.omega_radps
    period = 2 * math.pi / omega if omega > 0 else DEFAULTS.unforced_renorm_s
    return max(1, round(period / config.dt_s))


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _renormalise(
    q: FloatArray, companion: FloatArray, alive: npt.NDArray[np.bool_],
    companion_alive: npt.NDArray[np.bool_], offset: float, log_growth: FloatArray,
    accumulate: bool,
) -> None:
    """Renormalise every row alive in both, in place.

    Adds ln(``|companion − q|``/offset) to ``log_growth`` (if ``accumulate``) and pulls the
    companion back to distance ``offset``.
    """
    m_rows, n = q.shape
    for m in numba.prange(m_rows):
        if not (alive[m] and companion_alive[m]):
            continue
        d2 = 0.0
        for j in range(n):
            d = companion[m, j] - q[m, j]
            d2 += d * d
        dist = math.sqrt(d2)
        if dist == 0.0:  # the companion has merged with the trajectory: contracting
            log_growth[m] = -math.inf
            continue
        if accumulate:
            log_growth[m] += math.log(dist / offset)
        scale = offset / dist
        for j in range(n):
            companion[m, j] = q[m, j] + (companion[m, j] - q[m, j]) * scale


class Benettin:
    """Companions of every row of ``batch``, placed now (at the end of the transient).

    Step the batch one interval at a time and call :meth:`follow` after each; ``total`` is how
    many intervals the estimate will have.

    Parameters
    ----------
    batch : BatchStepper
        The runs whose exponents are estimated, at the end of their transient.
    interval : int
        Steps between renormalisations (:func:`renorm_steps`).
    total : int
        How many intervals the estimate will have (a share of them settles the companions
        first).
    """

    def __init__(self, batch: BatchStepper, *, interval: int, total: int) -> None:
        self.batch = batch
        self.interval = interval
        self.settle = total // (DEFAULTS.lyapunov_settle_fraction + 1)
        self.averaged_s = (total - self.settle) * interval * batch.dt
        offset = DEFAULTS.lyapunov_offset * direction(batch.current_state().shape[1])
        self.companion = batch.fork(batch.current_state() + offset)
        self.log_growth = np.zeros(batch.size)
        self.count = 0

    def follow(self) -> None:
        """Step the companions up to the batch; after a whole interval, renormalise."""
        steps = self.batch.step_count - self.companion.step_count
        self.companion.advance(steps)
        if steps != self.interval:  # a short final range is not averaged
            return
        moved = self.companion.current_state().copy()
        _renormalise(self.batch.current_state(), moved, self.batch.alive, self.companion.alive,
                     DEFAULTS.lyapunov_offset, self.log_growth, self.count >= self.settle)
        self.companion.set_state(moved)
        self.count += 1

    def exponents(self) -> FloatArray:
        """λ1 [1/s] per row: inf where the companion diverged, nan where the row did."""
        lam = (self.log_growth / self.averaged_s if self.averaged_s > 0
               else np.full(self.batch.size, np.nan))
        lam = np.where(self.companion.alive, lam, np.inf)
        return np.where(self.batch.alive, lam, np.nan)


def largest_lyapunov(
    config: SimConfig, *, transient_s: float = DEFAULTS.transient_s,
    periods: int = DEFAULTS.lyapunov_periods,
) -> float:
    """λ1 [1/s] of one run of ``config`` (a batch of one), by Benettin's method.

    Parameters
    ----------
    config : SimConfig
        The run: model, operating point and initial state.
    transient_s : float
        Sim time before the companion is placed [s].
    periods : int
        Renormalisation intervals averaged, after the settling ones; an interval is one
        forcing period, or ``unforced_renorm_s`` for an unforced run.

    Returns
    -------
    float
        λ1 [1/s]: positive for chaos, about 0 on a limit cycle, negative at a stable point;
        nan if the run diverges.
    """
    batch = BatchStepper(config, 1)
    batch.advance(round(transient_s / config.dt_s))
    if not batch.alive[0]:
        return math.nan
    interval = renorm_steps(config)
    total = periods + periods // DEFAULTS.lyapunov_settle_fraction
    companions = Benettin(batch, interval=interval, total=total)
    for _ in range(total):
        batch.advance(interval)
        companions.follow()
    return float(companions.exponents()[0])
