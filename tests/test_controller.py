"""External control across processes: flutter suppression in lockstep, determinism with a slow
controller, and a controller that dies mid-run."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.analysis.signals import load_recording
from tests.rig_harness import rig

pytestmark = pytest.mark.integration  # real processes, ROS or a browser

# case A at U = 11 m/s, unforced: an LCO of μ_pp ≈ 2.2 from φ(0) = 0.1 rad
LCO_11 = ("case:=A", "airspeed_mps:=11.0", "theta0_deg:=0.0", "theta_s_deg:=0.0", "freq_hz:=0.0",
          "initial.phi_dot_radps:=0.0")


def controller(domain: int, *params: str) -> subprocess.Popen[str]:
    args = [sys.executable, "-m", "blade_rig_sim.ros.controller", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                            stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def lockstep_run(tmp: Path, name: str, duration: float, *ctl: str) -> np.ndarray:
    params = (*LCO_11, "rig.lockstep:=true", "rig.real_time_factor:=0.0", "rig.qos:=reliable",
              "rig.record:=true",
              f"rig.bag_dir:={tmp}", f"rig.bag_name:={name}", f"rig.duration_s:={duration}")
    with rig(*params) as (proc, probe):
        ctl_proc = controller(probe.context.get_domain_id(), *ctl)
        try:
            assert probe.spin_until(lambda: proc.poll() is not None, 120), "lockstep run stalled"
        finally:
            ctl_proc.send_signal(signal.SIGINT)
            ctl_proc.wait(timeout=10)
    rec = load_recording(tmp / name)
    assert rec.t.size == round(duration * 1000) + 1
    return rec.phi


def test_rate_feedback_in_lockstep_suppresses_the_limit_cycle(tmp_path: Path) -> None:
    phi = lockstep_run(tmp_path, "pd", 12.0, "kd:=0.0025", "start_time_s:=4.0")
    before = 0.5 * np.ptp(phi[2000:4000]) / math.radians(1)
    after = 0.5 * np.ptp(phi[9000:]) / math.radians(1)
    assert before > 2.0
    assert after < before / 2  # measured: 2.20 → 0.066


def test_a_slow_controller_in_lockstep_gives_the_same_trajectory(tmp_path: Path) -> None:
    fast = lockstep_run(tmp_path, "fast", 2.0, "kd:=0.0025", "start_time_s:=1.0")
    slow = lockstep_run(tmp_path, "slow", 2.0, "kd:=0.0025", "start_time_s:=1.0", "delay_s:=0.003")
    np.testing.assert_array_equal(fast, slow)


def test_killed_controller_falls_back_and_the_recording_has_no_gap(tmp_path: Path) -> None:
    params = ("rig.record:=true", f"rig.bag_dir:={tmp_path}", "rig.bag_name:=kill",
              "rig.command_timeout_s:=0.1")
    with rig(*params) as (_proc, probe):
        ctl = controller(probe.context.get_domain_id(), "kd:=0.0005")
        assert probe.spin_until(lambda: bool(probe.diagnostics)
                                and probe.diagnostics[-1]["command_source"] == "external", 30)
        assert float(probe.diagnostics[-1]["command_latency_p50_ms"]) > 0.0
        # a VM stall can already have made a command stale once: count from here
        before = int(probe.diagnostics[-1]["command_fallbacks"])
        ctl.kill()
        ctl.wait()
        assert probe.spin_until(lambda: probe.diagnostics[-1]["command_source"] == "swashplate"
                                and int(probe.diagnostics[-1]["command_fallbacks"]) > before, 10)
        n = len(probe.diagnostics)
        assert probe.spin_until(lambda: len(probe.diagnostics) > n + 1, 10)
        assert probe.diagnostics[-1]["command_source"] == "swashplate"  # and it stays there
        probe.spin_for(0.5)
    rec = load_recording(tmp_path / "kill")
    steps = np.round(rec.t / 1e-3).astype(int)
    np.testing.assert_array_equal(np.diff(steps), 1)  # every step, before and after the kill
