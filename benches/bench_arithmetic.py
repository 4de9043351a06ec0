"""The batch kernel's two arithmetics side by side: what ``fused`` changes, and what it gains.

Every run below is integrated twice, through the sweep the report uses, in ``exact`` and in
``fused`` arithmetic (:data:`blade_rig_sim.model.arithmetic.ARITHMETIC`). Per run it prints:

* whether every row's §7.3 class is the same in both;
* over the rows whose motion is periodic (or at rest): the largest relative difference of μ,
  of μ_pp, and of the section points (φ, φ' at the section, against the row's largest);
* over the chaotic rows, the same differences, for the record only: on a strange attractor
  the last bit grows by e^(λ1 t), so two arithmetics part after a few seconds, whichever is
  more accurate, and only the class and the statistics of the motion can agree.

The yardstick for a changed class is the exact kernel itself with every row's airspeed moved
by one ulp (a change of the size of one rounding): the classes that flip under it are those
no arithmetic can decide, and the fused kernel's changes are read against them (how many,
and how many are the same rows).

The runs are the report's kinds: the unforced LCO sweep of claim A3, the forced sweeps of
cases A, B and C along U, and Fig. 10's initial-condition map at the paper's size (64 × 64,
110 s, λ1 where the section does not decide), which is also timed in both arithmetics.
Not a test: the VM stalls, so the times are best-of-rounds and the ratio is what to read.

    python benches/bench_arithmetic.py [--n 64] [--duration 110] [--json docs/arithmetic.json]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report.sweeps import SweepResult, sweep

ARITHMETICS = ("exact", "fused")

def settled(motion: str) -> bool:
    """Whether rows of this §7.3 class must agree to the last digits: at rest or periodic."""
    return motion == "static" or motion.startswith("periodic-")

UNFORCED = {"theta0_deg": 0.0, "theta_s_deg": 0.0, "freq_hz": 0.0}


def runs(n: int, duration: float) -> dict[str, tuple[SimConfig, dict[str, Any], dict[str, Any]]]:
    """name → (configuration, sweep options, rows)."""
    u = np.arange(10.0, 24.01, 1.0)
    g = np.linspace(-1.0, 1.0, n)
    xx, yy = np.meshgrid(0.8 * g, 80.0 * g)
    line = {"duration_s": 60.0, "transient_s": 30.0}
    return {
        "A3: unforced LCO, case A, U 12–22": (
            preset("A", **UNFORCED, initial__phi_rad=0.1), line,
            {"airspeed_mps": np.arange(12.0, 22.01, 0.5)}),
        "forced, case A, U 10–24": (preset("A"), line, {"airspeed_mps": u}),
        "forced, case B, U 10–24": (preset("B"), line, {"airspeed_mps": u}),
        "forced, case C, U 10–24": (preset("C"), line, {"airspeed_mps": u}),
        f"Fig. 10 map, case C, {n} × {n}, {duration:g} s": (
            preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0),
            {"duration_s": duration, "transient_s": 10.0, "lyapunov": "undecided"},
            {"phi": xx.ravel(), "phi_dot": yy.ravel()}),
    }


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b| / max(|a|) over the finite entries (0 where there are none)."""
    ok = np.isfinite(a) & np.isfinite(b)
    if not ok.any():
        return 0.0
    scale = float(np.max(np.abs(a[ok]))) or 1.0
    return float(np.max(np.abs(a[ok] - b[ok]))) / scale


def section_difference(e: SweepResult, f: SweepResult, rows: np.ndarray) -> float:
    """The largest relative difference of the section points of ``rows``."""
    worst = 0.0
    for m in rows:
        k = int(min(e.sec_n[m], f.sec_n[m]))
        if e.sec_n[m] != f.sec_n[m]:
            return math.inf
        for a, b in ((e.sec_phi, f.sec_phi), (e.sec_phi_dot, f.sec_phi_dot)):
            worst = max(worst, relative(a[m, :k], b[m, :k]))
    return worst


def changes(a: list[str], b: list[str]) -> list[tuple[int, str, str]]:
    """The rows whose class differs: (row, class in a, class in b)."""
    return [(m, x, y) for m, (x, y) in enumerate(zip(a, b, strict=True)) if x != y]


def compare(e: SweepResult, f: SweepResult, ulp: SweepResult) -> dict[str, Any]:
    """How far the fused run ``f`` is from the exact run ``e``, row for row; ``ulp`` is the
    exact run with the airspeed one ulp up."""
    ce, cf = e.classify(), f.classify()
    out: dict[str, Any] = {"rows": len(ce), "classes": {c: ce.count(c) for c in sorted(set(ce))},
                           "class_changes": changes(ce, cf),
                           "class_changes_one_ulp": changes(ce, ulp.classify())}
    for group, keep in (("settled", settled), ("chaotic", lambda c: c == "chaotic")):
        rows = np.array([m for m, c in enumerate(ce) if keep(c) and cf[m] == c], dtype=int)
        if rows.size:
            out[group] = {"rows": int(rows.size)}
            for against, other in (("fused", f), ("one_ulp", ulp)):
                out[group][against] = {
                    "mu": relative(e.mu[rows], other.mu[rows]),
                    "mu_pp": relative(e.mu_pp[rows], other.mu_pp[rows]),
                    "sections": section_difference(e, other, rows)}
    return out


def timed(cfg: SimConfig, options: dict[str, Any], rows: dict[str, Any],
          arithmetic: str) -> tuple[SweepResult, float]:
    t0 = time.perf_counter()
    res = sweep(cfg, arithmetic=arithmetic, **options, **rows)
    return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=64, help="map points per axis")
    ap.add_argument("--duration", type=float, default=110.0, help="seconds per map point")
    ap.add_argument("--rounds", type=int, default=2, help="timed rounds of the map in each")
    ap.add_argument("--json", type=Path, help="write the results here too")
    args = ap.parse_args()

    cfg0 = preset("C")
    for arithmetic in ARITHMETICS:  # compiled (or loaded) before anything is timed
        sweep(cfg0, duration_s=0.2, transient_s=0.1, lyapunov="all", arithmetic=arithmetic,
              phi=np.zeros(2))
    report: dict[str, Any] = {}
    for name, (cfg, options, rows) in runs(args.n, args.duration).items():
        results = {a: timed(cfg, options, rows, a) for a in ARITHMETICS}
        speeds = np.broadcast_to(rows.get("airspeed_mps", cfg.operating.airspeed_mps),
                                 next(iter(rows.values())).shape)
        moved = timed(cfg, options, {**rows, "airspeed_mps": np.nextafter(speeds, np.inf)},
                      "exact")[0]
        entry = compare(results["exact"][0], results["fused"][0], moved)
        if "map" in name:
            walls = {a: [results[a][1]] for a in ARITHMETICS}
            for _ in range(args.rounds - 1):
                for a in ARITHMETICS:
                    walls[a].append(timed(cfg, options, rows, a)[1])
            entry["wall_s"] = {a: min(w) for a, w in walls.items()}
        report[name] = entry
        print(f"{name}: {entry['rows']} rows {entry['classes']}; classes changed: fused "
              f"{len(entry['class_changes'])}, exact with U one ulp up "
              f"{len(entry['class_changes_one_ulp'])}")
        for label in ("class_changes", "class_changes_one_ulp"):
            for m, was, now in entry[label]:
                print(f"  {label}: row {m} {was} → {now}")
        for group in ("settled", "chaotic"):
            for against in ("fused", "one_ulp"):
                if group in entry:
                    g = entry[group][against]
                    print(f"  {group:8} {entry[group]['rows']:5} rows, {against:7}: μ "
                          f"{g['mu']:.1e}, μ_pp {g['mu_pp']:.1e}, section points "
                          f"{g['sections']:.1e} (largest relative difference from exact)")
        if "wall_s" in entry:
            w = entry["wall_s"]
            print(f"  wall: exact {w['exact']:.1f} s, fused {w['fused']:.1f} s "
                  f"({w['exact'] / w['fused']:.2f}×)")
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")


if __name__ == "__main__":
    main()
