"""A controller FMU in the 1 kHz lockstep loop: the real-time factor it keeps, and its cost.

Two lockstep runs of the flutter case (case A, U = 11 m/s, 1 kHz physics and states,
``rig.real_time_factor`` 1, so that the loop must answer each state within its millisecond to
keep real time): the packaged PD controller (Python, in its node) and the same PD law as a C
FMU (``examples/fmu/pd_controller.c``) in ``fmu_controller``, which runs it in a process of its
own. Printed per run: the real-time factor the rig achieved (its final diagnostics), the
command latency p50/p99, μ_pp after switch-on, and for the FMU the mean wall time of one
``step`` (inputs, ``doStep`` and outputs across the pipe to the FMU's process).

    python benches/bench_fmu.py [--dwell 20]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from blade_rig_sim.testing import Bench
from blade_rig_sim.testing.domains import lease
from blade_rig_sim.tools.sheet_index import final_diagnostics

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from tests.fmus import c_pd_fmu  # noqa: E402 - the tests' builder of the C FMU

FLUTTER = {"case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
           "freq_hz": 0.0, "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}


def main() -> int:
    """Run both and print one line each."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--dwell", type=float, default=20.0, help="sim time of each run [s]")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp, lease() as domain:
        base = Path(tmp)
        (base / "logs").mkdir()
        bench = Bench(base, {"ROS_DOMAIN_ID": str(domain.domain),
                             "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                             "ROS_LOG_DIR": str(base / "logs")})
        fmu = c_pd_fmu(base / "pd.fmu")
        for label, controller in (("packaged PD (Python node)", {"type": "pd", "kd": 0.0025}),
                                  ("PD as a C FMU (fmu_controller)",
                                   {"type": "fmu", "fmu": str(fmu)})):
            result = bench.run({**controller, "start_time_s": 4.0}, start_time_s=4.0,
                               dwell_s=args.dwell, rig={"real_time_factor": 1.0}, **FLUTTER)
            final = final_diagnostics(result.log)
            line = (f"{label}: RTF {float(final['real_time_factor_achieved']):.4f}, latency "
                    f"p50 {result.latency_p50_ms} ms p99 {result.latency_p99_ms} ms, "
                    f"μ_pp {result.mu_pp_before:.6f} → {result.mu_pp_after:.6f}, lockstep "
                    f"timeouts {result.counts.get('lockstep_timeouts', 0)}")
            ctl_log = result.log.parent / f"{result.name}-controller.log"
            for text in ctl_log.read_text().splitlines():
                if text.startswith("{") and "step_us" in text:
                    line += f", FMU step {json.loads(text)['step_us']} µs"
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
