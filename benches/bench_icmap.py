"""An initial-condition map at the paper's size: 64 × 64 points, 110 s each (Fig. 10's case C).

Times the batched sweep (all local cores) with and without the Lyapunov companions, and
compares it with what a per-trajectory loop would take: our own RK4 stepper one trajectory at
a time, and ``scipy.integrate.solve_ivp`` (RK45 and DOP853 on the same compiled RHS). The
loops are timed on a sample of map points over a short span and extrapolated to the
trajectory-seconds the map actually integrates (diverged rows stop early in the batch, so the
loops are charged only for the same live time). Not a test: the VM stalls; ratios are what
to read. The two batched maps are also run under the previous, scalar kernel (commit
``baseline.BASELINE``, in a child) and printed as ratios.

    python benches/bench_icmap.py [--n 64] [--duration 110] [--sample 4] [--span 1.0]
                                  [--baseline REF | --no-baseline]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from baseline import BASELINE, measure


def _config_and_grid(n: int):  # type: ignore[no-untyped-def]
    from blade_rig_sim.model.presets import preset

    cfg = preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)
    g = np.linspace(-1.0, 1.0, n)
    xx, yy = np.meshgrid(0.8 * g, 80.0 * g)
    return cfg, xx.ravel(), yy.ravel()


def map_times(n: int, duration: float) -> dict[str, float]:
    """Wall time [s] of the n × n map without Lyapunov companions, with them on every row, and
    (where the package has it) only on the rows their section leaves undecided, under
    whichever ``blade_rig_sim`` is imported (see ``baseline.measure``)."""
    from blade_rig_sim.report import sweeps

    modes: dict[str, object] = {"map_s": "none", "map_lyapunov_s": "all",
                                "map_lyapunov_undecided_s": "undecided"}
    if not hasattr(sweeps, "LyapunovRows"):  # a baseline from before the choice: a bool
        modes = {"map_s": False, "map_lyapunov_s": True}
    cfg, phi, phid = _config_and_grid(n)
    sweeps.sweep(cfg, duration_s=0.2, transient_s=0.1, lyapunov=modes["map_lyapunov_s"],
                 phi=phi[:8], phi_dot=phid[:8])
    out = {}
    for key, lyapunov in modes.items():
        t0 = time.perf_counter()
        sweeps.sweep(cfg, duration_s=duration, transient_s=10.0, lyapunov=lyapunov, phi=phi,
                     phi_dot=phid)
        out[key] = time.perf_counter() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=64, help="map points per axis")
    ap.add_argument("--duration", type=float, default=110.0, help="seconds per point")
    ap.add_argument("--sample", type=int, default=4, help="points timed for the loops")
    ap.add_argument("--span", type=float, default=1.0, help="seconds timed per sampled point")
    ap.add_argument("--baseline", default=BASELINE, help="the commit to compare with")
    ap.add_argument("--no-baseline", action="store_true", help="skip the baseline maps")
    args = ap.parse_args()

    from scipy.integrate import solve_ivp

    from blade_rig_sim.report.sweeps import sweep
    from blade_rig_sim.stepping.packing import initial_state
    from blade_rig_sim.stepping.simulate import scipy_rhs, simulate

    cfg, phi, phid = _config_and_grid(args.n)
    now = measure(None, "bench_icmap", "map_times", n=args.n, duration=args.duration)
    before = (None if args.no_baseline else
              measure(args.baseline, "bench_icmap", "map_times", n=args.n,
                      duration=args.duration))
    res = sweep(cfg, duration_s=args.duration, transient_s=10.0, phi=phi, phi_dot=phid)
    nsteps = round(args.duration / cfg.dt_s)
    live_s = float(np.sum(np.where(res.diverged, res.div_step, nsteps))) * cfg.dt_s
    classes = res.classify()

    rng = np.random.default_rng(1)
    pick = rng.choice(phi.size, args.sample, replace=False)
    points = [cfg.with_values(initial__phi_rad=float(phi[i]),
                              initial__phi_dot_radps=float(phid[i])) for i in pick]
    simulate(points[0], 0.01)

    def per_second(run_one) -> float:  # type: ignore[no-untyped-def]
        """Wall time per trajectory-second; ``run_one`` returns the sim time it reached."""
        t0 = time.perf_counter()
        reached = sum(run_one(c) for c in points)
        return (time.perf_counter() - t0) / reached

    def bounded(t: float, q: np.ndarray) -> float:  # stop where the batch does (§7.3)
        return min(cfg.phi_max_rad - abs(q[3]), cfg.beta_max_rad - abs(q[1]))

    bounded.terminal = True  # type: ignore[attr-defined]

    def ivp(method: str, **tol: float):  # type: ignore[no-untyped-def]
        return lambda c: solve_ivp(scipy_rhs(c), (0, args.span), initial_state(c),
                                   method=method, events=bounded, **tol).t[-1]

    loops = {
        "our RK4, one trajectory at a time": per_second(
            lambda c: simulate(c, args.span).t[-1]),
        "solve_ivp RK45, rtol 1e-6, atol 1e-9": per_second(ivp("RK45", rtol=1e-6, atol=1e-9)),
        "solve_ivp DOP853, rtol 1e-8, max_step 1 ms": per_second(
            ivp("DOP853", rtol=1e-8, max_step=1e-3)),
    }

    m = phi.size
    print(f"{args.n} × {args.n} map, {args.duration:g} s per point, {os.cpu_count()} cores; "
          f"{live_s / (m * args.duration):.0%} of the trajectory-time is live; "
          f"chaotic {classes.count('chaotic')}, divergent {classes.count('divergent')}, "
          f"left to λ1 by the section {int(res.undecided().sum())}")
    rows = [("batched sweep, no Lyapunov", now["map_s"], 1.0),
            ("batched sweep + Lyapunov companions on every row", now["map_lyapunov_s"], 1.0),
            ("batched sweep + λ1 where the section does not decide (as the report)",
             now["map_lyapunov_undecided_s"], 1.0)]
    rows += [(f"{name} (extrapolated)", sec * live_s, sec * live_s / now["map_s"])
             for name, sec in loops.items()]
    if before is not None:
        rows += [(f"batched sweep, no Lyapunov, kernel of {args.baseline}", before["map_s"],
                  before["map_s"] / now["map_s"]),
                 (f"batched sweep + Lyapunov on every row, kernel of {args.baseline}",
                  before["map_lyapunov_s"], before["map_lyapunov_s"] / now["map_lyapunov_s"])]
    width = max(len(r[0]) for r in rows)
    for name, wall, ratio in rows:
        rel = "" if ratio == 1.0 else f"{ratio:,.2f}× the same map now (like for like)"
        print(f"{name:<{width}}  {wall:>10.1f} s  {wall / 3600:>7.2f} h  {rel}")


if __name__ == "__main__":
    main()
