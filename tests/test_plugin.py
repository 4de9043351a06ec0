"""The blade_rig pytest plugin: a user's CI test runs a controller against the rig."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.testing import Bench, RunResult, assert_suppressed

pytest_plugins = ["pytester"]
REPO = Path(__file__).resolve().parent.parent
FLUTTER = {"case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
           "freq_hz": 0.0, "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}


@pytest.mark.integration  # pytest in a child, the rig and a controller as processes
def test_a_users_test_file_gets_the_fixture_from_the_installed_plugin(
        pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_users_controller=textwrap.dedent(f"""
        import sys

        from blade_rig_sim.testing import assert_suppressed

        CONTROLLER = [sys.executable, {str(REPO / "examples" / "minimal_controller.py")!r},
                      "--kd", "0.0025", "--start", "4.0"]

        def test_it_suppresses(blade_rig):
            result = blade_rig.run(CONTROLLER, start_time_s=4.0, dwell_s=12.0, **{FLUTTER!r})
            assert_suppressed(result, by=10)
            assert result.bag.is_dir() and result.latency_p99_ms is not None
    """))
    outcome = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider")
    outcome.assert_outcomes(passed=1)


@pytest.mark.integration
def test_the_packaged_pd_controller_suppresses_and_a_missing_one_does_not(
        blade_rig: Bench) -> None:
    pd = blade_rig.run({"type": "pd", "kd": 0.0025, "start_time_s": 4.0}, dwell_s=12.0,
                       **FLUTTER)
    assert_suppressed(pd, by=30)  # μ_pp 2.20 → 0.066 in lockstep, whatever the machine
    assert pd.mu_pp_before == pytest.approx(2.202, abs=1e-3)
    alone = blade_rig.run(None, dwell_s=12.0, **FLUTTER)
    assert alone.ok and alone.reduction is None and alone.mu_pp > 2.0
    with pytest.raises(AssertionError, match="reduced None×, not 10×"):
        assert_suppressed(alone, by=10)


def test_a_bench_refuses_a_bad_run_before_starting_anything(tmp_path: Path) -> None:
    bench = Bench(tmp_path, {})
    with pytest.raises(InputError, match="airspeed_mps"):
        bench.run(None, airspeed_mps=-3.0)
    with pytest.raises(InputError, match="argv must name a command"):
        bench.run([])
    with pytest.raises(InputError, match="unknown key"):
        bench.run({"type": "command", "argv": ["x"], "gain": 1.0})
    with pytest.raises(InputError, match=r"rig\.faults\[0\]: kind must be one of"):
        bench.run(None, faults=[{"kind": "meteor"}])
    with pytest.raises(InputError, match=r"rig\.sensors\.preset"):
        bench.run(None, sensors="ideal")
    with pytest.raises(InputError, match="below half the publish rate"):
        bench.run(None, sensors={"pitch": {"filter": "first_order", "cutoff_hz": 900.0}})
    assert not any(tmp_path.iterdir())  # nothing was started, nothing written


def test_an_in_process_controller_is_the_benchs_not_a_run_sheets(tmp_path: Path) -> None:
    from blade_rig_sim.tools.runsheet import execute, sheet_of

    line = {"name": "mine", "dwell_s": 1.0, "controller": {"type": "in_process"}}
    sheet = sheet_of({"output": str(tmp_path / "out"), "runs": [line]}, tmp_path, "sheet")
    with pytest.raises(InputError, match="run by the bench"):
        execute(sheet)
    assert not (tmp_path / "out").exists()  # refused before anything started


def test_a_run_sheet_line_takes_sensors_and_the_fault_list_itself(tmp_path: Path) -> None:
    from blade_rig_sim.tools.runsheet import rig_parameters, sheet_of

    line = {"name": "gusty", "dwell_s": 2.0, "rig": {
        "sensors": {"preset": "realistic", "pitch": {"noise_psd": 1e-9}},
        "faults": [{"kind": "gust_1cos", "at_s": 1.0, "for_s": 0.5, "amplitude_mps": 2.0}]}}
    sheet = sheet_of({"output": str(tmp_path / "out"), "runs": [line]}, tmp_path, "sheet")
    params = rig_parameters(sheet, sheet.runs[0])
    assert params["rig.sensors.preset"] == "realistic"
    assert params["rig.sensors.pitch.noise_psd"] == 1e-9
    assert json.loads(params["rig.faults"]) == line["rig"]["faults"]  # type: ignore[index]


def test_a_result_judges_its_own_reduction(tmp_path: Path) -> None:
    done = RunResult("r", tmp_path, tmp_path / "r.log", 0, mu=1.0, mu_pp=0.05,
                     mu_pp_before=2.0, mu_pp_after=0.05)
    assert done.ok and done.reduction == pytest.approx(40.0)
    assert_suppressed(done, by=39)
    with pytest.raises(AssertionError, match="not 41×"):
        assert_suppressed(done, by=41)
    failed = RunResult("f", tmp_path, tmp_path / "f.log", 1)
    with pytest.raises(AssertionError, match="did not end well"):
        assert_suppressed(failed, by=1)


def test_suppressed_within_a_time_reads_the_bag_from_then_on(tmp_path: Path) -> None:
    from tests.test_sensors_faults import recorded

    recorded(tmp_path, 3000, case="B", airspeed_mps=6.0, theta0_deg=0.0, theta_s_deg=0.0,
             freq_hz=0.0, initial__phi_rad=0.1)  # below flutter: the motion dies away
    run = RunResult("decay", tmp_path / "run", tmp_path / "run.log", 0, mu=1.0, mu_pp=0.01,
                    mu_pp_before=2.0, mu_pp_after=0.01, start_time_s=0.5)
    assert_suppressed(run, by=20, within_s=1.0)  # μ_pp 0.069 from 1.5 s on: 29×
    with pytest.raises(AssertionError, match=r"from 0\.5 s after switch-on, reduced 7\.0"):
        assert_suppressed(run, by=20, within_s=0.5)  # 0.283 from 1 s on: 7×


@pytest.mark.integration  # the rig as a process, the user's node in this one
def test_a_users_own_node_runs_in_process_under_sensor_noise_and_a_servo_fault(
        blade_rig: Bench) -> None:
    from rclpy.node import Node
    from sensor_msgs.msg import JointState

    class RateFeedback(Node):
        """A user's controller from the docs: answer every state, stamped, with −k_d φ'."""

        def __init__(self, context: object) -> None:
            super().__init__("my_controller", context=context)
            self.pub = self.create_publisher(JointState, "/pitch_command_stamped", 10)
            self.create_subscription(JointState, "/joint_states", self.on_state, 10)

        def on_state(self, msg: JointState) -> None:
            j = msg.name.index("pitch")
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            answer = JointState(name=["theta_cmd"],
                                position=[-0.0025 * msg.velocity[j] if t >= 4.0 else 0.0])
            answer.header.stamp = msg.header.stamp
            self.pub.publish(answer)

    result = blade_rig.run(RateFeedback, start_time_s=4.0, dwell_s=12.0,
                           sensors={"pitch": {"noise_psd": 1e-9}},
                           faults=[{"kind": "servo_rate_limit", "at_s": 6.0,
                                    "rate_limit_radps": 2.0}], **FLUTTER)
    assert_suppressed(result, by=10)
    assert result.counts["lockstep_timeouts"] == 0 and result.counts["commands_accepted"] > 11000


TWO_RUNS = f"""
import json, os, sys
from pathlib import Path

FLUTTER = {FLUTTER!r}
PD = [sys.executable, {str(REPO / "examples" / "minimal_controller.py")!r}, "--start", "2.0"]

def record(name, result):
    out = Path(os.environ["NUMBERS"]) / (name + ".json")
    out.write_text(json.dumps([result.mu_pp_before, result.mu_pp_after, result.mu_pp,
                               dict(result.counts)]))

def test_kd_0(blade_rig):
    record("kd0", blade_rig.run([*PD, "--kd", "0.0"], start_time_s=2.0, dwell_s=6.0, **FLUTTER))

def test_kd_0025(blade_rig):
    record("kd0025", blade_rig.run([*PD, "--kd", "0.0025"], start_time_s=2.0, dwell_s=6.0,
                                   **FLUTTER))
"""


@pytest.mark.integration  # two pytest workers, each with its rigs and controllers
def test_parallel_pytest_gives_exactly_the_numbers_of_a_serial_run(
        pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch) -> None:
    pytester.makepyfile(test_two=TWO_RUNS)
    numbers = {}
    for mode, args in (("serial", ["-p", "no:xdist"]), ("parallel", ["-n", "2"])):
        out = pytester.path / mode
        out.mkdir()
        monkeypatch.setenv("NUMBERS", str(out))
        pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider", *args).assert_outcomes(
            passed=2)
        numbers[mode] = {p.stem: json.loads(p.read_text()) for p in out.glob("*.json")}
    assert numbers["parallel"] == numbers["serial"]  # lockstep: to the last digit
    kd0, kd = numbers["serial"]["kd0"], numbers["serial"]["kd0025"]
    assert kd0[1] > 1.0 and kd[1] < 0.2  # the two runs differ, and neither saw the other's


@pytest.mark.integration  # a participant of this process on a domain
def test_a_taken_domain_is_refused_in_one_line(pytester: pytest.Pytester) -> None:
    import rclpy
    from rclpy.context import Context

    from blade_rig_sim.testing.domains import lease

    pytester.makepyfile(test_one="def test_it(blade_rig):\n    pass\n")
    with lease() as held:  # another run holds it
        outcome = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider",
                                                f"--blade-rig-domain={held.domain}")
        assert outcome.ret == pytest.ExitCode.USAGE_ERROR
        assert [line for line in outcome.errlines if line.strip()] == [
            f"ERROR: --blade-rig-domain: ROS domain {held.domain} is taken: another run on this "
            f"machine holds it ({held.path})"]
        domain = held.domain
    context = Context()  # a user's own graph on it: a DDS participant, no lock
    rclpy.init(context=context, domain_id=domain)
    try:
        node = rclpy.create_node("users_own", context=context)
        outcome = pytester.runpytest_subprocess("-q", "-p", "no:cacheprovider",
                                                f"--blade-rig-domain={domain}")
        assert outcome.ret == pytest.ExitCode.USAGE_ERROR
        assert "a DDS participant is on it (UDP port" in outcome.errlines[0]
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize(("field", "value", "needle"), [
    ("controller", {"type": "command", "argv": ["x"], "start_time_s": 1e20},
     "start_time_s must be a finite number ≥ 0 and ≤ 1e+07, got 1e+20"),
    ("controller", {"type": "command", "argv": ["x"], "start_time_s": 10**400},
     "start_time_s must be a finite number ≥ 0 and ≤ 1e+07, got inf"),
    ("first_answer_timeout_s", -1.0, "first_answer_timeout_s must be a finite number ≥ 0"),
    ("first_answer_timeout_s", float("nan"), "first_answer_timeout_s must be a finite"),
    ("deadline_s", 0.5, "deadline_s must be a finite number ≥ 1 and ≤ 1e+06, got 0.5"),
    ("dwell_s", 10**400, "dwell_s must be a finite number, got inf"),
    ("timeline", [], "run r: timeline: a list of 1 to 64 steps"),
    ("timeline", [{"at_s": 1.0}], "timeline[1]: one of at_s or on_event, and one of set or"),
    ("timeline", [{"at_s": -1.0, "set": {"airspeed_mps": 12.0}}], "at_s must be a sim time"),
    ("timeline", [{"at_s": 1.0, "set": {"case": "B"}}],
     "timeline[1]: case is not a parameter the rig changes as it runs"),
    ("timeline", [{"at_s": 1.0, "set": {"airspeed_mps": -3.0}}],
     "timeline[1]: parameter 'airspeed_mps': -3 m/s is outside"),
    ("timeline", [{"on_event": {"kind": "dropout"}, "add_faults": []}],
     "on_event is a mapping with the event's name"),
    ("timeline", [{"at_s": 1.0, "add_faults": [{"kind": "nope"}]}], "kind must be one of"),
])
def test_a_sheet_line_refuses_numbers_json_cannot_hold_or_no_run_can_take(
        tmp_path: Path, field: str, value: object, needle: str) -> None:
    from blade_rig_sim.tools.runsheet import sheet_of

    line = {"name": "r", "dwell_s": 2.0, field: value}
    with pytest.raises(InputError, match=re.escape(needle)) as refused:
        sheet_of({"output": "o", "runs": [line]}, tmp_path, "sheet.yaml")
    assert len(str(refused.value)) < 200  # no 400-digit echo


def test_a_script_fires_each_step_once_on_its_trigger() -> None:
    from blade_rig_sim.rig.script import Script, at, on_event, when

    steps = [at(0.5).set(airspeed_mps=13.0),
             on_event("fault", kind="dropout", phase="start").add_faults(
                 [{"kind": "packet_loss", "probability": 0.1}]),
             when(lambda s: s.phi_pp_deg(0.2) < 1.0, name="still").set(theta0_deg=1.0)]
    script = Script(steps)
    assert script.event({"event": "fault", "kind": "dropout", "phase": "end"}) == []
    assert script.event({"event": "fault", "kind": "dropout", "phase": "start"}) == [steps[1]]
    assert script.event({"event": "fault", "kind": "dropout", "phase": "start"}) == []  # once
    assert script.sample(0.1, [0.0, 0.05], [0.0, 0.0]) == []  # no 0.2 s window yet: inf
    assert script.sample(0.3, [0.0, 0.05], [0.0, 0.0]) == [steps[2]]  # φ still: 0° p-p
    assert script.sample(0.5, [0.0, 0.05], [0.0, 0.0]) == [steps[0]] and script.done
    assert steps[1].action.parameters["rig.add_faults"].startswith('[{"kind": "packet_loss"')
    with pytest.raises(InputError, match=r"rig.faults\[0\]: kind must be one of"):
        at(1.0).add_faults([{"kind": "no_such_kind"}])
    with pytest.raises(InputError, match="script: airspeed is not a parameter the rig changes"):
        at(1.0).set(airspeed=13.0)  # a typo the rig would ignore is refused before any run


def test_faults_added_mid_run_leave_the_others_acting() -> None:
    from tests.test_session import session

    rig, out, wall = session(rig__faults=json.dumps([{"kind": "gust_step", "amplitude_mps": 2.0,
                                                       "at_s": 0.05}]))
    for _ in range(100):
        wall.advance(1e-3)
        rig.tick()
    assert rig.set_parameters({"rig.add_faults": json.dumps(
        [{"kind": "dropout", "for_s": 0.02}])}).ok
    for _ in range(100):
        wall.advance(1e-3)
        rig.tick()
    faults = [json.loads(e) for e in out.events if '"fault"' in e]
    assert [(f["kind"], f["phase"]) for f in faults] == [
        ("gust_step", "start"), ("dropout", "start"), ("dropout", "end")]  # the gust goes on
    assert faults[1]["t_s"] == pytest.approx(0.1, abs=1.5e-3)
    assert rig.inputs.airspeed_seen == pytest.approx(14.0)
    too_many = json.dumps([{"kind": "dropout"}] * 64)
    refused = rig.set_parameters({"rig.add_faults": too_many})
    assert not refused.ok and "more than 64" in refused.message


@pytest.mark.integration  # the rig, a controller and the script's node beside them
def test_a_script_steers_a_run_and_the_bag_says_when_the_controller_reacted(
        blade_rig: Bench) -> None:
    from blade_rig_sim.testing import assert_reacted, at, events_of, on_event, when

    result = blade_rig.run(
        {"type": "pd", "kd": 0.0025, "start_time_s": 0.0}, dwell_s=6.0, **FLUTTER,
        script=[at(1.0).add_faults([{"kind": "gust_w_step", "amplitude_mps": 1.0,
                                     "for_s": 0.5}]),
                on_event("fault", kind="gust_w_step", phase="end").add_faults(
                    [{"kind": "dropout", "for_s": 0.1}]),
                when(lambda s: s.t_s > 3.0 and s.phi_pp_deg(0.5) < 5.0,
                     name="settled").set(airspeed_mps=11.5)])
    assert [(f.name, f.ok) for f in result.script] == [
        ("at 1 s", True), ("on fault (kind=gust_w_step, phase=end)", True), ("settled", True)]
    events = events_of(result.bag)
    starts = {e["kind"]: e["t_s"] for e in events if e["event"] == "fault"
              and e["phase"] == "start"}
    assert 1.0 <= starts["gust_w_step"] < 1.5 and starts["dropout"] >= starts["gust_w_step"] + 0.5
    changed = [e for e in events if e["event"] == "parameters"
               and e["changes"].get("airspeed_mps") == 11.5]
    assert len(changed) == 1 and changed[0]["t_s"] >= 3.0
    took = assert_reacted(result.bag, {"event": "fault", "kind": "gust_w_step", "phase": "start"},
                          within_ms=20.0)
    assert 0.0 <= took <= 0.02


def test_an_index_line_with_a_controller_on_from_the_start_has_no_before() -> None:
    from blade_rig_sim.tools.sheet_index import markdown

    entry = {"name": "r", "parameters": {}, "controller": {"type": "pd", "start_time_s": 0.0},
             "summary": {"mu": 0.1, "mu_pp": 0.2, "class": "static", "mu_pp_before": None,
                         "mu_pp_after": 0.2}}
    assert "| – → 0.2 |" in markdown([entry])  # once a TypeError that lost the sheet's index
