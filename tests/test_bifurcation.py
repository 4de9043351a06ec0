"""Bifurcation diagrams across a period-doubling cascade of this model, and searches that refine."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.errors import InputError
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report.bifurcation import bifurcation
from blade_rig_sim.report.nearest import Neighbourhood, nearest
from blade_rig_sim.report.refine import refine

#: Case A at U = 8 m/s forced at 10 Hz: as θs rises from 2.15° the response doubles
#: 1 → 2 → 4 → 8 and turns chaotic near 2.60° (found with `blade-rig bifurcation`).
CASCADE = preset("A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5, freq_hz=10.0)
ONSET_DEG = 2.60


def test_a_cascade_doubles_in_order_and_lambda1_crosses_zero_at_the_onset_of_chaos() -> None:
    values = np.round(np.arange(2.15, 2.70 + 1e-9, 0.01), 4)
    (d,) = bifurcation(CASCADE, "theta_s", values).diagrams
    firsts = [d.first(m) for m in ("periodic-1", "periodic-2", "periodic-4", "periodic-8")]
    assert None not in firsts and firsts == sorted(firsts), d.windows()
    last = d.windows()[-1]
    assert last.motion == "chaotic" and abs(last.lo - ONSET_DEG) < 0.015, d.windows()
    lam = d.lyapunov_per_s
    before = (values >= firsts[2]) & (values < last.lo)  # the doublings 4 → 8 up to chaos
    assert (lam[before] < 0).all(), lam[before]
    assert (lam[values >= last.lo] > DEFAULTS.lyapunov_threshold_per_s).all()
    assert firsts[3] < last.lo
    # the section's point count per value: one per forcing period after the transient
    assert (d.sec_n == 200).all() and d.clock == "external"


def test_continuation_follows_each_branch_up_and_down_the_range(tmp_path: Path) -> None:
    values = np.round(np.arange(2.50, 2.64 + 1e-9, 0.02), 4)
    b = bifurcation(CASCADE, "theta_s", values, continuation=True, points=120)
    up, down = b.diagrams
    assert (up.direction, down.direction) == ("up", "down")
    order = [w.motion for w in up.windows()]
    assert order[-1] == "chaotic" and "periodic-8" in order, up.windows()
    assert order.index("periodic-4") < order.index("periodic-8") < order.index("chaotic")
    assert down.classes[-1] == "chaotic"  # the down branch starts in chaos, as up ends
    npz, meta = b.save(tmp_path)
    saved, doc = np.load(npz), json.loads(meta.read_text())
    np.testing.assert_array_equal(saved["values"], values)
    np.testing.assert_array_equal(saved["up.sec_phi"], up.sec_phi)
    assert list(saved["down.classes"]) == list(down.classes)
    assert doc["parameter"] == "theta_s" and doc["unit"] == "deg"
    assert doc["branches"]["up"]["classes"] == list(up.classes)
    assert doc["resolution"] == pytest.approx(0.02)


def test_an_unforced_diagram_runs_on_the_internal_clock() -> None:
    cfg = preset("A", theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.1)
    (d,) = bifurcation(cfg, "U", np.array([9.0, 14.0, 18.0]), duration_s=30.0).diagrams
    assert d.clock == "maxima"
    assert d.classes == ("static", "periodic-1", "periodic-1"), d.classes
    assert d.mu[2] > d.mu[1] > d.mu[0]


def test_a_continuation_through_divergence_starts_again_from_the_initial_condition() -> None:
    cfg = preset("A", theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.1)
    up, down = bifurcation(cfg, "U", np.array([20.0, 22.0, 26.0, 27.0]), duration_s=12.0,
                           transient_s=4.0, continuation=True).diagrams
    assert up.classes[2:] == ("divergent", "divergent")
    # coming down, 22 and 20 m/s start from the fixed IC again, not from a diverged state
    assert down.classes[:2] == up.classes[:2] == ("periodic-1", "periodic-1")
    np.testing.assert_allclose(down.mu[:2], up.mu[:2], rtol=1e-3)


@pytest.mark.parametrize(("kw", "message"), [
    ({"parameter": "mach", "values": [1.0, 2.0]}, "no parameter 'mach'"),
    ({"parameter": "U", "values": [12.0, 11.0]}, "increasing"),
    ({"parameter": "U", "values": [11.0, np.nan]}, "finite"),
    ({"parameter": "freq", "values": [0.0, 5.0]}, "must be positive"),
    ({"parameter": "phi0", "values": [0.0, 0.1], "continuation": True}, "initial condition"),
])
def test_a_diagram_that_cannot_be_run_is_refused(kw: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        bifurcation(CASCADE, **kw)  # type: ignore[arg-type]


# --- searches that refine -------------------------------------------------------------------
def _synthetic(coords: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
    """A line with a window 0.04 m/s wide, between a periodic and a quasi-periodic region."""
    u = coords["U"]
    classes = ["periodic-1" if x < 1.47 else "chaotic" if x < 1.51 else "quasi-periodic"
               for x in u]
    return classes, np.full(u.size, np.nan)


def test_refinement_finds_a_window_narrower_than_the_coarse_step_that_the_grid_misses() -> None:
    paper = {"U": 0.0}
    coarse = {"U": np.arange(0.0, 3.01, 1.0)}
    classes, _ = _synthetic(coarse)
    assert not nearest(Neighbourhood(coarse, paper, {"U": 1.0}), [c == "chaotic" for c in classes]
                       ).found
    search = refine(coarse, _synthetic, {"U": 0.02})
    found = nearest(Neighbourhood.of_search(search, paper, {"U": 1.0}, "synthetic"),
                    [c == "chaotic" for c in search.classes])
    assert found.found and 1.47 <= found.setting["U"] < 1.51, found
    assert search.refined.gaps == 1 and search.refined.points == 49  # only the gap 1 → 2
    assert found.refined is not None and found.refined.floor == {"U": 0.02}
    assert "refined to U 0.02 m/s across the 1 gaps" in found.summary()


def test_refinement_runs_where_lambda1_is_near_its_threshold_and_respects_its_budget() -> None:
    def near(coords: dict[str, np.ndarray]) -> tuple[list[str], np.ndarray]:
        u = coords["U"]
        lam = np.where(np.isclose(u, 2.0), DEFAULTS.lyapunov_threshold_per_s, -1.0)
        return ["periodic-1"] * u.size, lam

    search = refine({"U": [0.0, 1.0, 2.0, 3.0], "theta0_deg": [0.0, 4.0]}, near,
                    {"U": 0.1}, max_points=30)
    assert search.refined.gaps == 4  # U 1–2 and 2–3, at both θ0 (θ0 has no floor)
    assert search.refined.floor == {"U": 0.2}  # 4 × 9 points at 0.1 is over the budget
    assert search.refined.points == 16 and len(search.classes) == 8 + 16
    assert set(np.round(search.coords["theta0_deg"], 6)) == {0.0, 4.0}


@pytest.mark.integration  # the verb end to end, in a process of its own
def test_the_bifurcation_verb_writes_its_files(tmp_path: Path) -> None:
    out = tmp_path / "diagram"
    done = subprocess.run(
        [sys.executable, "-m", "blade_rig_sim", "bifurcation", "--case", "A", "--U", "8",
         "--theta0-deg", "0", "--theta-s-deg", "1.5", "--freq-hz", "10", "--parameter",
         "theta_s", "--from", "2.5", "--to", "2.7", "--n", "11", "--mark", "2.6", "--out",
         str(out)], capture_output=True, text=True, check=False, timeout=300)
    assert done.returncode == 0, done.stderr
    line = json.loads(done.stdout)
    assert line["values"] == 11 and line["windows"]["fixed-ic"][-1][0] == "chaotic"
    assert (out / "bifurcation.png").stat().st_size > 20_000
    assert {p.name for p in out.iterdir()} == {"bifurcation.npz", "bifurcation.json",
                                              "bifurcation.png"}
    bad = subprocess.run([sys.executable, "-m", "blade_rig_sim", "bifurcation", "--parameter",
                          "U", "--from", "3", "--to", "2", "--out", str(out)],
                         capture_output=True, text=True, check=False, timeout=120)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr


@pytest.mark.parametrize(("args", "needle"), [
    (["--from", "10", "--to", "11", "--n", "1000000000"], "would be 1e+09"),
    (["--from", "10", "--to", "11", "--n", "1"], "2 to 10001 values"),
    (["--from", "0", "--to", "1e9"], "at 0.025 apart would be 4e+10"),
    (["--from=-1e308", "--to", "1e308"], "would be inf"),
    (["--from", "10", "--to", "11", "--duration", "1e12"], "got 10.0, 1000000000000.0"),
    (["--from", "10", "--to", "11", "--duration", "inf"], "got 10.0, inf"),
    (["--from", "10", "--to", "11", "--duration", "nan"], "got 10.0, nan"),
    (["--from", "10", "--to", "11", "--transient", "-1"], "need 0 <= transient"),
])
def test_the_bifurcation_verb_checks_before_it_allocates(
        args: list[str], needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import tracemalloc

    from blade_rig_sim.tools.cli import main

    tracemalloc.start()
    try:
        code = main(["bifurcation", "--parameter", "U", *args, "--out", str(tmp_path / "d")])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err
    assert peak < 64 << 20  # imports only: refused before any array of the diagram's size
    assert not (tmp_path / "d").exists()  # nor any output made


@pytest.mark.parametrize("kind", ["file", "dangling link"])
def test_the_bifurcation_verb_refuses_an_output_it_cannot_write_before_computing(
        kind: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from blade_rig_sim.tools.cli import main

    out = tmp_path / "out"
    if kind == "file":
        out.write_text("mine")
    else:
        out.symlink_to(tmp_path / "nowhere")
    code = main(["bifurcation", "--parameter", "U", "--from", "10", "--to", "11", "--n", "2",
                 "--duration", "1e5", "--transient", "1", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and str(out) in err[0], err
    assert out.is_symlink() or out.read_text() == "mine"
