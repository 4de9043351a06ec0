"""Every run ends, leaves nothing behind and says how it ended: run sheets and the bench."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from blade_rig_sim.testing import Bench, RunError, assert_suppressed
from tests.rig_harness import next_domain
from tests.test_supervisor import running_with, unique_seconds, wait_until

pytestmark = pytest.mark.integration  # the rig, controllers and runners as processes
pytest_plugins = ["pytester"]

REPO = Path(__file__).resolve().parent.parent
FLUTTER = {"case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
           "freq_hz": 0.0, "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}
CASE_A = "{case: A, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0}"


def runsheet(sheet: Path, **popen: object) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "blade_rig_sim", "runsheet", str(sheet)],
                            env=dict(os.environ, ROS_DOMAIN_ID=str(next_domain())), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)  # type: ignore[call-overload]


def test_a_sheet_ends_every_line_whatever_its_controller_does_and_goes_on(
        tmp_path: Path) -> None:
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(f"""
output: out
defaults: {CASE_A}
runs:
  - {{name: silent, airspeed_mps: 11.0, dwell_s: 2.0, first_answer_timeout_s: 3.0,
     controller: {{type: command, argv: [sleep, "600"]}}}}
  - {{name: quits, airspeed_mps: 11.0, dwell_s: 2.0,
     controller: {{type: command, argv: ["{sys.executable}", -c, "raise SystemExit(3)"]}}}}
  - {{name: diverges, airspeed_mps: 26.0, dwell_s: 60.0}}
  - {{name: plain, airspeed_mps: 9.0, dwell_s: 1.0}}
""")
    proc = runsheet(sheet)
    _, err = proc.communicate(timeout=240)  # each line ends by itself; this bounds a bug
    assert proc.returncode == 1, err  # two lines could not be run to their end
    index = {e["name"]: e for e in json.loads((tmp_path / "out/index.json").read_text())}
    assert [index[n]["ended"] for n in ("silent", "quits", "diverges", "plain")] == [
        "no_answer", "controller_exited", "diverged", "duration"]
    assert "never answered within first_answer_timeout_s = 3 s" in index["silent"]["error"]
    assert "the controller exited (status 3)" in index["quits"]["error"]
    assert 0 < index["diverges"]["ended_at_s"] < 60.0 and "error" not in index["diverges"]
    assert index["plain"]["summary"]["class"] and "error" not in index["plain"]
    assert running_with(str(tmp_path)) == []


@pytest.mark.parametrize("argv", [["no-such-controller-here"], ["python", "x" * 200_000]])
def test_a_controller_that_cannot_start_stops_the_rig_in_one_line(
        tmp_path: Path, argv: list[str]) -> None:
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(json.dumps({"output": "out", "runs": [
        {"name": "r", "dwell_s": 5.0, "controller": {"type": "command", "argv": argv}}]}))
    proc = runsheet(sheet)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2 and err.count("\n") == 1, err
    assert "run r: the controller: cannot start" in err and "Traceback" not in err
    assert running_with(str(tmp_path)) == []  # the rig started just before: stopped


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_the_runner_alone_stops_rig_controller_and_grandchildren(
        tmp_path: Path, sig: signal.Signals) -> None:
    t = unique_seconds()
    controller = REPO / "examples" / "minimal_controller.py"
    family = f"sleep {t} & setsid sleep {t} & exec {sys.executable} {controller} --kd 0.0025"
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(json.dumps({"output": "out", "runs": [
        {"name": "long", "dwell_s": 600.0, **{k.replace("__", "."): v for k, v in
                                              FLUTTER.items()},
         "controller": {"type": "command", "argv": ["sh", "-c", family]}}]}))
    proc = runsheet(sheet, start_new_session=True)
    try:
        assert wait_until(lambda: len(running_with(t)) == 2 and bool(running_with(
            str(tmp_path))), 60)
        proc.send_signal(sig)  # the runner alone
        proc.communicate(timeout=60)
        assert proc.returncode == 128 + sig
        assert running_with(t) == [] and running_with(str(tmp_path)) == []
        assert json.loads((tmp_path / "out/index.json").read_text()) == []  # written, valid
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def test_a_silent_controller_fails_the_test_with_its_verdict(blade_rig: Bench) -> None:
    started = time.monotonic()
    with pytest.raises(RunError, match=r"never answered within first_answer_timeout_s = 3 s; "
                                       r"see .*; the rig had reached t = 0\.0 s of 2 s"):
        blade_rig.run([sys.executable, "-c", "import time; time.sleep(600)"], dwell_s=2.0,
                      first_answer_timeout_s=3.0, **FLUTTER)
    with pytest.raises(RunError, match=r"the controller exited \(status 1\)"):
        blade_rig.run([sys.executable, "-c", "raise SystemExit('boom')"], dwell_s=2.0,
                      **FLUTTER)
    print(f"two silent controllers' verdicts in {time.monotonic() - started:.1f} s")


def test_an_in_process_node_that_never_publishes_fails_the_test(blade_rig: Bench) -> None:
    from rclpy.node import Node

    with pytest.raises(RunError, match="never answered"):
        blade_rig.run(lambda context: Node("mute", context=context), dwell_s=2.0,
                      first_answer_timeout_s=3.0, **FLUTTER)


def test_a_run_that_diverges_ends_there_and_says_so(blade_rig: Bench) -> None:
    result = blade_rig.run(None, dwell_s=60.0, **{**FLUTTER, "airspeed_mps": 26.0})
    assert result.diverged and not result.ok and 0 < (result.ended_at_s or 0) < 60.0
    with pytest.raises(AssertionError, match=r"diverged at t = \d"):
        assert_suppressed(result, by=10)


def test_a_run_past_its_deadline_is_stopped_with_what_it_reached(blade_rig: Bench) -> None:
    slow = {"type": "pd", "kd": 0.0025, "delay_s": 0.05}  # 20 answers a wall second
    with pytest.raises(RunError, match=r"no end after 8 s of wall time \(deadline_s\).*the rig "
                                       r"had reached t = 0\.\d+ s of 12 s"):
        blade_rig.run(slow, dwell_s=12.0, deadline_s=8.0, **FLUTTER)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_to_pytest_alone_stops_the_fixtures_rig_and_controller(
        pytester: pytest.Pytester, sig: signal.Signals) -> None:
    t = unique_seconds()
    family = (f"sleep {t} & exec {sys.executable} {REPO / 'examples' / 'minimal_controller.py'}"
              " --kd 0.0025")
    pytester.makepyfile(test_long=f"""
        def test_long(blade_rig):
            blade_rig.run(["sh", "-c", {family!r}], dwell_s=600.0, **{FLUTTER!r})
    """)
    proc = subprocess.Popen([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                             str(pytester.path)], cwd=pytester.path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        assert wait_until(lambda: bool(running_with(t)) and bool(running_with(
            str(pytester.path))), 90)
        proc.send_signal(sig)  # pytest alone
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == pytest.ExitCode.INTERRUPTED, out[-2000:]
        assert running_with(t) == [] and running_with(str(pytester.path)) == []
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
