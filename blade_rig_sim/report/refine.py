"""Searches that refine: a coarse grid, then fine lines wherever the class changes.

A grid every 1 m/s or 1° says nothing of what lies between its points, and in this system
periodic windows, doublings and chaos live in windows far narrower than that. So a search
keeps its coarse pass and then, between every pair of grid neighbours whose class differs (and
at every point whose λ1 lies near the chaos threshold, towards both its neighbours), runs a
line of values at the resolution floor along the axis that joins them. Every window at least
the floor wide inside such a gap is then seen; the result says what resolution was reached.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS

__all__ = ["NEAR_THRESHOLD_PER_S", "Evaluate", "FloatArray", "Refined", "Search", "product",
           "refine", "spacing"]


FloatArray = npt.NDArray[np.float64]
#: What a search runs: coordinates (one array per axis, one value per point) → (the class of
#: each point, its λ1 [1/s], nan where not computed).
Evaluate = Callable[[dict[str, FloatArray]], tuple[list[str], FloatArray]]
#: A point is refined around when its λ1 is this close to the chaos threshold [1/s].
NEAR_THRESHOLD_PER_S = 0.5


@dataclass(frozen=True)
class Refined:
    """What the refining pass added: the floor per axis it refined along, its gaps, its points."""

    floor: dict[str, float]
    gaps: int
    points: int


@dataclass(frozen=True)
class Search:
    """Every point a search ran, coarse then refined, with its class and λ1 [1/s]."""

    coords: dict[str, FloatArray]
    classes: list[str]
    lyapunov_per_s: FloatArray
    spacing: dict[str, float]  # the coarse grid's largest gap per axis
    refined: Refined


def spacing(values: npt.ArrayLike) -> float:
    """The largest gap between neighbouring distinct values (0 for a single one).

    Parameters
    ----------
    values : array_like
        The values along one axis.
    """
    u = np.unique(np.asarray(values, dtype=np.float64))
    return round(float(np.max(np.diff(u))), 6) if u.size > 1 else 0.0


def product(**axes: npt.ArrayLike) -> dict[str, npt.NDArray[np.float64]]:
    """Every combination of the axes, flattened (the first axis slowest).

    Parameters
    ----------
    **axes : array_like
        Each axis's values, by name.
    """
    grids = np.meshgrid(*(np.atleast_1d(np.asarray(a, np.float64)) for a in axes.values()),
                        indexing="ij")
    return {k: g.ravel() for k, g in zip(axes, grids, strict=True)}


def refine(axes: Mapping[str, npt.ArrayLike], evaluate: Evaluate, floor: Mapping[str, float],
           *, max_points: int = 20_000,
           near_per_s: float = NEAR_THRESHOLD_PER_S) -> Search:
    """Run the grid of ``axes`` (every combination), then refine it down to ``floor``.

    Parameters
    ----------
    axes : mapping of str to array_like
        The coarse values of each axis, increasing.
    evaluate : callable
        Runs a batch of points: ``coords`` → (classes, λ1 [1/s]).
    floor : mapping of str to float
        The resolution to refine each axis to, in its unit; an axis without one is not refined.
    max_points : int
        At most this many refined points: beyond it the floor is doubled (and the result says so).
    near_per_s : float
        A point whose λ1 is within this of the threshold [1/s] is refined towards its neighbours.

    Returns
    -------
    Search
        The coarse points first, then the refined ones.
    """
    values = {k: np.unique(np.asarray(v, dtype=np.float64)) for k, v in axes.items()}
    names = list(values)
    shape = tuple(v.size for v in values.values())
    coarse = product(**values)
    classes, lam = evaluate(coarse)
    cls = np.array(classes, dtype=object).reshape(shape)
    near = (np.abs(np.asarray(lam) - DEFAULTS.lyapunov_threshold_per_s) < near_per_s).reshape(
        shape)
    gaps = _gaps(cls, near, [k in floor for k in names])
    steps = dict(floor)
    lines = _lines(gaps, values, names, steps)
    while sum(p.shape[0] for p in lines) > max_points:
        steps = {k: 2.0 * s for k, s in steps.items()}
        lines = _lines(gaps, values, names, steps)
    fine = np.concatenate(lines) if lines else np.empty((0, len(names)))
    extra = {k: fine[:, i] for i, k in enumerate(names)}
    if fine.shape[0]:
        more, more_lam = evaluate(extra)
    else:
        more, more_lam = [], np.empty(0)
    return Search({k: np.concatenate([coarse[k], extra[k]]) for k in names}, list(classes) + more,
                  np.concatenate([np.asarray(lam, dtype=np.float64), more_lam]),
                  {k: spacing(v) for k, v in values.items()},
                  Refined({k: steps[k] for k in names  # the axes its lines moved along
                           if not np.isin(extra[k], values[k]).all()},
                          len(gaps), fine.shape[0]))


def _gaps(cls: npt.NDArray[np.object_], near: npt.NDArray[np.bool_],
          refinable: list[bool]) -> list[tuple[int, tuple[int, ...]]]:
    """(axis, lower index) of every pair of grid neighbours to refine between."""
    out = []
    for axis, ok in enumerate(refinable):
        if not ok or cls.shape[axis] < 2:
            continue
        lo = [slice(None)] * cls.ndim
        hi = [slice(None)] * cls.ndim
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        marked = (cls[tuple(lo)] != cls[tuple(hi)]) | near[tuple(lo)] | near[tuple(hi)]
        out += [(axis, tuple(int(i) for i in idx)) for idx in np.argwhere(marked)]
    return out


def _lines(gaps: list[tuple[int, tuple[int, ...]]], values: Mapping[str, FloatArray],
           names: list[str], steps: Mapping[str, float]) -> list[FloatArray]:
    """The interior points of each gap's line, ``steps`` apart along its axis."""
    lines = []
    for axis, idx in gaps:
        axis_values = values[names[axis]]
        a, b = axis_values[idx[axis]], axis_values[idx[axis] + 1]
        step = steps[names[axis]]
        n = math.ceil((b - a) / step - 1e-9)
        if n < 2:
            continue
        inner = np.round(a + (b - a) * np.arange(1, n) / n, 9)
        point = np.array([values[k][i] for k, i in zip(names, idx, strict=True)])
        line = np.repeat(point[None, :], inner.size, axis=0)
        line[:, axis] = inner
        lines.append(line)
    return lines
