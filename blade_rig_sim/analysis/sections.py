"""Poincaré sections (MODEL.md §7.3), located on cubic Hermite interpolants.

A section point is never the nearest sample.

Two sources, one interpolant (``hermite`` of :mod:`blade_rig_sim.stepping.interpolation`, a
compiled function):

* a sampled run (a bag or a whole simulated run): the external clock (sin Ωt = 0, cos Ωt > 0),
  the internal clock (β = 0 crossings) and the maxima of φ, from
  :class:`~blade_rig_sim.analysis.signals.Recording` columns;
* a batch being stepped (sweeps and maps): :class:`SectionStream` takes the stepper's per-step
  samples (:class:`~blade_rig_sim.stepping.batch.SampleBuffer`) chunk by chunk, keeping for
  every row its section (the external clock of a forced row, the maxima of φ of an unforced
  one, as :func:`maxima_section` has them) and the extremes of φ after the transient, so that
  thousands of trajectories are classified without storing their histories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.stepping.batch import BatchStepper, SampleBuffer
from blade_rig_sim.stepping.interpolation import hermite

__all__ = ["ROOT_BISECTIONS", "STREAM_LABELS", "FloatArray", "Section", "SectionStream",
           "StreamedSections", "after_transient", "distinct_points", "external_section",
           "internal_section", "maxima_section", "period_order"]


FloatArray = npt.NDArray[np.float64]
#: The state columns a section stream samples.
STREAM_LABELS = ("phi", "phi_dot")
#: Bisections that locate a maximum of φ inside its step, as for a recorded run's sections.
ROOT_BISECTIONS = DEFAULTS.root_bisections


# --- sections of a sampled run ---------------------------------------------------------------
@dataclass(frozen=True)
class Section:
    """The points of a Poincaré section: when [s], and φ [rad], φ' [rad/s] there.

    The external clock also gives β, β' and the tip strip's α and C_l (empty arrays
    otherwise).
    """

    t: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    beta: FloatArray = field(default_factory=lambda: np.empty(0))
    beta_dot: FloatArray = field(default_factory=lambda: np.empty(0))
    alpha_tip: FloatArray = field(default_factory=lambda: np.empty(0))
    cl_tip: FloatArray = field(default_factory=lambda: np.empty(0))

    @property
    def size(self) -> int:
        """The number of section points."""
        return int(self.phi.size)


def after_transient(rec: Recording, transient_s: float = DEFAULTS.transient_s) -> slice:
    """The samples after the transient: a view (empty for a run no longer than it).

    Parameters
    ----------
    rec : Recording
        The recorded run.
    transient_s : float, optional
        The sim time left out at the start [s].
    """
    return slice(int(np.searchsorted(rec.t, rec.t[0] + transient_s)), None)


def _hermite_at(
    t: FloatArray, x: FloatArray, dxdt: FloatArray, i: npt.NDArray[np.intp], tq: FloatArray
) -> FloatArray:
    """The Hermite interpolant of (t, x, x') at ``tq``, each inside [t_i, t_i+1]."""
    h = t[i + 1] - t[i]
    result: FloatArray = hermite(x[i], dxdt[i], x[i + 1], dxdt[i + 1], (tq - t[i]) / h, h)
    return result


def _interpolate(t: FloatArray, x: FloatArray, dxdt: FloatArray, tq: FloatArray) -> FloatArray:
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    return _hermite_at(t, x, dxdt, i, tq)


def _empty() -> Section:
    """The section of a window too short to have one."""
    return Section(np.empty(0), np.empty(0), np.empty(0))


def external_section(
    rec: Recording, transient_s: float = DEFAULTS.transient_s
) -> Section:
    """The external-clock Poincaré section of a forced run (MODEL.md §7.3).

    Parameters
    ----------
    rec : Recording
        A forced run (Ω > 0), with φ' and φ'' sampled at every step.
    transient_s : float
        Sim time left out at the start [s].

    Returns
    -------
    Section
        The states at t_k = 2πk/Ω (sin Ωt = 0, cos Ωt > 0) after the transient, by cubic
        Hermite interpolation between the samples either side.
    """
    w = after_transient(rec, transient_s)
    t = rec.t[w]
    if rec.omega_radps <= 0 or t.size < 3:
        return _empty()
    period = 2 * math.pi / rec.omega_radps
    k = np.arange(math.ceil(t[0] / period), math.floor(t[-1] / period) + 1)
    tk = k * period
    phi, phi_d, beta, beta_d = rec.phi[w], rec.phi_dot[w], rec.beta[w], rec.beta_dot[w]
    return Section(
        t=tk,
        phi=_interpolate(t, phi, phi_d, tk),
        phi_dot=_interpolate(t, phi_d, np.gradient(phi_d, t), tk),
        beta=_interpolate(t, beta, beta_d, tk),
        beta_dot=_interpolate(t, beta_d, np.gradient(beta_d, t), tk),
        alpha_tip=np.interp(tk, t, rec.alpha[w, -1]),
        cl_tip=np.interp(tk, t, rec.cl[w, -1]),
    )


def internal_section(
    rec: Recording, transient_s: float = DEFAULTS.transient_s, *, upward_only: bool = False
) -> Section:
    """States at the β = 0 crossings: the internal clock.

    Both directions count unless ``upward_only``; each crossing is located on the Hermite
    interpolant of (β, β').

    Parameters
    ----------
    rec : Recording
        The recorded run.
    transient_s : float, optional
        The sim time left out at the start [s].
    upward_only : bool, optional
        Only the crossings where β increases.
    """
    w = after_transient(rec, transient_s)
    t = rec.t[w]
    if t.size < 3:
        return _empty()
    beta = rec.beta[w]
    sign = np.signbit(beta)
    idx = np.nonzero(sign[1:] != sign[:-1])[0]
    if upward_only:
        idx = idx[rec.beta_dot[w][idx] > 0]
    tc = _roots(t, beta, rec.beta_dot[w], idx)
    phi_d = rec.phi_dot[w]
    return Section(
        t=tc,
        phi=_hermite_at(t, rec.phi[w], phi_d, idx, tc),
        phi_dot=_hermite_at(t, phi_d, np.gradient(phi_d, t), idx, tc),
    )


def _roots(
    t: FloatArray, x: FloatArray, dxdt: FloatArray, idx: npt.NDArray[np.intp]
) -> FloatArray:
    """Zeros of the Hermite interpolant, all at once by bisection.

    They are searched inside the intervals [t_i, t_i+1] (i in ``idx``) where x changes sign.
    """
    lo, hi = t[idx].copy(), t[idx + 1].copy()
    f_lo = x[idx]
    for _ in range(DEFAULTS.root_bisections):
        mid = 0.5 * (lo + hi)
        f_mid = _hermite_at(t, x, dxdt, idx, mid)
        same = np.signbit(f_mid) == np.signbit(f_lo)
        lo = np.where(same, mid, lo)
        f_lo = np.where(same, f_mid, f_lo)
        hi = np.where(same, hi, mid)
    result: FloatArray = 0.5 * (lo + hi)
    return result


def maxima_section(
    rec: Recording, transient_s: float = DEFAULTS.transient_s
) -> Section:
    """φ and φ' at the maxima of φ (φ' = 0 crossings downward).

    This is the autonomous section of §7.3 that works when β barely moves.

    Parameters
    ----------
    rec : Recording
        The recorded run.
    transient_s : float, optional
        The sim time left out at the start [s].
    """
    w = after_transient(rec, transient_s)
    t, phi, phi_d = rec.t[w], rec.phi[w], rec.phi_dot[w]
    if t.size < 3:
        return _empty()
    idx = np.nonzero((phi_d[:-1] > 0) & (phi_d[1:] <= 0))[0]
    phi_dd = np.gradient(phi_d, t)
    tc = _roots(t, phi_d, phi_dd, idx)
    return Section(t=tc, phi=_hermite_at(t, phi, phi_d, idx, tc), phi_dot=np.zeros(tc.size))


# --- what a section says -----------------------------------------------------------------------
def distinct_points(
    phi: FloatArray, phi_dot: FloatArray, res: float = DEFAULTS.distinct_resolution
) -> int:
    """Distinct section points on a (φ, φ') grid of ``res`` (rad, rad/s).

    Parameters
    ----------
    phi : numpy.ndarray
        φ of the section points [rad].
    phi_dot : numpy.ndarray
        φ' of the section points [rad/s].
    res : float, optional
        The grid spacing points are told apart on.
    """
    if phi.size == 0:
        return 0
    cells = np.stack([np.round(phi / res), np.round(phi_dot / res)], axis=1)
    return int(np.unique(cells, axis=0).shape[0])


def period_order(x: FloatArray, max_m: int = DEFAULTS.max_period) -> int | None:
    """The least period m ≤ max_m of a section, or None (§7.3).

    The period is the least m with max ``|x_{k+m} − x_k|`` below ``period_tolerance`` of
    max(ptp, 1°).

    Parameters
    ----------
    x : numpy.ndarray
        A coordinate of the section points, in order.
    max_m : int, optional
        The longest period looked for.
    """
    if x.size < 2 * max_m + 2:
        max_m = max(1, x.size // 2 - 1)
    if x.size < 4:
        return None
    tol = DEFAULTS.period_tolerance * max(float(np.ptp(x)), math.radians(1.0))
    for m in range(1, max_m + 1):
        if np.max(np.abs(x[m:] - x[:-m])) < tol:
            return m
    return None


# --- sections of a batch as it is stepped ------------------------------------------------------
@dataclass(frozen=True)
class StreamedSections:
    """Per row: the extremes and the standard deviation of φ after the transient.

    It also holds each row's section: the external clock where the row is forced (``forced``),
    the maxima of φ (φ' = 0 there) where it is not.
    """

    max_abs_phi: FloatArray
    min_phi: FloatArray
    max_phi: FloatArray
    std_phi: FloatArray
    sec_phi: FloatArray  # (M, max_sections), valid up to sec_n
    sec_phi_dot: FloatArray
    sec_n: npt.NDArray[np.int64]
    forced: npt.NDArray[np.bool_]


@numba.njit(cache=True, parallel=True, error_model="numpy")
def _scan(
    step0: int, dt: float, count: npt.NDArray[np.int64], x: FloatArray, dx: FloatArray,
    omega: FloatArray, window: int, stats: FloatArray, sec_phi: FloatArray,
    sec_phid: FloatArray, sec_n: npt.NDArray[np.int64], carry: FloatArray, next_k: FloatArray,
) -> None:
    """Fold one chunk of samples into the rows' statistics and sections.

    The samples are φ, φ' and their derivatives at step starts. ``stats[m]`` = (max ``|φ|``,
    min φ, max φ, n, φ_ref, Σ(φ − φ_ref), Σ(φ − φ_ref)²), shifted by the first φ so that the
    variance does not cancel. ``carry[m]`` is the last sample seen (its step first, −1 if
    none), so that the step across two chunks is not lost; ``next_k[m]`` the next section's k.
    An unforced row's section points are the maxima of φ: where φ' falls through zero, located
    on the Hermite interpolant of φ' by bisection, as :func:`maxima_section` locates them.
    """
    max_sec = sec_phi.shape[1]
    for m in numba.prange(x.shape[0]):
        n = count[m]
        if n == 0:
            continue
        period = 2.0 * math.pi / omega[m] if omega[m] > 0.0 else 0.0
        c_step, phi0, phid0, phidd0 = carry[m, 0], carry[m, 1], carry[m, 2], carry[m, 3]
        abs_max, lo, hi = stats[m, 0], stats[m, 1], stats[m, 2]
        n_stat, ref, s1, s2 = stats[m, 3], stats[m, 4], stats[m, 5], stats[m, 6]
        for i in range(n):
            step = step0 + i
            phi1, phid1, phidd1 = x[m, i, 0], x[m, i, 1], dx[m, i, 1]
            if c_step + 1.0 == step and step >= window:  # the step from c_step to step
                abs_max = max(abs_max, abs(phi1))
                lo = min(lo, phi1)
                hi = max(hi, phi1)
                if n_stat == 0.0:
                    ref = phi1
                n_stat += 1.0
                s1 += phi1 - ref
                s2 += (phi1 - ref) * (phi1 - ref)
                if period > 0.0 and sec_n[m] < max_sec:
                    t0 = c_step * dt
                    if next_k[m] < 0.0:  # the first section time at or after the window
                        next_k[m] = math.ceil(t0 / period - 1e-9)
                    tk = next_k[m] * period
                    if tk <= t0 + dt * (1.0 + 1e-9):
                        next_k[m] += 1.0
                        s = min(max((tk - t0) / dt, 0.0), 1.0)
                        sec_phi[m, sec_n[m]] = hermite(phi0, phid0, phi1, phid1, s, dt)
                        sec_phid[m, sec_n[m]] = hermite(phid0, phidd0, phid1, phidd1, s, dt)
                        sec_n[m] += 1
                elif period == 0.0 and phid0 > 0.0 and phid1 <= 0.0 and sec_n[m] < max_sec:
                    lo_s, hi_s = 0.0, 1.0
                    for _ in range(ROOT_BISECTIONS):
                        mid = 0.5 * (lo_s + hi_s)
                        if hermite(phid0, phidd0, phid1, phidd1, mid, dt) > 0.0:
                            lo_s = mid
                        else:
                            hi_s = mid
                    sec_phi[m, sec_n[m]] = hermite(phi0, phid0, phi1, phid1, 0.5 * (lo_s + hi_s),
                                                   dt)
                    sec_phid[m, sec_n[m]] = 0.0
                    sec_n[m] += 1
            c_step, phi0, phid0, phidd0 = step, phi1, phid1, phidd1
        carry[m, 0], carry[m, 1], carry[m, 2], carry[m, 3] = c_step, phi0, phid0, phidd0
        stats[m, 0], stats[m, 1], stats[m, 2] = abs_max, lo, hi
        stats[m, 3], stats[m, 4], stats[m, 5], stats[m, 6] = n_stat, ref, s1, s2


class SectionStream:
    """Sections and extremes of every row of ``batch`` from step ``window`` on.

    Advance the batch with :meth:`advance` from step ``window − 1`` (the first window step
    needs its start sample); :meth:`result` adds the final states to the extremes.

    Parameters
    ----------
    batch : BatchStepper
        The runs, stepped by :meth:`advance` only.
    omega_radps : numpy.ndarray
        The forcing frequency of each row [rad/s] (its external section's clock; 0: none).
    window : int
        The step from which samples count (the end of the transient).
    max_sections : int
        The most section points kept per row.
    chunk_steps : int
        The most steps one :meth:`advance` takes.
    """

    def __init__(self, batch: BatchStepper, omega_radps: FloatArray, *, window: int,
                 max_sections: int, chunk_steps: int) -> None:
        m = batch.size
        self.batch = batch
        self.window = window
        self.omega = np.ascontiguousarray(np.broadcast_to(omega_radps, (m,)), dtype=np.float64)
        self.buffer = batch.sample_buffer(STREAM_LABELS, chunk_steps)
        self.stats = np.zeros((m, 7))
        self.stats[:, 1] = np.inf
        self.stats[:, 2] = -np.inf
        self.sec_phi = np.zeros((m, max_sections))
        self.sec_phi_dot = np.zeros((m, max_sections))
        self.sec_n = np.zeros(m, dtype=np.int64)
        self.carry = np.full((m, 4), -1.0)
        self.next_k = np.full(m, -1.0)

    @property
    def chunk_steps(self) -> int:
        """The steps one advance of the batch samples at most."""
        return self.buffer.capacity

    def advance(self, nsteps: int) -> None:
        """Advance the batch ``nsteps`` (≤ ``chunk_steps``) steps, folding in its samples.

        Parameters
        ----------
        nsteps : int
            How many steps to take (at most :attr:`chunk_steps`).
        """
        buf: SampleBuffer = self.buffer
        self.batch.advance(nsteps, record=buf)
        _scan(buf.step0, self.batch.dt, buf.count, buf.x, buf.dx, self.omega, self.window,
              self.stats, self.sec_phi, self.sec_phi_dot, self.sec_n, self.carry, self.next_k)

    def result(self) -> StreamedSections:
        """The statistics (with the rows' final states) and the sections so far."""
        st = self.stats.copy()
        if self.batch.step_count >= self.window:
            a = self.batch.alive
            phi = self.batch.current_state()[a, self.batch.state_labels.index("phi")]
            ref = np.where(st[a, 3] == 0.0, phi, st[a, 4])
            st[a] = np.stack([np.maximum(st[a, 0], np.abs(phi)), np.minimum(st[a, 1], phi),
                              np.maximum(st[a, 2], phi), st[a, 3] + 1.0, ref,
                              st[a, 5] + (phi - ref), st[a, 6] + (phi - ref) ** 2], axis=1)
        n = np.maximum(st[:, 3], 1.0)
        std = np.sqrt(np.maximum(st[:, 6] / n - (st[:, 5] / n) ** 2, 0.0))
        return StreamedSections(st[:, 0], st[:, 1], st[:, 2], std, self.sec_phi,
                                self.sec_phi_dot, self.sec_n, self.omega > 0.0)
