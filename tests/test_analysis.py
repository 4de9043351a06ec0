"""Analysis: chaos and periodicity per MODEL.md §7.3, bags and npz alike, bad inputs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from blade_rig_sim.analysis.amplitude import reference_phi, run_amplitude
from blade_rig_sim.analysis.sections import external_section
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.analysis.summary import summarize
from blade_rig_sim.bags import cdr as messages
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.simulate import simulate

SAMPLE = Path(__file__).resolve().parent.parent / "bags/sample"


def test_forced_case_a_is_chaotic_with_a_diffuse_section() -> None:
    """F1: U = 8, θs = 1.5°, 10 Hz, zero IC; 1000 driving cycles after the transient."""
    cfg = preset("A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5, freq_hz=10.0,
                 initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
    rec = Recording.from_trajectory(simulate(cfg, 110.0))
    sec = external_section(rec)
    assert sec.phi.size == pytest.approx(1000, abs=2)
    summary = summarize(rec).as_dict()
    assert summary["evidence"]["distinct_points"] >= 500
    assert summary["class"] == "chaotic"
    assert summary["evidence"]["lyapunov_per_s"] > 0.05


@pytest.mark.integration
def test_a_clean_lco_is_periodic_and_mu_matches_simulate(tmp_path: Path) -> None:
    cfg = preset("A", airspeed_mps=14.0, theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0,
                 initial__phi_rad=0.001, initial__phi_dot_radps=0.0)
    traj = simulate(cfg, 30.0)
    path = traj.save_npz(tmp_path / "lco.npz")
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "analyze", str(path),
                          "--out", str(tmp_path / "out")], capture_output=True, text=True,
                         check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    summary = json.loads((tmp_path / "out/summary.json").read_text())
    assert summary["class"] == "periodic-1"
    assert summary["mu"] == pytest.approx(run_amplitude(traj.phi, reference_phi(cfg))[0], rel=0.02)
    for name in ("time_history", "phase_planes", "poincare_internal", "cl_alpha", "spectra"):
        assert (tmp_path / "out" / f"{name}.png").stat().st_size > 10_000


def test_the_sample_bag_analyses_like_its_re_simulation(tmp_path: Path) -> None:
    from blade_rig_sim.analysis.signals import load_recording

    rec = load_recording(SAMPLE)
    assert rec.config is not None and rec.t.size == 10001
    again = Recording.from_trajectory(simulate(rec.config, 10.0))
    a, b = (summarize(r, lyapunov=False).as_dict() for r in (rec, again))
    assert a["mu"] == pytest.approx(b["mu"], abs=1e-9)
    assert a["class"] == b["class"]


def write_foreign(path: Path) -> None:
    with BagWriter(path) as w:
        w.add_topic("/chatter", messages.FLOAT64)
        w.write("/chatter", 0, messages.float64(1.0))


def write_empty(path: Path) -> None:
    with BagWriter(path):
        pass


@pytest.mark.integration
@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (write_foreign, "has no messages on /joint_states"),
        (write_empty, "is empty"),
        (lambda p: p.write_text("not a bag"), "not a rosbag2 directory or an .mcap file"),
        (lambda p: None, "no such bag"),
    ],
)
def test_analyze_refuses_bad_inputs_with_exit_2(tmp_path: Path, make, needle: str) -> None:  # type: ignore[no-untyped-def]
    target = tmp_path / "input"
    make(target)
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "analyze", str(target)],
                         capture_output=True, text=True, check=False, timeout=120)
    assert res.returncode == 2
    assert needle in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
