"""`blade-rig runsheet` and `blade-rig up` end to end, in their own ROS domain."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from blade_rig_sim.bags.reader import bag_info, read_bag
from blade_rig_sim.testing import Bench, events_of
from tests.rig_harness import next_domain

REPO = Path(__file__).resolve().parent.parent
CASE_A = ("{case: A, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0, "
          "initial: {phi_dot_radps: 0.0}}")


def blade_rig(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain()))
    return subprocess.run([sys.executable, "-m", "blade_rig_sim", *args], env=env,
                          capture_output=True, text=True, timeout=timeout, check=False)


@pytest.mark.integration
def test_a_run_sheet_of_three_runs(tmp_path: Path) -> None:
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(f"""
output: out
defaults: {CASE_A}
runs:
  - {{name: 7, airspeed_mps: 9.0, dwell_s: 12.0}}
  - {{name: lco, airspeed_mps: 14.0, dwell_s: 3.0}}
  - {{name: lco-pd, airspeed_mps: 11.0, dwell_s: 3.0,
     controller: {{kd: 0.0025, start_time_s: 1.0}}}}
""")
    res = blade_rig("runsheet", str(sheet))
    assert res.returncode == 0, res.stderr
    index = json.loads((tmp_path / "out/index.json").read_text())
    assert [e["name"] for e in index] == ["7", "lco", "lco-pd"]  # 7 stays a name, not an int
    for e in index:
        assert bag_info(e["bag"]).topics[0].count >= 3001
        assert e["summary"]["class"] and e["summary"]["mu"] is not None
    assert index[0]["summary"]["class"] == "static"
    assert index[1]["summary"]["mu_pp"] > 2.0
    assert any(m.topic == "/pitch_command_stamped"  # the controller was in it
               for m in read_bag(index[2]["bag"]).messages)
    assert "| lco-pd |" in (tmp_path / "out/index.md").read_text()


@pytest.mark.integration  # the rig as a process, the timeline's node in the runner
def test_a_sheet_lines_timeline_changes_its_run_as_it_goes(tmp_path: Path) -> None:
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(f"""
output: out
real_time_factor: 1.0
defaults: {CASE_A}
runs:
  - {{name: steps, airspeed_mps: 9.0, dwell_s: 3.0,
     rig: {{faults: [{{kind: gust_w_step, amplitude_mps: 0.5, at_s: 0.5, for_s: 0.5}}]}},
     timeline: [{{at_s: 1.5, set: {{airspeed_mps: 10.0}}}},
                {{on_event: {{event: fault, kind: gust_w_step, phase: end}},
                 add_faults: [{{kind: dropout, for_s: 0.2}}]}}]}}
""")
    res = blade_rig("runsheet", str(sheet))
    assert res.returncode == 0, res.stderr
    (entry,) = json.loads((tmp_path / "out/index.json").read_text())
    assert sorted((f["name"], f["ok"]) for f in entry["timeline"]) == [
        ("at 1.5 s", True), ("on fault (kind=gust_w_step, phase=end)", True)]
    events = events_of(Path(entry["bag"]))
    faults = {(e["kind"], e["phase"]): e["t_s"] for e in events if e["event"] == "fault"}
    assert faults[("gust_w_step", "end")] <= faults[("dropout", "start")]  # one led to the other
    assert faults[("dropout", "end")] == pytest.approx(faults[("dropout", "start")] + 0.2,
                                                       abs=2e-3)
    (changed,) = [e for e in events if e["event"] == "parameters"
                  and e["changes"].get("airspeed_mps") == 10.0]
    assert 1.5 <= changed["t_s"] < entry["dwell_s"]


@pytest.mark.integration
def test_bad_run_sheets_are_refused_before_anything_runs(tmp_path: Path) -> None:
    cases = {
        "unknown: 1\noutput: o\nruns: [{name: a, dwell_s: 1.0}]\n": "unknown key(s) unknown",
        "output: o\nruns: [{name: a, dwell_s: 1.0, airspeed_mps: -3.0}]\n":
            "run a: parameter 'airspeed_mps': -3 m/s is outside",
        "output: o\nruns: [{name: a, dwell_s: 1.0, controller: {gain: 1.0}}]\n":
            "controller: unknown key 'gain'",
        "output: o\nruns: [{name: a}]\n": "needs a name and a dwell_s",
        "output: o\nreal_time_factor: abc\nruns: [{name: a, dwell_s: 1.0}]\n":
            "real_time_factor must be a number",
        "output: o\nruns: [{name: a, dwell_s: abc}]\n": "dwell_s must be a number",
        "output: o\nruns: [{name: a, dwell_s: 1.0, controller: {kd: abc}}]\n":
            "parameter 'kd': got 'abc'",
        "output: 5\nruns: [{name: a, dwell_s: 1.0}]\n": "output must be a non-empty string",
        "output: o\nruns: [{name: ../x, dwell_s: 1.0}]\n": "must be a plain name",
        "output: o\nruns: [{name: a, dwell_s: 1.0, rig: {command_delay: 5}}]\n":
            "run a: parameter 'rig.command_delay': unknown rig parameter",
        "output: o\nruns: [{name: a, dwell_s: 1.0, rig: {command_delay_ms: -5}}]\n":
            "parameter 'rig.command_delay_ms': -5 ms is outside",
        "output: o\nruns: [{name: a, dwell_s: 1.0, rig: {duration_s: 5}}]\n":
            "'rig.duration_s': the run sheet sets it",
        "output: o\nruns: [{name: a, dwell_s: 1.0}, {name: b, dwell_s: 0.0004}]\n":
            "run b: rig.duration_s = 0.0004 s is shorter than one step (dt = 0.001 s)",
        "output: o\nruns: [{name: a, dwell_s: 1.0}, {name: b, dwell_s: 2.0e+7}]\n":
            "run b: parameter 'rig.duration_s': 2e+07 s is outside",
    }
    for body, needle in cases.items():
        sheet = tmp_path / "s.yaml"
        sheet.write_text(body)
        res = blade_rig("runsheet", str(sheet))
        assert res.returncode == 2 and needle in res.stderr, (body, res.stderr)
        assert "Traceback" not in res.stderr and not (tmp_path / "o").exists()
    for body, needle in {"rig: {params: [1, 2]}\n": "rig.params must be a mapping",
                         "rig: {}\nrecord: {topics: []}\n": "record needs an output",
                         "rig: {}\ncontrollers: [5]\n": "controller 1 must be a mapping",
                         "rig: {}\ncontrollers: [{kd: abc}]\n": "parameter 'kd'",
                         "rig: {params: {rig.duration_s: 0.0004}}\n": "shorter than one step",
                         "rig: {params: {airspeed_mps: -1.0}}\n":
                             "rig.params: parameter 'airspeed_mps'"}.items():
        sheet = tmp_path / "u.yaml"
        sheet.write_text(body)
        res = blade_rig("up", str(sheet))
        assert res.returncode == 2 and needle in res.stderr, (body, res.stderr)
        assert "Traceback" not in res.stderr


@pytest.mark.integration
def test_up_brings_rig_recorder_and_controller_up_and_down_together(tmp_path: Path) -> None:
    conf = tmp_path / "up.yaml"
    conf.write_text("""
rig:
  params: {case: A, airspeed_mps: 11.0, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0,
           rig.lockstep: true, rig.qos: reliable, rig.duration_s: 3.0}
record: {output: bag, topics: [/joint_states, /pitch_command_stamped]}
controllers:
  - {kd: 0.0025, start_time_s: 1.0}
""")
    res = blade_rig("up", str(conf), timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Traceback" not in res.stderr
    contents = read_bag(tmp_path / "bag")
    assert set(contents.topics) == {"/joint_states", "/pitch_command_stamped"}
    answers = sum(m.topic == "/pitch_command_stamped" for m in contents.messages)
    assert answers >= 290  # lockstep at 100 Hz for 3 s: one stamped answer a period
    assert contents.config_values() is not None  # the rig's latched parameters


def test_the_launch_file_is_installed_and_parses() -> None:
    import ast

    repo = Path(__file__).resolve().parent.parent
    tree = ast.parse((repo / "launch/rig.launch.py").read_text())
    assert any(isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description"
               for n in tree.body)
    assert "launch/*.launch.py" in (repo / "setup.py").read_text()


@pytest.mark.integration  # the rig and the suppressor as processes, in lockstep
def test_the_committed_hil_table_comes_back_on_this_machine(blade_rig: Bench) -> None:
    """`make bench-hil` runs in lockstep with a fixed loop delay and seeded sensors, so its
    committed numbers come back to the digit on any machine, loaded or not (free-running at
    half real time, the realistic row gave μ_pp 0.553 under load against 0.228 committed)."""
    doc = json.loads((REPO / "docs/hil/results.json").read_text())
    setting = doc["setting"]
    row = next(r for r in doc["rows"] if r["name"] == "realistic")
    result = blade_rig.run(setting["controller"], dwell_s=setting["dwell_s"], rig=setting["rig"],
                           sensors=row["sensors"], faults=row["faults"], **setting["flutter"])
    assert (result.mu_pp_before, result.mu_pp_after) == (row["mu_pp_before"],
                                                        row["mu_pp_after"])
