"""Bifurcation diagrams: section points, λ1 and the §7.3 class against one parameter.

One parameter of a configuration (U, θ0, θs, the forcing frequency, or an initial-condition
coordinate) is swept over a range at N values; each value is one run of ``duration_s`` whose
first ``transient_s`` is left out. A diagram gives, per value, the run's Poincaré section
points (the external clock of a forced run, the maxima of φ of an unforced one, MODEL.md
§7.3), its largest Lyapunov exponent λ1 and its class, so that every periodic window,
period doubling and crisis along the line shows.

Two ways to start each run: from the configuration's fixed initial condition (independent
runs, one batch on the kernel, on a dask cluster when given), or by continuation, each run
from the final state of the run at the neighbouring value, up the range and down it (two rows
stepped together, value after value), so that coexisting attractors and hysteresis show as
the two branches parting.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.errors import InputError
from blade_rig_sim.files import atomic_output, write_text
from blade_rig_sim.model.arithmetic import SWEEP_ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.report.axes import AXES, MAX_VALUES, Axis
from blade_rig_sim.report.refine import spacing
from blade_rig_sim.report.sweeps import SweepJob, SweepResult, run
from blade_rig_sim.stepping.packing import initial_state

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["Bifurcation", "Diagram", "Direction", "FloatArray", "Window", "bifurcation"]


FloatArray = npt.NDArray[np.float64]
Direction = Literal["fixed-ic", "up", "down"]
@dataclass(frozen=True)
class Window:
    """A run of neighbouring values with one class: from ``lo`` to ``hi``, ``count`` values."""

    motion: str
    lo: float
    hi: float
    count: int


@dataclass(frozen=True)
class Diagram:
    """One branch of a bifurcation diagram: per value its section, λ1 [1/s], μ and class.

    ``sec_phi`` [rad] and ``sec_phi_dot`` [rad/s] hold each value's section points after the
    transient, valid up to ``sec_n``; ``direction`` says how each run started.
    """

    parameter: str
    values: FloatArray
    direction: Direction
    clock: Literal["external", "maxima"]
    sec_phi: FloatArray
    sec_phi_dot: FloatArray
    sec_n: npt.NDArray[np.int64]
    lyapunov_per_s: FloatArray
    mu: FloatArray
    classes: tuple[str, ...]

    @classmethod
    def of(cls, parameter: str, values: FloatArray, direction: Direction,
           res: SweepResult) -> Diagram:
        """The diagram of a sweep's rows, one per value.

        Parameters
        ----------
        parameter : str
            The swept parameter's name.
        values : numpy.ndarray
            Its value at each row.
        direction : str
            ``up`` or ``down``: the way the sweep continued from row to row.
        res : SweepResult
            The sweep's result.
        """
        return cls(parameter, values, direction,
                   "external" if bool(res.forced.all()) else "maxima", res.sec_phi,
                   res.sec_phi_dot, res.sec_n, res.lyapunov_per_s, res.mu,
                   tuple(res.classify()))

    def windows(self) -> list[Window]:
        """The values grouped into runs of one class, in order along the parameter."""
        out, i = [], 0
        for motion, group in itertools.groupby(self.classes):
            n = len(list(group))
            out.append(Window(motion, float(self.values[i]), float(self.values[i + n - 1]), n))
            i += n
        return out

    def first(self, motion: str) -> float | None:
        """The first value (along the parameter) with class ``motion``, or None.

        Parameters
        ----------
        motion : str
            A motion class (§7.3).
        """
        return next((float(v) for v, c in zip(self.values, self.classes, strict=True)
                     if c == motion), None)

    def as_dict(self) -> dict[str, Any]:
        """The diagram as the JSON file holds it (the section points are in the npz)."""
        return {"direction": self.direction, "clock": self.clock,
                "classes": list(self.classes),
                "lyapunov_per_s": [_finite(x) for x in self.lyapunov_per_s],
                "mu": [_finite(x) for x in self.mu],
                "section_points": self.sec_n.tolist(),
                "windows": [vars(w) for w in self.windows()]}


@dataclass(frozen=True)
class Bifurcation:
    """A bifurcation diagram: its parameter, its values and one or two branches."""

    axis: Axis
    values: FloatArray
    diagrams: tuple[Diagram, ...]
    setting: dict[str, Any]

    @property
    def resolution(self) -> float:
        """The largest spacing of the values, in the parameter's unit."""
        return spacing(self.values)

    def as_dict(self) -> dict[str, Any]:
        """What ``bifurcation.json`` holds: labels, the setting, and per branch its classes."""
        return {"parameter": self.axis.name, "unit": self.axis.unit, "label": self.axis.label,
                "values": self.values.tolist(), "resolution": self.resolution,
                "setting": self.setting, "lyapunov_threshold_per_s":
                DEFAULTS.lyapunov_threshold_per_s,
                "branches": {d.direction: d.as_dict() for d in self.diagrams}}

    def figure_arguments(self, mark: float | None = None) -> dict[str, Any]:
        """The numbers :func:`~blade_rig_sim.report.figures.bifurcation_diagram` draws.

        ``mark`` is a value to mark (a claim's setting), in the parameter's unit.

        Parameters
        ----------
        mark : float or None, optional
            A value to mark (a claim's setting), in the parameter's unit; None: none.
        """
        branches = {}
        for d in self.diagrams:
            x = np.repeat(self.values, d.sec_n)
            mask = np.arange(d.sec_phi.shape[1])[None, :] < d.sec_n[:, None]
            branches[d.direction] = (x, np.degrees(d.sec_phi[mask]), d.lyapunov_per_s)
        return {"label": self.axis.label, "values": self.values, "branches": branches,
                "bands": [(w.motion, w.lo, w.hi) for w in self.diagrams[0].windows()],
                "threshold_per_s": DEFAULTS.lyapunov_threshold_per_s, "mark": mark}

    def save(self, out: Path) -> list[Path]:
        """Write ``bifurcation.npz`` (every array, labelled) and ``bifurcation.json`` to ``out``.

        Parameters
        ----------
        out : Path
            The directory.
        """
        import json

        out.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {"values": self.values}
        for d in self.diagrams:
            for name in ("sec_phi", "sec_phi_dot", "sec_n", "lyapunov_per_s", "mu"):
                arrays[f"{d.direction}.{name}"] = getattr(d, name)
            arrays[f"{d.direction}.classes"] = np.array(d.classes)
        npz = out / "bifurcation.npz"
        with atomic_output(npz) as tmp, tmp.open("wb") as f:
            np.savez_compressed(f, **arrays)
        meta = out / "bifurcation.json"
        write_text(meta, json.dumps(self.as_dict(), indent=1))
        return [npz, meta]


def bifurcation(
    config: SimConfig, parameter: str, values: npt.ArrayLike, *, duration_s: float = 110.0,
    transient_s: float = DEFAULTS.transient_s, continuation: bool = False, points: int = 200,
    client: Client | None = None, progress: bool = False, arithmetic: Arithmetic = SWEEP_ARITHMETIC,
) -> Bifurcation:
    """Sweep ``parameter`` of ``config`` over ``values``: a bifurcation diagram.

    Parameters
    ----------
    config : SimConfig
        The run everything else comes from: model, operating point, initial condition.
    parameter : str
        A name of :data:`~blade_rig_sim.report.axes.AXES`: ``U`` [m/s], ``theta0``, ``theta_s``
        [deg], ``freq`` [Hz], or an initial-condition coordinate ``phi0``, ``beta0`` [rad],
        ``phid0``, ``betad0`` [rad/s].
    values : array_like
        The parameter's values, in its unit, strictly increasing.
    duration_s : float
        Each run [s].
    transient_s : float
        The start of each run left out of its section and λ1 [s].
    continuation : bool
        Start each run from the final state of the previous value's, up the range and down it
        (two branches); else every run starts from ``config``'s initial condition.
    points : int
        Section points kept per value.
    client : dask.distributed.Client, optional
        Run the independent runs on its workers (a continuation is sequential and runs here).
    progress : bool
        Show a progress bar.
    arithmetic : {"exact", "fused"}
        The batch kernel's (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).

    Returns
    -------
    Bifurcation
        Its diagrams: one (``fixed-ic``), or two (``up``, ``down``) with ``continuation``.

    Raises
    ------
    InputError
        For an unknown parameter, values that are not finite and increasing, a forcing
        frequency that is not positive, or continuation along an initial condition.
    """
    axis = _axis(parameter)
    v = np.asarray(values, dtype=np.float64)
    if v.ndim != 1 or v.size < 2 or v.size > MAX_VALUES or not np.isfinite(v).all() \
            or not (np.diff(v) > 0).all():
        raise InputError(f"a diagram needs 2 to {MAX_VALUES} finite, increasing values of "
                         f"{axis.name}, got {v.size}")
    if axis.name == "freq" and v[0] <= 0.0:
        raise InputError("the forcing frequency of a diagram must be positive (an unforced "
                         "diagram runs along another parameter with --freq-hz 0)")
    if continuation and axis.initial:
        raise InputError(f"continuation along the initial condition {axis.name} would start "
                         "every run from the previous one's end: use independent runs")
    if points < 1:
        raise InputError(f"points must be at least 1, got {points}")
    kw: dict[str, Any] = {"duration_s": duration_s, "transient_s": transient_s,
                          "max_sections": points, "lyapunov": "all", "arithmetic": arithmetic}
    diagrams: tuple[Diagram, ...]
    if continuation:
        diagrams = _continuation(config, axis, v, kw, progress)
    else:
        rows: dict[str, Any] = {axis.row: v * axis.scale}
        job = SweepJob.of(config, **kw, **rows)
        diagrams = (Diagram.of(axis.name, v, "fixed-ic",
                               run([job], client=client, progress=progress)[0]),)
    op, ic = config.operating, config.initial
    setting = {"case": config.model.case, "airspeed_mps": round(op.airspeed_mps, 9),
               "theta0_deg": round(math.degrees(op.theta0_rad), 9),
               "theta_s_deg": round(math.degrees(op.theta_s_rad), 9),
               "freq_hz": round(op.omega_radps / (2 * math.pi), 9),
               "initial": {"beta": ic.beta, "beta_dot": ic.beta_dot, "phi": ic.phi,
                           "phi_dot": ic.phi_dot},
               "duration_s": duration_s, "transient_s": transient_s,
               "swept": f"{axis.name} replaces the setting's value"}
    return Bifurcation(axis, v, diagrams, setting)


def _axis(parameter: str) -> Axis:
    try:
        return AXES[parameter]
    except KeyError:
        raise InputError(f"no parameter {parameter!r} to run a diagram along; one of "
                         f"{', '.join(AXES)}") from None


def _continuation(config: SimConfig, axis: Axis, v: FloatArray, kw: dict[str, Any],
                  progress: bool) -> tuple[Diagram, Diagram]:
    """Both branches, stepped as the two rows of one batch, value after value.

    A run that diverges hands on the fixed initial condition, not the state it left its
    bounds at.
    """
    start = initial_state(config)
    state = np.stack([start, start])
    parts: list[SweepResult] = []
    steps: Sequence[int] = range(v.size)
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc=f"continuation along {axis.name}", unit="value", leave=False)
    for i in steps:
        rows: dict[str, Any] = {axis.row: np.array([v[i], v[-1 - i]]) * axis.scale}
        job = SweepJob.of(config, initial_state=state, **kw, **rows)
        res = run([job])[0]
        parts.append(res)
        state = np.where(res.diverged[:, None], start[None, :], res.final_state)
    up = SweepResult.concatenate([p.select(np.array([0])) for p in parts])
    down = SweepResult.concatenate([p.select(np.array([1])) for p in reversed(parts)])
    return Diagram.of(axis.name, v, "up", up), Diagram.of(axis.name, v, "down", down)


def _finite(x: float) -> float | None:
    return round(float(x), 6) if math.isfinite(x) else None
