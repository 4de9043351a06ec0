"""A 400-value bifurcation diagram of 110 s runs, with λ1 on every run (target: ≤ 30 s here).

Times ``blade-rig bifurcation``'s work, batched on the kernel, for case A's period-doubling line
(θs at U = 8 m/s, 10 Hz) and case C's C4 line (φ(0) at U = 12 m/s), and compares it with what
one run at a time would take: ``simulate`` plus ``largest_lyapunov`` on a sample of the
values, extrapolated to all of them. A continuation (two branches, value after value) is timed
on a few values and given per value. Not a test: the VM stalls; the ratios are what to read.

    python benches/bench_bifurcation.py [--values 400] [--duration 110] [--sample 3]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

LINES = {
    "case A, θs 2.0…3.0° (U = 8, 10 Hz)": ("A", "theta_s", 2.0, 3.0,
                                           {"airspeed_mps": 8.0, "theta0_deg": 0.0,
                                            "theta_s_deg": 1.5, "freq_hz": 10.0}),
    "case C, φ(0) −0.8…0.8 rad (C4's line)": ("C", "phi0", -0.8, 0.8,
                                              {"airspeed_mps": 12.0, "theta0_deg": 1.0,
                                               "theta_s_deg": 1.5, "freq_hz": 11.0}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--values", type=int, default=400)
    ap.add_argument("--duration", type=float, default=110.0)
    ap.add_argument("--sample", type=int, default=3, help="values run one at a time")
    ap.add_argument("--continuation", type=int, default=8, help="values of the continuation")
    args = ap.parse_args()

    from blade_rig_sim.analysis.lyapunov import largest_lyapunov
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.report.axes import AXES
    from blade_rig_sim.report.bifurcation import bifurcation
    from blade_rig_sim.stepping.simulate import simulate

    out = {}
    for title, (case, parameter, lo, hi, kw) in LINES.items():
        cfg = preset(case, **kw)
        values = np.linspace(lo, hi, args.values)
        bifurcation(cfg, parameter, values[:2], duration_s=0.5, transient_s=0.2)  # compiled
        t0 = time.perf_counter()
        b = bifurcation(cfg, parameter, values, duration_s=args.duration)
        batched = time.perf_counter() - t0
        axis = AXES[parameter]
        t0 = time.perf_counter()
        for v in values[:: max(1, values.size // args.sample)][: args.sample]:
            key = {"theta_s": "theta_s_deg", "phi0": "initial__phi_rad"}[parameter]
            one = preset(case, **{**kw, key: float(v)})
            simulate(one, args.duration)
            largest_lyapunov(one)
        loop = (time.perf_counter() - t0) / args.sample * values.size
        t0 = time.perf_counter()
        if not axis.initial:
            bifurcation(cfg, parameter, values[: args.continuation], duration_s=args.duration,
                        continuation=True)
        per_value = (time.perf_counter() - t0) / args.continuation
        out[title] = {"values": values.size, "batched_s": round(batched, 1),
                      "one_at_a_time_s": round(loop, 1), "speedup": round(loop / batched, 1),
                      "continuation_s_per_value": round(per_value, 2) if not axis.initial
                      else None,
                      "windows": len(b.diagrams[0].windows())}
        print(title, json.dumps(out[title]), flush=True)


if __name__ == "__main__":
    main()
