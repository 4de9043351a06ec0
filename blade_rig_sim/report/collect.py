"""What a report collects as it runs.

Its claims (with verdicts), its figures, its grid notes and the results two of its steps share.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.files import atomic_output
from blade_rig_sim.model.arithmetic import SWEEP_ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import Case, ParamValue, SimConfig
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report import calibration
from blade_rig_sim.report.nearest import Finding
from blade_rig_sim.report.sweeps import SweepJob, SweepResult, run
from blade_rig_sim.stepping.simulate import simulate

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["DEG", "LAMBDA_MIN", "MOVING", "VERDICTS", "Claim", "Report", "current_calibration",
           "lco_speeds", "plain"]


#: Degrees per radian, for the figures' axes.
DEG = 180 / math.pi
VERDICTS = ("reproduced", "reproduced-at-offset", "differs", "not evaluated")


@dataclass
class Claim:
    """One claim of the paper: its statement, our numbers, the verdict and the nearest setting."""

    id: str
    statement: str
    ours: dict[str, Any]
    verdict: str  # reproduced | reproduced-at-offset | differs | not evaluated
    detail: str = ""
    nearest: dict[str, Any] | None = None  # where the behaviour appears, for a claim that differs

    @property
    def offset_steps(self) -> float | None:
        """How far the nearest setting is, in steps of the search's finest grid.

        The largest over the coordinates of the offset's size over the step, the step being a
        refined search's floor where it has one; None for a claim without a nearest setting.
        """
        near = self.nearest
        if not near or not near.get("found") or not near.get("offset"):
            return None
        floor = (near.get("refined") or {}).get("floor", {})
        steps = [abs(off) / float(floor.get(k, near["spacing"].get(k, 0.0)))
                 for k, off in near["offset"].items()
                 if float(floor.get(k, near["spacing"].get(k, 0.0))) > 0]
        return max(steps, default=0.0)


@dataclass
class Report:
    """A report as it is built: where it writes, its options, its claims and figures."""

    out: Path
    quick: bool
    client: Client | None = None
    sensitivity: bool = False
    arithmetic: Arithmetic = SWEEP_ARITHMETIC  # every sweep's (arithmetic.ARITHMETIC)
    overrides: dict[str, ParamValue] = field(default_factory=dict)  # on every configuration
    progress: bool = False  # progress bars on standard error
    claims: list[Claim] = field(default_factory=list)
    figures: list[tuple[str, Path]] = field(default_factory=list)
    grids: dict[str, list[str]] = field(default_factory=dict)  # figure file stem → grid notes
    timings: list[tuple[str, float]] = field(default_factory=list)
    sections: list[str] = field(default_factory=list)  # Markdown after the claims table
    _memo: dict[Any, Any] = field(default_factory=dict)

    def claim(self, cid: str, statement: str, ok: bool | None, detail: str = "",
              search: Callable[[], Finding] | None = None, **ours: Any) -> None:
        """Record a claim.

        One that differs and has a ``search`` gets the nearest setting where the paper's behaviour
        appears (verdict ``reproduced-at-offset``), or "not found".

        Parameters
        ----------
        cid : str
            The claim's id (``A1`` …).
        statement : str
            What the paper claims.
        ok : bool or None
            Whether it is reproduced; None: not evaluated.
        detail : str, optional
            What was found, in words.
        search : callable or None, optional
            Finds the nearest setting where the paper's behaviour appears (for a claim that
            differs); None: no search.
        **ours : object
            The numbers found, by name.
        """
        verdict = "not evaluated" if ok is None else ("reproduced" if ok else "differs")
        found = search() if search is not None and ok is False else None
        if found is not None:
            verdict = "reproduced-at-offset" if found.found else "differs"
            detail = f"{detail}; {found.summary()}" if detail else found.summary()
        self.claims.append(Claim(cid, statement, plain(ours), verdict, detail,
                                 None if found is None else plain(found.as_dict())))

    def figure(self, name: str, title: str, fig: Figure, grid: str = "") -> None:
        """Save ``fig`` as ``name``.png under its ``title``, and list it.

        Parameters
        ----------
        name : str
            The PNG's name, without suffix.
        title : str
            Its title in the report.
        fig : matplotlib.figure.Figure
            The figure.
        grid : str, optional
            The grid it was computed on, in words.
        """
        path = self.out / f"{name}.png"
        fig.suptitle(title)
        with atomic_output(path) as tmp:
            fig.savefig(tmp, dpi=100)
        self.figures.append((title, path))
        if grid:
            self.grids.setdefault(name, []).append(grid)

    def preset(self, case: Case, **kw: ParamValue) -> SimConfig:
        """The case with the report's overrides, then the figure's own settings.

        Parameters
        ----------
        case : str
            ``A``, ``B`` or ``C``.
        **kw : ParamValue
            The figure's own settings, by flat key.
        """
        return preset(case, **{**self.overrides, **kw})

    def trajectory(self, case: Case, duration: float, **kw: ParamValue) -> Recording:
        """One run of ``case``'s preset (with ``kw``) for ``duration`` [s], as a recording.

        Parameters
        ----------
        case : str
            ``A``, ``B`` or ``C``.
        duration : float
            The run's length [s].
        **kw : ParamValue
            Its settings beyond the preset's, by flat key.
        """
        return Recording.from_trajectory(simulate(self.preset(case, **kw), duration))

    def sweep(self, config: SimConfig, **kw: Any) -> SweepResult:
        """One sweep job of ``config``, run.

        Parameters
        ----------
        config : SimConfig
            The configuration swept.
        **kw : object
            The job's settings and rows (:meth:`SweepJob.of
            <blade_rig_sim.report.sweeps.SweepJob.of>`).
        """
        return self.sweeps([SweepJob.of(config, **kw)])[0]

    def sweeps(self, jobs: list[SweepJob]) -> list[SweepResult]:
        """Run sweep jobs in the report's arithmetic, on its dask client when it has one.

        Parameters
        ----------
        jobs : list of SweepJob
            The jobs.
        """
        return run([replace(job, arithmetic=self.arithmetic) for job in jobs],
                   client=self.client, progress=self.progress)

    def memo(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per report (results that two figures share).

        Parameters
        ----------
        key : object
            The result's key (hashable).
        compute : callable
            Computes it.
        """
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]


def plain(d: dict[str, Any]) -> dict[str, Any]:
    """``d`` in the form JSON takes.

    Numbers rounded to 5 decimals, non-finite ones ``None``, arrays as lists.

    Parameters
    ----------
    d : dict
        Values that may be numpy scalars, arrays or tuples.
    """
    def conv(v: Any) -> Any:
        if isinstance(v, (np.floating, float)):
            return None if not math.isfinite(float(v)) else round(float(v), 5)
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (list, tuple, np.ndarray)):
            return [conv(x) for x in v]
        if isinstance(v, dict):
            return plain(v)
        return v
    return {k: conv(v) for k, v in d.items()}


#: The analysis thresholds the report states (from DEFAULTS, never typed again).
MOVING, LAMBDA_MIN = DEFAULTS.moving_mu_pp, DEFAULTS.lyapunov_threshold_per_s


def current_calibration(rep: Report) -> calibration.Calibration:
    """C1 amplitudes and C2's LCO onsets with the report's own ONERA constants.

    Computed once, for Fig. 3's C2 and for C1.

    Parameters
    ----------
    rep : Report
        The report (its ONERA constants).
    """
    values = rep.preset("C").values
    sigma_m, alpha_m, e2 = (float(values[k]) for k in calibration.KEYS)

    def compute() -> calibration.Calibration:
        return calibration.calibrate([(sigma_m, alpha_m, e2)], lco_speeds(rep), base=rep.overrides,
                                     client=rep.client, progress=rep.progress,
                                     arithmetic=rep.arithmetic)

    current: calibration.Calibration = rep.memo("calibration", compute)
    return current


def lco_speeds(rep: Report) -> npt.NDArray[np.float64]:
    """The airspeeds [m/s] of the LCO figures (3, 5) and of the calibration's onsets.

    Parameters
    ----------
    rep : Report
        The report (quick or full).
    """
    return np.arange(9.0, 25.0, 1.0 if rep.quick else 0.5)
