"""Issue 16: named ONERA sets, the nearest setting where a differing claim holds, and the
limiting-mechanism study of case B."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters

from blade_rig_sim.analysis.amplitude import run_amplitude
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.analysis.summary import classify
from blade_rig_sim.errors import InputError
from blade_rig_sim.model.onera_sets import ONERA_KEYS, ONERA_SETS, onera_set
from blade_rig_sim.model.presets import UNFORCED, load_config, preset
from blade_rig_sim.report.limiting import STALL_VARIANTS
from blade_rig_sim.report.nearest import Neighbourhood, nearest, with_evidence
from blade_rig_sim.report.paper import build
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.tools.cli import build_parser
from blade_rig_sim.tools.verbs import node_argv
from tests.rig_harness import rig


def test_a_set_replaces_the_files_onera_values_and_yields_to_explicit_ones() -> None:
    # config/rig.yaml lists every onera.* key explicitly: the set must still win over it
    assert load_config().model.onera.e2 == -0.6
    petot = load_config(onera=onera_set("petot-e2").values())
    assert petot.model.onera.e2 == -0.07
    assert petot.model.onera.sigma_m == load_config().model.onera.sigma_m
    mixed = load_config(overrides={"onera.e2": -0.3}, onera=onera_set("petot-e2").values())
    assert mixed.model.onera.e2 == -0.3
    cal = load_config(onera=onera_set("calibrated").values()).model.onera
    assert (cal.sigma_m, cal.alpha_m, cal.e2) == (-0.2945, 0.624, -0.6)
    for s in ONERA_SETS.values():
        assert set(s.values()) == set(ONERA_KEYS) and s.source and s.confidence
    with pytest.raises(InputError, match="sets are default, calibrated, petot-e2"):
        onera_set("petot")


@pytest.mark.integration
def test_simulate_runs_with_the_set(repo: Path) -> None:
    """The calibrated set turns the case C run of claim C1 from static into an LCO."""
    out = {}
    for name in ("default", "calibrated"):
        res = subprocess.run(
            [sys.executable, "-m", "blade_rig_sim", "simulate", "--case", "C", "--U", "12",
             "--theta0-deg", "0", "--theta-s-deg", "0", "--freq-hz", "0", "--phi0", "0.05",
             "--phid0", "0", "--duration", "40", "--onera-set", name],
            capture_output=True, text=True, timeout=120, check=True, cwd=repo)
        out[name] = json.loads(res.stdout)
    assert out["default"]["mu_pp"] < 0.05 < out["calibrated"]["mu_pp"]


@pytest.mark.integration
@pytest.mark.parametrize("command", [["simulate"], ["paper", "--quick"], ["node"],
                                     ["flutter"]])
def test_an_unknown_set_is_one_line_and_exit_2(command: list[str], repo: Path,
                                               tmp_path: Path) -> None:
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", *command, "--onera-set",
                          "nope"], capture_output=True, text=True, timeout=60, check=False,
                         cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert "unknown ONERA set 'nope'" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def _node_parameters(probe, names: list[str]) -> list[float]:  # type: ignore[no-untyped-def]
    answer = probe.call(GetParameters, "/rig_node/get_parameters", GetParameters.Request(
        names=names))
    return [v.double_value for v in answer.values]


@pytest.mark.integration
def test_the_node_takes_the_set_and_a_later_p_still_wins() -> None:
    """`blade-rig node --onera-set petot-e2 -p onera.a2:=0.2`: the running rig reports the
    set's e2 over the file's, the user's a2 over the set's, the rest as the file has them."""
    args = build_parser().parse_args(["node", "--onera-set", "petot-e2", "-p", "onera.a2:=0.2"])
    argv = node_argv(args)
    params = [argv[i + 1] for i, a in enumerate(argv) if a == "-p"]
    assert params.index("onera.e2:=-0.07") < params.index("onera.a2:=0.2")
    with rig(*params) as (_, probe):
        e2, a2, sigma_m = _node_parameters(probe, ["onera.e2", "onera.a2", "onera.sigma_m"])
    assert (e2, a2) == (-0.07, 0.2)
    assert sigma_m == pytest.approx(-np.pi / 4)


def test_nearest_picks_the_closest_candidate_where_the_behaviour_appears() -> None:
    where = Neighbourhood({"U": np.array([9.0, 10.5, 11.0, 12.0]),
                           "theta0_deg": np.array([0.0, 4.0, 1.0, 0.0])},
                          {"U": 10.0, "theta0_deg": 0.0}, {"U": 1.0, "theta0_deg": 2.0})
    found = nearest(where, [False, True, True, True])
    assert found.index == 2  # distance √(1 + 0.25) beats √(0.25 + 4) and 2
    assert found.offset == {"U": 1.0, "theta0_deg": 1.0}
    assert "nearest at ΔU = +1 m/s, Δθ0 = +1°" in found.summary()
    assert with_evidence(found, motion="chaotic").as_dict()["evidence"] == {"motion": "chaotic"}
    none = nearest(where, [False] * 4)
    assert not none.found and none.as_dict()["searched"] == {"U": [9.0, 12.0],
                                                             "theta0_deg": [0.0, 4.0]}
    assert "not found within U 9…12 m/s" in none.summary()
    with pytest.raises(ValueError, match="one verdict per candidate"):
        nearest(where, [True])


@pytest.fixture(scope="module")
def fold(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:  # type: ignore[type-arg]
    out = tmp_path_factory.mktemp("fold")
    build(out, quick=True, only=["fig4"])
    return {c["id"]: c for c in json.loads((out / "claims.json").read_text())}


def test_a2_is_reproduced_just_above_the_fold_and_the_finding_holds(fold) -> None:  # type: ignore[no-untyped-def]
    a2 = fold["A2"]
    assert a2["verdict"] == "reproduced-at-offset", a2
    near = a2["nearest"]
    assert near["found"] and 0.0 < near["offset"]["U"] <= 0.3
    # an independent run at the setting found gives the paper's behaviour
    u = near["setting"]["U"]
    cfg = preset("A", airspeed_mps=u, initial__phi_rad=0.1, **UNFORCED)
    traj = simulate(cfg, 20.0)
    mu, mu_pp = run_amplitude(traj.phi, cfg.model.freeplay.phi_a_rad)
    assert abs(mu / 1.979 - 1) < 0.05 and mu_pp > 0.5
    assert near["evidence"]["mu"] == pytest.approx(mu, rel=1e-3)


def test_a_behaviour_not_found_says_where_it_was_looked_for(fold) -> None:  # type: ignore[no-untyped-def]
    a4 = fold["A4"]
    assert a4["verdict"] == "differs" and a4["nearest"]["found"] is False
    assert a4["nearest"]["searched"] == {"U": [8.0, 11.0]}
    assert "not found within U 8…11 m/s" in a4["detail"]
    assert fold["A1"]["nearest"] is None  # reproduced claims are not searched


@pytest.mark.integration  # a report step, end to end
def test_the_limiting_study_reports_bands_per_stall_law(tmp_path: Path) -> None:
    rep = build(tmp_path, quick=True, only=["limiting"])
    (b3,) = [c for c in rep.claims if c.id == "B3"]
    bands = b3.ours["bands"]
    assert set(bands) == {label for label, _ in STALL_VARIANTS}
    for band in bands.values():
        assert set(band) == {"theta0_0", "theta0_8", "theta0_12"}
        for lo, _ in band.values():
            assert 14.0 <= lo <= 34.0  # every θ0 goes unstable inside the swept range
    text = (tmp_path / "report.md").read_text()
    assert "## The limiting mechanism" in text and "limiting_case_b.png" in text


@pytest.mark.integration  # a report step, end to end
def test_a_forced_case_c_finding_is_chaotic_when_run_on_its_own(tmp_path: Path) -> None:
    """C5's nearest chaotic setting, run again as one trajectory and judged by the single-run
    classifier, is chaotic: the search's sweep rows and a plain run agree."""
    build(tmp_path, quick=True, only=["fig12_15"])
    c5 = {c["id"]: c for c in json.loads((tmp_path / "claims.json").read_text())}["C5"]
    near = c5["nearest"]
    assert c5["verdict"] == "reproduced-at-offset" and near["found"], c5
    assert near["searched"]["theta0_deg"] == [0.0, 16.0]  # the paper's whole θ0 range
    s = near["setting"]
    cfg = preset("C", airspeed_mps=s["U"], theta0_deg=s["theta0_deg"], theta_s_deg=1.5,
                 freq_hz=11.0, initial__phi_rad=s["phi0"], initial__phi_dot_radps=s["phid0"])
    summary = classify(Recording.from_trajectory(simulate(cfg, 40.0)))
    assert summary.motion == "chaotic" == near["evidence"]["motion"]
    assert summary.evidence.lyapunov_per_s == pytest.approx(near["evidence"]["lyapunov_per_s"],
                                                            rel=0.2)
