"""Kernel speed: the rig's per-step path, whole runs, the batched stepper, and compile cost.

Prints absolute numbers and ratios against baselines measured in the same run: the previous,
scalar kernel (commit ``baseline.BASELINE``, in a child, alternating with the current tree),
the same RHS and RK4 executed as plain Python/numpy (numba's JIT disabled, in a child) and
scipy's ``solve_ivp`` (DOP853). Not a test: the VM stalls, so read the best of several repeats.

    python benches/bench_kernel.py [--batch 4096] [--repeats 5] [--baseline REF]
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from baseline import BASELINE, measure

CHILD = "_BLADE_RIG_BENCH_CHILD"


def best_of(repeats: int, func) -> float:  # type: ignore[no-untyped-def]
    """Best wall time [s] of ``repeats`` calls."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - t0)
    return best


def rig_step_us(steps: int, repeats: int) -> float:
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.stepping.stepper import Stepper

    stepper = Stepper(preset("C"))

    def loop() -> None:
        for _ in range(steps):
            stepper.step()

    return best_of(repeats, loop) / steps * 1e6


def batch_rate(batch: int, repeats: int, **arithmetic: str) -> float:
    """The batched stepper's trajectory-steps/s, case C (in ``arithmetic``, where given)."""
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.stepping.batch import BatchStepper

    stepper = BatchStepper(preset("C"), batch, **arithmetic)
    stepper.reinit(phi=np.linspace(-0.5, 0.5, batch))
    stepper.advance(1)
    nsteps = 500
    return batch * nsteps / best_of(repeats, lambda: stepper.advance(nsteps))


def speeds(batch: int, repeats: int) -> dict[str, float]:
    """The rig step and a whole recorded run [µs a step], and the batched rate
    [trajectory-steps/s] of whichever ``blade_rig_sim`` is imported (``baseline.measure``),
    in the fused arithmetic too where it has one."""
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.stepping.batch import BatchStepper
    from blade_rig_sim.stepping.simulate import simulate

    out = {"step_us": rig_step_us(20000, repeats),
           "run_us": best_of(repeats, lambda: simulate(preset("C"), 20.0)) / 20000 * 1e6,
           "batch_per_s": batch_rate(batch, repeats)}
    if "arithmetic" in inspect.signature(BatchStepper).parameters:
        out["batch_fused_per_s"] = batch_rate(batch, repeats, arithmetic="fused")
    return out


def start_times() -> dict[str, float]:
    """The first call's wall time [s] on a cold numba cache, then on the warm one, each in a
    fresh child (of whichever ``blade_rig_sim`` is imported)."""
    code = ("import time; t=time.perf_counter(); "
            "from blade_rig_sim.model.presets import preset; "
            "from blade_rig_sim.stepping.stepper import Stepper; "
            "from blade_rig_sim.stepping.batch import BatchStepper; "
            "Stepper(preset('C')); b=BatchStepper(preset('C'), 2); b.advance(1); "
            "print(time.perf_counter()-t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        times = [float(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                      capture_output=True, text=True).stdout.split()[-1])
                 for _ in range(2)]
    return {"cold_s": times[0], "warm_s": times[1]}


def child_numpy_step_us() -> None:
    """Run in a child with NUMBA_DISABLE_JIT=1: the same kernel as plain Python/numpy."""
    print(json.dumps({"numpy_step_us": rig_step_us(200, 1)}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=4096)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--baseline", default=BASELINE, help="the commit to compare with")
    ap.add_argument("--rounds", type=int, default=2, help="alternating child runs of each")
    args = ap.parse_args()

    runs: dict[str | None, list[dict[str, float]]] = {args.baseline: [], None: []}
    for _ in range(args.rounds):
        for ref, results in runs.items():
            results.append(measure(ref, "bench_kernel", "speeds", batch=args.batch,
                                   repeats=args.repeats))
    def best(results: list[dict[str, float]]) -> dict[str, float]:
        fastest = {key: max(r.get(key, 0.0) for r in results)
                   for key in ("batch_per_s", "batch_fused_per_s")}
        return {"step_us": min(r["step_us"] for r in results),
                "run_us": min(r["run_us"] for r in results), **fastest}

    before, now = best(runs[args.baseline]), best(runs[None])

    start = {ref: measure(ref, "bench_kernel", "start_times") for ref in (args.baseline, None)}
    cold, warm = start[None]["cold_s"], start[None]["warm_s"]

    from scipy.integrate import solve_ivp

    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.stepping.packing import initial_state
    from blade_rig_sim.stepping.simulate import scipy_rhs

    cfg = preset("C")
    step_us, run_us, batch_now = now["step_us"], now["run_us"], now["batch_per_s"]

    child = subprocess.run([sys.executable, __file__], env=dict(os.environ, NUMBA_DISABLE_JIT="1",
                           **{CHILD: "1"}), check=True, capture_output=True, text=True)
    numpy_us = json.loads(child.stdout)["numpy_step_us"]

    f = scipy_rhs(cfg)
    span = 0.2
    t_ivp = best_of(1, lambda: solve_ivp(f, (0, span), initial_state(cfg), method="DOP853",
                                         rtol=1e-8, max_step=1e-3))
    ivp_ms = t_ivp / (span * 1000) * 1e3

    ref = args.baseline
    rows = [
        ("rig path: Stepper.step(), case C", f"{step_us:.2f} µs/step",
         f"{numpy_us / step_us:,.0f}× numpy"),
        (f"  the same, kernel of {ref}", f"{before['step_us']:.2f} µs/step",
         f"now {before['step_us'] / step_us:.2f}× faster"),
        ("whole run: simulate() incl. outputs", f"{run_us:.2f} µs/step",
         f"{numpy_us / run_us:,.0f}× numpy"),
        (f"  the same, kernel of {ref}", f"{before['run_us']:.2f} µs/step",
         f"now {before['run_us'] / run_us:.2f}× faster"),
        (f"batched, M = {args.batch}, {os.cpu_count()} cores",
         f"{batch_now:.3g} traj-steps/s", f"{batch_now * numpy_us * 1e-6:,.0f}× numpy"),
        (f"  the same, kernel of {ref}", f"{before['batch_per_s']:.3g} traj-steps/s",
         f"now {batch_now / before['batch_per_s']:.2f}× faster"),
        ("  the same, fused arithmetic (as sweeps run)",
         f"{now['batch_fused_per_s']:.3g} traj-steps/s",
         f"{now['batch_fused_per_s'] / before['batch_per_s']:.2f}× the kernel of {ref}"),
        ("plain numpy RK4 (same RHS, JIT off)", f"{numpy_us:.0f} µs/step", "1×"),
        ("scipy solve_ivp DOP853, rtol 1e-8", f"{ivp_ms:.2f} ms per sim ms",
         f"{ivp_ms * 1e3 / run_us:,.0f}× slower than RK4"),
        ("first call, cold numba cache", f"{cold:.1f} s",
         f"kernel of {ref}: {start[ref]['cold_s']:.1f} s"),
        ("first call, warm cache (every later start)", f"{warm:.2f} s",
         f"kernel of {ref}: {start[ref]['warm_s']:.2f} s"),
    ]
    width = max(len(r[0]) for r in rows)
    for name, value, ratio in rows:
        print(f"{name:<{width}}  {value:>24}  {ratio}")


if __name__ == "__main__":
    if os.environ.get(CHILD):
        child_numpy_step_us()
    else:
        main()
