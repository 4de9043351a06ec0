"""Controllers written by users, from the README alone: the standalone example
(``examples/minimal_controller.py``, which imports nothing from blade_rig_sim) with the
tutorials' QoS and with sensor-data QoS, free-running and in lockstep; a peer with QoS that
cannot match; misbehaving controllers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.bags.reader import read_bag
from blade_rig_sim.tools.sheet_index import FINAL_DIAGNOSTICS
from tests.rig_harness import REPO, rig
from tests.test_controller import LCO_11, lockstep_run

pytestmark = pytest.mark.integration  # real processes, ROS or a browser

EXAMPLE = REPO / "examples" / "minimal_controller.py"


def example(domain: int, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, str(EXAMPLE), *args],
                            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen[str]) -> dict[str, int]:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert "Traceback" not in err, err
    return dict(json.loads(out.strip().splitlines()[-1]))


def test_tutorial_and_sensor_data_controllers_connect_with_no_option_set() -> None:
    """The rig with its defaults; each controller gets the states and is heard."""
    with rig(*LCO_11) as (_, probe):
        domain = probe.context.get_domain_id()
        for args in (["--qos", "default", "--unstamped"], ["--qos", "sensor"]):
            before = int(probe.latest_diag()["commands_accepted"])
            ctl = example(domain, *args, "--start", "1e9")  # the law alone: no feedback
            # a count, not a wall-clock window: on a slow machine the rig publishes fewer
            # states per wall second while it catches up (it keeps sim time, not wall rate)
            def heard(enough: int = 600, since: int = before) -> bool:
                return bool(probe.diagnostics) and (
                    int(probe.diagnostics[-1]["commands_accepted"]) - since >= enough)
            assert probe.spin_until(heard, 60.0), (args, probe.diagnostics[-1:])
            tally = stop(ctl)
            after = int(probe.latest_diag()["commands_accepted"])
            assert tally["states"] > 500 and tally["answers"] > 500, (args, tally)
            assert after - before >= 0.95 * tally["answers"], (args, tally, after - before)


def example_in_lockstep(*params: str) -> tuple[subprocess.Popen[str], dict[str, int], str]:
    """A 2 s lockstep run of case A at U = 11 answered by the example controller (PD from
    1 s): the rig's process, the controller's tally and the rig's stderr."""
    with rig(*LCO_11, "rig.lockstep:=true", "rig.duration_s:=2.0", *params) as (proc, probe):
        ctl = example(probe.context.get_domain_id(), "--kd", "0.0025", "--start", "1.0")
        try:
            assert probe.spin_until(lambda: proc.poll() is not None, 120), "lockstep stalled"
        finally:
            tally = stop(ctl)
        _, err = proc.communicate(timeout=20)
    return proc, tally, err


def test_the_example_controller_in_lockstep_is_the_packaged_one(tmp_path: Path) -> None:
    """Same law, same gains: the standalone example gives the packaged pitch_controller's run
    sample for sample, every period answered by its stamped command."""
    proc, tally, _ = example_in_lockstep("rig.real_time_factor:=0.0", "rig.record:=true",
                                         f"rig.bag_dir:={tmp_path}", "rig.bag_name:=example")
    assert proc.returncode == 0
    answers = [m for m in read_bag(tmp_path / "example").messages
               if m.topic == "/pitch_command_stamped"]
    assert len(answers) == 2000 and tally["answers"] >= 2000
    packaged = lockstep_run(tmp_path, "packaged", 2.0, "kd:=0.0025", "start_time_s:=1.0",
                            "slew_limit_radps:=1000.0", "limit_deg:=90.0")
    np.testing.assert_array_equal(load_recording(tmp_path / "example").phi, packaged)


def test_a_peer_whose_qos_cannot_match_is_in_the_diagnostics() -> None:
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with rig(*LCO_11) as (_, probe):
        probe.node.create_subscription(JointState, "/joint_states", lambda _m: None, latched)
        assert probe.spin_until(lambda: int(probe.latest_diag().get("qos_incompatible", 0)) > 0,
                                20), "no incompatible-QoS report"
        assert "/joint_states" in probe.diagnostics[-1]["qos_incompatible_last"]


def test_a_misbehaving_lockstep_controller_is_counted_and_the_rig_keeps_its_time(
    tmp_path: Path,
) -> None:
    """Answers right for 30 periods, then with the previous state's stamp, then with a stamp
    not yet published, then NaN, then nothing: every period still runs (the timeouts give it
    to the swashplate law, a NaN runs it with the last command held), each misdeed is
    counted, and the bag holds every state.

    The timeout (wall time) is above the VM's stalls (40-180 ms): with 0.1 s, a stall made
    this probe answer a state late, after the rig had moved on, and the counts shifted."""
    params = (*LCO_11, "rig.lockstep:=true", "rig.publish_rate_hz:=100.0",
              "rig.lockstep_timeout_s:=0.3", "rig.duration_s:=0.7", "rig.record:=true",
              f"rig.bag_dir:={tmp_path}", "rig.bag_name:=bad")
    with rig(*params) as (proc, probe):
        pub = probe.publisher(JointState, "/pitch_command_stamped")
        seen: list[int] = []

        def answer(state: JointState) -> None:
            stamp = state.header.stamp.sec * 10**9 + state.header.stamp.nanosec
            if seen and stamp == seen[-1]:
                return  # the hello: the same state again
            seen.append(stamp)
            k = len(seen)
            msg = JointState(name=["theta_cmd"], position=[0.0])
            if k <= 30:
                msg.header.stamp = state.header.stamp
            elif k <= 40:  # stale: the state before
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(seen[-2], 10**9)
            elif k <= 50:  # future: a state 10 ms on
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp + 10**7, 10**9)
            elif k <= 60:
                msg.header.stamp, msg.position = state.header.stamp, [float("nan")]
            else:
                return  # silent
            pub.publish(msg)

        probe.node.create_subscription(JointState, "/joint_states", answer,
                                       QoSProfile(depth=100,
                                                  reliability=ReliabilityPolicy.RELIABLE))
        assert probe.spin_until(lambda: proc.poll() is not None, 60), "the rig lost its time"
        probe.spin_for(0.5)
        report = probe.diagnostics[-1]  # the final one, sent as the run ends
    assert proc.returncode == 0
    assert report["sim_time_s"] == "0.700000"
    assert int(report["stale_commands"]) == 9 and int(report["duplicate_commands"]) == 1
    assert int(report["future_commands"]) == 10
    assert int(report["commands_rejected"]) >= 10  # the NaNs
    assert int(report["lockstep_timeouts"]) >= 30  # stale, future and silent periods (a NaN
    # answer is refused and runs its period at once, the last command held)
    rec = load_recording(tmp_path / "bad")
    assert rec.t.size == 71 and np.all(np.diff(rec.t) > 0)  # every state, in order


def test_the_suppressor_free_running_over_dds_suppresses_the_lco(tmp_path: Path) -> None:
    """The model-based suppressor against the free-running rig over DDS, with 2 ms of
    injected delay inside the rig's fixed 10 ms loop delay: the U = 14 m/s limit cycle (μ_pp
    2.70) at least halved after switch-on (measured: to 5e-6 to 7e-6, also with both cores
    busy), the latency in the index. At half real time: a loaded CI machine's latency (p50
    16 ms, p99 57 ms seen) is then half as long in sim time, within what the design takes."""
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text("""
output: out
defaults: {case: A, theta0_deg: 0.0, theta_s_deg: 0.0, freq_hz: 0.0, initial: {phi_dot_radps: 0.0}}
runs:
  - {name: u14-d2, airspeed_mps: 14.0, dwell_s: 10.0, free_running: true,
     rig: {real_time_factor: 0.5, command_delay_ms: 10.0},
     controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 2}}
""")
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "runsheet", str(sheet)],
                         capture_output=True, text=True, timeout=300, check=False)
    assert res.returncode == 0, res.stdout + res.stderr
    (entry,) = json.loads((tmp_path / "out" / "index.json").read_text())
    s = entry["summary"]
    controller = (tmp_path / "out" / "u14-d2-controller.log").read_text()
    assert "a loop delay of 10 periods" in controller  # designed for the rig's fixed delay
    assert s["mu_pp_before"] > 2.5 and s["mu_pp_after"] < s["mu_pp_before"] / 2, (s, controller)
    assert s["latency_p50_ms"] >= 2.0  # the 2 ms injected (4 ms of wall time), and DDS
    assert "u14-d2" in (tmp_path / "out" / "index.md").read_text()


def test_lockstep_at_real_time_never_outruns_the_clock() -> None:
    """rig.real_time_factor bounds lockstep: a controller answering in well under a period
    drove sim time 1.27-1.65x the wall clock before. A VM stall can only slow the run, so the
    bound is one-sided: the run's achieved factor, from the rig's final diagnostics, ≤ 1."""
    proc, tally, err = example_in_lockstep("rig.real_time_factor:=1.0")
    final = json.loads(next(line for line in err.splitlines()
                            if line.startswith(FINAL_DIAGNOSTICS)).removeprefix(FINAL_DIAGNOSTICS))
    assert proc.returncode == 0 and tally["answers"] >= 1900
    assert 0.2 < float(final["real_time_factor_achieved"]) <= 1.0 + 1e-3, final
