"""What a run sheet's index says of each of its lines: the rig's verdict and the run's numbers.

From a line's rig log (its final diagnostics) and its bag (μ, μ_pp, the class and the
frequencies; with a controller its effect, before and after it switches on, and its latency),
``index.json`` and its table ``index.md``. JSON holds no NaN or infinity: a number that is not
finite is written as null.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import BladeRigError

__all__ = ["COUNTS", "FINAL_DIAGNOSTICS", "final_diagnostics", "finite_number", "markdown",
           "summary"]


def finite_number(text: object) -> float | None:
    """A finite float from ``text``, or None (JSON holds no NaN or infinity).

    Parameters
    ----------
    text : object
        A value from the rig's log.
    """
    try:
        x = float(text)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


FINAL_DIAGNOSTICS = "rig_node: final diagnostics "
#: The final diagnostics' counts an index keeps for a run with a controller.
COUNTS = ("commands_accepted", "commands_rejected", "commands_saturated", "command_fallbacks",
          "lockstep_timeouts", "unanswerable_states", "stale_commands", "late_commands")


def final_diagnostics(log: Path) -> dict[str, str]:
    """The rig's final diagnostics, from its log ({} if it printed none).

    Parameters
    ----------
    log : Path
        The rig's log file.
    """
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith(FINAL_DIAGNOSTICS):
            try:
                final = json.loads(line.removeprefix(FINAL_DIAGNOSTICS))
            except json.JSONDecodeError:
                return {}
            return final if isinstance(final, dict) else {}
    return {}


def summary(bag: Path, controller: dict[str, Any] | None,
             final: Mapping[str, str]) -> dict[str, Any] | None:
    """μ, μ_pp, class and frequencies of the run's bag; with a controller, its effect.

    None when the bag holds too little to analyse (a run that diverged at once).

    Parameters
    ----------
    bag : Path
        The run's bag.
    controller : dict or None
        The line's controller; None: none.
    final : mapping
        The rig's final diagnostics.
    """
    from blade_rig_sim.analysis.amplitude import before_after
    from blade_rig_sim.analysis.signals import load_recording
    from blade_rig_sim.analysis.summary import summarize

    try:
        rec = load_recording(bag)
        s = summarize(rec).as_dict()
    except (BladeRigError, ValueError):
        return None
    out: dict[str, Any] = {k: s[k] for k in ("mu", "mu_pp", "class", "dominant_hz")}
    out["mu"], out["mu_pp"] = finite_number(out["mu"]), finite_number(out["mu_pp"])
    if controller is None:
        return out
    t_on = float(controller.get("start_time_s", 0.0))
    before, after = before_after(rec.t, rec.phi, rec.phi_a, t_on)
    out.update({"mu_pp_before": finite_number(round(before, 6)),
                "mu_pp_after": finite_number(round(after, 6)),
                "reduction": round(before / after, 1) if after > 0 and math.isfinite(
                    before / after) else None})
    if final:
        out["latency_p50_ms"] = finite_number(final.get("command_latency_p50_ms"))
        out["latency_p99_ms"] = finite_number(final.get("command_latency_p99_ms"))
        out["counts"] = {k: int(final[k]) for k in COUNTS if k in final}
    return out


def markdown(index: list[dict[str, Any]]) -> str:
    """``index.md``: the sheet's index as a table, one row a line.

    Parameters
    ----------
    index : list of dict
        The index, one entry a line.
    """
    rows = ["| run | parameters | controller | μ | μ_pp | class | μ_pp before → after | "
            "latency p50 / p99 |", "|---|---|---|---|---|---|---|---|"]
    for e in index:
        s = e["summary"] or {}
        params = ", ".join(f"{k}={v}" for k, v in e["parameters"].items())
        ctl = ", ".join(f"{k}={v}" for k, v in (e["controller"] or {}).items()) or "off"
        if e.get("free_running"):
            ctl += " (free-running)"
        switch = (f"{_number(s['mu_pp_before'])} → {_number(s['mu_pp_after'])}"
                  if "mu_pp_after" in s else "")
        latency = (f"{s['latency_p50_ms']:.2f} / {s['latency_p99_ms']:.2f} ms"
                   if "latency_p99_ms" in s else "")
        rows.append(f"| {e['name']} | {params} | {ctl} | {s.get('mu')} | {s.get('mu_pp')} | "
                    f"{s.get('class', e.get('error'))} | {switch} | {latency} |")
    return "\n".join(rows) + "\n"


def _number(value: float | None) -> str:
    """A number of the index to three figures; – for none (no window before a switch-on at 0)."""
    return "–" if value is None else f"{value:.3g}"

