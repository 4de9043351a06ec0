"""``blade-rig paper``: the paper's figures and its claims (MODEL.md §7), reproduced or not.

Writes ``report.md`` (each figure with its grid and wall time), one PNG per figure of the paper
and ``claims.json`` (id, the paper's statement, our numbers, a verdict). Sweeps and maps run on
the batched stepper (:mod:`blade_rig_sim.report.sweeps`), on this machine's cores or on a dask
cluster; ``quick`` uses coarse grids.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tqdm import tqdm

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import output_dir, write_text
from blade_rig_sim.model.arithmetic import SWEEP_ARITHMETIC, Arithmetic
from blade_rig_sim.model.onera_sets import ONERA_SETS
from blade_rig_sim.model.onera_sets import onera_set as onera_set_named
from blade_rig_sim.model.params import ParamValue
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report.case_a import fig2, fig3, fig4, fig5, fig6
from blade_rig_sim.report.case_b import check_34hz, fig7, fig8
from blade_rig_sim.report.case_c import c1, fig9, fig10_11, fig12_15, fig13_14
from blade_rig_sim.report.collect import VERDICTS, Claim, Report
from blade_rig_sim.report.limiting import limiting
from blade_rig_sim.report.lines import lines

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["FIGURES", "build"]


def _scalars(ours: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    """The claim's scalar numbers for the table, nested ones as ``outer.inner``.

    Lists are left to claims.json.
    """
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
                            fig13_14, c1, limiting, check_34hz, lines)
}


def build(out: Path, *, quick: bool, client: Client | None = None, sensitivity: bool = False,
          only: list[str] | None = None, overrides: dict[str, ParamValue] | None = None,
          onera_set: str | None = None, arithmetic: Arithmetic = SWEEP_ARITHMETIC,
          progress: bool = False) -> Report:
    """Run the steps (all, or ``only`` those named) and write the report into ``out``.

    With ``progress``, a bar over the steps (the figure or claim running named beside it), and
    one under it for each long sweep.

    ``onera_set`` names the ONERA constants (:data:`~blade_rig_sim.model.onera_sets.ONERA_SETS`,
    default ``default``); ``overrides`` (flat parameter keys) apply on top of it to every
    configuration of the report; each figure's own operating point still takes precedence.
    ``arithmetic`` is every sweep's (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).

    Parameters
    ----------
    out : Path
        Where the report, its figures and claims.json go.
    quick : bool
        Coarse grids (what the tests run, about a minute).
    client : Client, optional
        A trusted dask scheduler's client: sweeps run there.
    sensitivity : bool
        Add C1's calibration grid (and its step).
    only : list of str, optional
        The steps to run, by name (default: all).
    overrides : dict, optional
        Flat parameter keys applied to every configuration.
    onera_set : str, optional
        The ONERA constants' set (default ``default``).
    arithmetic : {"exact", "fused"}
        The sweeps' kernel arithmetic.
    progress : bool
        Progress bars on standard error.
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
    rep = Report(out, quick, client=client, sensitivity=sensitivity, arithmetic=arithmetic,
                 overrides=overrides, progress=progress)
    t0 = time.perf_counter()
    bar = tqdm(steps, desc="paper", unit="step", disable=not progress)
    for name in bar:
        bar.set_postfix_str(name)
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
                  f"{n} {v}{_how_far(rep.claims) if v == 'reproduced-at-offset' else ''}"
                  for v, n in counts.items() if n) + ".", ""]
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


def _how_far(claims: list[Claim]) -> str:
    """How far the claims reproduced at an offset are, for the report's counts.

    Within one step of the search's finest grid of the paper's setting, or beyond (and which).
    """
    far = [c for c in claims if c.verdict == "reproduced-at-offset"]
    beyond = [c.id for c in far if (c.offset_steps or 0.0) > 1.0]
    return (f" ({len(far) - len(beyond)} within one grid step of the paper's setting, "
            f"{len(beyond)} beyond: {', '.join(beyond) or 'none'})")

