"""Where a claim that differs does hold: the nearest setting in a searched neighbourhood.

A search is a set of candidate settings (coordinates such as U, θ0, an initial condition or an
initial-condition window), whether the paper's behaviour appears at each, and a unit per
coordinate that makes the offsets comparable (1 m/s ≈ 1° ≈ a quarter window …). The nearest
candidate where it appears, by Euclidean distance in those units, is the claim's
``reproduced-at-offset`` setting; none gives "not found within" the searched box.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim.report.refine import Refined, Search, spacing

__all__ = ["LABELS", "Finding", "Neighbourhood", "nearest", "with_evidence"]


#: How the report names a coordinate: symbol and unit.
LABELS = {"U": ("U", " m/s"), "theta0_deg": ("θ0", "°"), "window": ("IC window", ""),
          "phi0": ("φ(0)", " rad"), "phid0": ("φ'(0)", " rad/s")}


def _label(name: str) -> tuple[str, str]:
    return LABELS.get(name, (name, ""))


@dataclass(frozen=True)
class Neighbourhood:
    """The candidates of a search, and how far each lies from the paper's setting.

    Per coordinate its values (one per candidate), the paper's value, and the unit of distance;
    ``refined`` says what a refining pass (:func:`~blade_rig_sim.report.refine.refine`) added
    to the coarse grid, whose spacing is the largest gap between its values unless given.
    """

    coords: Mapping[str, npt.NDArray[np.float64]]
    paper: Mapping[str, float]
    units: Mapping[str, float]
    note: str = ""  # how the behaviour was judged, for the reader
    spacing: Mapping[str, float] = field(default_factory=dict)
    refined: Refined | None = None

    @classmethod
    def of_search(cls, search: Search, paper: Mapping[str, float],
                  units: Mapping[str, float], note: str) -> Neighbourhood:
        """The candidates of a refining search: its coarse grid and its refined lines.

        Parameters
        ----------
        search : Search
            The refining search.
        paper : mapping
            The paper's setting, by coordinate.
        units : mapping
            Each coordinate's unit length (distances are measured in them).
        note : str
            What the candidates are, in words.
        """
        return cls(search.coords, paper, units, note, search.spacing, search.refined)

    def grid_spacing(self) -> dict[str, float]:
        """The coarse grid's largest gap per coordinate (0 for a single value)."""
        if self.spacing:
            return dict(self.spacing)
        return {k: spacing(v) for k, v in self.coords.items()}

    def distances(self) -> npt.NDArray[np.float64]:
        """Each candidate's distance to the paper's setting, in the units' measure."""
        d2 = sum(((np.asarray(v) - self.paper[k]) / self.units[k]) ** 2
                 for k, v in self.coords.items())
        return np.sqrt(np.asarray(d2, dtype=np.float64))

    def box(self) -> dict[str, list[float]]:
        """The searched range of every coordinate."""
        return {k: [float(np.min(v)), float(np.max(v))] for k, v in self.coords.items()}

    def size(self) -> int:
        """How many candidates."""
        return int(next(iter(self.coords.values())).size)


@dataclass(frozen=True)
class Finding:
    """The result of a search: the nearest candidate where the behaviour appears, if any."""

    searched: dict[str, list[float]]
    candidates: int
    note: str
    index: int | None = None
    setting: dict[str, float] = field(default_factory=dict)
    offset: dict[str, float] = field(default_factory=dict)
    distance: float = math.inf
    evidence: dict[str, Any] = field(default_factory=dict)
    spacing: dict[str, float] = field(default_factory=dict)
    refined: Refined | None = None

    @property
    def found(self) -> bool:
        """Whether the behaviour appears at any candidate."""
        return self.index is not None

    def resolution(self) -> str:
        """The resolution searched at, in words: the grid's spacing and the refined floor."""
        every = ", ".join(f"{_label(k)[0]} {v:g}{_label(k)[1]}"
                          for k, v in self.spacing.items() if v > 0)
        text = f"every {every}" if every else "at one setting"
        r = self.refined
        if r is None:
            return text
        if not r.points:
            return f"{text}; no class changed between grid neighbours, nothing to refine"
        floor = ", ".join(f"{_label(k)[0]} {v:g}{_label(k)[1]}" for k, v in r.floor.items())
        return (f"{text}, refined to {floor} across the {r.gaps} gaps where the class changed "
                f"or λ1 was near its threshold ({r.points} more runs)")

    def summary(self) -> str:
        """One phrase for the report table."""
        if not self.found:
            box = ", ".join(f"{_label(k)[0]} {lo:g}…{hi:g}{_label(k)[1]}"
                            for k, (lo, hi) in self.searched.items())
            return f"not found within {box} ({self.candidates} settings, {self.resolution()})"
        offs = ", ".join(f"Δ{_label(k)[0]} = {v:+.3g}{_label(k)[1]}"
                         for k, v in self.offset.items() if v != 0.0)
        return (f"nearest at {offs or 'the paper’s setting'} ({self.candidates} settings "
                f"searched, {self.resolution()})")

    def as_dict(self) -> dict[str, Any]:
        """The finding as the report's JSON holds it."""
        out: dict[str, Any] = {"found": self.found, "searched": self.searched,
                               "candidates": self.candidates, "judged_by": self.note,
                               "spacing": self.spacing, "resolution": self.resolution()}
        if self.refined is not None:
            out["refined"] = {"floor": self.refined.floor, "gaps": self.refined.gaps,
                              "points": self.refined.points}
        if self.found:
            out.update(setting=self.setting, offset=self.offset,
                       distance=round(self.distance, 4), evidence=self.evidence)
        return out


def nearest(where: Neighbourhood, appears: npt.ArrayLike) -> Finding:
    """The nearest candidate of ``where`` at which ``appears`` is true.

    Parameters
    ----------
    where : Neighbourhood
        The candidates and the paper's setting.
    appears : array_like
        Whether the paper's behaviour appears, per candidate.
    """
    ok = np.asarray(appears, dtype=bool)
    if ok.shape != (where.size(),):
        raise ValueError(f"need one verdict per candidate ({where.size()}), got {ok.shape}")
    d = np.where(ok, where.distances(), np.inf)
    base = Finding(where.box(), where.size(), where.note, spacing=where.grid_spacing(),
                   refined=where.refined)
    if not np.any(ok):
        return base
    i = int(np.argmin(d))
    setting = {k: float(v[i]) for k, v in where.coords.items()}
    return replace(base, index=i, setting=setting,
                   offset={k: round(setting[k] - where.paper[k], 6) for k in setting},
                   distance=float(d[i]))


def with_evidence(finding: Finding, **evidence: Any) -> Finding:
    """``finding`` with the found candidate's evidence (class, λ1, section points …).

    Parameters
    ----------
    finding : Finding
        The finding.
    **evidence : object
        What the found candidate shows, by name.
    """
    return replace(finding, evidence=dict(evidence))
