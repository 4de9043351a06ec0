"""Sweeps and initial-condition maps on the batched stepper (no ROS).

Each row of a sweep is one trajectory with its own initial state and operating point, stepped
by the :class:`~blade_rig_sim.stepping.batch.BatchStepper`; a
:class:`~blade_rig_sim.analysis.sections.SectionStream` keeps the amplitude extremes and the
external-clock Poincaré section of every row, so that thousands of trajectories are classified
(MODEL.md §7.3, the one classifier) without storing their histories. With ``lyapunov="all"``
every row also carries a Benettin companion from the end of the transient, giving its largest
Lyapunov exponent; with ``"undecided"`` only the rows whose section leaves their class to λ1
do (the classifier asks for λ1 only when a row is bounded, moving and not periodic): they are
stepped a second time from the end of the transient with their companions, to the same λ1 bit
for bit, and a map of mostly periodic or divergent cells costs little more than none.

Rows never interact, so a sweep can be cut into blocks anywhere: :func:`run` integrates the
jobs on this machine's cores, or, given a ``dask.distributed`` client, as blocks on its workers,
with the same numbers either way.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, fields, replace
from typing import TYPE_CHECKING, Any, Literal, get_args

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.amplitude import Amplitude, amplitudes, reference_phi
from blade_rig_sim.analysis.classify import classify_motion
from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.lyapunov import Benettin, renorm_steps
from blade_rig_sim.analysis.sections import SectionStream, StreamedSections
from blade_rig_sim.errors import InputError
from blade_rig_sim.files import check_memory
from blade_rig_sim.model.arithmetic import SWEEP_ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.report.axes import check_span
from blade_rig_sim.stepping.batch import BatchStepper
from blade_rig_sim.stepping.packing import checked_arithmetic

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["BLOCKS_PER_THREAD", "CHUNK_STEPS", "INITIAL_KEYS", "INPUT_KEYS",
           "SAMPLE_CHUNK_STEPS", "FloatArray", "LyapunovRows", "SweepJob", "SweepResult",
           "integrate", "run", "sweep"]


FloatArray = npt.NDArray[np.float64]
#: Steps per compiled call before the transient ends, and per sampled call after it.
CHUNK_STEPS = 2000
SAMPLE_CHUNK_STEPS = 250
#: Blocks per worker thread when a sweep is spread over a dask cluster (load balance).
BLOCKS_PER_THREAD = 2
#: An unforced oscillation counts as an LCO when half its peak-to-peak exceeds this many φ_a.
INITIAL_KEYS = ("beta", "beta_dot", "phi", "phi_dot")
INPUT_KEYS = ("airspeed_mps", "theta0_rad", "theta_s_rad", "omega_radps")
#: Which rows of a sweep get λ1: none, every row, or those whose section does not decide.
LyapunovRows = Literal["none", "all", "undecided"]


@dataclass(frozen=True)
class SweepResult(StreamedSections):
    """Per row: the streamed statistics and section, where it diverged, λ1 and the final state."""

    div_step: npt.NDArray[np.int64]
    lyapunov_per_s: FloatArray  # nan where not computed (or the row diverged)
    final_state: FloatArray  # (M, n): where each row ended (a diverged one: where it stopped)
    phi_a: float

    @property
    def diverged(self) -> npt.NDArray[np.bool_]:
        """Per row, whether it diverged (MODEL.md §7.3)."""
        return self.div_step >= 0

    @property
    def amplitude(self) -> Amplitude:
        """Per row, μ and μ_pp over the steady window (§5.4), nan where the row diverged."""
        return amplitudes(self.max_abs_phi, self.min_phi, self.max_phi, self.phi_a,
                          self.diverged)

    @property
    def mu(self) -> FloatArray:
        """Per row, μ = max ``|φ|``/φ_a (§5.4)."""
        return self.amplitude.mu

    @property
    def mu_pp(self) -> FloatArray:
        """Per row, μ_pp = ½ (max φ − min φ)/φ_a (§5.4)."""
        return self.amplitude.mu_pp

    @property
    def lco(self) -> npt.NDArray[np.bool_]:
        """Rows that oscillate with μ_pp > ``DEFAULTS.lco_mu_pp`` and stay bounded."""
        return (~self.diverged) & (self.mu_pp > DEFAULTS.lco_mu_pp)

    def classify(self) -> list[str]:
        """Per row, the §7.3 class (:func:`~blade_rig_sim.analysis.classify.classify_motion`).

        It is decided from the row's section (the external clock when it is forced, the maxima
        of φ when not) and, where computed, λ1.
        """
        return [self._classify_row(m, functools.partial(float, self.lyapunov_per_s[m]))
                for m in range(self.div_step.size)]

    def undecided(self) -> npt.NDArray[np.bool_]:
        """Per row, whether the classifier asks for λ1 (its section does not decide)."""
        asked = np.zeros(self.div_step.size, dtype=np.bool_)

        def ask(m: int) -> float:
            asked[m] = True
            return math.nan

        for m in range(asked.size):
            self._classify_row(m, functools.partial(ask, m))
        return asked

    def _classify_row(self, m: int, lyapunov: Callable[[], float]) -> str:
        n = int(self.sec_n[m])
        return classify_motion(
            diverged=bool(self.diverged[m]), phi_std_rad=float(self.std_phi[m]),
            clock="external" if self.forced[m] else "maxima", section_phi=self.sec_phi[m, :n],
            section_phi_dot=self.sec_phi_dot[m, :n], lyapunov=lyapunov).motion

    def select(self, index: slice | npt.NDArray[np.intp]) -> SweepResult:
        """The rows ``index`` of this result.

        Parameters
        ----------
        index : slice or numpy.ndarray
            The rows.
        """
        arrays = {f.name: getattr(self, f.name)[index] for f in fields(self) if f.name != "phi_a"}
        return SweepResult(**arrays, phi_a=self.phi_a)

    @classmethod
    def concatenate(cls, parts: Sequence[SweepResult]) -> SweepResult:
        """The results of a job's blocks as one, rows in order.

        Parameters
        ----------
        parts : sequence of SweepResult
            The blocks' results, in order.
        """
        arrays = {f.name: np.concatenate([getattr(p, f.name) for p in parts])
                  for f in fields(cls) if f.name != "phi_a"}
        return cls(**arrays, phi_a=parts[0].phi_a)


@dataclass(frozen=True)
class SweepJob:
    """One batch: a configuration, how long to integrate it, and its rows.

    ``rows`` may hold ``beta``, ``beta_dot``, ``phi``, ``phi_dot`` (initial states),
    ``airspeed_mps``, ``theta0_rad``, ``theta_s_rad`` and ``omega_radps``, broadcast to one
    length; anything absent takes the configuration's value. ``initial_state`` (M, n), when
    given, is every row's whole initial state (aerodynamic states too): a continuation starts
    each run where the previous one ended.
    """

    config: SimConfig
    duration_s: float
    transient_s: float
    rows: dict[str, FloatArray]
    max_sections: int = 1200
    lyapunov: LyapunovRows = "none"
    initial_state: FloatArray | None = None
    arithmetic: Arithmetic = SWEEP_ARITHMETIC

    @classmethod
    def of(cls, config: SimConfig, *, duration_s: float, transient_s: float,
           max_sections: int = 1200, lyapunov: LyapunovRows = "none",
           initial_state: npt.ArrayLike | None = None, arithmetic: Arithmetic = SWEEP_ARITHMETIC,
           **rows: npt.ArrayLike) -> SweepJob:
        """A sweep of ``config`` over ``rows`` (inputs or initial states, one value a row).

        ``duration_s`` and ``transient_s`` [s] are each run's length and the part before its
        window; ``lyapunov`` says which rows get λ1 (``"undecided"``: those whose section does
        not decide); ``arithmetic`` is the batch kernel's
        (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).

        Parameters
        ----------
        config : SimConfig
            The configuration swept.
        duration_s : float
            Each run's length [s].
        transient_s : float
            The sim time before sections and extremes count [s].
        max_sections : int, optional
            The most section points kept per row.
        lyapunov : {"none", "all", "undecided"}, optional
            Rows whose λ1 is estimated: none, all, or those the section leaves undecided.
        initial_state : array_like or None, optional
            One initial state for every row; None: the configuration's.
        arithmetic : {"exact", "fused"}, optional
            ``exact`` or ``fused``.
        **rows : array_like
            Inputs or initial states, by name, one value a row (broadcast).
        """
        if lyapunov not in get_args(LyapunovRows):
            raise InputError(f"lyapunov must be one of {', '.join(get_args(LyapunovRows))}, "
                             f"got {lyapunov!r}")
        checked_arithmetic(arithmetic)
        unknown = set(rows) - set(INITIAL_KEYS) - set(INPUT_KEYS)
        if unknown:
            raise InputError(f"unknown sweep rows {sorted(unknown)}; "
                             f"allowed: {', '.join(INITIAL_KEYS + INPUT_KEYS)}")
        check_span(duration_s, transient_s)
        arrays = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in rows.items()}
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays.values()), (1,))
        except ValueError as exc:
            raise InputError(f"sweep rows must have one common length: {exc}") from None
        if len(shape) != 1:
            raise InputError(f"sweep rows must be one-dimensional, got shape {shape}")
        arrays = {k: np.ascontiguousarray(np.broadcast_to(a, shape)) for k, a in arrays.items()}
        state = None
        if initial_state is not None:
            state = np.array(initial_state, dtype=np.float64, ndmin=2)
            if state.shape != (shape[0], config.model.n_states) or not np.isfinite(state).all():
                raise InputError(f"initial_state must be finite, one row of "
                                 f"{config.model.n_states} states per sweep row ({shape[0]}), "
                                 f"got shape {state.shape}")
        # state copies: the batch; its companions; or a copy at the transient's end, then the
        # undecided rows and their companions
        copies = {"none": 1, "all": 2, "undecided": 4}[lyapunov]
        per_row = (2 * max_sections + config.model.n_states * copies
                   + 4 * SAMPLE_CHUNK_STEPS + 16) * 8
        check_memory(shape[0] * per_row, f"a sweep of {shape[0]} rows")
        return cls(config, float(duration_s), float(transient_s), arrays, max_sections, lyapunov,
                   state, arithmetic)

    @property
    def size(self) -> int:
        """The number of rows."""
        return next(iter(self.rows.values())).size if self.rows else 1

    def block(self, lo: int, hi: int) -> SweepJob:
        """The same job over rows ``lo`` to ``hi`` (exclusive).

        Parameters
        ----------
        lo : int
            The first row.
        hi : int
            The row after the last.
        """
        rows = self.rows or {"phi": np.full(1, self.config.initial.phi)}
        state = None if self.initial_state is None else self.initial_state[lo:hi]
        return replace(self, rows={k: v[lo:hi] for k, v in rows.items()}, initial_state=state)

    def blocks(self, count: int) -> list[SweepJob]:
        """The job cut into at most ``count`` blocks of consecutive rows.

        Parameters
        ----------
        count : int
            The most blocks.
        """
        edges = np.linspace(0, self.size, min(count, self.size) + 1).round().astype(int)
        return [self.block(lo, hi) for lo, hi in itertools.pairwise(edges)]


def sweep(
    config: SimConfig, *, duration_s: float, transient_s: float, max_sections: int = 1200,
    lyapunov: LyapunovRows = "none", progress: bool = False, client: Client | None = None,
    arithmetic: Arithmetic = SWEEP_ARITHMETIC, **rows: npt.ArrayLike,
) -> SweepResult:
    """Integrate one row per element of the broadcast ``rows`` arrays, on the batched kernel.

    Parameters
    ----------
    config : SimConfig
        What every row shares; the rows override its inputs or initial state.
    duration_s : float
        Each row's run [s].
    transient_s : float
        The part of the run before its window of sections and amplitudes [s].
    max_sections : int
        Section points kept per row.
    lyapunov : {"none", "all", "undecided"}
        Which rows get λ1: none, all, or those whose section does not decide their class.
    progress : bool
        Show a progress bar.
    client : dask.distributed.Client, optional
        Run the blocks on its workers instead of this process's cores.
    arithmetic : {"exact", "fused"}
        The batch kernel's arithmetic (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).
    **rows : array_like
        Per-row values of the inputs (``airspeed_mps``, ``theta0_rad``, …) or initial states
        (``phi``, ``phi_dot``, …), broadcast together.

    Returns
    -------
    SweepResult
        Per row: statistics, section, divergence and λ1; :meth:`~SweepResult.classify` classes.

    Examples
    --------
    >>> import numpy as np
    >>> from blade_rig_sim.model.presets import preset
    >>> unforced = preset("A", theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.1)
    >>> res = sweep(unforced, duration_s=20.0, transient_s=10.0,
    ...             airspeed_mps=np.array([10.0, 14.0, 18.0]))
    >>> [round(float(m), 2) for m in res.mu]
    [2.56, 2.7, 4.11]
    """
    job = SweepJob.of(config, duration_s=duration_s, transient_s=transient_s,
                      max_sections=max_sections, lyapunov=lyapunov, arithmetic=arithmetic,
                      **rows)
    return run([job], client=client, progress=progress)[0]


def run(jobs: Sequence[SweepJob], *, client: Client | None = None,
        progress: bool = False) -> list[SweepResult]:
    """Integrate every job, here or on the workers of ``client``.

    Here the jobs run one after another on all cores; with a client, all at once as blocks on
    its workers. The results are the same either way, row for row.

    Parameters
    ----------
    jobs : sequence of SweepJob
        The jobs.
    client : dask.distributed.Client or None, optional
        The workers to run on; None: this process.
    progress : bool, optional
        Show a progress bar.
    """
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


def integrate(job: SweepJob, *, progress: bool = False) -> SweepResult:
    """Integrate one job in this process (all local cores).

    Parameters
    ----------
    job : SweepJob
        The job.
    progress : bool, optional
        Show a progress bar.
    """
    config, m = job.config, job.size
    # rows are shuffled so that the cores, which take contiguous blocks, share the early
    # divergers evenly; results come back in the caller's order
    order = np.random.default_rng(0).permutation(m)
    rows = {k: v[order] for k, v in job.rows.items()}
    batch = BatchStepper(config, m, arithmetic=job.arithmetic)
    batch.reinit(**{k: rows[k] for k in INITIAL_KEYS if k in rows})
    if job.initial_state is not None:
        batch.set_state(job.initial_state[order])
    batch.set_inputs(**{k: rows[k] for k in INPUT_KEYS if k in rows})
    dt = config.dt_s
    nsteps = round(job.duration_s / dt)
    window = round(job.transient_s / dt)
    omega = rows.get("omega_radps", np.full(m, config.operating.omega_radps))
    interval = renorm_steps(config) if job.lyapunov != "none" else None
    stream = SectionStream(batch, omega, window=window, max_sections=job.max_sections,
                           chunk_steps=max(SAMPLE_CHUNK_STEPS, interval or 0))
    companions: Benettin | None = None
    at_transient_end: BatchStepper | None = None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(job.duration_s), desc=f"{m} trajectories", unit="s sim",
                   leave=False)
    for start, stop in _chunks(nsteps, window, interval):
        if interval is not None and start == window:  # the end of the transient
            if job.lyapunov == "all":
                companions = _companions(batch, nsteps, window, interval)
            else:
                at_transient_end = batch.select(np.arange(m))
        if start < window - 1:
            batch.advance(stop - start)
        else:
            stream.advance(stop - start)
        if companions is not None:
            companions.follow()
        if bar is not None and round(stop * dt) > bar.n:
            bar.update(round(stop * dt) - bar.n)
    if bar is not None:
        bar.close()
    sec = stream.result()
    streamed: dict[str, Any] = {f.name: getattr(sec, f.name) for f in fields(StreamedSections)}
    lam = companions.exponents() if companions is not None else np.full(m, np.nan)
    result = SweepResult(**streamed, div_step=batch.div_step.copy(), lyapunov_per_s=lam,
                         final_state=batch.current_state().copy(), phi_a=reference_phi(config))
    if at_transient_end is not None and interval is not None:
        undecided = np.flatnonzero(result.undecided())
        if undecided.size:
            lam = lam.copy()
            lam[undecided] = _exponents(at_transient_end.select(undecided), nsteps, window,
                                        interval)
            result = replace(result, lyapunov_per_s=lam)
    return result.select(np.argsort(order))


def _exponents(batch: BatchStepper, nsteps: int, window: int, interval: int) -> FloatArray:
    """λ1 of the rows of ``batch``, from the end of the transient (step ``window``).

    The rows are stepped to ``nsteps`` with their companions in the ranges of the one-pass
    sweep.
    """
    companions = _companions(batch, nsteps, window, interval)
    for start, stop in _chunks(nsteps, window, interval):
        if start >= window:
            batch.advance(stop - start)
            companions.follow()
    return companions.exponents()


def _companions(batch: BatchStepper, nsteps: int, window: int, interval: int) -> Benettin:
    """Companions of the rows of ``batch``, placed at the end of the transient.

    The transient ends at step ``window``; they serve the renormalisations up to ``nsteps``.
    """
    return Benettin(batch, interval=interval, total=(nsteps - window) // interval)


def _chunks(nsteps: int, window: int, interval: int | None) -> Iterator[tuple[int, int]]:
    """The step ranges of a one-pass sweep.

    They are unsampled ranges of ``CHUNK_STEPS`` up to the step before the window, then
    sampled ones of ``SAMPLE_CHUNK_STEPS``; with Lyapunov companions every range from the
    window on is one renormalisation interval.
    """
    edges = [0, *range(CHUNK_STEPS, max(window - 1, 0), CHUNK_STEPS)]
    if window >= 1:
        edges += [window - 1, window]
    after = interval if interval is not None else SAMPLE_CHUNK_STEPS
    edges += list(range(max(window, 0) + after, nsteps, after))
    edges = sorted({min(e, nsteps) for e in edges} | {nsteps})
    yield from itertools.pairwise(edges)
