"""``blade-rig paper``: the paper's figures and its claims (MODEL.md §7), reproduced or not.

Writes ``report.md`` (each figure with its grid and wall time), one PNG per figure of the paper
and ``claims.json`` (id, the paper's statement, our numbers, a verdict). Sweeps and maps run on
the batched stepper (:mod:`blade_rig_sim.sweeps`), on this machine's cores or on a dask cluster;
``quick`` uses coarse grids.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from blade_rig_sim.analysis.amplitude import run_amplitude, steady_window, window_amplitude
from blade_rig_sim.analysis.classify import Classification
from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.recording import Recording
from blade_rig_sim.analysis.sections import (
    Section,
    after_transient,
    external_section,
    internal_section,
)
from blade_rig_sim.analysis.summary import classify
from blade_rig_sim.errors import InputError
from blade_rig_sim.files import atomic_output, output_dir, write_text
from blade_rig_sim.model import flutter
from blade_rig_sim.model.airfoil import static_curves
from blade_rig_sim.model.freeplay import net_static_moment, static_equilibria
from blade_rig_sim.model.onera_sets import ONERA_SETS
from blade_rig_sim.model.onera_sets import onera_set as onera_set_named
from blade_rig_sim.model.params import PARAMETERS, UNFORCED, Case, ParamValue, SimConfig, preset
from blade_rig_sim.report import calibration
from blade_rig_sim.report.nearest import Finding, Neighbourhood, nearest, with_evidence
from blade_rig_sim.report.sweeps import SweepJob, SweepResult, run
from blade_rig_sim.stepping.simulate import simulate

if TYPE_CHECKING:
    from distributed import Client

DEG = 180 / math.pi


VERDICTS = ("reproduced", "reproduced-at-offset", "differs", "not evaluated")


@dataclass
class Claim:
    id: str
    statement: str
    ours: dict[str, Any]
    verdict: str  # reproduced | reproduced-at-offset | differs | not evaluated
    detail: str = ""
    nearest: dict[str, Any] | None = None  # where the behaviour appears, for a claim that differs


@dataclass
class Report:
    out: Path
    quick: bool
    client: Client | None = None
    sensitivity: bool = False
    overrides: dict[str, ParamValue] = field(default_factory=dict)  # on every configuration
    claims: list[Claim] = field(default_factory=list)
    figures: list[tuple[str, Path]] = field(default_factory=list)
    grids: dict[str, list[str]] = field(default_factory=dict)  # figure file stem → grid notes
    timings: list[tuple[str, float]] = field(default_factory=list)
    sections: list[str] = field(default_factory=list)  # Markdown after the claims table
    _memo: dict[Any, Any] = field(default_factory=dict)

    def claim(self, cid: str, statement: str, ok: bool | None, detail: str = "",
              search: Callable[[], Finding] | None = None, **ours: Any) -> None:
        """Record a claim; one that differs and has a ``search`` gets the nearest setting where
        the paper's behaviour appears (verdict ``reproduced-at-offset``), or "not found"."""
        verdict = "not evaluated" if ok is None else ("reproduced" if ok else "differs")
        found = search() if search is not None and ok is False else None
        if found is not None:
            verdict = "reproduced-at-offset" if found.found else "differs"
            detail = f"{detail}; {found.summary()}" if detail else found.summary()
        self.claims.append(Claim(cid, statement, _plain(ours), verdict, detail,
                                 None if found is None else _plain(found.as_dict())))

    def figure(self, name: str, title: str, fig: Figure, grid: str = "") -> None:
        path = self.out / f"{name}.png"
        fig.suptitle(title)
        with atomic_output(path) as tmp:
            fig.savefig(tmp, dpi=100)
        plt.close(fig)
        self.figures.append((title, path))
        if grid:
            self.grids.setdefault(name, []).append(grid)

    def preset(self, case: Case, **kw: ParamValue) -> SimConfig:
        """The case with the report's overrides, then the figure's own settings."""
        return preset(case, **{**self.overrides, **kw})

    def trajectory(self, case: Case, duration: float, **kw: ParamValue) -> Recording:
        return Recording.from_trajectory(simulate(self.preset(case, **kw), duration))

    def sweep(self, config: SimConfig, **kw: Any) -> SweepResult:
        return self.sweeps([SweepJob.of(config, **kw)])[0]

    def sweeps(self, jobs: list[SweepJob]) -> list[SweepResult]:
        return run(jobs, client=self.client, progress=not self.quick)

    def memo(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per report (results that two figures share)."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    def conv(v: Any) -> Any:
        if isinstance(v, (np.floating, float)):
            return None if not math.isfinite(float(v)) else round(float(v), 5)
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (list, tuple, np.ndarray)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return _plain(v)
        return v
    return {k: conv(v) for k, v in d.items()}


# --- searches: where a claim that differs does hold (report/nearest.py) -------------------------
def _product(**axes: npt.ArrayLike) -> dict[str, npt.NDArray[np.float64]]:
    """Every combination of the axes, flattened (the first axis slowest)."""
    grids = np.meshgrid(*(np.atleast_1d(np.asarray(a, np.float64)) for a in axes.values()),
                        indexing="ij")
    return {k: g.ravel() for k, g in zip(axes, grids, strict=True)}


def _around(centre: float, step: float, reach: float, lo: float = -math.inf,
            hi: float = math.inf) -> npt.NDArray[np.float64]:
    """centre, centre ± step, … up to ± reach, kept within [lo, hi]."""
    k = np.arange(-round(reach / step), round(reach / step) + 1)
    values = np.round(centre + k * step, 6)
    return values[(values >= lo - 1e-9) & (values <= hi + 1e-9)]


#: Units of distance between settings: 1 m/s of U weighs as 1° of θ0 and as half the paper's
#: initial-condition window (window = 1 is the paper's, 0.5 its central half).
#: Claim A2's limit-cycle amplitude at U = 10 m/s (the paper, MODEL.md §7).
A2_MU = 1.979
#: The analysis thresholds the report states (from DEFAULTS, never typed again).
MOVING, LAMBDA_MIN = DEFAULTS.moving_mu_pp, DEFAULTS.lyapunov_threshold_per_s
UNITS = {"U": 1.0, "theta0_deg": 1.0, "window": 0.5, "phi0": 0.05, "phid0": 5.0}
#: θ0 range of the paper's forced figures.
THETA0_RANGE_DEG = (0.0, 16.0)


def _theta0_axis(paper_deg: float, step: float) -> npt.NDArray[np.float64]:
    """The whole θ0 range of the paper's forced figures every ``step``, and the paper's θ0."""
    return np.union1d(np.arange(THETA0_RANGE_DEG[0], THETA0_RANGE_DEG[1] + 1e-9, step),
                      [paper_deg])


def _forced_search(rep: Report, case: Case, paper: dict[str, float],
                   ics: dict[str, npt.NDArray[np.float64]] | None, **cfg_kw: ParamValue
                   ) -> tuple[Neighbourhood, SweepResult, list[str]]:
    """Chaos of a forced run near the paper's (U, θ0) and, with ``ics``, initial conditions:
    one sweep, each row classified by §7.3 (external clock, λ1)."""
    full = not rep.quick
    if ics is None:  # the whole θ0 range, U a few m/s each way
        axes: dict[str, npt.ArrayLike] = {
            "U": _around(paper["U"], 1.0 if full else 2.0, 3.0 if full else 2.0),
            "theta0_deg": _theta0_axis(paper["theta0_deg"], 1.0 if full else 4.0)}
    else:  # initial conditions, with U each way and θ0 over the whole range, coarser
        axes = {"U": _around(paper["U"], 2.0, 2.0 if full else 0.0),
                "theta0_deg": _theta0_axis(paper["theta0_deg"], 4.0 if full else 16.0),
                **ics}
    grid = _product(**axes)
    rows: dict[str, npt.ArrayLike] = {"airspeed_mps": grid["U"],
                                      "theta0_rad": np.radians(grid["theta0_deg"])}
    if ics is not None:
        rows.update(phi=grid["phi0"], phi_dot=grid["phid0"])
    cfg = rep.preset(case, **cfg_kw)
    res = rep.sweep(cfg, duration_s=110.0 if full else 40.0, transient_s=10.0,
                    lyapunov="undecided", **rows)
    where = Neighbourhood(grid, {k: paper[k] for k in grid}, {k: UNITS[k] for k in grid},
                          f"§7.3 chaotic (external clock, λ1 > {LAMBDA_MIN:g}/s), "
                          f"{110 if full else 40} s runs, 10 s transient")
    return where, res, res.classify()


def _kinds(classes: list[str]) -> npt.NDArray[np.int64]:
    """Map colours: 0 periodic or static, 1 chaotic, 2 divergent, 3 anything else."""
    return np.array([0 if c.startswith("periodic") or c == "static" else
                     1 if c == "chaotic" else 2 if c == "divergent" else 3 for c in classes])


def _map_stats(kind: npt.NDArray[np.int64], x: npt.NDArray[np.float64],
               y: npt.NDArray[np.float64]) -> dict[str, float]:
    """What the claims read from an initial-condition map (x, y: the two ICs)."""
    first = (x > 0) & (y > 0)
    return {"chaotic_fraction": float(np.mean(kind == 1)),
            "divergent_fraction": float(np.mean(kind == 2)),
            "chaotic_in_first_quadrant": float(np.sum((kind == 1) & first)),
            "chaotic_total": float(np.sum(kind == 1)), "points": float(kind.size)}


#: A coarse search map counts as showing chaos only with this many chaotic cells in its window.
MIN_CHAOTIC_CELLS = 3


def _map_search(rep: Report, paper: dict[str, float], maps: dict[str, tuple[str, str, float,
                float]], appears: Callable[[dict[str, dict[str, float]]], bool],
                **cfg_kw: ParamValue) -> Finding:
    """A map claim near the paper's (U, θ0) and in the central half of its IC window: coarse
    maps (8 × 8, or 4 × 4 quick) of 40 s runs with λ1, per setting and window judged by
    ``appears`` on the same statistics as the claim, with at least MIN_CHAOTIC_CELLS chaotic
    cells among its maps (one cell of a coarse map decides nothing)."""
    full = not rep.quick
    n = 8 if full else 4
    settings = _product(U=_around(paper["U"], 1.0 if full else 2.0, 2.0),
                        theta0_deg=_theta0_axis(paper["theta0_deg"], 4.0 if full else 16.0))
    count = settings["U"].size
    g = np.linspace(-1.0, 1.0, n)
    gx, gy = (a.ravel() for a in np.meshgrid(g, g))  # in units of the window's half-widths
    cfg = rep.preset("C", **cfg_kw)
    jobs = []
    for x, y, xr, yr in maps.values():
        ics: dict[str, Any] = {k: 0.0 for k in ("beta", "beta_dot", "phi", "phi_dot")}
        ics[x], ics[y] = np.tile(gx * xr, count), np.tile(gy * yr, count)
        jobs.append(SweepJob.of(cfg, duration_s=40.0, transient_s=10.0, lyapunov="undecided",
                                airspeed_mps=np.repeat(settings["U"], n * n),
                                theta0_rad=np.radians(np.repeat(settings["theta0_deg"], n * n)),
                                **ics))
    kinds = {name: _kinds(res.classify()).reshape(count, n * n)
             for name, res in zip(maps, rep.sweeps(jobs), strict=True)}
    windows = (1.0, 0.5)
    stats = [{name: _map_stats(k[i, inside], gx[inside], gy[inside])
              for name, k in kinds.items()}
             for w in windows for inside in [(np.abs(gx) <= w + 1e-9) & (np.abs(gy) <= w + 1e-9)]
             for i in range(count)]
    where = Neighbourhood(
        {"U": np.tile(settings["U"], len(windows)),
         "theta0_deg": np.tile(settings["theta0_deg"], len(windows)),
         "window": np.repeat(windows, count)},
        {**paper, "window": 1.0}, UNITS,
        f"the claim's own test on {n} × {n} maps of 40 s runs (10 s transient, λ1 where a "
        "cell's section does not decide), "
        f"over the whole IC window and its central half, with ≥ {MIN_CHAOTIC_CELLS} chaotic "
        "cells")
    found = nearest(where, [appears(s) and sum(m["chaotic_total"] for m in s.values())
                            >= MIN_CHAOTIC_CELLS for s in stats])
    return found if found.index is None else with_evidence(found, **stats[found.index])


def _c4(maps: dict[str, dict[str, float]]) -> bool:
    return maps["flap"]["chaotic_fraction"] > maps["pitch"]["chaotic_fraction"]


def _c6(maps: dict[str, dict[str, float]]) -> bool:
    pitch = maps["pitch"]
    first = pitch["chaotic_in_first_quadrant"] / max(pitch["chaotic_total"], 1.0)
    return pitch["chaotic_total"] > 0 and first > 0.5 and maps["flap"]["chaotic_total"] == 0


def _c8(maps: dict[str, dict[str, float]]) -> bool:
    return maps["pitch"]["chaotic_fraction"] > 0.5


def _chaos_evidence(res: SweepResult, classes: list[str], i: int) -> dict[str, Any]:
    return {"motion": classes[i], "lyapunov_per_s": float(res.lyapunov_per_s[i]),
            "section_points": int(res.sec_n[i]), "mu": float(res.mu[i])}




# --- the figures --------------------------------------------------------------------------------
def fig2(rep: Report) -> None:
    model = rep.preset("A").model
    phi = np.radians(np.linspace(-4, 4, 801))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    for ax, theta0 in zip(axes, (0.0, 3.0), strict=True):
        for u in (0.0, 10.0, 15.0, 20.0):
            ax.plot(phi * DEG, net_static_moment(model, phi, u, math.radians(theta0)),
                    label=f"U = {u:g} m/s")
        ax.axhline(0, color="k", lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="M_s − Q(θ0 + φ) [1/s²]", title=f"θ0 = {theta0:g}°")
        ax.legend()
    rep.figure("fig02_static_moment", "Fig. 2 — net static moment with freeplay", fig)
    eq = static_equilibria(model, 10.0, 0.0)
    rep.claim("eq-5.2", "static equilibria φ_p± = ±1.037 φ_a at U = 10, θ0 = 0 (eq. 16)",
              abs(max(eq) / model.freeplay.phi_a_rad - 1.0372) < 1e-3,
              phi_p_over_phi_a=max(eq) / model.freeplay.phi_a_rad)


def _speeds(rep: Report) -> npt.NDArray[np.float64]:
    return np.arange(9.0, 25.0, 1.0 if rep.quick else 0.5)


#: μ below which a case-A run sits at the fold (Figs. 3, 5): the cycle barely outside the gap
#: (μ = 1 at its edge); the LCOs of U ≥ 11 m/s have μ > 2.
FOLD_MU = 1.25


def _lco_points(rep: Report, theta0_deg: float) -> dict[str, SweepResult]:
    """Cases A and C from φ(0) = 0.1 rad at every speed of :func:`_speeds` (Figs. 3 and 5)."""
    def compute() -> dict[str, SweepResult]:
        speeds = _speeds(rep)
        jobs = [SweepJob.of(rep.preset(case, **{**UNFORCED, "theta0_deg": theta0_deg}),
                            duration_s=20.0, transient_s=14.0, airspeed_mps=speeds,
                            phi=np.full(speeds.size, 0.1)) for case in ("A", "C")]
        return dict(zip(("A", "C"), rep.sweeps(jobs), strict=True))
    points: dict[str, SweepResult] = rep.memo(("lco", theta0_deg), compute)
    return points


def _plot_lco_points(ax: Any, speeds: npt.NDArray[np.float64],
                     points: dict[str, SweepResult]) -> None:
    for (case, res), marker in zip(points.items(), ("o", "s"), strict=True):
        ax.plot(speeds[res.lco], res.mu[res.lco], marker, mfc="none",
                label=f"time integration, case {case}")


def _df_curve(rep: Report) -> flutter.DescribingFunctionCurve:
    mu = np.concatenate([np.linspace(1.02, 2.0, 25 if rep.quick else 60),
                         np.geomspace(2.05, 30, 20 if rep.quick else 60)])
    curve: flutter.DescribingFunctionCurve = rep.memo(
        "df", lambda: flutter.describing_function_curve(rep.preset("A").model, mu))
    return curve


def fig3(rep: Report) -> None:
    """DF curves and time-integration LCO points, cases A and C."""
    model = rep.preset("A").model
    curve = _df_curve(rep)
    mu = curve.mu
    speeds = _speeds(rep)
    points = _lco_points(rep, 0.0)
    fig, ax = plt.subplots(figsize=(8, 5.5), layout="constrained")
    ax.plot(curve.flutter_mps, mu, label="U_F (describing function)")
    ax.plot(curve.divergence_mps, mu, label="U_D (describing function)")
    _plot_lco_points(ax, speeds, points)
    lin = flutter.flutter_speed(model)
    ax.axvline(lin, ls="--", color="gray", label=f"linear U_F = {lin:.2f} m/s")
    ax.set(xlabel="U [m/s]", ylabel="μ = φ_L/φ_a", yscale="log", xlim=(0, 55), ylim=(1, 30))
    ax.legend(fontsize=8)
    rep.figure("fig03_flutter_vs_mu", "Fig. 3 — flutter and divergence speed vs μ (θ0 = 0)", fig,
               f"DF: {mu.size} values of μ; time integration: U = {speeds[0]:g}…{speeds[-1]:g} "
               f"m/s every {speeds[1] - speeds[0]:g}, 20 s runs from φ(0) = 0.1, μ over the last "
               "6 s")
    fold_mu, fold_u = curve.fold
    rep.claim("A7", "with freeplay the flutter speed is below the linear one, at every μ",
              bool(np.all(curve.flutter_mps < lin)), fold_mu=fold_mu, fold_u=fold_u,
              linear_flutter_mps=lin)
    df10 = flutter.lco_amplitude(model, 10.0)
    rep.claim("A2-DF", f"describing function at U = 10: μ = {A2_MU:g}", abs(df10 - A2_MU) < 0.02,
              mu=df10)
    current = _current_calibration(rep)
    onset_a, onset_c = current.onset_a_mps, current.variants[0].onset_mps
    rep.claim("C2", "case C critical (LCO-onset) speed above case A's", onset_c > onset_a,
              f"LCO from φ(0) = {calibration.ONSET_PHI0_RAD} rad after "
              f"{calibration.TRANSIENT_S:g} s, on a {speeds[1] - speeds[0]:g} m/s grid",
              onset_A_mps=onset_a, onset_C_mps=onset_c)
    res_a = points["A"]
    band = (speeds >= 12) & (speeds <= 22)
    rep.claim("A3", "U > 13 m/s: LCO (cases A and C), here from φ(0) = 0.1 for U = 12–22",
              bool(np.all((~res_a.diverged[band]) & (res_a.mu_pp[band] > 1.5))),
              mu_pp=res_a.mu_pp[band].tolist(), speeds=speeds[band].tolist())


def _stable_branch(hb: flutter.BiasedBalance, u_linear: float) -> tuple[
        npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(U, μ) of the stable LCO branch, dU_F/dμ > 0: from the largest amplitude down while U
    keeps falling (solutions at the linear U_F, small oscillations about the deflected
    equilibrium, are left out)."""
    keep = hb.airspeed_mps < u_linear - 1e-3
    order = np.argsort(-hb.amplitude_rad[keep])
    u, mu = hb.airspeed_mps[keep][order], hb.mu[keep][order]
    stop = next((i for i in range(1, u.size) if u[i] > u[i - 1]), u.size)
    return u[:stop][::-1], mu[:stop][::-1]


def fig5(rep: Report) -> None:
    """Biased harmonic balance at θ0 = 3° (§6.4) with time-integration points, cases A and C."""
    model = rep.preset("A").model
    theta0 = math.radians(3.0)
    amps = np.radians(np.geomspace(0.02, 25.0, 40 if rep.quick else 120))
    hb_speeds = np.arange(0.5, 30.0, 0.25 if rep.quick else 0.1)
    hb = flutter.biased_balance(model, theta0, amps, hb_speeds)
    lin = flutter.flutter_speed(model)
    u_branch, mu_branch = _stable_branch(hb, lin)
    speeds = _speeds(rep)
    points = _lco_points(rep, 3.0)
    fig, ax = plt.subplots(figsize=(8, 5.5), layout="constrained")
    ax.plot(hb.airspeed_mps, hb.mu, ".", ms=3, color="tab:blue",
            label="harmonic balance with bias: U_F(N1) = U")
    ax.plot(u_branch, mu_branch, "-", color="tab:blue", lw=1, label="its stable branch")
    _plot_lco_points(ax, speeds, points)
    ax.axvline(lin, ls="--", color="gray", label=f"linear U_F = {lin:.2f} m/s")
    u_d = flutter.divergence_speed(model)
    ax.axvline(u_d, ls=":", color="tab:orange",
               label=f"U_D = {u_d:.2f} m/s: with bias the mean deflection φ0 → ∞ there")
    ax.set(xlabel="U [m/s]", ylabel="μ = (|φ0| + A)/φ_a", yscale="log", xlim=(0, 55),
           ylim=(1, 30))
    ax.legend(fontsize=8)
    rep.figure("fig05_flutter_vs_mu_theta3", "Fig. 5 — instability boundary, case A, θ0 = 3°",
               fig, f"harmonic balance: {amps.size} amplitudes × {hb_speeds.size} speeds; time "
               "integration as Fig. 3")
    a3, a0 = points["A"], _lco_points(rep, 0.0)["A"]
    lco3, lco0 = a3.lco, a0.lco
    band = lco3 & (speeds >= 12) & (speeds <= 22)
    hb_error = np.abs(np.interp(speeds[band], u_branch, mu_branch) / a3.mu[band] - 1)
    df_error = np.abs(_df_curve(rep).stable_lco(speeds[band]) / a0.mu[band] - 1)
    worst3 = float(hb_error.max()) if hb_error.size else math.inf
    worst0 = float(df_error.max()) if df_error.size else math.inf
    # at the fold the cycle barely leaves the gap (μ below FOLD_MU) and whether a 20 s run
    # ends on it turns on rounding (MODEL.md §9.2): those speeds are not compared
    decided = (a3.mu >= FOLD_MU) & (a0.mu >= FOLD_MU)
    same_pattern = bool(np.array_equal(lco3 & decided, lco0 & decided)
                        and np.array_equal(a3.diverged, a0.diverged))
    rep.claim("A8", "θ0 = 3°: the time-integration points are similar to Fig. 3's",
              same_pattern and worst3 < worst0 + 0.05,
              "the same speeds give an LCO and divergence as at θ0 = 0 (away from the fold, "
              f"μ ≥ {FOLD_MU}), and over U = 12–22 the biased harmonic balance is as close to "
              "time integration as the describing function is in Fig. 3 (within 5 points)",
              lco_speeds=speeds[lco3].tolist(),
              max_hb_error_theta3=worst3, max_df_error_theta0=worst0,
              mu_theta3=a3.mu[band].tolist(), mu_theta0=a0.mu[band].tolist(),
              not_compared_at_the_fold=speeds[~decided].tolist())


def _search_a4(rep: Report) -> Finding:
    """A4's chaos near the fold: 40 s runs from φ(0) = 0.1 over U, judged as A4 is."""
    speeds = _around(9.5, 0.25 if rep.quick else 0.05, 1.5)
    motions, mus = [], []
    for u in speeds:
        rec = rep.trajectory("A", 40.0, airspeed_mps=float(u), initial__phi_rad=0.1, **UNFORCED)
        motions.append(classify(rec, lyapunov=False).motion)
        mus.append(window_amplitude(rec.phi[rec.last(10.0)], rec.phi_a)[0])
    found = nearest(Neighbourhood({"U": speeds}, {"U": 9.5}, UNITS, "§7.3 chaotic as in A4 "
                                  "(40 s from φ(0) = 0.1, last 10 s)"),
                    [m == "chaotic" for m in motions])
    if found.index is None:
        return found
    return with_evidence(found, motion=motions[found.index], mu=mus[found.index],
                         motions_seen=sorted(set(motions)))


def _search_a2(rep: Report) -> Finding:
    """A2's LCO with μ = A2_MU across the fold: 20 s runs from φ(0) = 0.1 over U."""
    speeds = _around(10.0, 0.1 if rep.quick else 0.02, 1.0)
    res = rep.sweep(rep.preset("A", **UNFORCED), duration_s=20.0, transient_s=14.0,
                    airspeed_mps=speeds, phi=np.full(speeds.size, 0.1))
    found = nearest(Neighbourhood({"U": speeds}, {"U": 10.0}, UNITS, "an LCO (bounded, "
                                  f"μ_pp > {DEFAULTS.lco_mu_pp:g}) with μ within 5 % of "
                                  f"{A2_MU:g}, 20 s runs, μ over the last 6 s"),
                    res.lco & (np.abs(res.mu / A2_MU - 1) < 0.05))
    if found.index is None:
        return found
    return with_evidence(found, mu=float(res.mu[found.index]),
                         mu_pp=float(res.mu_pp[found.index]))


def fig4(rep: Report) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    results = {}
    for ax, u in zip(axes, (9.5, 20.0), strict=True):
        rec = rep.trajectory("A", 40.0, airspeed_mps=u, initial__phi_rad=0.1, **UNFORCED)
        w = rec.last(10.0)
        ax.plot(rec.phi[w] * DEG, rec.phi_dot[w], lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=f"U = {u:g} m/s, φ(0) = 0.1")
        results[u] = (classify(rec, lyapunov=False).motion,
                      window_amplitude(rec.phi[w], rec.phi_a)[0])
    rep.figure("fig04_phase_planes", "Fig. 4 — case A phase planes, last 10 s", fig)
    cls95, mu95 = results[9.5]
    rep.claim("A4", "U = 9.5, φ(0) = 0.1: bounded chaotic motion", cls95 == "chaotic",
              "MODEL.md §9.2 expects this to differ: the fold lies near 10.1 m/s here",
              search=lambda: _search_a4(rep), motion=cls95, mu=mu95)
    cls20, mu20 = results[20.0]
    rep.claim("A5", "U = 20, φ(0) = 0.1: bounded periodic LCO", cls20.startswith("periodic"),
              motion=cls20, mu=mu20)
    a1 = rep.trajectory("A", 20.0, airspeed_mps=10.0, initial__phi_rad=0.03, **UNFORCED)
    mu1 = run_amplitude(a1.phi, a1.phi_a)[0]
    rep.claim("A1", "U = 10, φ(0) ≤ 0.045: static equilibrium, μ ≈ 1.04",
              abs(mu1 - 1.04) < 0.01 and float(np.std(a1.phi[steady_window(a1.t.size)]))
              < DEFAULTS.static_std_rad, mu=mu1)
    mu2 = {}
    for u in (10.0, 10.3):
        a2 = rep.trajectory("A", 20.0, airspeed_mps=u, initial__phi_rad=0.1, **UNFORCED)
        mu2[u] = run_amplitude(a2.phi, a2.phi_a)[0]
    rep.claim("A2", f"U = 10, φ(0) > 0.045: LCO with μ = {A2_MU:g}",
              abs(mu2[10.0] / A2_MU - 1) < 0.05,
              "here the fold lies near 10.1 m/s (MODEL.md §9.1): at U = 10 the run settles on "
              f"φ_p; at 10.3 m/s it is an LCO with μ = {mu2[10.3]:.3f} "
              f"({100 * (mu2[10.3] / A2_MU - 1):+.1f} %)", search=lambda: _search_a2(rep),
              mu=mu2[10.0], mu_at_10_3=mu2[10.3])
    div = rep.trajectory("A", 20.0, airspeed_mps=24.5, initial__phi_rad=0.1, **UNFORCED)
    rep.claim("A6", "U ≥ 24.5: no bounded motion", div.diverged, t_diverged_s=div.t[-1])


def _forced_run(rep: Report, case: Case, **kw: ParamValue) -> tuple[
        Recording, Section, Classification, Figure, Any]:
    """110 s of a forced run from rest (Figs. 6 and 8): the recording, its external-clock
    section, its §7.3 class, and a figure whose left panel is the pitch phase plane of the
    last 5 s; the right panel, returned, is the caller's to draw the section on."""
    rec = rep.trajectory(case, 110.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0, **kw)
    sec = external_section(rec)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    w = rec.last(5.0)
    axes[0].plot(rec.phi[w] * DEG, rec.phi_dot[w], lw=0.4)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title="pitch phase plane, last 5 s")
    axes[1].set(title=f"Poincaré, external clock, {sec.phi.size} points")
    return rec, sec, classify(rec), fig, axes[1]


def fig6(rep: Report) -> None:
    _, sec, summary, fig, ax = _forced_run(rep, "A", airspeed_mps=8.0, theta0_deg=0.0,
                                           theta_s_deg=1.5, freq_hz=10.0)
    ax.plot(sec.phi * DEG, sec.phi_dot, ".", ms=2)
    ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]")
    rep.figure("fig06_forced_case_a", "Fig. 6 — case A forced, U = 8, θs = 1.5°, 10 Hz", fig)
    ev = summary.evidence
    rep.claim("F1", "case A, U = 8, θs = 1.5°, 10 Hz: chaotic, diffuse 1000-point section",
              summary.motion == "chaotic" and (ev.distinct_points or 0) >= 500,
              motion=summary.motion, section_points=ev.section_points,
              distinct_points=ev.distinct_points, lyapunov_per_s=ev.lyapunov_per_s,
              phi_range_deg=[float(sec.phi.min() * DEG), float(sec.phi.max() * DEG)])
    hi = classify(rep.trajectory("A", 60.0, airspeed_mps=22.0, theta0_deg=0.0, theta_s_deg=1.5,
                                 freq_hz=10.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0))
    rep.claim("F2", "near the high flutter speed the forced response is periodic (U = 22 here)",
              hi.motion.startswith("periodic"), motion=hi.motion)


def fig7(rep: Report) -> None:
    """Case B: lowest airspeed with a sustained oscillation from a small disturbance, vs θ0."""
    thetas = np.arange(0.0, 17.0, 4.0 if rep.quick else 1.0)
    speeds = np.arange(14.0, 34.0, 1.0 if rep.quick else 0.5)
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = rep.preset("B", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.01,
                     initial__phi_dot_radps=0.0)
    res = rep.sweep(cfg, duration_s=20.0, transient_s=15.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    unstable = (res.diverged | (res.mu_pp > MOVING)).reshape(tt.shape)
    boundary = np.array([speeds[row].min() if row.any() else np.nan for row in unstable])
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.plot(thetas, boundary, "o-", label="time integration (this rig)")
    ref_t = [0, 4, 8, 10, 11, 12, 13, 14, 16]
    ref_u = [29.1, 28.8, 29.3, 25.0, 22.4, 19.4, 17.7, 17.1, 18.2]
    ax.plot(ref_t, ref_u, "s--", mfc="none", label="linearised boundary (MODEL.md §9.1)")
    ax.set(xlabel="θ0 [deg]", ylabel="U_F [m/s]")
    ax.legend()
    rep.figure("fig07_case_b_boundary", "Fig. 7 — case B instability boundary vs θ0", fig,
               f"{thetas.size} θ0 × {speeds.size} speeds ({speeds[1] - speeds[0]:g} m/s), 20 s "
               f"runs from φ(0) = 0.01; unstable if divergent or μ_pp > {MOVING:g} after 15 s")
    ok = bool(np.isfinite(boundary[0]) and np.nanmin(boundary[thetas >= 12]) < boundary[0])
    rep.claim("B1", "case B flutter boundary falls as θ0 rises", ok,
              theta0_deg=thetas.tolist(), boundary_mps=boundary.tolist())


def fig9(rep: Report) -> None:
    thetas = np.arange(0.0, 17.0, 2.0 if rep.quick else 1.0)
    speeds = np.array([10.0, 14.0, 18.0, 22.0])
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = rep.preset("C", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.05,
                     initial__phi_dot_radps=0.0)
    res = rep.sweep(cfg, duration_s=20.0, transient_s=14.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    mu = res.mu.reshape(tt.shape)
    osc = (res.mu_pp > MOVING).reshape(tt.shape)
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    for j, u in enumerate(speeds):
        line = ax.plot(thetas, np.where(np.isfinite(mu[:, j]), mu[:, j], np.nan), "-",
                       label=f"U = {u:g} m/s")[0]
        ax.plot(thetas[osc[:, j]], mu[osc[:, j], j], "o", color=line.get_color())
    ax.set(xlabel="θ0 [deg]", ylabel="μ", yscale="log")
    ax.legend(title="markers: LCO")
    rep.figure("fig09_mu_vs_theta0", "Fig. 9 — case C: μ vs θ0, φ(0) = 0.05 rad", fig,
               f"{thetas.size} θ0 × {speeds.size} speeds, 20 s runs, μ over the last 6 s")
    grows = bool(np.all(np.diff(mu[:4, 0]) > -1e-6))
    div22 = bool(np.all(~np.isfinite(mu[thetas > 11, -1])))
    rep.claim("C3", "μ grows with θ0 and U; divergent for U ≳ 22 and θ0 > 11°",
              grows and div22, mu_U10=mu[:, 0].tolist(), mu_U22=mu[:, -1].tolist(),
              theta0_deg=thetas.tolist())


_IC_LABELS = {"phi": "φ(0) [rad]", "phi_dot": "φ'(0) [rad/s]", "beta": "β(0) [rad]",
              "beta_dot": "β'(0) [rad/s]"}
_CLASS_COLOURS = {"periodic": "#4c72b0", "chaotic": "#dd8452", "divergent": "#222222",
                  "other": "#bbbbbb"}


def _ic_map(rep: Report, name: str, title: str, cfg: SimConfig, x: str, y: str,
            xr: float, yr: float) -> dict[str, float]:
    n = 12 if rep.quick else 64
    gx, gy = np.linspace(-xr, xr, n), np.linspace(-yr, yr, n)
    xx, yy = np.meshgrid(gx, gy)
    rows: dict[str, npt.ArrayLike] = {k: 0.0 for k in ("beta", "beta_dot", "phi", "phi_dot")}
    rows[x], rows[y] = xx.ravel(), yy.ravel()
    duration = 40.0 if rep.quick else 110.0
    res = rep.sweep(cfg, duration_s=duration, transient_s=10.0, lyapunov="undecided",
                    beta=rows["beta"], beta_dot=rows["beta_dot"], phi=rows["phi"],
                    phi_dot=rows["phi_dot"])
    kind = _kinds(res.classify())
    fig, ax = plt.subplots(figsize=(6.5, 5.5), layout="constrained")
    cmap = ListedColormap(list(_CLASS_COLOURS.values()))
    ax.pcolormesh(gx, gy, kind.reshape(n, n), cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    ax.set(xlabel=_IC_LABELS[x], ylabel=_IC_LABELS[y])
    handles = [Rectangle((0, 0), 1, 1, color=c) for c in _CLASS_COLOURS.values()]
    ax.legend(handles, ["periodic/static", "chaotic", "divergent", "quasi-periodic/other"],
              loc="upper right", fontsize=8)
    rep.figure(name, title, fig, f"{n} × {n} initial conditions, {duration:g} s each, 10 s "
               f"transient; chaotic = not periodic and λ1 > {LAMBDA_MIN:g}/s (Benettin, every "
               "period)")
    return _map_stats(kind, xx.ravel(), yy.ravel())


def fig10_11(rep: Report) -> None:
    cfg = rep.preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)
    windows = {"pitch": ("phi", "phi_dot", 0.8, 80.0), "flap": ("beta", "beta_dot", 0.8, 80.0)}
    pitch = _ic_map(rep, "fig10_ic_map_pitch", "Fig. 10 — case C IC map, pitch (U = 12)", cfg,
                    *windows["pitch"])
    flap = _ic_map(rep, "fig11_ic_map_flap", "Fig. 11 — case C IC map, flap (U = 12)", cfg,
                   *windows["flap"])
    rep.claim("C4", "U = 12, θ0 = 1°, θs = 1.5°, 11 Hz: chaos more sensitive to flap ICs",
              _c4({"pitch": pitch, "flap": flap}), "the §7.3 class per map cell",
              search=lambda: _map_search(rep, {"U": 12.0, "theta0_deg": 1.0}, windows, _c4,
                                         theta_s_deg=1.5, freq_hz=11.0), pitch=pitch, flap=flap)


def fig8(rep: Report) -> None:
    rec, sec, summary, fig, ax = _forced_run(rep, "B", airspeed_mps=20.4, theta0_deg=7.8,
                                             theta_s_deg=3.0, freq_hz=11.0)
    ax.plot(sec.alpha_tip * DEG, sec.cl_tip, ".", ms=2, color="tab:red")
    ax.set(xlabel="α at r̄ = 0.875 [deg]", ylabel="C_l [-]")
    rep.figure("fig08_case_b_forced", "Fig. 8 — case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz",
               fig)
    alpha = rec.alpha[after_transient(rec), -1] * DEG

    def search() -> Finding:
        where, res, classes = _forced_search(rep, "B", {"U": 20.4, "theta0_deg": 7.8}, None,
                                             theta_s_deg=3.0, freq_hz=11.0,
                                             initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
        found = nearest(where, [c == "chaotic" for c in classes])
        if found.index is None:
            return found
        at = rep.trajectory("B", 110.0 if not rep.quick else 40.0,
                            airspeed_mps=found.setting["U"],
                            theta0_deg=found.setting["theta0_deg"], theta_s_deg=3.0,
                            freq_hz=11.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
        tip = at.alpha[after_transient(at), -1] * DEG
        return with_evidence(found, **_chaos_evidence(res, classes, found.index),
                             tip_alpha_range_deg=[float(tip.min()), float(tip.max())])

    rep.claim("B2", "case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz: chaotic; tip α spans −5…28°",
              summary.motion == "chaotic", search=search, motion=summary.motion,
              lyapunov_per_s=summary.evidence.lyapunov_per_s,
              tip_alpha_range_deg=[float(alpha.min()), float(alpha.max())])


def fig13_14(rep: Report) -> None:
    cfg = rep.preset("C", airspeed_mps=16.0, theta0_deg=9.0, theta_s_deg=3.0, freq_hz=11.0)
    windows = {"pitch": ("phi", "phi_dot", 0.8, 80.0), "flap": ("beta", "beta_dot", 0.4, 40.0)}
    pitch = _ic_map(rep, "fig13_ic_map_pitch", "Fig. 13 — case C IC map, pitch (U = 16, "
                    "θ0 = 9°)", cfg, *windows["pitch"])
    flap = _ic_map(rep, "fig14_ic_map_flap", "Fig. 14 — case C IC map, flap (U = 16, θ0 = 9°)",
                   cfg, *windows["flap"])
    rep.claim("C6", "U = 16, θ0 = 9°: pitch-map chaos mostly in the first quadrant; flap map "
              "without chaos", _c6({"pitch": pitch, "flap": flap}),
              search=lambda: _map_search(rep, {"U": 16.0, "theta0_deg": 9.0}, windows, _c6,
                                         theta_s_deg=3.0, freq_hz=11.0),
              pitch=pitch, flap=flap)
    at18 = _ic_map(rep, "fig13b_ic_map_pitch_u18", "Case C IC map, pitch, U = 18 (claim C8)",
                   cfg.with_values(airspeed_mps=18.0), *windows["pitch"])
    rep.claim("C8", "U = 18 in that configuration: chaos dominates", _c8({"pitch": at18}),
              search=lambda: _map_search(rep, {"U": 18.0, "theta0_deg": 9.0},
                                         {"pitch": windows["pitch"]}, _c8, theta_s_deg=3.0,
                                         freq_hz=11.0), pitch=at18)


def fig12_15(rep: Report) -> None:
    for fig_id, claim_id, phi0, phid0, cfg_kw, expect in (
        ("fig12", "C5", 0.1, -5.0, {"airspeed_mps": 12.0, "theta0_deg": 1.0,
                                     "theta_s_deg": 1.5}, 2200),
        ("fig15", "C7", 0.5, 40.0, {"airspeed_mps": 16.0, "theta0_deg": 9.0,
                                     "theta_s_deg": 3.0}, 2372),
    ):
        rec = rep.trajectory("C", 110.0, freq_hz=11.0, initial__phi_rad=phi0,
                             initial__phi_dot_radps=phid0, **cfg_kw)
        sec = internal_section(rec)
        motion = classify(rec).motion
        fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
        ax.plot(sec.phi * DEG, sec.phi_dot, ".", ms=2)
        ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=f"{sec.phi.size} points")
        rep.figure(f"{fig_id}_internal_clock", f"Fig. {fig_id[3:]} — internal clock (β = 0), "
                   f"φ(0) = {phi0}, φ'(0) = {phid0}", fig)
        rep.claim(claim_id, f"internal clock: {expect} points in 100 s, chaotic",
                  motion == "chaotic", search=partial(_search_internal, rep, cfg_kw, phi0, phid0),
                  points=int(sec.phi.size), motion=motion)


def _search_internal(rep: Report, cfg_kw: dict[str, float], phi0: float,
                     phid0: float) -> Finding:
    """C5/C7: chaos near the run's initial condition (and a little off its U, θ0)."""
    reach = (0.1, 10.0) if not rep.quick else (0.05, 5.0)
    where, res, classes = _forced_search(
        rep, "C", {"U": cfg_kw["airspeed_mps"], "theta0_deg": cfg_kw["theta0_deg"],
                   "phi0": phi0, "phid0": phid0},
        {"phi0": _around(phi0, 0.05, reach[0]), "phid0": _around(phid0, 5.0, reach[1])},
        theta_s_deg=cfg_kw["theta_s_deg"], freq_hz=11.0)
    found = nearest(where, [c == "chaotic" for c in classes])
    if found.index is None:
        return found
    s = found.setting
    at = rep.trajectory("C", 110.0, freq_hz=11.0, airspeed_mps=s["U"], theta0_deg=s["theta0_deg"],
                        theta_s_deg=cfg_kw["theta_s_deg"], initial__phi_rad=s["phi0"],
                        initial__phi_dot_radps=s["phid0"])
    return with_evidence(found, **_chaos_evidence(res, classes, found.index),
                         internal_clock_points=int(internal_section(at).phi.size))


#: Variants of the limiting-mechanism study: (label, changes). The terms of the stall equations
#: (7), where the paper's hysteretic damping would come from (MODEL.md §4), then what they act
#: on: the moment's stall deficit (the C_ms cubic, D4) and its circulatory constants.
STALL_VARIANTS: tuple[tuple[str, dict[str, float]], ...] = (
    ("this set", {}),
    ("e2 = 0", {"onera.e2": 0.0}),
    ("e2 sign reversed", {"onera.e2": 0.6}),
    ("a2 × 10", {"onera.a2": 1.0}),
    ("r2 = 0", {"onera.r2": 0.0}),
    ("moment stall × 4 (b1, b2)", {k: 4 * float(PARAMETERS[k].default)
                                   for k in ("airfoil.b1", "airfoil.b2")}),
    ("σ_m, α_m calibrated", dict(ONERA_SETS["calibrated"].changes)),
)
#: The tip strip's lift stalls beyond this |α| (eq. 23: the deficit starts at 10°).
STALL_ONSET_DEG = 10.0


def limiting(rep: Report) -> None:
    """Does stall limit the amplitude above the case-B flutter boundary, or do runs diverge?

    Case B unforced at three θ0 from a small and a large disturbance, over U across the
    boundary, for the report's constants and for the stall-law variants of STALL_VARIANTS.
    """
    thetas = (0.0, 8.0, 12.0)
    speeds = np.arange(14.0, 34.01, 2.0 if rep.quick else 0.5)
    ics = (0.01, 0.1)
    grid = _product(theta0_deg=thetas, U=speeds, phi0=ics)
    jobs = [SweepJob.of(rep.preset("B", **{**UNFORCED, **changes}), duration_s=40.0,
                        transient_s=30.0, airspeed_mps=grid["U"],
                        theta0_rad=np.radians(grid["theta0_deg"]), phi=grid["phi0"])
            for _, changes in STALL_VARIANTS]
    shape = (len(thetas), speeds.size, len(ics))
    fig, axes = plt.subplots(1, len(thetas), figsize=(15, 4.8), layout="constrained",
                             sharey=True)
    bands: dict[str, dict[str, list[float]]] = {}
    for (label, _), res in zip(STALL_VARIANTS, rep.sweeps(jobs), strict=True):
        diverged = res.diverged.reshape(shape)
        osc = ((~res.diverged) & (res.mu_pp > MOVING)).reshape(shape)
        amp = np.where(res.diverged, np.nan, res.mu).reshape(shape)
        bands[label] = {}
        for k, (ax, theta0) in enumerate(zip(axes, thetas, strict=True)):
            unstable = (diverged[k] | osc[k]).any(axis=1)
            bounded = osc[k].all(axis=1)  # an LCO from both disturbances
            u_b = speeds[unstable].min(initial=np.inf)
            lco_speeds = speeds[bounded & (speeds >= u_b)]
            bands[label][f"theta0_{theta0:g}"] = [float(u_b), float(lco_speeds.max())
                                                  if lco_speeds.size else math.nan]
            line = ax.plot(speeds, np.fmax.reduce(amp[k], axis=1), "-", label=label)[0]
            dead = diverged[k].any(axis=1)
            ax.plot(speeds[dead], np.full(dead.sum(), 40.0), "x", color=line.get_color())
            ax.set(title=f"θ0 = {theta0:g}°", xlabel="U [m/s]", yscale="log", ylim=(0.5, 50))
    axes[0].set(ylabel="μ = max|φ|/φ_a over the last 10 s (× at top: diverged)")
    axes[-1].legend(fontsize=8)
    rep.figure("limiting_case_b", "Case B above its flutter boundary: bounded or divergent, by "
               "stall law", fig, f"{speeds.size} speeds × {len(thetas)} θ0 × φ(0) = 0.01, 0.1; "
               "40 s runs, the last 10 s judged; per variant")
    ours = bands["this set"]
    limited = {t: not math.isnan(b[1]) for t, b in ours.items()}
    stalled = {}  # where every run diverges: how long the tip was stalled before it did
    for theta0, (key, (u_b, _)) in zip(thetas, ours.items(), strict=True):
        if limited[key] or not math.isfinite(u_b):
            continue
        rec = rep.trajectory("B", 40.0, airspeed_mps=u_b + 0.5, initial__phi_rad=0.01,
                             **{**UNFORCED, "theta0_deg": theta0})
        tip = np.abs(rec.alpha[:, -1]) * DEG
        stalled[key] = {"airspeed_mps": u_b + 0.5, "diverged_at_s": float(rec.t[-1])
                        if rec.diverged else math.nan, "tip_alpha_max_deg": float(tip.max()),
                        "tip_stalled_s": float(np.sum(tip > STALL_ONSET_DEG)
                                                * np.mean(np.diff(rec.t)))}
    helps = [label for label, b in bands.items() if label != "this set" and any(
        not math.isnan(x[1]) and not x[1] <= ours[t][1] for t, x in b.items())]
    rep.claim("B3", "cases B, C: stall adds hysteretic damping, so LCOs exist near the flutter "
              "boundary (case B, above it)", any(limited.values()),
              "[U_boundary, last speed with a bounded LCO from both disturbances] per θ0; "
              + ("variants that bound LCOs where this set does not, or further above "
                 "the boundary: " + ", ".join(helps) if helps else
                 "no variant bounds LCOs further above the boundary than this set"),
              bands=bands, stalled_before_divergence=stalled)
    rep.sections.append("\n".join([
        "## The limiting mechanism (case B above its flutter boundary)", "",
        "Per stall-law variant and θ0: the lowest unstable speed and the highest speed at or "
        "above it where both disturbances (φ(0) = 0.01, 0.1) end in a bounded oscillation "
        f"(μ_pp > {MOVING:g}); — when every unstable run diverges.", "",
        "| variant | " + " | ".join(f"θ0 = {t:g}°" for t in thetas) + " |",
        "|---|" + "---|" * len(thetas),
        *(f"| {label} | " + " | ".join(
            f"{b[0]:g} → {'—' if math.isnan(b[1]) else f'{b[1]:g}'}" for b in band.values())
          + " |" for label, band in bands.items()), "",
        *(f"At θ0 = {k.removeprefix('theta0_')}°, U = {s['airspeed_mps']:g} m/s from φ(0) = "
          f"0.01 the tip is stalled (|α| > {STALL_ONSET_DEG:g}°) for {s['tip_stalled_s']:.2f} s "
          f"before the run diverges at {s['diverged_at_s']:.1f} s (|α| up to "
          f"{s['tip_alpha_max_deg']:.0f}°): stall acts there, and does not bound the motion."
          for k, s in stalled.items()), "",
        *limiting_conclusion(limited, helps)]))


def limiting_conclusion(limited: dict[str, bool], helps: list[str]) -> list[str]:
    """The section's conclusion, from what its bands show: a model change that bounds the
    motion changes the sentence too, never leaving fixed text to contradict the table."""
    unbounded = [key.removeprefix("theta0_") + "°" for key, ok in limited.items() if not ok]
    if not unbounded:
        return ["With this set every θ0 of the table has a bounded oscillation above its "
                "flutter boundary.", ""]
    where = ", ".join(unbounded)
    if helps:
        return [f"At θ0 = {where} every unstable run of this set diverges; "
                f"{', '.join(helps)} bound the motion where this set does not, or further above "
                "the boundary (the table).", ""]
    others = "; ".join(label for label, _ in STALL_VARIANTS if label != "this set")
    return [f"Where every run diverges (θ0 = {where}), the flutter grows from φ(0) = 0.01 to "
            "stall within about a second and the pitch then runs away in a few cycles. None of "
            f"the stall-law variants of the table ({others}) changes that. A limit there would "
            "need the stalled aerodynamics to take energy out of the pitch motion at these "
            "amplitudes: a moment-stall loop traversed with positive damping (the C_ms curve "
            "beyond 13° and its lag, eq. 24 and eq. 7 for z = m). That is an inference from "
            "what does not work; our Table-2 moment curve with the Petot e law does not give "
            "it.", ""]


def check_34hz(rep: Report) -> None:
    """§4.2: the stall model's undamped frequency √r·U/(2πb), √r = √r0 + r2·ΔC_l², at the
    paper's α = 28° and U = 20.4 m/s, from the report's own configuration (its ONERA set, its
    airfoil and chord): a change of any of them can move the verdict."""
    model = rep.preset("B").model
    dcl = float(static_curves(math.radians(28.0), model.airfoil).dcl)
    f = ((model.onera.sqrt_r0 + model.onera.r2 * dcl**2) * 20.4
         / (2 * math.pi * model.structure.semi_chord_m))
    rep.claim("34Hz", "stall-model natural frequency at 28°, U = 20.4 m/s: 34 Hz",
              abs(f - 34.0) < 0.1, frequency_hz=f)


def _current_calibration(rep: Report) -> calibration.Calibration:
    """C1 amplitudes and LCO onsets (C2) with the report's own ONERA constants, computed once
    for Fig. 3's C2 and for C1."""
    values = rep.preset("C").values
    sigma_m, alpha_m, e2 = (float(values[k]) for k in calibration.KEYS)

    def compute() -> calibration.Calibration:
        return calibration.calibrate([(sigma_m, alpha_m, e2)], _speeds(rep), base=rep.overrides,
                                     client=rep.client, progress=not rep.quick)

    current: calibration.Calibration = rep.memo("calibration", compute)
    return current


def c1(rep: Report) -> None:
    """Claim C1 with the report's ONERA constants; with ``sensitivity``, the σ_m × α_m × e2 grid
    of :mod:`blade_rig_sim.calibration` over MODEL.md's ranges, ranked by closeness to C1."""
    used = _current_calibration(rep).variants[0]
    (phi1, ref1), (phi2, ref2) = calibration.C1_POINTS

    def search() -> Finding:
        speeds = _around(calibration.C1_AIRSPEED_MPS, 0.5 if rep.quick else 0.25, 3.0)
        ics = np.array([phi for phi, _ in calibration.C1_POINTS])
        res = rep.sweep(rep.preset("C", **UNFORCED), duration_s=calibration.DURATION_S,
                        transient_s=calibration.TRANSIENT_S,
                        airspeed_mps=np.repeat(speeds, ics.size), phi=np.tile(ics, speeds.size))
        mu, lco = res.mu.reshape(speeds.size, ics.size), res.lco.reshape(speeds.size, ics.size)
        errors = np.array([replace(used, mu_c1=tuple(m)).c1_error() for m in mu])
        found = nearest(Neighbourhood({"U": speeds}, {"U": calibration.C1_AIRSPEED_MPS}, UNITS,
                                      "both C1 runs LCOs with an RMS log error of μ below "
                                      "ln 1.05, as C1 is judged"),
                        lco.all(axis=1) & (errors < math.log(1.05)))
        if found.index is None:
            return found
        return with_evidence(found, mu_from_0_035=float(mu[found.index, 0]),
                             mu_from_0_05=float(mu[found.index, 1]),
                             c1_rms_log_error=float(errors[found.index]))

    rep.claim("C1", f"case C, θ0 = 0, U = 12: μ = {ref1} from φ(0) = {phi1}, {ref2} from {phi2}",
              used.c1_error() < math.log(1.05),
              "a calibration target (MODEL.md §9.3): the paper's ONERA moment constants are "
              "unknown; `--sensitivity` ranks σ_m, α_m, e2", search=search,
              mu_from_0_035=used.mu_c1[0],
              mu_from_0_05=used.mu_c1[1], c1_rms_log_error=used.c1_error(),
              sigma_m=used.sigma_m, alpha_m=used.alpha_m, e2=used.e2)
    if not rep.sensitivity:
        return
    lo = [float(PARAMETERS[k].default) for k in calibration.KEYS]  # MODEL.md §9.3's ranges
    grids = (np.linspace(lo[0], 0.0, 4 if rep.quick else 9),
             np.linspace(lo[1], 1.0, 3 if rep.quick else 6),
             np.array([lo[2], -0.07] if rep.quick else [lo[2], -0.3, -0.07]))
    speeds = _speeds(rep)
    cal = calibration.calibrate(calibration.grid(*grids), speeds, base=rep.overrides,
                                client=rep.client, progress=not rep.quick)
    ranked = cal.ranked()
    write_text(rep.out / "sensitivity.json", json.dumps(
        {"onset_A_mps": cal.onset_a_mps, "speeds_mps": speeds.tolist(),
         "variants": [_plain({**v.__dict__, "c1_error": v.c1_error(),
                              "keeps_C2": v.keeps_c2(cal.onset_a_mps)}) for v in ranked]},
        indent=2))
    sig, alp, e2s = (np.asarray(g, np.float64) for g in grids)
    fig, axes = plt.subplots(1, e2s.size, figsize=(4.5 * e2s.size, 4.2), layout="constrained",
                             squeeze=False)
    lookup = {(v.sigma_m, v.alpha_m, v.e2): v for v in cal.variants}
    for ax, e2 in zip(axes[0], e2s, strict=True):
        err = np.array([[lookup[(s_, a, e2)].c1_error() for s_ in sig] for a in alp])
        im = ax.imshow(err, origin="lower", aspect="auto", cmap="viridis_r", vmin=0, vmax=1,
                       extent=(sig[0], sig[-1], alp[0], alp[-1]) if sig.size > 1 and alp.size > 1
                       else None)
        for a in alp:
            for s_ in sig:
                v = lookup[(s_, a, e2)]
                mark = "" if v.keeps_c2(cal.onset_a_mps) else " ✗C2"
                ax.text(s_, a, f"{v.mu_c1[1]:.2f}{mark}", ha="center", va="center", fontsize=6,
                        color="w")
        ax.set(xlabel="σ_m", ylabel="α_m", title=f"e2 = {e2:g}")
    fig.colorbar(im, ax=axes[0].tolist(), label="C1 RMS log error (text: μ from φ(0) = 0.05)")
    rep.figure("sensitivity_c1", "C1 sensitivity to the ONERA moment constants (case C, U = 12)",
               fig, f"{sig.size} σ_m × {alp.size} α_m × {e2s.size} e2; each: μ from the two C1 "
               f"ICs and the LCO onset on {speeds.size} speeds (40 s runs)")
    best = ranked[0]
    rep.sections.append("\n".join([
        "## Calibration of C1 (`--sensitivity`)", "",
        f"Case A's LCO onset: {cal.onset_a_mps:g} m/s. Closest to C1 (C2 kept, then LCOs "
        "before static runs, then the error): "
        f"σ_m = {best.sigma_m:.4g}, α_m = {best.alpha_m:.4g}, e2 = {best.e2:g} "
        f"(μ = {best.mu_c1[0]:.3f} / {best.mu_c1[1]:.3f} against {ref1} / {ref2}).", "",
        "| σ_m | α_m | e2 | μ from 0.035 | μ from 0.05 | motion | C1 RMS log error | "
        "onset [m/s] | keeps C2 |", "|---|---|---|---|---|---|---|---|---|",
        *(f"| {v.sigma_m:.4g} | {v.alpha_m:.4g} | {v.e2:g} | {v.mu_c1[0]:.3f} | "
          f"{v.mu_c1[1]:.3f} | {'LCO' if v.lco_c1 else 'static'} | {v.c1_error():.3f} | "
          f"{v.onset_mps:g} | "
          f"{'yes' if v.keeps_c2(cal.onset_a_mps) else 'no'} |" for v in ranked[:10]),
        "", f"All {len(ranked)} variants: `sensitivity.json`.", ""]))


def _scalars(ours: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """The claim's scalar numbers for the table, nested ones as ``outer.inner`` (lists are
    left to claims.json)."""
    out: list[tuple[str, Any]] = []
    for k, v in ours.items():
        if isinstance(v, dict):
            out += _scalars(v, f"{prefix}{k}.")
        elif not isinstance(v, list):
            out.append((prefix + k, v))
    return out


#: The report's steps, in order; ``only`` selects some by name.
FIGURES: dict[str, Callable[[Report], None]] = {
    f.__name__: f for f in (fig2, fig3, fig4, fig5, fig6, fig7, fig8, fig9, fig10_11, fig12_15,
                            fig13_14, c1, limiting, check_34hz)
}


def build(out: Path, *, quick: bool, client: Client | None = None, sensitivity: bool = False,
          only: list[str] | None = None, overrides: dict[str, ParamValue] | None = None,
          onera_set: str | None = None) -> Report:
    """Run the steps (all, or ``only`` those named) and write the report into ``out``.

    ``onera_set`` names the ONERA constants (:data:`ONERA_SETS`, default ``default``);
    ``overrides`` (flat parameter keys) apply on top of it to every configuration of the
    report; each figure's own operating point still takes precedence.
    """
    chosen = onera_set_named(onera_set or "default")
    user = dict(overrides or {})
    overrides = {**chosen.values(), **user}
    for case in ("A", "B", "C"):
        preset(case, **overrides)  # a bad key or value fails here, before any work
    steps = list(FIGURES) if only is None else list(only)
    unknown = [name for name in steps if name not in FIGURES]
    if unknown or not steps:
        raise InputError(f"unknown report steps {unknown or '(none given)'}; choose from "
                         f"{', '.join(FIGURES)}")
    if sensitivity and "c1" not in steps:
        steps.append("c1")
    output_dir(out)
    rep = Report(out, quick, client=client, sensitivity=sensitivity, overrides=overrides)
    t0 = time.perf_counter()
    for name in steps:
        t = time.perf_counter()
        FIGURES[name](rep)
        rep.timings.append((name, time.perf_counter() - t))
    wall = time.perf_counter() - t0
    write_text(out / "claims.json", json.dumps(
        [c.__dict__ for c in rep.claims], indent=2, ensure_ascii=False))
    dask: Any = client
    where = "on this machine" if dask is None else f"on dask scheduler {dask.scheduler.address}"
    lines = [f"# Tang & Dowell, reproduced ({'quick' if quick else 'full'} grids, "
             f"{wall:.0f} s wall {where})", ""]
    counts = {v: sum(c.verdict == v for c in rep.claims) for v in VERDICTS}
    lines += [f"ONERA constants: set `{chosen.name}` — {chosen.source}. Confidence: "
              f"{chosen.confidence}. With it, of {len(rep.claims)} claims: " + ", ".join(
                  f"{n} {v}" for v, n in counts.items() if n) + ".", ""]
    changed = {**chosen.changes, **user}
    if changed:
        lines += ["Parameters changed from MODEL.md's defaults: " + ", ".join(
            f"`{k} = {v}`" for k, v in changed.items()) + ".", ""]
    lines += ["Other named sets (`--onera-set`): " + "; ".join(
        f"`{s.name}`" + (" (" + ", ".join(f"{k} = {v:g}" for k, v in s.changes.items()) + ")"
                         if s.changes else " (MODEL.md D6)")
        for s in ONERA_SETS.values() if s.name != chosen.name) + ".", ""]
    lines += ["| claim | statement | verdict | ours |", "|---|---|---|---|"]
    for c in rep.claims:
        ours = ", ".join(f"{k}={v}" for k, v in _scalars(c.ours))
        lines.append(f"| {c.id} | {c.statement} | **{c.verdict}** {c.detail} | {ours} |")
    lines += ["", "Wall time per step: " + ", ".join(f"{n} {t:.0f} s" for n, t in rep.timings),
              "", *rep.sections]
    for title, path in rep.figures:
        lines += [f"## {title}", "", f"![{title}]({path.name})", ""]
        lines += [f"*Grid:* {g}" for g in rep.grids.get(path.stem, [])] + [""]
    write_text(out / "report.md", "\n".join(lines))
    return rep
