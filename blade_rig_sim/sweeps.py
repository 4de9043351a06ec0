"""Sweeps and initial-condition maps on the batched stepper (no ROS).

Each row of a sweep is one trajectory with its own initial state and operating point; the
compiled :func:`~blade_rig_sim.kernel.sweep_batch` keeps the amplitude statistics and the
external-clock Poincaré section of every row, so that thousands of trajectories are classified
(MODEL.md §7.3) without storing their histories. With ``lyapunov=True`` every row also carries
a Benettin companion, giving its largest Lyapunov exponent.

Rows never interact, so a sweep can be cut into blocks anywhere: :func:`run` integrates the
jobs on this machine's cores, or, given a ``dask.distributed`` client, as blocks on its workers,
with the same numbers either way.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim import kernel
from blade_rig_sim.analysis import (
    CHAOS_DISTINCT_FRACTION,
    LYAPUNOV_OFFSET,
    LYAPUNOV_SETTLE_FRACTION,
    LYAPUNOV_THRESHOLD,
    MIN_PROXY_POINTS,
    STATIC_STD_RAD,
    distinct_points,
    lyapunov_direction,
    period_order,
)
from blade_rig_sim.errors import InputError
from blade_rig_sim.params import SimConfig
from blade_rig_sim.stepper import BatchStepper

if TYPE_CHECKING:
    from distributed import Client

FloatArray = npt.NDArray[np.float64]
CHUNK_STEPS = 2000
#: Renormalisation interval of the Lyapunov companions when the sweep is unforced (§7.3).
UNFORCED_RENORM_S = 0.1
#: Blocks per worker thread when a sweep is spread over a dask cluster (load balance).
BLOCKS_PER_THREAD = 2
#: An unforced oscillation counts as an LCO when half its peak-to-peak exceeds this many φ_a.
LCO_MU_PP = 0.5
INITIAL_KEYS = ("beta", "beta_dot", "phi", "phi_dot")
INPUT_KEYS = ("airspeed_mps", "theta0_rad", "theta_s_rad", "omega_radps")


@dataclass(frozen=True)
class SweepResult:
    div_step: npt.NDArray[np.int64]
    max_abs_phi: FloatArray
    min_phi: FloatArray
    max_phi: FloatArray
    sec_phi: FloatArray  # (M, max_sections), valid up to sec_n
    sec_phi_dot: FloatArray
    sec_n: npt.NDArray[np.int64]
    lyapunov_per_s: FloatArray  # nan where not computed (or the row diverged)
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

    @property
    def lco(self) -> npt.NDArray[np.bool_]:
        """Rows that oscillate with μ_pp > LCO_MU_PP and stay bounded."""
        return (~self.diverged) & (self.mu_pp > LCO_MU_PP)

    def classify(self) -> list[str]:
        """Per row: divergent, static, oscillating (unforced), periodic-m, chaotic,
        quasi-periodic or unresolved. A non-periodic row is chaotic when its λ1 exceeds
        ``LYAPUNOV_THRESHOLD``; without λ1, when its section is diffuse (the §7.3 proxy)."""
        return [self._classify_row(m) for m in range(self.div_step.size)]

    def _classify_row(self, m: int) -> str:
        if self.diverged[m]:
            return "divergent"
        if self.max_phi[m] - self.min_phi[m] < 2 * STATIC_STD_RAD:
            return "static"
        n = int(self.sec_n[m])
        if n == 0:
            return "oscillating"
        phi = self.sec_phi[m, :n]
        order = period_order(phi)
        if order is not None:
            return f"periodic-{order}"
        lam = self.lyapunov_per_s[m]
        if not math.isnan(lam):
            return "chaotic" if lam > LYAPUNOV_THRESHOLD else "quasi-periodic"
        if n < MIN_PROXY_POINTS:
            return "unresolved"
        diffuse = distinct_points(phi, self.sec_phi_dot[m, :n]) > CHAOS_DISTINCT_FRACTION * n
        return "chaotic" if diffuse else "quasi-periodic"

    def select(self, index: slice | npt.NDArray[np.intp]) -> SweepResult:
        """The rows ``index`` of this result."""
        arrays = {f.name: getattr(self, f.name)[index] for f in fields(self) if f.name != "phi_a"}
        return SweepResult(**arrays, phi_a=self.phi_a)

    @classmethod
    def concatenate(cls, parts: Sequence[SweepResult]) -> SweepResult:
        arrays = {f.name: np.concatenate([getattr(p, f.name) for p in parts])
                  for f in fields(cls) if f.name != "phi_a"}
        return cls(**arrays, phi_a=parts[0].phi_a)


@dataclass(frozen=True)
class SweepJob:
    """One batch: a configuration, how long to integrate it, and its rows.

    ``rows`` may hold ``beta``, ``beta_dot``, ``phi``, ``phi_dot`` (initial states),
    ``airspeed_mps``, ``theta0_rad``, ``theta_s_rad`` and ``omega_radps``, broadcast to one
    length; anything absent takes the configuration's value.
    """

    config: SimConfig
    duration_s: float
    transient_s: float
    rows: dict[str, FloatArray]
    max_sections: int = 1200
    lyapunov: bool = False

    @classmethod
    def of(cls, config: SimConfig, *, duration_s: float, transient_s: float,
           max_sections: int = 1200, lyapunov: bool = False,
           **rows: npt.ArrayLike) -> SweepJob:
        unknown = set(rows) - set(INITIAL_KEYS) - set(INPUT_KEYS)
        if unknown:
            raise InputError(f"unknown sweep rows {sorted(unknown)}; "
                             f"allowed: {', '.join(INITIAL_KEYS + INPUT_KEYS)}")
        if not 0.0 <= transient_s < duration_s:
            raise InputError(f"need 0 <= transient_s < duration_s, got {transient_s}, "
                             f"{duration_s}")
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in rows.items()}
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays.values()), (1,))
        except ValueError as exc:
            raise InputError(f"sweep rows must have one common length: {exc}") from None
        if len(shape) != 1:
            raise InputError(f"sweep rows must be one-dimensional, got shape {shape}")
        arrays = {k: np.ascontiguousarray(np.broadcast_to(a, shape)) for k, a in arrays.items()}
        return cls(config, float(duration_s), float(transient_s), arrays, max_sections, lyapunov)

    @property
    def size(self) -> int:
        return next(iter(self.rows.values())).size if self.rows else 1

    def block(self, lo: int, hi: int) -> SweepJob:
        rows = self.rows or {"phi": np.full(1, self.config.initial.phi)}
        return replace(self, rows={k: v[lo:hi] for k, v in rows.items()})

    def blocks(self, count: int) -> list[SweepJob]:
        edges = np.linspace(0, self.size, min(count, self.size) + 1).round().astype(int)
        return [self.block(lo, hi) for lo, hi in itertools.pairwise(edges)]


def sweep(
    config: SimConfig, *, duration_s: float, transient_s: float, max_sections: int = 1200,
    lyapunov: bool = False, progress: bool = False, client: Client | None = None,
    **rows: npt.ArrayLike,
) -> SweepResult:
    """Integrate one row per element of the broadcast ``rows`` arrays (see :class:`SweepJob`)."""
    job = SweepJob.of(config, duration_s=duration_s, transient_s=transient_s,
                      max_sections=max_sections, lyapunov=lyapunov, **rows)
    return run([job], client=client, progress=progress)[0]


def run(jobs: Sequence[SweepJob], *, client: Client | None = None,
        progress: bool = False) -> list[SweepResult]:
    """Integrate every job: here, one after another on all cores, or all at once as blocks on
    the workers of ``client``. The results are the same either way, row for row."""
    if client is None:
        return [integrate(job, progress=progress) for job in jobs]
    dask: Any = client  # distributed's API carries no type hints
    threads = max(1, sum(dask.nthreads().values()))
    blocks = [job.blocks(BLOCKS_PER_THREAD * threads) for job in jobs]
    flat = [b for bs in blocks for b in bs]
    futures = dask.map(integrate, flat, pure=False)
    if progress:
        from distributed import as_completed
        from tqdm import tqdm

        completed: Any = as_completed
        for _ in tqdm(completed(futures), total=len(futures), desc="sweep blocks", leave=False):
            pass
    results: Iterator[SweepResult] = iter(dask.gather(futures))
    return [SweepResult.concatenate([next(results) for _ in bs]) for bs in blocks]


def connect(address: str, *, timeout_s: float = 10.0) -> Client:
    """A client of the dask.distributed scheduler at ``address`` (``tcp://HOST:PORT``), once
    its workers are known to run this version of the package."""
    import distributed

    dist: Any = distributed  # distributed's API carries no type hints
    try:
        dask = dist.Client(address, timeout=timeout_s)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"cannot use the dask scheduler at {address!r}: {exc}") from None
    try:
        versions = dask.run(_package_version)
    except Exception as exc:  # a worker that cannot import the package at all
        dask.close()
        raise InputError(f"the workers of {address} cannot run blade_rig_sim: {exc}") from None
    wrong = {w: v for w, v in versions.items() if v != _package_version()}
    if not versions or wrong:
        dask.close()
        raise InputError(f"the scheduler at {address} has no workers with blade_rig_sim "
                         f"{_package_version()}" + (f" (found {wrong})" if wrong else ""))
    client: Client = dask
    return client


def _package_version() -> str:
    from blade_rig_sim import __version__

    return __version__


def integrate(job: SweepJob, *, progress: bool = False) -> SweepResult:
    """Integrate one job in this process (all local cores)."""
    config, m = job.config, job.size
    # rows are shuffled so that the cores, which take contiguous blocks, share the early
    # divergers evenly; results come back in the caller's order
    order = np.random.default_rng(0).permutation(m)
    rows = {k: v[order] for k, v in job.rows.items()}
    batch = BatchStepper(config, m)
    batch.set_initial(**{k: rows[k] for k in INITIAL_KEYS if k in rows})
    batch.set_inputs(**{k: rows[k] for k in INPUT_KEYS if k in rows})
    dt = config.dt_s
    nsteps = round(job.duration_s / dt)
    window = round(job.transient_s / dt)
    stats = np.empty((m, 3))
    stats[:, 0] = 0.0
    stats[:, 1] = np.inf
    stats[:, 2] = -np.inf
    sec_phi = np.zeros((m, job.max_sections))
    sec_phi_dot = np.zeros((m, job.max_sections))
    sec_n = np.zeros(m, dtype=np.int64)
    pending = np.full((m, 5), -1.0)  # a section awaiting its φ'' at the step end; next k
    lyap = _Companions(batch, window, nsteps) if job.lyapunov else None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(job.duration_s), desc=f"{m} trajectories", unit="s sim",
                   leave=False)
    for start, stop in _chunks(nsteps, window, lyap.interval if lyap else None):
        if lyap is not None and start == window:
            lyap.start()
        kernel.sweep_batch(start, dt, stop - start, batch.q, batch.p, batch.u, batch.div_step,
                           window, stats, sec_phi, sec_phi_dot, sec_n, pending)
        if lyap is not None:
            lyap.follow(start, stop)
        if bar is not None and round(stop * dt) > bar.n:
            bar.update(round(stop * dt) - bar.n)
    if bar is not None:
        bar.close()
    lam = lyap.exponents() if lyap else np.full(m, np.nan)
    phi_a = config.model.freeplay.phi_a_rad or math.radians(1.0)
    back = np.argsort(order)
    return SweepResult(batch.div_step[back], stats[back, 0], stats[back, 1], stats[back, 2],
                       sec_phi[back], sec_phi_dot[back], sec_n[back], lam[back], phi_a)


def _chunks(nsteps: int, window: int, interval: int | None) -> Iterator[tuple[int, int]]:
    """Step ranges: CHUNK_STEPS long, except that with Lyapunov companions every range after
    ``window`` is one renormalisation interval."""
    start = 0
    while start < nsteps:
        if interval is not None and start >= window:
            stop = start + interval
        else:
            stop = start + CHUNK_STEPS
            if interval is not None:
                stop = min(stop, window)
        stop = min(stop, nsteps)
        yield start, stop
        start = stop


class _Companions:
    """Benettin companions of a batch (§7.3): started at the end of the transient with the
    offset ``LYAPUNOV_OFFSET`` along a fixed direction, renormalised every forcing period of
    the configuration (or ``UNFORCED_RENORM_S``); the first 1/(F+1) of the renormalisations,
    F = ``LYAPUNOV_SETTLE_FRACTION``, let the offset align and are not averaged."""

    def __init__(self, batch: BatchStepper, window: int, nsteps: int) -> None:
        omega = batch.config.operating.omega_radps
        period = 2 * math.pi / omega if omega > 0 else UNFORCED_RENORM_S
        self.interval = max(1, round(period / batch.dt))
        self.batch = batch
        self.window = window
        total = (nsteps - window) // self.interval
        self.settle = total // (LYAPUNOV_SETTLE_FRACTION + 1)
        self.averaged_s = (total - self.settle) * self.interval * batch.dt
        self.q = np.empty_like(batch.q)
        self.div_step = np.full(batch.size, -1, dtype=np.int64)
        self.log_growth = np.zeros(batch.size)
        self.count = 0

    def start(self) -> None:
        """Place the companions next to the batch (call at the end of the transient)."""
        self.q[:] = self.batch.q + LYAPUNOV_OFFSET * lyapunov_direction(self.q.shape[1])

    def follow(self, start: int, stop: int) -> None:
        """Advance the companions over [start, stop), as the batch just was, and renormalise
        after every whole interval."""
        if start < self.window:
            return
        kernel.advance_batch(start, self.batch.dt, stop - start, self.q, self.batch.p,
                             self.batch.u, self.div_step)
        if stop - start == self.interval:  # a short final range is not averaged
            kernel.renormalise(self.batch.q, self.q, self.batch.div_step, self.div_step,
                               LYAPUNOV_OFFSET, self.log_growth, self.count >= self.settle)
            self.count += 1

    def exponents(self) -> FloatArray:
        lam = self.log_growth / self.averaged_s if self.averaged_s > 0 else np.full(
            self.log_growth.size, np.nan)
        lam = np.where(self.div_step >= 0, np.inf, lam)
        return np.where(self.batch.div_step >= 0, np.nan, lam)

