"""The report's counts say how far a claim reproduced at an offset is from the paper's setting."""

from __future__ import annotations

import json
from pathlib import Path

from blade_rig_sim.report.collect import Claim
from blade_rig_sim.report.paper import _how_far

QUICK = Path(__file__).resolve().parent.parent / "docs" / "paper-quick" / "claims.json"


def test_an_offset_is_measured_in_steps_of_the_finest_grid_searched() -> None:
    claims = [Claim(**c) for c in json.loads(QUICK.read_text())]
    steps = {c.id: c.offset_steps for c in claims if c.verdict == "reproduced-at-offset"}
    # A2: ΔU = 0.1 m/s on a 0.1 m/s grid; B2: Δθ0 = 7.2° on a search refined to 1°
    assert steps["A2"] == 1.0 and steps["B2"] == 7.2
    assert all(c.offset_steps is None for c in claims if c.nearest is None)
    beyond = sorted(k for k, v in steps.items() if v is not None and v > 1.0)
    assert _how_far(claims) == (f" ({len(steps) - len(beyond)} within one grid step of the "
                                f"paper's setting, {len(beyond)} beyond: {', '.join(beyond)})")
