"""Bifurcation diagrams along the lines the paper's differing claims lie on.

Each claim that differs with the default constants (A4, B2, C4, C6) is a statement about a
setting on a line: behaviour against U, against θ0, or against an initial condition. The report
draws the bifurcation diagram along that line, at the claim's other settings, with the claim's
setting marked, and states which classes appear along it and where chaos is, at the diagram's
resolution. A full report runs every line at :data:`~blade_rig_sim.report.axes.FINE_STEP`
(a window 0.05 wide holds two values); a quick one at 0.1.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from blade_rig_sim.files import write_text
from blade_rig_sim.model.params import Case, ParamValue
from blade_rig_sim.report import figures
from blade_rig_sim.report.axes import AXES, FINE_STEP, diagram_values
from blade_rig_sim.report.bifurcation import Bifurcation, bifurcation
from blade_rig_sim.report.collect import Report

__all__ = ["LINES", "QUICK_STEP", "Line", "line_result", "lines"]


#: A quick report's spacing along a line.
QUICK_STEP = 0.1


@dataclass(frozen=True)
class Line:
    """A claim's line: the case and settings it holds, the parameter it runs along and where."""

    claim: str
    case: Case
    parameter: str
    lo: float
    hi: float
    mark: float
    settings: Mapping[str, ParamValue] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The figure's file name."""
        return f"line_{self.claim}_{self.parameter}"


_FORCED_B2 = {"theta_s_deg": 3.0, "freq_hz": 11.0, "initial__phi_rad": 0.0,
              "initial__phi_dot_radps": 0.0}
_C4 = {"airspeed_mps": 12.0, "theta0_deg": 1.0, "theta_s_deg": 1.5, "freq_hz": 11.0,
       "initial__phi_rad": 0.0, "initial__phi_dot_radps": 0.0}
_C6 = {"airspeed_mps": 16.0, "theta0_deg": 9.0, "theta_s_deg": 3.0, "freq_hz": 11.0,
       "initial__phi_rad": 0.0, "initial__phi_dot_radps": 0.0}
#: The lines, each at the claim's other settings (the IC maps' lines cross the map's centre).
LINES = (
    Line("A4", "A", "U", 8.0, 11.0, 9.5, {"theta0_deg": 0.0, "theta_s_deg": 0.0,
                                          "freq_hz": 0.0, "initial__phi_rad": 0.1}),
    Line("B2", "B", "theta0", 0.0, 16.0, 7.8, {"airspeed_mps": 20.4, **_FORCED_B2}),
    Line("B2", "B", "U", 17.4, 23.4, 20.4, {"theta0_deg": 7.8, **_FORCED_B2}),
    Line("C4", "C", "phi0", -0.8, 0.8, 0.0, _C4),
    Line("C4", "C", "beta0", -0.8, 0.8, 0.0, _C4),
    Line("C6", "C", "phi0", -0.8, 0.8, 0.0, _C6),
    Line("C6", "C", "beta0", -0.4, 0.4, 0.0, _C6),
)


def line_result(line: Line, b: Bifurcation) -> dict[str, Any]:
    """What a line shows: its classes, where chaos is, at which resolution.

    Parameters
    ----------
    line : Line
        The line the diagram runs along.
    b : Bifurcation
        Its diagram.
    """
    (d,) = b.diagrams
    chaotic = [[w.lo, w.hi] for w in d.windows() if w.motion == "chaotic"]
    at = int(np.argmin(np.abs(b.values - line.mark)))
    return {"claim": line.claim, "case": line.case, "parameter": line.parameter,
            "unit": b.axis.unit, "range": [line.lo, line.hi], "values": int(b.values.size),
            "resolution": round(b.resolution, 6), "mark": line.mark,
            "class_at_mark": d.classes[at], "classes_seen": sorted(set(d.classes)),
            "chaotic_windows": chaotic, "figure": f"{line.name}.png"}


def lines(rep: Report) -> None:
    """Draw every claim's line and state what it shows (``lines.json`` and a section).

    Parameters
    ----------
    rep : Report
        The report being built.
    """
    step = QUICK_STEP if rep.quick else FINE_STEP
    duration = 40.0 if rep.quick else 110.0
    results = []
    for line in LINES:
        values = diagram_values(line.lo, line.hi, step=step)
        b = bifurcation(rep.preset(line.case, **line.settings), line.parameter, values,
                        duration_s=duration, client=rep.client, progress=rep.progress)
        result = line_result(line, b)
        results.append(result)
        rep.figure(line.name, f"{line.claim} along {AXES[line.parameter].label} (case "
                   f"{line.case})", figures.bifurcation_diagram(**b.figure_arguments(line.mark)),
                   f"{values.size} values every {b.resolution:g} {b.axis.unit}, {duration:g} s "
                   "runs from the claim's initial condition, 10 s transient, λ1 on every run")
    write_text(rep.out / "lines.json", json.dumps(results, indent=2, ensure_ascii=False))
    rows = ["## Along the claims' lines", "",
            "| claim | line | values | resolution | class at the claim's setting | chaos along "
            "the line |", "|---|---|---|---|---|---|"]
    for r in results:
        chaos = "; ".join(f"{lo:g}…{hi:g}" for lo, hi in r["chaotic_windows"]) or "none"
        rows.append(f"| {r['claim']} | case {r['case']}, {AXES[r['parameter']].label} "
                    f"{r['range'][0]:g}…{r['range'][1]:g} | {r['values']} | {r['resolution']:g} "
                    f"{r['unit']} | {r['class_at_mark']} | {chaos} |")
    rep.sections.append("\n".join([*rows, ""]))

