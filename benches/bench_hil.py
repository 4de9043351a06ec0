"""The packaged flutter suppressor on the HIL bench: perfect sensors, the realistic preset, and
each fault in turn; the table the HIL guide shows, and one picture of a run with a gust.

Each row is one lockstep run of ``flutter_suppressor`` against the rig (case A at U = 11,
switched on at 4 s, with a fixed 10 ms loop delay, ``rig.command_delay_ms``, so that no
machine's speed or load decides the result: any machine gives the same numbers), on a ROS
domain of its own, with the fault from 9 s (a parked blade disturbed) or from switch-on at
4 s (a degraded loop asked to capture the cycle); on perfect sensors, so that each row shows
one effect, unless it says otherwise. μ_pp before is over the 2 s before switch-on, after over
the run's steady window (its second half, 8–16 s: the fault and what follows it); "holds" is a
reduction of at least 10×.

    python benches/bench_hil.py [--out docs/hil] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.protocol import JOINT_STATES, TRUTH_AIRSPEED, TRUTH_JOINT_STATES
from blade_rig_sim.testing import Bench
from blade_rig_sim.testing.domains import lease

REPO = Path(__file__).resolve().parent.parent
FLUTTER: dict[str, Any] = {
    "case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0, "freq_hz": 0.0,
    "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}
SUPPRESSOR = {"type": "suppressor", "start_time_s": 4.0}
RIG = {"command_delay_ms": 10.0}
DWELL_S, AT_S, HOLDS_BY = 16.0, 9.0, 10.0
#: Each row: its name, what it is, the sensors and the faults (from AT_S unless they say).
ROWS: tuple[tuple[str, str, str | None, list[dict[str, Any]]], ...] = (
    ("perfect", "perfect sensors, no fault", None, []),
    ("realistic", "the `realistic` sensor preset", "realistic", []),
    ("dropout", "no states for 0.5 s", None, [{"kind": "dropout", "for_s": 0.5}]),
    ("packet-loss", "20 % of states lost, from switch-on", None,
     [{"kind": "packet_loss", "probability": 0.2, "at_s": 4.0}]),
    ("frozen-stamp", "a frozen stamp for 0.5 s", None,
     [{"kind": "frozen_stamp", "for_s": 0.5}]),
    ("stuck-pitch", "φ sensor stuck for 0.5 s", None,
     [{"kind": "stuck", "channel": "pitch", "for_s": 0.5}]),
    ("saturated-pitch", "φ sensor saturated at ±0.01 rad, from switch-on", None,
     [{"kind": "saturated", "channel": "pitch", "limit_rad": 0.01, "at_s": 4.0}]),
    ("servo-stuck", "servo stuck for 0.5 s", None,
     [{"kind": "servo_stuck", "for_s": 0.5}]),
    ("servo-rate", "servo rate limit 1 rad/s, from switch-on", None,
     [{"kind": "servo_rate_limit", "rate_limit_radps": 1.0, "at_s": 4.0}]),
    ("servo-bandwidth", "servo bandwidth 10 Hz, from switch-on", None,
     [{"kind": "servo_bandwidth", "bandwidth_hz": 10.0, "at_s": 4.0}]),
    ("servo-dead-band", "servo dead band 0.005 rad, from switch-on", None,
     [{"kind": "servo_dead_band", "width_rad": 0.005, "at_s": 4.0}]),
    ("gust-step", "U + 1 m/s step", None,
     [{"kind": "gust_step", "amplitude_mps": 1.0}]),
    ("gust-1cos", "1 − cos gust, 2 m/s over 0.5 s", None,
     [{"kind": "gust_1cos", "amplitude_mps": 2.0, "for_s": 0.5}]),
    ("gust-1cos-realistic", "the same gust, `realistic` sensors", "realistic",
     [{"kind": "gust_1cos", "amplitude_mps": 2.0, "for_s": 0.5}]),
    ("dryden", "Dryden σ_u 0.5 m/s, L_u 2 m", None,
     [{"kind": "dryden", "intensity_mps": 0.5, "scale_m": 2.0}]),
    ("gust-w-step", "vertical gust w + 0.5 m/s step", None,
     [{"kind": "gust_w_step", "amplitude_mps": 0.5}]),
    ("gust-w-1cos", "CS-25 vertical gust, U_ds 1 m/s, H 3 m", None,
     [{"kind": "gust_w_1cos", "amplitude_mps": 1.0, "gradient_m": 3.0}]),
    ("dryden-w", "vertical Dryden σ_w 0.5 m/s, L_w 2 m", None,
     [{"kind": "dryden_w", "intensity_mps": 0.5, "scale_m": 2.0}]),
    ("von-karman", "von Kármán σ_u 0.5 m/s, L_u 2 m", None,
     [{"kind": "von_karman", "intensity_mps": 0.5, "scale_m": 2.0}]),
    ("von-karman-w", "vertical von Kármán σ_w 0.5 m/s, L_w 2 m", None,
     [{"kind": "von_karman_w", "intensity_mps": 0.5, "scale_m": 2.0}]),
    ("clock-jitter", "sample-clock jitter σ 100 µs, from switch-on", None,
     [{"kind": "clock_jitter", "sigma_us": 100.0, "at_s": 4.0}]),
    ("duplicate", "20 % of states sent twice, from switch-on", None,
     [{"kind": "duplicate", "probability": 0.2, "at_s": 4.0}]),
    ("reorder", "20 % of states held behind the next, from switch-on", None,
     [{"kind": "reorder", "probability": 0.2, "at_s": 4.0}]),
    ("delay-jitter", "states delayed by 0 to 2 periods more, from switch-on", None,
     [{"kind": "delay_jitter", "max_periods": 2, "at_s": 4.0}]),
    ("scale-factor", "φ reads 5 % high, from switch-on", None,
     [{"kind": "scale_factor", "channel": "pitch", "error": 0.05, "at_s": 4.0}]),
    ("cross-coupling", "φ reads 2 % of β besides, from switch-on", None,
     [{"kind": "cross_coupling", "channel": "pitch", "coefficient": 0.02, "at_s": 4.0}]),
    ("nonlinearity", "φ reads φ + 10 φ³, from switch-on", None,
     [{"kind": "nonlinearity", "channel": "pitch", "cubic_per_rad2": 10.0, "at_s": 4.0}]),
    ("backlash", "φ read through 0.002 rad of play, from switch-on", None,
     [{"kind": "backlash", "channel": "pitch", "width_rad": 0.002, "at_s": 4.0}]),
    ("missed-counts", "φ's encoder misses 1 % of 0.0004 rad counts, from switch-on", None,
     [{"kind": "missed_counts", "channel": "pitch", "probability": 0.01,
       "count_rad": 0.0004, "at_s": 4.0}]),
    ("bias-walk", "φ's bias random-walks, σ 0.001 rad/√s, from switch-on", None,
     [{"kind": "bias_walk", "channel": "pitch", "sigma_radps": 0.001, "at_s": 4.0}]),
    ("flicker-noise", "1/f noise on φ, 1e-9 rad²/Hz at 1 Hz, from switch-on", None,
     [{"kind": "flicker_noise", "channel": "pitch", "level_rad2_per_hz": 1e-9, "at_s": 4.0}]),
    ("burst-loss", "burst loss (Gilbert–Elliott, 1/p_bad_good = 4 states), from switch-on",
     None, [{"kind": "burst_loss", "p_good_bad": 0.02, "p_bad_good": 0.25, "at_s": 4.0}]),
    ("freeplay-growth", "freeplay φ_a 1° → 2° over 2 s", None,
     [{"kind": "freeplay_growth", "rate_degps": 0.5, "for_s": 2.0}]),
)


def run_row(bench: Bench, name: str, sensors: str | None,
            faults: list[dict[str, Any]]) -> dict[str, Any]:
    started = time.monotonic()
    result = bench.run(SUPPRESSOR, dwell_s=DWELL_S, name=name, rig=RIG,
                       sensors=sensors, faults=[{"at_s": AT_S, **f} for f in faults],
                       **FLUTTER)
    reduction = result.reduction
    return {"name": name, "ok": result.ok, "mu_pp_before": result.mu_pp_before,
            "mu_pp_after": result.mu_pp_after,  # JSON has no inf: a blade parked still is "inf"
            "reduction": "inf" if reduction == math.inf else reduction,
            "holds": bool(reduction is not None and reduction >= HOLDS_BY),
            "latency_p50_ms": result.latency_p50_ms, "latency_p99_ms": result.latency_p99_ms,
            "counts": dict(result.counts), "wall_s": round(time.monotonic() - started, 1),
            "bag": str(result.bag)}


def gust_picture(bag: Path, out: Path) -> None:
    """The whole run's φ, then U and φ (true and measured) around the 1 − cos gust."""
    def topic(name: str, joints: tuple[str, ...]) -> dict[str, np.ndarray]:
        return cdr.decode_joint_states([m.data for m in Bag(bag).messages([name])], joints)

    truth = topic(TRUTH_JOINT_STATES.name, ("flap", "pitch"))
    measured = topic(JOINT_STATES.name, ("flap", "pitch"))
    wind = topic(TRUTH_AIRSPEED.name, ("airspeed",))
    fig, (ax_run, ax_u, ax_phi) = plt.subplots(3, 1, figsize=(8, 7),
                                               gridspec_kw={"height_ratios": [2, 1, 2]})
    ax_run.plot(truth["t"], truth["position"][:, 1], lw=0.5, color="tab:blue")
    ax_run.axvline(SUPPRESSOR["start_time_s"], color="grey", ls=":")
    ax_run.axvspan(AT_S, AT_S + 0.5, color="tab:green", alpha=0.2)
    ax_run.set_ylabel("φ true [rad]")
    ax_run.set_title("the run: flutter, the suppressor on at 4 s, the gust at 9 s", fontsize=9)
    zoom = (AT_S - 0.3, AT_S + 1.2)

    def window(d: dict[str, np.ndarray]) -> np.ndarray:
        return (d["t"] >= zoom[0]) & (d["t"] <= zoom[1])

    w, m, t = window(wind), window(measured), window(truth)
    ax_u.plot(wind["t"][w], wind["position"][w, 0], color="tab:green")
    ax_u.set_ylabel("U [m/s]")
    ax_phi.step(measured["t"][m], measured["position"][m, 1], where="post", lw=0.7,
                color="tab:orange", label="φ measured (/joint_states)")
    ax_phi.plot(truth["t"][t], truth["position"][t, 1], lw=1.0, color="tab:blue",
                label="φ true (/blade_rig/truth/joint_states)")
    ax_phi.set_ylabel("φ [rad]")
    ax_phi.set_xlabel("sim time [s]")
    ax_phi.legend(loc="lower right", fontsize=8)
    ax_u.set_title("around the gust: the encoder's counts and the residual cycle", fontsize=9)
    fig.suptitle("flutter_suppressor, realistic sensors, a 2 m/s 1 − cos gust over 0.5 s "
                 "(case A, U = 11)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "hil")
    parser.add_argument("--only", nargs="*", default=None, help="row names to run")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-hil-"))
    (work / "logs").mkdir()
    rows = []
    with lease() as domain:
        bench = Bench(work, {"ROS_DOMAIN_ID": str(domain.domain),
                             "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                             "ROS_LOG_DIR": str(work / "logs")})
        for name, what, sensors, faults in ROWS:
            if args.only and name not in args.only:
                continue
            row = {"what": what, "sensors": sensors or "perfect", "faults": faults,
                   **run_row(bench, name, sensors, faults)}
            print(json.dumps({k: row[k] for k in ("name", "mu_pp_before", "mu_pp_after",
                                                  "reduction", "holds", "wall_s")}),
                  flush=True)
            rows.append(row)
    args.out.mkdir(parents=True, exist_ok=True)
    results = args.out / "results.json"
    if args.only and results.exists():  # the other rows kept, in the table's order
        kept = {r["name"]: r for r in json.loads(results.read_text())["rows"]}
        kept.update({r["name"]: r for r in rows})
        rows = [kept[name] for name, *_ in ROWS if name in kept]
    results.write_text(json.dumps(
        {"setting": {"flutter": FLUTTER, "controller": SUPPRESSOR, "rig": RIG,
                     "dwell_s": DWELL_S, "fault_at_s": AT_S, "holds_by": HOLDS_BY},
         "rows": [{k: v for k, v in r.items() if k != "bag"} for r in rows]}, indent=1) + "\n")
    gust = next((r for r in rows if r["name"] == "gust-1cos-realistic"), None)
    if gust is not None and gust["ok"] and "bag" in gust:
        gust_picture(Path(gust["bag"]), args.out / "gust.png")
    print(f"wrote {results}; runs in {work}")
    return 0 if all(r["ok"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
