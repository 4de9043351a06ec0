"""rig_node across processes: data equal to `simulate`, commands, services, divergence, exit."""

from __future__ import annotations

import math
import signal

import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from blade_rig_sim.model.presets import load_config
from blade_rig_sim.protocol import ENDINGS, Ending
from blade_rig_sim.stepping.simulate import simulate
from tests.rig_harness import rig, stamp_s

pytestmark = pytest.mark.integration  # real processes, ROS or a browser

RELIABLE = "rig.qos:=reliable"
DIVERGING = ("case:=A", "airspeed_mps:=26.0", "theta_s_deg:=0.0")  # above U_F: unbounded


def wait_for_divergence(probe) -> int:  # type: ignore[no-untyped-def]
    """Spin until the rig reports a diverged run; return how many joint states came so far."""
    assert probe.spin_until(lambda: bool(probe.diagnostics)
                            and probe.diagnostics[-1]["motion"] == "diverged", 20)
    probe.spin_for(0.5)  # messages published before the divergence may still be in flight
    return len(probe.joints)


def test_joint_states_equal_simulate_step_for_step() -> None:
    with rig(RELIABLE, "rig.real_time_factor:=2.0") as (_proc, probe):
        assert probe.spin_until(lambda: len(probe.joints) >= 1500, 30)
    msgs = probe.joints
    assert msgs[0].name == ["flap", "pitch"]
    cfg = load_config()
    steps = np.array([round(stamp_s(m) / cfg.dt_s) for m in msgs])
    assert np.all(np.diff(steps) >= 1)  # in order
    # every physics step is published; a loaded subscriber may still miss a few
    assert steps.size >= 0.9 * (steps[-1] - steps[0] + 1)
    ref = simulate(cfg, steps[-1] * cfg.dt_s)
    got = np.array([m.position for m in msgs])
    np.testing.assert_allclose(got[:, 0], ref.beta[steps], rtol=0, atol=1e-9)
    np.testing.assert_allclose(got[:, 1], ref.phi[steps], rtol=0, atol=1e-9)
    rates = np.array([m.velocity for m in msgs])
    np.testing.assert_allclose(rates[:, 1], ref.phi_dot[steps], rtol=0, atol=1e-9)


def test_bad_commands_are_rejected_counted_and_the_rig_keeps_running() -> None:
    with rig() as (_proc, probe):
        swash = probe.publisher(Float64MultiArray, "/swashplate")
        pitch = probe.publisher(Float64, "/pitch_command")
        speed = probe.publisher(Float64, "/airspeed")

        def send_bad() -> None:
            pitch.publish(Float64(data=math.nan))
            pitch.publish(Float64(data=math.inf))
            swash.publish(Float64MultiArray(data=[0.01, 0.02]))  # wrong length
            swash.publish(Float64MultiArray(data=[0.01, math.inf, 60.0]))
            speed.publish(Float64(data=-5.0))

        assert probe.spin_until_acted(send_bad, lambda: bool(probe.diagnostics) and int(
            probe.diagnostics[-1]["commands_rejected"]) >= 5)
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n + 100)  # still publishing
        assert probe.diagnostics[-1]["command_source"] == "swashplate"


def test_pitch_command_goes_through_the_servo_and_falls_back_when_stale() -> None:
    from sensor_msgs.msg import JointState

    from tests.rig_harness import BEST_EFFORT as QOS

    applied: list[JointState] = []
    with rig("rig.command_timeout_s:=0.5") as (_proc, probe):  # longer than a VM stall
        probe.node.create_subscription(JointState, "/pitch/applied", applied.append, QOS)
        pitch = probe.publisher(Float64, "/pitch_command")
        for _ in range(60):  # 0.6 s of a 100 Hz controller holding 0.05 rad
            pitch.publish(Float64(data=0.05))
            probe.spin_for(0.01)
        assert applied[-1].position[0] == pytest.approx(0.05, abs=2e-3)
        assert applied[-1].velocity[0] == pytest.approx(0.0, abs=0.05)
        probe.spin_for(2.0)  # no more commands: stale after 0.5 s of sim time
        diag = probe.latest_diag()
        assert diag["command_source"] == "swashplate" and int(diag["command_fallbacks"]) >= 1
        assert int(diag["commands_accepted"]) >= 55
        cfg = load_config()
        t = stamp_s(applied[-1])
        law = cfg.operating.theta0_rad + cfg.operating.theta_s_rad * math.sin(
            cfg.operating.omega_radps * t)
        assert applied[-1].position[0] == pytest.approx(law, abs=1e-9)


def test_pause_step_and_sim_time_for_other_nodes() -> None:
    with rig(RELIABLE, "rig.start_paused:=true", "rig.step_count:=250") as (_proc, probe):
        # the t = 0 sample may predate discovery; wait for the rig to be up and matched
        assert probe.spin_until(lambda: probe.node.count_publishers("/joint_states") > 0
                                and bool(probe.diagnostics))
        listener = Node("listener", context=probe.context,
                        parameter_overrides=[Parameter("use_sim_time", value=True)])
        probe.executor.add_node(listener)
        clocks: list[Clock] = []
        probe.node.create_subscription(Clock, "/clock", clocks.append, 10)
        probe.spin_for(0.5)
        assert all(stamp_s(m) == 0.0 for m in probe.joints)  # paused: nothing advances

        def stepped() -> int:
            return sum(stamp_s(m) > 0 for m in probe.joints)

        reply = probe.call(Trigger, "/rig_node/step", Trigger.Request())
        assert reply.success, reply.message
        assert probe.spin_until(lambda: stepped() >= 250)
        probe.spin_for(0.3)
        assert stepped() == 250
        assert stamp_s(probe.joints[-1]) == pytest.approx(0.25, abs=1e-12)
        assert probe.spin_until(lambda: listener.get_clock().now().nanoseconds == 250_000_000)
        assert probe.call(SetBool, "/rig_node/pause", SetBool.Request(data=False)).success
        assert probe.spin_until(lambda: len(probe.joints) > 400)
        reply = probe.call(Trigger, "/rig_node/step", Trigger.Request())
        assert not reply.success and "paused" in reply.message
        assert probe.call(Trigger, "/rig_node/reset", Trigger.Request()).success
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n and stamp_s(probe.joints[-1]) < 0.2)
        listener.destroy_node()


def test_divergence_stops_with_error_and_no_non_finite_values() -> None:
    with rig(*DIVERGING, RELIABLE) as (_proc, probe):
        n = wait_for_divergence(probe)
        probe.spin_for(0.5)
        assert len(probe.joints) == n  # stopped
        assert probe.levels[-1] == 2  # DiagnosticStatus.ERROR
    values = np.array([[*m.position, *m.velocity, *m.effort] for m in probe.joints])
    assert values.size and np.all(np.isfinite(values))
    assert np.all(np.abs(values[:, 1]) <= math.pi / 2)


def test_parameters_are_validated_at_run_time() -> None:
    from rcl_interfaces.msg import Parameter as ParamMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    def set_one(probe, name: str, value: float):  # type: ignore[no-untyped-def]
        req = SetParameters.Request(parameters=[ParamMsg(name=name, value=ParameterValue(
            type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
        return probe.call(SetParameters, "/rig_node/set_parameters", req).results[0]

    with rig() as (_proc, probe):
        assert not set_one(probe, "airspeed_mps", math.nan).successful
        bad = set_one(probe, "airspeed_mps", 500.0)
        assert not bad.successful
        assert not set_one(probe, "structure.radius_m", 0.7).successful  # read-only
        for tiny in (1e-300, 1e-5):  # below the range: refused, not a crash
            assert not set_one(probe, "rig.real_time_factor", tiny).successful
        assert not set_one(probe, "rig.publish_rate_hz", 1e-320).successful
        assert set_one(probe, "airspeed_mps", 15.0).successful
        assert probe.spin_until(lambda: probe.latest_diag()["airspeed_mps"] == "15")
        assert int(probe.latest_diag()["parameter_refusals"]) == 6
        # the slowest factor, then real time again: no frozen stretch in between
        assert set_one(probe, "rig.real_time_factor", 0.01).successful
        probe.spin_for(1.0)
        assert set_one(probe, "rig.real_time_factor", 1.0).successful
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n + 500, 10), "no steps after"


def test_sigterm_is_a_clean_exit() -> None:
    with rig() as (proc, probe):
        assert probe.spin_until(lambda: len(probe.joints) > 10)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        _out, err = proc.communicate()
        assert "Traceback" not in err, err


def test_bad_parameter_file_exits_with_a_clear_message(tmp_path) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    airspeed_mps: 500.0\n")
    with rig(config=bad) as (proc, _probe):
        assert proc.wait(timeout=20) == 2
        err = proc.communicate()[1]
    assert "airspeed_mps" in err and "Traceback" not in err


def test_rclpy_is_not_imported_by_the_core() -> None:
    import subprocess
    import sys

    code = ("import sys, blade_rig_sim.stepping.stepper, blade_rig_sim.model.flutter, "
            "blade_rig_sim.rig.session, blade_rig_sim.tools.cli; print('rclpy' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


#: How long after a swashplate command took effect its spectrum is measured [s] (sim time).
SETTLE_S = 2.0


def test_a_swashplate_command_shows_up_in_the_pitch_spectrum() -> None:
    """At U = 6 m/s: at 8 m/s case A with freeplay has a second attractor for this forcing,
    and which one the blade settles on turns on the phase of sin Ωt when the rig takes the
    command, i.e. on the machine's timing. Stepped offline from 120 command times over 2.5 s,
    6 of the 8 m/s runs peak at 15.9–16.4 Hz (the 16.1 and 16.6 Hz seen in CI), none of 100
    at 6 m/s."""
    params = ("case:=A", "airspeed_mps:=6.0", "theta0_deg:=0.0", "theta_s_deg:=0.0",
              "initial.phi_rad:=0.0", "initial.phi_dot_radps:=0.0", RELIABLE,
              "rig.real_time_factor:=4.0")
    with rig(*params) as (_proc, probe):
        swash = probe.publisher(Float64MultiArray, "/swashplate")
        assert probe.spin_until(lambda: len(probe.joints) > 10)
        assert max(abs(m.position[1]) for m in probe.joints) == 0.0  # at rest, unforced
        law = Float64MultiArray(data=[0.0, math.radians(1.5), 2 * math.pi * 7.0])

        def onset() -> float | None:  # the first sample the command moved (φ was exactly 0)
            return next((stamp_s(m) for m in probe.joints if m.position[1] != 0.0), None)

        def settled() -> bool:
            t0 = onset()
            return t0 is not None and stamp_s(probe.joints[-1]) > t0 + SETTLE_S + 4.2

        # the spectrum of the forced response from 2 s after the command took effect (not from
        # when it was sent: a stall is ~0.7 s of sim time at 4x), on one rig's stream in order
        assert probe.spin_until_acted(lambda: swash.publish(law), lambda: onset() is not None,
                                      60)  # the same law each time: Ωt is absolute sim time
        assert probe.spin_until(settled, 60)
    # the probe may lose samples while the machine is loaded: φ on the rig's 1 ms grid from the
    # samples' stamps, not from their count
    stamps = np.array([stamp_s(m) for m in probe.joints])
    assert np.all(np.diff(stamps) > 0), "the probe's samples are not one rig's stream in order"
    start = onset()
    assert start is not None
    grid = start + SETTLE_S + 1e-3 * np.arange(4096)
    phi = np.interp(grid, stamps, [m.position[1] for m in probe.joints])
    spec = np.abs(np.fft.rfft((phi - phi.mean()) * np.hanning(phi.size)))
    peak_hz = np.fft.rfftfreq(phi.size, 1e-3)[int(np.argmax(spec))]
    assert peak_hz == pytest.approx(7.0, abs=0.3)


def test_on_divergence_hold_keeps_publishing_the_last_finite_sample() -> None:
    with rig(*DIVERGING, "rig.on_divergence:=hold") as (_proc, probe):
        n = wait_for_divergence(probe)
        assert probe.spin_until(lambda: len(probe.joints) > n + 50)
    tail = probe.joints[-20:]
    assert len({stamp_s(m) for m in tail}) == 1  # sim time is frozen at the last good step
    assert all(np.all(np.isfinite(m.position)) for m in tail)


@pytest.mark.parametrize(("params", "ending"), [
    ((*DIVERGING, "rig.duration_s:=60.0", "rig.real_time_factor:=0.0"), ENDINGS["diverged"]),
    (("rig.lockstep:=true", "rig.duration_s:=5.0", "rig.first_answer_timeout_s:=2.0"),
     ENDINGS["no_answer"]),
])
def test_a_run_ends_by_itself_with_a_status_and_a_line_that_say_how(
        params: tuple[str, ...], ending: Ending) -> None:
    import json
    import os
    import subprocess
    import sys

    from tests.rig_harness import next_domain

    args = [sys.executable, "-m", "blade_rig_sim.ros.node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    done = subprocess.run(args, env=dict(os.environ, ROS_DOMAIN_ID=str(next_domain())),
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == ending.status, done.stderr[-2000:]
    assert f"the run ends ({ending.name})" in done.stderr
    final = json.loads(done.stderr.split("rig_node: final diagnostics ")[1].splitlines()[0])
    assert final["ended"] == ending.name and float(final["ended_at_s"]) < 60.0


def test_a_parameter_change_is_applied_only_once_rclpy_has_stored_it() -> None:
    """Checked in the on-set callback, applied in the post-set one: a change refused after the
    rig's check (here by a later on-set callback) changes nothing in the run."""
    import rclpy
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.context import Context

    from blade_rig_sim.ros.node import RigNode
    from tests.rig_harness import next_domain

    context = Context()
    rclpy.init(context=context, domain_id=next_domain())
    try:
        node = RigNode(context=context)
        refuse = lambda _params: SetParametersResult(successful=False,  # noqa: E731
                                                     reason="refused by another")
        node._on_set_parameters_callbacks.append(refuse)  # runs after the rig's check
        result = node.set_parameters_atomically([Parameter("airspeed_mps", value=9.0)])
        assert not result.successful and result.reason == "refused by another"
        assert node.session.stepper.input("airspeed_mps") == 12.0  # not applied
        assert node.get_parameter("airspeed_mps").value == 12.0
        node._on_set_parameters_callbacks.remove(refuse)
        assert node.set_parameters_atomically([Parameter("airspeed_mps", value=9.0)]).successful
        assert node.session.stepper.input("airspeed_mps") == 9.0  # applied once stored
        node.close()
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
