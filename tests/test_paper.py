"""`blade-rig paper --quick`: the robust claims of MODEL.md §7 hold; every claim has a verdict."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.analysis.sections import external_section, maxima_section
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report.collect import Report
from blade_rig_sim.report.paper import build
from blade_rig_sim.report.sweeps import SweepJob, run, sweep
from blade_rig_sim.stepping.simulate import simulate

ROBUST = ("A1", "A2-DF", "A3", "A5", "A6", "A7", "A8", "F1", "B1", "C2", "34Hz", "eq-5.2")
CHECKLIST = {f"A{i}" for i in range(1, 9)} | {"F1", "F2", "B1", "B2"} | {
    f"C{i}" for i in range(1, 9)}


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("paper")
    build(out, quick=True, sensitivity=True)
    return out


@pytest.mark.integration  # the whole quick report, end to end
def test_robust_claims_are_reproduced(report: Path) -> None:
    claims = {c["id"]: c for c in json.loads((report / "claims.json").read_text())}
    for cid in ROBUST:
        assert claims[cid]["verdict"] == "reproduced", claims[cid]
    assert claims["F1"]["ours"]["distinct_points"] >= 500
    assert claims["C2"]["ours"]["onset_C_mps"] > claims["C2"]["ours"]["onset_A_mps"]
    # A2 holds just above the fold, which lies near 10.1 m/s here (MODEL.md §9.1)
    assert claims["A2"]["ours"]["mu_at_10_3"] == pytest.approx(2.08, abs=0.02)
    a8 = claims["A8"]["ours"]
    away = [u for u in a8["lco_speeds"] if u not in a8["not_compared_at_the_fold"]]
    assert away == list(range(11, 23)) and set(a8["not_compared_at_the_fold"]) <= {9.0, 10.0}


@pytest.mark.integration  # the whole quick report, end to end
def test_every_claim_has_a_verdict_and_the_report_its_figures(report: Path) -> None:
    claims = json.loads((report / "claims.json").read_text())
    assert {c["id"] for c in claims} >= CHECKLIST
    assert all(c["verdict"] in ("reproduced", "reproduced-at-offset", "differs") and c["ours"]
               for c in claims)
    for c in claims:  # a claim that differs says where its behaviour was looked for
        assert (c["nearest"] is None) == (c["verdict"] == "reproduced"), c
        if c["verdict"] == "reproduced-at-offset":
            assert c["nearest"]["found"] and c["nearest"]["evidence"], c
    text = (report / "report.md").read_text()
    pngs = sorted(report.glob("*.png"))
    assert {f"fig{i:02d}" for i in range(2, 16)} <= {p.name[:5] for p in pngs}
    for png in pngs:
        assert f"({png.name})" in text and png.stat().st_size > 10_000


def test_the_reports_arithmetic_reaches_its_sweeps(tmp_path: Path) -> None:
    job = SweepJob.of(preset("C"), duration_s=2.0, transient_s=1.0, arithmetic="fused",
                      phi=np.linspace(-0.2, 0.2, 3))
    exact = Report(tmp_path, quick=True, arithmetic="exact").sweeps([job])[0].final_state
    fused = Report(tmp_path, quick=True).sweeps([job])[0].final_state
    np.testing.assert_array_equal(exact, run([replace(job, arithmetic="exact")])[0].final_state)
    np.testing.assert_array_equal(fused, run([job])[0].final_state)
    assert not np.array_equal(exact, fused)
    np.testing.assert_allclose(fused, exact, rtol=1e-9, atol=1e-12)


def test_sweep_sections_equal_the_analysis_of_one_trajectory() -> None:
    cfg = preset("A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5, freq_hz=10.0,
                 initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
    # a chaotic run (F1): in the single trajectory's arithmetic, exact
    res = sweep(cfg, duration_s=30.0, transient_s=10.0, phi=np.zeros(3), arithmetic="exact",
                airspeed_mps=np.array([8.0, 8.0, 9.0]))
    sec = external_section(Recording.from_trajectory(simulate(cfg, 30.0)))
    n = int(res.sec_n[0])
    assert n == sec.phi.size - 1 or n == sec.phi.size
    np.testing.assert_allclose(res.sec_phi[0, :n], sec.phi[:n], atol=1e-12)
    np.testing.assert_allclose(res.sec_phi_dot[0, :n], sec.phi_dot[:n], atol=1e-9)
    np.testing.assert_array_equal(res.sec_phi[0], res.sec_phi[1])  # rows are independent


def test_an_unforced_rows_section_is_the_maxima_of_phi_of_one_trajectory() -> None:
    cfg = preset("A", airspeed_mps=14.0, theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0,
                 initial__phi_rad=0.1)
    res = sweep(cfg, duration_s=30.0, transient_s=10.0, airspeed_mps=np.array([14.0, 20.0]))
    sec = maxima_section(Recording.from_trajectory(simulate(cfg, 30.0)))
    n = int(res.sec_n[0])
    assert n > 100 and n in (sec.phi.size - 1, sec.phi.size)
    np.testing.assert_allclose(res.sec_phi[0, :n], sec.phi[:n], atol=1e-9)
    assert not res.sec_phi_dot[0, :n].any()
    assert res.classify() == ["periodic-1", "periodic-1"]  # the internal clock decides


@pytest.mark.integration  # the whole quick report, end to end
def test_sensitivity_ranks_the_variants_against_c1(report: Path) -> None:
    sens = json.loads((report / "sensitivity.json").read_text())
    variants = sens["variants"]
    assert len(variants) == 4 * 3 * 2
    best = variants[0]
    assert best["keeps_C2"] and best["lco_c1"]  # an LCO at U = 12 that keeps C2 exists
    assert "Closest to C1" in (report / "report.md").read_text()


@pytest.mark.integration
@pytest.mark.parametrize(("args", "message"), [
    (["--only", "fig3,fig99"], "fig99"),
    (["--only", ""], "none given"),
    (["--out", "README.md"], "is a file"),
    (["--out", "/proc/blade-rig"], "cannot write into"),
    (["--set", "onera.sigma_mm=0"], "did you mean 'onera.sigma_m'"),
    (["--set", "onera.alpha_m=-1"], "onera.alpha_m"),
    (["--arithmetic", "fast"], "invalid choice: 'fast'"),
])
def test_bad_paper_options_are_one_clear_error(args: list[str], message: str,
                                               repo: Path) -> None:
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "paper", "--quick", *args],
                         capture_output=True, text=True, timeout=60, check=False, cwd=repo)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr


@pytest.mark.integration  # the whole quick report, end to end
def test_calibrated_constants_reach_every_run_of_the_report(tmp_path: Path) -> None:
    """The best --sensitivity variant of the full grid, applied with overrides, makes the
    forced case C of Fig. 12 chaotic (C5), where the default constants give periodic-11."""
    calibrated = {"onera.sigma_m": -0.2945, "onera.alpha_m": 0.624}
    build(tmp_path, quick=True, only=["fig12_15", "c1"], overrides=calibrated)
    claims = {c["id"]: c for c in json.loads((tmp_path / "claims.json").read_text())}
    assert claims["C5"]["verdict"] == "reproduced", claims["C5"]
    assert claims["C1"]["ours"]["sigma_m"] == -0.2945
    assert claims["C1"]["ours"]["mu_from_0_05"] == pytest.approx(2.13, abs=0.02)
    assert "`onera.sigma_m = -0.2945`" in (tmp_path / "report.md").read_text()


def test_the_34_hz_check_follows_the_reports_constants(tmp_path: Path) -> None:
    """The check is computed from the report's ONERA set and chord, so it can fail: a stall
    law with √r0 = 0.3 is not the paper's 34 Hz."""
    def verdict(out: Path, **overrides: float) -> tuple[str, float]:
        build(out, quick=True, only=["check_34hz"], overrides=overrides)
        claim = next(c for c in json.loads((out / "claims.json").read_text())
                     if c["id"] == "34Hz")
        return claim["verdict"], claim["ours"]["frequency_hz"]

    assert verdict(tmp_path / "paper") == ("reproduced", pytest.approx(34.02, abs=0.01))
    differs, f = verdict(tmp_path / "other", **{"onera.sqrt_r0": 0.3})
    assert differs != "reproduced" and f > 40.0


def test_thelimiting_conclusion_says_what_the_bands_show() -> None:
    from blade_rig_sim.report.limiting import limiting_conclusion

    runaway = limiting_conclusion({"theta0_0": True, "theta0_8": False}, [])
    assert "θ0 = 8°" in runaway[0] and "None of the stall-law variants" in runaway[0]
    assert "e2 = 0" in runaway[0]  # the variants are the table's, by name
    helped = limiting_conclusion({"theta0_8": False}, ["a2 × 10"])
    assert "a2 × 10 bound the motion" in helped[0] and "None of" not in helped[0]
    assert "bounded oscillation" in limiting_conclusion({"theta0_8": True}, [])[0]
