"""Where a claim that differs does hold.

The grids the nearest-reproduction searches run on (:mod:`blade_rig_sim.report.nearest` judges
them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.params import Case, ParamValue, SimConfig
from blade_rig_sim.report.collect import LAMBDA_MIN, Report
from blade_rig_sim.report.nearest import Finding, Neighbourhood, nearest, with_evidence
from blade_rig_sim.report.refine import Search, product, refine
from blade_rig_sim.report.sweeps import SweepJob, SweepResult

__all__ = ["FLOOR", "MAX_REFINED", "MAX_REFINED_WITH_ICS", "MIN_CHAOTIC_CELLS", "QUICK_FLOOR",
           "THETA0_RANGE_DEG", "UNITS", "Coords", "around", "chaos_evidence", "forced_search",
           "map_kinds", "map_search", "map_stats", "swept_search", "theta0_axis"]


def around(centre: float, step: float, reach: float, lo: float = -math.inf,
            hi: float = math.inf) -> npt.NDArray[np.float64]:
    """centre, centre ± step, … up to ± reach, kept within [lo, hi].

    Parameters
    ----------
    centre : float
        The centre value.
    step : float
        The spacing.
    reach : float
        The farthest offset from ``centre``.
    lo : float, optional
        The least value kept.
    hi : float, optional
        The largest value kept.
    """
    k = np.arange(-round(reach / step), round(reach / step) + 1)
    values = np.round(centre + k * step, 6)
    return values[(values >= lo - 1e-9) & (values <= hi + 1e-9)]


#: Units of distance between settings: 1 m/s of U weighs as 1° of θ0 and as half the paper's
#: initial-condition window (window = 1 is the paper's, 0.5 its central half).
UNITS = {"U": 1.0, "theta0_deg": 1.0, "window": 0.5, "phi0": 0.05, "phid0": 5.0}
#: θ0 range of the paper's forced figures.
THETA0_RANGE_DEG = (0.0, 16.0)


def theta0_axis(paper_deg: float, step: float) -> npt.NDArray[np.float64]:
    """The whole θ0 range of the paper's forced figures every ``step``, and the paper's θ0.

    Parameters
    ----------
    paper_deg : float
        The paper's θ0 [deg].
    step : float
        The spacing [deg].
    """
    return np.union1d(np.arange(THETA0_RANGE_DEG[0], THETA0_RANGE_DEG[1] + 1e-9, step),
                      [paper_deg])


#: The floor a full report's searches refine to: 0.02 m/s of U, 0.02° of θ0; a quick one's.
FLOOR = {"U": 0.02, "theta0_deg": 0.02}
QUICK_FLOOR = {"U": 0.5, "theta0_deg": 1.0}
#: At most this many refined runs per search (beyond, the floor is doubled, and said); a search
#: over initial conditions too has four axes and many more gaps, so less per gap.
MAX_REFINED = {"full": 3000, "quick": 60}
MAX_REFINED_WITH_ICS = {"full": 600, "quick": 30}


Coords = dict[str, npt.NDArray[np.float64]]


def swept_search(rep: Report, cfg: SimConfig, axes: Mapping[str, npt.ArrayLike],
                 rows: Callable[[Coords], dict[str, npt.ArrayLike]], floor: Mapping[str, float],
                 *, duration_s: float, max_points: int = 20_000) -> tuple[Search, SweepResult]:
    """A refining search whose points are sweep rows of ``cfg`` (``rows`` maps them).

    Each run is ``duration_s`` long with a 10 s transient, λ1 where its section does not
    decide; the result's rows are the search's points, coarse then refined.

    Parameters
    ----------
    rep : Report
        The report.
    cfg : SimConfig
        The configuration swept.
    axes : mapping
        The coarse grid's values, by coordinate.
    rows : callable
        Maps coordinates to the sweep's rows.
    floor : mapping
        The finest spacing refined to, by coordinate.
    duration_s : float
        Each run's length [s].
    max_points : int, optional
        The most points the search takes.
    """
    results: list[SweepResult] = []

    def evaluate(coords: Coords) -> tuple[list[str], npt.NDArray[np.float64]]:
        res = rep.sweep(cfg, duration_s=duration_s, transient_s=10.0, lyapunov="undecided",
                        **rows(coords))
        results.append(res)
        return res.classify(), res.lyapunov_per_s

    search = refine(axes, evaluate, floor, max_points=max_points)
    return search, SweepResult.concatenate(results)


def forced_search(rep: Report, case: Case, paper: dict[str, float],
                   ics: dict[str, npt.NDArray[np.float64]] | None, **cfg_kw: ParamValue
                   ) -> tuple[Neighbourhood, SweepResult, list[str]]:
    """Chaos of a forced run near the paper's (U, θ0) and, with ``ics``, initial conditions.

    A coarse grid, refined in U and θ0 wherever neighbours' classes differ
    (:func:`~blade_rig_sim.report.refine.refine`); each run classified by §7.3 (external
    clock, λ1). The result's rows are the search's points, coarse then refined.

    Parameters
    ----------
    rep : Report
        The report.
    case : str
        ``A``, ``B`` or ``C``.
    paper : dict
        The paper's setting (``U``, ``theta0_deg``).
    ics : dict or None
        Initial conditions to search over, by state name; None: the operating point only.
    **cfg_kw : ParamValue
        The run's settings beyond the preset's, by flat key.
    """
    full = not rep.quick
    if ics is None:  # the whole θ0 range, U a few m/s each way
        axes: dict[str, npt.ArrayLike] = {
            "U": around(paper["U"], 1.0 if full else 2.0, 3.0 if full else 2.0),
            "theta0_deg": theta0_axis(paper["theta0_deg"], 1.0 if full else 4.0)}
    else:  # initial conditions, with U each way and θ0 over the whole range, coarser
        axes = {"U": around(paper["U"], 2.0, 2.0 if full else 0.0),
                "theta0_deg": theta0_axis(paper["theta0_deg"], 4.0 if full else 16.0),
                **ics}
    cfg = rep.preset(case, **cfg_kw)
    duration = 110.0 if full else 40.0

    def rows(coords: Coords) -> dict[str, npt.ArrayLike]:
        out: dict[str, npt.ArrayLike] = {"airspeed_mps": coords["U"],
                                         "theta0_rad": np.radians(coords["theta0_deg"])}
        if ics is not None:
            out.update(phi=coords["phi0"], phi_dot=coords["phid0"])
        return out

    search, res = swept_search(rep, cfg, axes, rows, FLOOR if full else QUICK_FLOOR,
                               duration_s=duration,
                               max_points=(MAX_REFINED if ics is None else MAX_REFINED_WITH_ICS)[
                                   "full" if full else "quick"])
    where = Neighbourhood.of_search(
        search, {k: paper[k] for k in search.coords}, {k: UNITS[k] for k in search.coords},
        f"§7.3 chaotic (external clock, λ1 > {LAMBDA_MIN:g}/s), {duration:g} s runs, 10 s "
        "transient")
    return where, res, search.classes


def map_kinds(classes: list[str]) -> npt.NDArray[np.int64]:
    """Map colours: 0 periodic or static, 1 chaotic, 2 divergent, 3 anything else.

    Parameters
    ----------
    classes : list of str
        The classes of the map's cells.
    """
    return np.array([0 if c.startswith("periodic") or c == "static" else
                     1 if c == "chaotic" else 2 if c == "divergent" else 3 for c in classes])


def map_stats(kind: npt.NDArray[np.int64], x: npt.NDArray[np.float64],
               y: npt.NDArray[np.float64]) -> dict[str, float]:
    """What the claims read from an initial-condition map (x, y: the two ICs).

    Parameters
    ----------
    kind : numpy.ndarray
        Each cell's colour (:func:`map_kinds`).
    x : numpy.ndarray
        Each cell's first initial condition.
    y : numpy.ndarray
        Each cell's second initial condition.
    """
    first = (x > 0) & (y > 0)
    return {"chaotic_fraction": float(np.mean(kind == 1)),
            "divergent_fraction": float(np.mean(kind == 2)),
            "chaotic_in_first_quadrant": float(np.sum((kind == 1) & first)),
            "chaotic_total": float(np.sum(kind == 1)), "points": float(kind.size)}


#: A coarse search map counts as showing chaos only with this many chaotic cells in its window.
MIN_CHAOTIC_CELLS = 3


def map_search(rep: Report, paper: dict[str, float], maps: dict[str, tuple[str, str, float,
                float]], appears: Callable[[dict[str, dict[str, float]]], bool],
                **cfg_kw: ParamValue) -> Finding:
    """A map claim near the paper's (U, θ0) and in the central half of its IC window.

    Coarse maps (8 × 8, or 4 × 4 quick) of 40 s runs with λ1, per setting and window judged by
    ``appears`` on the same statistics as the claim, with at least MIN_CHAOTIC_CELLS chaotic cells
    among its maps (one cell of a coarse map decides nothing).

    Parameters
    ----------
    rep : Report
        The report.
    paper : dict
        The paper's setting (``U``, ``theta0_deg``).
    maps : mapping
        The maps to compute: (x state, y state, x centre, y centre) by name.
    appears : callable
        Whether the paper's behaviour appears, from each map's :func:`map_stats`.
    **cfg_kw : ParamValue
        The runs' settings beyond the preset's, by flat key.
    """
    full = not rep.quick
    n = 8 if full else 4
    settings = product(U=around(paper["U"], 1.0 if full else 2.0, 2.0),
                        theta0_deg=theta0_axis(paper["theta0_deg"], 4.0 if full else 16.0))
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
    kinds = {name: map_kinds(res.classify()).reshape(count, n * n)
             for name, res in zip(maps, rep.sweeps(jobs), strict=True)}
    windows = (1.0, 0.5)
    stats = [{name: map_stats(k[i, inside], gx[inside], gy[inside])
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


def chaos_evidence(res: SweepResult, classes: list[str], i: int) -> dict[str, Any]:
    """What run ``i`` of a sweep shows: its class, λ1 [1/s], section points and μ.

    Parameters
    ----------
    res : SweepResult
        The sweep's result.
    classes : list of str
        Its rows' classes.
    i : int
        The row.
    """
    return {"motion": classes[i], "lyapunov_per_s": float(res.lyapunov_per_s[i]),
            "section_points": int(res.sec_n[i]), "mu": float(res.mu[i])}
