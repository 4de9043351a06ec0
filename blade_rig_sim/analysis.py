"""Offline analysis of a run (a bag or a ``simulate`` npz): sections, spectra, classification.

MODEL.md §7.3 made executable: Poincaré sections with the external clock (sin Ωt = 0,
cos Ωt > 0) and the internal clock (β = 0 crossings), both located on cubic Hermite
interpolants of the recorded states and rates; the motion class (static / periodic-m /
quasi-periodic / chaotic / divergent) with its evidence, the largest Lyapunov exponent by
Benettin's method, re-simulating from the recorded configuration.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from mcap.exceptions import McapError

from blade_rig_sim.bagio import CONFIG_METADATA, BagError, find_mcap, iter_messages, read_metadata
from blade_rig_sim.chunkscan import iter_batches, message_counts
from blade_rig_sim.messages import decode, decode_joint_states
from blade_rig_sim.params import SimConfig, config_from_values
from blade_rig_sim.stepper import Stepper, Trajectory

FloatArray = npt.NDArray[np.float64]

#: §7.3 thresholds
TRANSIENT_S = 10.0
STATIC_STD_RAD = 1e-6
PERIOD_TOLERANCE = 1e-3
MAX_PERIOD = 32
DISTINCT_RESOLUTION = 1e-3
CHAOS_DISTINCT_FRACTION = 0.2
MIN_PROXY_POINTS = 200  # fewer section points cannot tell chaos from a long period
LYAPUNOV_THRESHOLD = 0.05
LYAPUNOV_OFFSET = 1e-8
LYAPUNOV_SETTLE_FRACTION = 5  # the first periods/5 renormalisations are not averaged


@dataclass
class Recording:
    """The rig's signals on a common sim-time base."""

    t: FloatArray
    beta: FloatArray
    beta_dot: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    alpha: FloatArray  # (n, N) per strip [rad]
    cl: FloatArray  # (n, N)
    cm: FloatArray  # (n, N)
    theta_con: FloatArray
    config: SimConfig | None
    omega_radps: float
    diverged: bool = False
    commanded: bool = False  # external pitch commands acted on the run
    source: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def phi_a(self) -> float:
        return self.config.model.freeplay.phi_a_rad if self.config else math.radians(1.0)

    @classmethod
    def from_trajectory(cls, traj: Trajectory, source: str = "") -> Recording:
        n = traj.config.model.n_strips
        out = traj.outputs
        return cls(
            t=traj.t, beta=traj.beta, beta_dot=traj.states[:, 0], phi=traj.phi,
            phi_dot=traj.phi_dot, alpha=out[:, :n], cl=out[:, n:2 * n], cm=out[:, 2 * n:3 * n],
            theta_con=traj.output("theta_con"), config=traj.config,
            omega_radps=traj.config.operating.omega_radps, diverged=traj.diverged_at is not None,
            source=source,
        )


def load_recording(path: str | Path) -> Recording:
    """Load a rig bag (directory or .mcap) or a ``blade-rig simulate`` npz."""
    p = Path(path)
    if p.suffix == ".npz":
        if not p.exists():
            raise BagError(f"no such file: {p}")
        try:
            return Recording.from_trajectory(Trajectory.load_npz(p), str(p))
        except (KeyError, ValueError, OSError) as exc:
            raise BagError(f"{p} is not a blade-rig simulate output ({exc})") from None
    streams, omega_cmds, commanded = _read_streams(p)
    joints = streams["/joint_states"]
    if joints["t"].size == 0:
        found = sorted(_topics_of(p))
        if not found:
            raise BagError(f"{p} is empty")
        raise BagError(f"{p} has no rig topics (/joint_states); it has {', '.join(found)}")
    t = joints["t"]
    aero = streams["/aero/coefficients"]
    if aero["t"].size == 0:  # a recording of the joint states alone
        aero = {"t": t, "position": np.full((t.size, 2), np.nan),
                "velocity": np.full((t.size, 2), np.nan), "effort": np.full((t.size, 2), np.nan)}
    pitch = streams["/pitch/applied"]
    # align the streams on the joint-state stamps (the rig stamps all three alike)
    ia = _align(aero["t"], t)
    metadata = read_metadata(p)
    raw = metadata.get(CONFIG_METADATA, {}).get("values")
    config = config_from_values(json.loads(raw)) if raw else None
    omega = config.operating.omega_radps if config else 0.0
    if omega_cmds:  # the law in force at the end of the run
        omega = omega_cmds[-1]
    n = aero["position"].shape[1] - 1
    theta = (pitch["position"][_align(pitch["t"], t), 0] if pitch["t"].size
             else np.full(t.size, np.nan))
    return Recording(
        t=t, beta=joints["position"][:, 0], phi=joints["position"][:, 1],
        beta_dot=joints["velocity"][:, 0], phi_dot=joints["velocity"][:, 1],
        alpha=aero["position"][ia, :n], cl=aero["velocity"][ia, :n], cm=aero["effort"][ia, :n],
        theta_con=theta, config=config, omega_radps=omega,
        diverged="diverged_at_s" in metadata.get("blade_rig_events", {}),
        commanded=commanded, source=str(p),
    )


def _align(ts: FloatArray, t: FloatArray) -> slice | npt.NDArray[np.intp]:
    """Indices of ``ts`` at the stamps ``t``: a plain slice (no copy) when they coincide."""
    if ts.size == t.size and np.array_equal(ts, t):
        return slice(None)
    idx: npt.NDArray[np.intp] = np.searchsorted(ts, t).clip(0, ts.size - 1)
    return idx


_JOINT_TOPICS = ("/joint_states", "/aero/coefficients", "/pitch/applied")


class _Stream:
    """One JointState topic's columns, preallocated from the bag's message counts."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.filled = 0
        self.cols: dict[str, FloatArray] = {}

    def add(self, part: dict[str, FloatArray]) -> None:
        n = part["t"].size
        if not self.cols:
            self.cols = {k: np.empty((self.count, *v.shape[1:])) for k, v in part.items()}
        if self.filled + n > self.count:
            raise BagError("the bag holds more messages than its summary says")
        for k, v in part.items():
            self.cols[k][self.filled:self.filled + n] = v
        self.filled += n

    def arrays(self) -> dict[str, FloatArray]:
        if not self.cols:
            return {"t": np.empty(0), "position": np.empty((0, 1))}
        cols = {k: v[:self.filled] for k, v in self.cols.items()}
        if np.all(np.diff(cols["t"]) >= 0):
            return cols
        order = np.argsort(cols["t"], kind="stable")
        return {k: v[order] for k, v in cols.items()}


def _read_streams(
    path: Path,
) -> tuple[dict[str, dict[str, FloatArray]], list[float], bool]:
    """Decode the rig's JointState topics chunk by chunk into preallocated columns, and the
    Ω commands."""
    omega: list[float] = []
    file = find_mcap(path)
    try:
        counts = message_counts(file)
        commanded = counts.get("/pitch_command", 0) > 0
        streams = {t: _Stream(counts.get(t, 0)) for t in _JOINT_TOPICS}
        for batch in iter_batches(file, (*_JOINT_TOPICS, "/swashplate")):
            if batch.topic == "/swashplate":
                rows = batch.rows if isinstance(batch.rows, list) else [
                    r.tobytes() for r in batch.rows]
                omega += [float(decode(r, batch.msgtype).data[2]) for r in rows]  # type: ignore[attr-defined]
            else:
                streams[batch.topic].add(decode_joint_states(batch.rows))
    except (McapError, ValueError, EOFError, OSError) as exc:
        raise BagError(f"{file} is damaged or truncated ({type(exc).__name__}: {exc}); "
                       f"try 'blade-rig bag repair {path}'") from None
    return {t: s.arrays() for t, s in streams.items()}, omega, commanded


def _topics_of(path: Path) -> set[str]:
    return {m.topic for m in iter_messages(path)}


# --- sections ------------------------------------------------------------------------------------
def _window(rec: Recording, transient_s: float) -> slice:
    """The samples after the transient (at most the first half is discarded): a view."""
    start = min(transient_s, 0.5 * float(rec.t[-1] - rec.t[0]))
    return slice(int(np.searchsorted(rec.t, rec.t[0] + start)), None)


def _hermite(t: FloatArray, x: FloatArray, dxdt: FloatArray, tq: FloatArray) -> FloatArray:
    """The cubic Hermite interpolant of (t, x, x') at ``tq`` — what
    ``scipy.interpolate.CubicHermiteSpline`` gives, without building it over the whole run."""
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, t.size - 2)
    return _hermite_on(t, x, dxdt, i, tq)


def _hermite_on(
    t: FloatArray, x: FloatArray, dxdt: FloatArray, i: npt.NDArray[np.intp], tq: FloatArray
) -> FloatArray:
    h = t[i + 1] - t[i]
    s = (tq - t[i]) / h
    s2, s3 = s * s, s * s * s
    result: FloatArray = ((2 * s3 - 3 * s2 + 1) * x[i] + (s3 - 2 * s2 + s) * h * dxdt[i]
                          + (-2 * s3 + 3 * s2) * x[i + 1] + (s3 - s2) * h * dxdt[i + 1])
    return result


def external_section(rec: Recording, transient_s: float = TRANSIENT_S) -> dict[str, FloatArray]:
    """States at t_k = 2πk/Ω (sin Ωt = 0, cos Ωt > 0), by cubic Hermite interpolation (§7.3)."""
    if rec.omega_radps <= 0:
        return {"t": np.empty(0), "phi": np.empty(0), "phi_dot": np.empty(0),
                "beta": np.empty(0), "beta_dot": np.empty(0)}
    w = _window(rec, transient_s)
    t = rec.t[w]
    period = 2 * math.pi / rec.omega_radps
    k = np.arange(math.ceil(t[0] / period), math.floor(t[-1] / period) + 1)
    tk = k * period
    phi, phi_d, beta, beta_d = rec.phi[w], rec.phi_dot[w], rec.beta[w], rec.beta_dot[w]
    return {
        "t": tk,
        "phi": _hermite(t, phi, phi_d, tk),
        "phi_dot": _hermite(t, phi_d, np.gradient(phi_d, t), tk),
        "beta": _hermite(t, beta, beta_d, tk),
        "beta_dot": _hermite(t, beta_d, np.gradient(beta_d, t), tk),
        "alpha_tip": np.interp(tk, t, rec.alpha[w, -1]),
        "cl_tip": np.interp(tk, t, rec.cl[w, -1]),
    }


def internal_section(
    rec: Recording, transient_s: float = TRANSIENT_S, *, upward_only: bool = False
) -> dict[str, FloatArray]:
    """States at the β = 0 crossings (both directions unless ``upward_only``), located on the
    Hermite interpolant of (β, β')."""
    w = _window(rec, transient_s)
    t = rec.t[w]
    beta = rec.beta[w]
    sign = np.signbit(beta)
    idx = np.nonzero(sign[1:] != sign[:-1])[0]
    if upward_only:
        idx = idx[rec.beta_dot[w][idx] > 0]
    tc = _roots(t, beta, rec.beta_dot[w], idx)
    phi_d = rec.phi_dot[w]
    return {
        "t": tc,
        "phi": _hermite_on(t, rec.phi[w], phi_d, idx, tc),
        "phi_dot": _hermite_on(t, phi_d, np.gradient(phi_d, t), idx, tc),
    }


def _roots(
    t: FloatArray, x: FloatArray, dxdt: FloatArray, idx: npt.NDArray[np.intp]
) -> FloatArray:
    """Zeros of the Hermite interpolant inside the intervals [t_i, t_i+1] (i in ``idx``) where
    x changes sign, all at once by bisection (to ~1e-15 s)."""
    lo, hi = t[idx].copy(), t[idx + 1].copy()
    f_lo = x[idx]
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        f_mid = _hermite_on(t, x, dxdt, idx, mid)
        same = np.signbit(f_mid) == np.signbit(f_lo)
        lo = np.where(same, mid, lo)
        f_lo = np.where(same, f_mid, f_lo)
        hi = np.where(same, hi, mid)
    result: FloatArray = 0.5 * (lo + hi)
    return result


def maxima_section(rec: Recording, transient_s: float = TRANSIENT_S) -> dict[str, FloatArray]:
    """φ and φ' at the maxima of φ (φ' = 0 crossings downward): the autonomous section of §7.3
    that works when β barely moves."""
    w = _window(rec, transient_s)
    t, phi, phi_d = rec.t[w], rec.phi[w], rec.phi_dot[w]
    idx = np.nonzero((phi_d[:-1] > 0) & (phi_d[1:] <= 0))[0]
    phi_dd = np.gradient(phi_d, t)
    tc = _roots(t, phi_d, phi_dd, idx)
    return {"t": tc, "phi": _hermite_on(t, phi, phi_d, idx, tc),
            "phi_dot": np.zeros(tc.size)}


def distinct_points(phi: FloatArray, phi_dot: FloatArray, res: float = DISTINCT_RESOLUTION) -> int:
    """Distinct section points on a (φ, φ') grid of ``res`` (rad, rad/s)."""
    if phi.size == 0:
        return 0
    cells = np.stack([np.round(phi / res), np.round(phi_dot / res)], axis=1)
    return int(np.unique(cells, axis=0).shape[0])


def period_order(x: FloatArray, max_m: int = MAX_PERIOD) -> int | None:
    """The least m ≤ max_m with max|x_{k+m} − x_k| < 1e-3·max(ptp, 1°), or None (§7.3)."""
    if x.size < 2 * max_m + 2:
        max_m = max(1, x.size // 2 - 1)
    if x.size < 4:
        return None
    tol = PERIOD_TOLERANCE * max(float(np.ptp(x)), math.radians(1.0))
    for m in range(1, max_m + 1):
        if np.max(np.abs(x[m:] - x[:-m])) < tol:
            return m
    return None


# --- Lyapunov ------------------------------------------------------------------------------------
def lyapunov_direction(n: int) -> FloatArray:
    """The unit offset of Benettin's companion: fixed, so that every run gives the same λ1."""
    d = np.random.default_rng(0).standard_normal(n)
    return d / np.linalg.norm(d)


def largest_lyapunov(
    config: SimConfig, *, transient_s: float = TRANSIENT_S, periods: int = 500,
    renorm_s: float | None = None,
) -> float:
    """λ1 [1/s] by Benettin: a companion offset by 1e-8 in the full state, renormalised every
    forcing period (or 0.1 s unforced), averaged over ``periods`` renormalisations (§7.3)."""
    omega = config.operating.omega_radps
    interval = renorm_s or (2 * math.pi / omega if omega > 0 else 0.1)
    steps = max(1, round(interval / config.dt_s))
    base = Stepper(config)
    if not base.advance(round(transient_s / config.dt_s)):
        return math.inf
    comp = Stepper(config)
    comp.q[:] = base.q
    comp.step_count = base.step_count
    comp.q += LYAPUNOV_OFFSET * lyapunov_direction(base.q.size)
    total = 0.0
    settle = periods // LYAPUNOV_SETTLE_FRACTION  # let the offset align with the leading direction
    for k in range(settle + periods):
        if not (base.advance(steps) and comp.advance(steps)):
            return math.inf
        diff = comp.q - base.q
        dist = float(np.linalg.norm(diff))
        if dist == 0.0:
            return -math.inf
        if k >= settle:
            total += math.log(dist / LYAPUNOV_OFFSET)
        comp.q[:] = base.q + diff * (LYAPUNOV_OFFSET / dist)
    return total / (periods * steps * config.dt_s)


# --- the summary ---------------------------------------------------------------------------------
def dominant_frequencies(t: FloatArray, x: FloatArray, count: int = 3) -> list[float]:
    """The ``count`` strongest spectral peaks [Hz] (Hann window)."""
    if x.size < 16:
        return []
    dt = float(np.median(np.diff(t)))
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    freqs = np.fft.rfftfreq(x.size, dt)
    peaks = [i for i in range(1, spec.size - 1) if spec[i - 1] < spec[i] >= spec[i + 1]]
    best = sorted(peaks, key=lambda i: spec[i], reverse=True)[:count]
    return [round(float(freqs[i]), 3) for i in best]


def classify(
    rec: Recording, *, transient_s: float = TRANSIENT_S, lyapunov: bool = True
) -> dict[str, Any]:
    """The motion class of §7.3 and its evidence: static, periodic-m, quasi-periodic, chaotic,
    divergent, or unresolved (too few section points for the proxy and no re-simulation)."""
    evidence: dict[str, Any] = {}
    w = _window(rec, transient_s)
    phi = rec.phi[w]
    limits = (math.pi / 2, math.pi / 4) if rec.config is None else (
        rec.config.phi_max_rad, rec.config.beta_max_rad)
    if (rec.diverged or not np.all(np.isfinite(rec.phi)) or np.max(np.abs(rec.phi)) > limits[0]
            or np.max(np.abs(rec.beta)) > limits[1]):
        return {"class": "divergent", "evidence": evidence}
    evidence["phi_std_rad"] = float(np.std(phi))
    if evidence["phi_std_rad"] < STATIC_STD_RAD:
        return {"class": "static", "evidence": evidence}
    if rec.omega_radps > 0:
        sec = external_section(rec, transient_s)
        evidence["clock"] = "external"
    else:
        sec = maxima_section(rec, transient_s)
        evidence["clock"] = "internal (φ' = 0 maxima)"
    evidence["section_points"] = int(sec["phi"].size)
    evidence["distinct_points"] = distinct_points(sec["phi"], sec["phi_dot"])
    if rec.omega_radps > 0:
        m = period_order(sec["phi"])
    else:  # autonomous: the section collapses to at most MAX_PERIOD clusters (§7.3)
        clusters = evidence["distinct_points"]
        m = clusters if 0 < clusters <= MAX_PERIOD else None
    if m is not None:
        return {"class": f"periodic-{m}", "evidence": evidence}
    if rec.commanded:
        evidence["note"] = "externally commanded: the recorded parameters cannot re-simulate it"
    if lyapunov and rec.config is not None and not rec.commanded:
        lam = largest_lyapunov(rec.config, transient_s=transient_s)
        evidence["lyapunov_per_s"] = lam
        cls = "chaotic" if lam > LYAPUNOV_THRESHOLD else "quasi-periodic"
    else:
        evidence["lyapunov_per_s"] = None
        evidence["proxy"] = "distinct section points (no re-simulation)"
        if evidence["section_points"] < MIN_PROXY_POINTS:
            return {"class": "unresolved", "evidence": evidence}
        diffuse = evidence["distinct_points"] > CHAOS_DISTINCT_FRACTION * evidence["section_points"]
        cls = "chaotic" if diffuse else "quasi-periodic"
    return {"class": cls, "evidence": evidence}


def summarize(
    rec: Recording, *, transient_s: float = TRANSIENT_S, lyapunov: bool = True,
    window_fraction: float = 0.3,
) -> dict[str, Any]:
    """μ, μ_pp (last 30 %), dominant frequencies and the motion class."""
    n = rec.t.size
    last = slice(int(n * (1 - window_fraction)), n)
    phi = rec.phi[last]
    result = classify(rec, transient_s=transient_s, lyapunov=lyapunov)
    divergent = result["class"] == "divergent"

    def num(x: float) -> float | None:
        return None if divergent or not math.isfinite(x) else round(x, 6)

    return {
        "source": rec.source,
        "duration_s": float(rec.t[-1] - rec.t[0]),
        "samples": int(n),
        "omega_radps": rec.omega_radps,
        "mu": num(float(np.max(np.abs(phi)) / rec.phi_a)),
        "mu_pp": num(float(0.5 * np.ptp(phi) / rec.phi_a)),
        "dominant_hz": {"phi": dominant_frequencies(rec.t[last], phi),
                        "beta": dominant_frequencies(rec.t[last], rec.beta[last])},
        "class": result["class"],
        "evidence": result["evidence"],
        "parameters": dict(rec.config.values) if rec.config else None,
    }
