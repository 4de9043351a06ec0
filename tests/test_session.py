"""The rig session, policy by policy, with a fake wall clock and no ROS; the pacer and the servo
on their own."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import read_bag
from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.params import defaults
from blade_rig_sim.rig.diagnostics import Diagnostics
from blade_rig_sim.rig.outputs import Level
from blade_rig_sim.rig.pacing import Pacer
from blade_rig_sim.rig.parameters import NODE_PARAMETERS
from blade_rig_sim.rig.samples import RigSample
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.rig.session import RigSession
from blade_rig_sim.stepping.simulate import simulate


class FakeWall:
    """Wall time in whole microseconds, so that ticks land exactly on step boundaries."""

    def __init__(self) -> None:
        self.us = 0

    def __call__(self) -> float:
        return self.us * 1e-6

    def advance(self, seconds: float) -> None:
        self.us += round(seconds * 1e6)


@dataclass
class Collector:
    """RigOutputs that keeps everything."""

    samples: list[RigSample] = field(default_factory=list)
    repeats: int = 0
    repeated: list[RigSample] = field(default_factory=list)
    reports: list[Diagnostics] = field(default_factory=list)
    logs: list[tuple[Level, str]] = field(default_factory=list)
    events: list[str] = field(default_factory=list)
    configs: list[str] = field(default_factory=list)

    def publish(self, sample: RigSample, *, fresh: bool) -> None:
        if fresh:
            self.samples.append(sample)
        else:
            self.repeats += 1
            self.repeated.append(sample)

    def diagnostics(self, report: Diagnostics) -> None:
        self.reports.append(report)

    def log(self, level: Level, text: str) -> None:
        self.logs.append((level, text))

    def event(self, text: str) -> None:
        self.events.append(text)

    def config(self, text: str) -> None:
        self.configs.append(text)

    @property
    def phi(self) -> np.ndarray:
        return np.array([s.joints.position[1] for s in self.samples])


def session(**values: object) -> tuple[RigSession, Collector, FakeWall]:
    flat = {**defaults(), **{k: s.default for k, s in NODE_PARAMETERS.items()}}
    flat.update({k.replace("__", "."): v for k, v in values.items()})
    out, wall = Collector(), FakeWall()
    rig = RigSession(flat, out, wall=wall)
    rig.start()
    rig.tick()  # the first tick anchors the pacer: sim time 0 is now
    return rig, out, wall


def test_paced_ticks_give_the_simulated_trajectory_step_for_step() -> None:
    rig, out, wall = session()
    for _ in range(500):
        wall.advance(1e-3)
        rig.tick()
    reference = simulate(rig.config, 0.5)
    assert len(out.samples) == 501
    np.testing.assert_array_equal(out.phi, reference.phi)
    assert out.samples[-1].stamp_ns == 500_000_000


def test_a_stall_is_caught_up_within_bounds_then_lost_and_reported() -> None:
    rig, _, wall = session(rig__max_catchup_steps=50)
    wall.advance(0.02)  # 20 steps late: all caught up at once
    rig.tick()
    assert rig.stepper.step_count == 20 and rig.pacer.lost_s == 0.0
    wall.advance(0.5)  # 500 steps late: 50 taken, the rest is lost and said so
    rig.tick()
    assert rig.stepper.step_count == 70
    assert rig.pacer.lost_s == pytest.approx(0.45) and rig.pacer.reanchors == 1
    report = rig.diagnostics()
    assert report.level == "warn" and "lost" in report.message


def test_reading_the_diagnostics_changes_nothing_and_roll_starts_a_window() -> None:
    rig, _, wall = session()
    for _ in range(10):
        wall.advance(1e-3)
        rig.tick()
    wall.advance(3e-4)
    rig.intake.pitch_stamped(0.01, 8_000_000)  # a latency of 2.3 ms in this window
    first = rig.diagnostics().values
    assert rig.diagnostics().values == first  # an error path may read it: nothing is lost
    assert float(first["command_latency_p99_ms"]) == pytest.approx(2.3)
    assert first["motion"] == "oscillating" or first["motion"] == "static"
    rig.roll()
    wall.advance(1e-3)
    rig.tick()
    after = rig.diagnostics().values
    assert after["command_latency_p99_ms"] == "0.000" and after["motion"] != "unknown"
    assert float(rig.diagnostics(whole_run=True).values["command_latency_p99_ms"]) \
        == pytest.approx(2.3, abs=0.011)  # the run's figures stay


def test_a_fresh_command_acts_through_the_servo_and_a_stale_one_falls_back() -> None:
    rig, out, wall = session(rig__command_timeout_s=0.05)
    rig.intake.pitch_command(0.02)
    for _ in range(30):
        wall.advance(1e-3)
        rig.tick()
    theta = [s.pitch.position[0] for s in out.samples]
    assert rig.pitch.external and 0.0 < theta[-1] < 0.02 + 1e-9  # the servo moves towards θ_cmd
    assert np.all(np.abs(np.diff(theta)) <= 10.0 * 1e-3 + 1e-12)  # within its rate limit
    for _ in range(100):  # no further command: stale after 50 ms of sim time
        wall.advance(1e-3)
        rig.tick()
    assert not rig.pitch.external and rig.tally.counts.fallbacks == 1
    assert any("stale" in text for _, text in out.logs)


def test_bad_commands_are_refused_counted_and_change_nothing() -> None:
    rig, out, _ = session()
    rig.intake.pitch_command(math.nan)
    rig.intake.pitch_command(math.inf)
    rig.intake.swashplate([0.0, 0.1])
    rig.intake.swashplate([0.0, 0.1, math.inf])
    rig.intake.airspeed(-3.0)
    assert rig.tally.counts.rejected == 5 and rig.tally.counts.accepted == 0
    assert not rig.pitch.external and rig.stepper.input("airspeed_mps") == 12.0
    assert len([1 for level, _ in out.logs if level == "warn"]) == 3  # one per kind and second


def test_a_command_beyond_the_servo_limit_acts_at_the_limit_and_is_counted() -> None:
    rig, out, _ = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                             rig__real_time_factor=0.0)
    limit = math.radians(20.0)  # rig.servo.position_limit_deg
    rig.intake.pitch_stamped(10.0, 0)  # a finite answer, however large, answers its state
    assert rig.stepper.step_count == 10 and rig.tally.counts.saturated == 1
    assert rig.servo.command == pytest.approx(limit)
    rig.intake.pitch_stamped(-10.0, 10_000_000)
    assert rig.stepper.step_count == 20 and rig.servo.command == pytest.approx(-limit)
    assert rig.tally.counts.accepted == 2 and rig.tally.counts.rejected == 0
    assert rig.diagnostics().values["commands_saturated"] == "2"
    assert any("acted on at the limit" in text for _, text in out.logs)


def test_a_flood_of_bad_commands_is_counted_whole_and_logged_once_a_second() -> None:
    rig, out, wall = session()
    for i in range(20000):  # a 20 kHz NaN flood for one second
        if i % 20 == 0:
            wall.advance(1e-3)
            rig.tick()
        rig.intake.pitch_command(math.nan)
    warnings = [text for level, text in out.logs if level == "warn"]
    assert rig.tally.counts.rejected == 20000 and rig.stepper.step_count == 1000
    assert len(warnings) == 1 and rig.stepper.time == pytest.approx(1.0)
    wall.advance(1.0)
    rig.intake.pitch_command(math.nan)
    assert "(and 19999 more like it)" in out.logs[-1][1]


def test_a_swashplate_command_during_an_external_command_waits_for_it_to_go_stale() -> None:
    rig, _, wall = session(rig__command_timeout_s=0.01)
    rig.intake.pitch_command(0.0)
    rig.intake.swashplate([0.05, 0.0, 0.0])
    assert rig.stepper.input("theta0_rad") == 0.0  # the external command still acts
    for _ in range(20):
        wall.advance(1e-3)
        rig.tick()
    assert not rig.pitch.external and rig.stepper.input("theta0_rad") == 0.05


def test_lockstep_moves_only_on_answers_and_times_out_on_silence() -> None:
    rig, out, wall = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                             rig__lockstep_timeout_s=0.5, rig__real_time_factor=0.0)
    for _ in range(5):
        wall.advance(0.2)
        rig.tick()
    assert rig.stepper.step_count == 0 and out.repeats == 5  # hello until a first answer
    rig.intake.pitch_command(0.0)  # unstamped: cannot answer
    assert rig.stepper.step_count == 0 and rig.tally.counts.unstamped_in_lockstep == 1
    rig.intake.pitch_stamped(0.0, 10_000_000)  # a state not yet published
    assert rig.stepper.step_count == 0 and rig.tally.counts.future_commands == 1
    rig.intake.pitch_stamped(0.0, 0)  # the answer to t = 0
    assert rig.stepper.step_count == 10  # one control period, at once
    rig.intake.pitch_stamped(0.0, 0)  # again: a duplicate
    assert rig.stepper.step_count == 10 and rig.tally.counts.duplicate_commands == 1
    rig.intake.pitch_stamped(float("nan"), 10_000_000)  # refused; the period runs, held
    assert rig.stepper.step_count == 20 and rig.tally.counts.rejected == 1
    wall.advance(0.4)
    rig.tick()
    assert rig.stepper.step_count == 20  # waiting, not yet timed out
    wall.advance(0.2)
    rig.tick()
    assert rig.stepper.step_count == 30 and rig.tally.counts.lockstep_timeouts == 1
    rig.intake.pitch_stamped(0.0, 20_000_000)  # the answer to a state no longer waited for
    assert rig.stepper.step_count == 30 and rig.tally.counts.stale_commands == 1
    rig.intake.pitch_stamped(0.0, 30_000_000)
    assert rig.stepper.step_count == 40
    report = rig.diagnostics().values
    assert (report["stale_commands"], report["duplicate_commands"], report["future_commands"],
            report["unstamped_in_lockstep"]) == ("1", "1", "1", "1")


def test_a_state_is_answered_once_whatever_stamps_a_peer_invents() -> None:
    rig, _, wall = session()
    for _ in range(10):
        wall.advance(1e-3)
        rig.tick()
    for offset_ns in range(1, 50):  # distinct stamps inside one step: the stamp of no state
        rig.intake.pitch_stamped(0.01, 8_000_000 + offset_ns)
    assert rig.tally.counts.accepted == 0 and rig.tally.counts.rejected == 49
    rig.intake.pitch_joint_state(["theta_cmd"], [0.01], 0, 2_008_000_000)  # nanosec ≥ 10⁹
    assert rig.tally.counts.accepted == 0 and rig.tally.counts.rejected == 50
    rig.intake.pitch_cdr(cdr.joint_state(0, 8_000_000, [f"j{i}" for i in range(100_000)],
                                          [0.0] * 100_000, [], []))  # refused by size alone
    rig.intake.pitch_cdr(b"\x00\x01\x00\x00garbage")
    assert rig.tally.counts.accepted == 0 and rig.tally.counts.rejected == 52
    rig.intake.pitch_cdr(cdr.joint_state(0, 8_000_000, ["theta_cmd"], [0.01], [], []))
    rig.intake.pitch_cdr(cdr.joint_state(0, 8_000_000, ["theta_cmd"], [0.01], [], []))
    assert rig.tally.counts.accepted == 1 and rig.tally.counts.duplicate_commands == 1


@pytest.mark.parametrize("factor", [1.0, 0.5])
def test_lockstep_never_runs_ahead_of_the_scaled_clock(factor: float) -> None:
    """A controller answering at once: at rig.real_time_factor = R sim time stays within one
    period of R × the wall time since the first answer, never ahead of it."""
    rig, _, wall = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                           rig__real_time_factor=factor)
    rig.intake.pitch_stamped(0.0, 0)  # the first answer starts the clock
    for _ in range(1600):  # 0.4 s of wall time, in 0.25 ms ticks, every state answered at once
        wall.advance(2.5e-4)
        rig.tick()
        while rig.broadcast.last_sample is not None and rig.turns.awaiting:
            before = rig.stepper.step_count
            rig.intake.pitch_stamped(0.0, rig.broadcast.last_sample.stamp_ns)
            if rig.stepper.step_count == before:
                break
        assert rig.stepper.step_count * 1e-3 <= factor * wall() + 1e-9
    assert rig.stepper.step_count * 1e-3 >= factor * 0.4 - 0.01


def test_lockstep_paces_from_the_first_answer_not_from_the_rigs_start() -> None:
    """A controller that answers 3 s after a reset (a peer's ~/reset while it waited): the
    scaled clock starts at its answer, so the run does not rush through the 3 s."""
    rig, _, wall = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                           rig__real_time_factor=1.0)
    wall.advance(1.0)
    assert rig.reset().ok  # anchors the clock at 1 s
    wall.advance(3.0)
    rig.intake.pitch_stamped(0.0, 0)
    for _ in range(50):  # answered at once, with no wall time passing
        if rig.broadcast.last_sample is None or not rig.turns.awaiting:
            break
        rig.intake.pitch_stamped(0.0, rig.broadcast.last_sample.stamp_ns)
    assert rig.stepper.step_count <= 10  # one period at most, not 3 s of them


def test_lockstep_at_factor_zero_runs_as_fast_as_the_answers() -> None:
    rig, _, _ = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                           rig__real_time_factor=0.0)
    for k in range(50):  # no wall time passes at all
        rig.intake.pitch_stamped(0.0, k * 10_000_000)
    assert rig.stepper.step_count == 500


def test_stamped_commands_free_running_give_the_command_to_state_latency() -> None:
    rig, _, wall = session()
    for _ in range(10):
        wall.advance(1e-3)
        rig.tick()
    wall.advance(3e-4)
    rig.intake.pitch_stamped(0.01, 8_000_000)  # the state of t = 8 ms, answered 2.3 ms on
    rig.intake.pitch_stamped(0.01, 7_000_000)  # out of order: stale
    assert float(rig.diagnostics().values["command_latency_p99_ms"]) == pytest.approx(2.3)
    rig.intake.pitch_command(0.01)  # unstamped stays valid free-running
    run = rig.diagnostics(whole_run=True).values  # the run's figures, not the last window's
    assert float(run["command_latency_p99_ms"]) == pytest.approx(2.3, abs=0.011)
    assert float(run["real_time_factor_achieved"]) == pytest.approx(1.0, abs=0.05)
    counts = rig.tally.counts
    assert rig.pitch.external and counts.stale_commands == 1 and counts.accepted == 2


@pytest.mark.parametrize("policy", ["stop", "reset", "hold"])
def test_the_divergence_policies(policy: str) -> None:
    rig, out, wall = session(case="A", airspeed_mps=30.0, rig__on_divergence=policy)
    for _ in range(2000):
        wall.advance(1e-3)
        rig.tick()
    assert rig.tally.counts.divergences >= 1
    assert all(np.isfinite(s.joints.position).all() for s in out.samples)
    if policy == "reset":
        assert not rig.loop.halted and out.samples[-1].stamp_ns < 2_000_000_000
    else:
        assert out.reports[0].level == "error" and rig.loop.halted
        assert rig.diagnostics().values["motion"] == "diverged"
        assert (out.repeats > 0) == (policy == "hold")


def test_pause_step_and_reset() -> None:
    rig, out, wall = session(rig__step_count=7)
    assert not rig.step_paused().ok
    rig.pause(True)
    wall.advance(1.0)
    rig.tick()
    assert rig.stepper.step_count == 0
    assert rig.step_paused().ok and rig.stepper.step_count == 7
    rig.pause(False)
    wall.advance(0.003)
    rig.tick()
    assert rig.stepper.step_count == 10  # resumed from now, not from before the pause
    assert rig.reset().ok and rig.stepper.step_count == 0 and out.samples[-1].stamp_ns == 0


def test_a_rig_waiting_for_its_controller_holds_t0_until_one_publishes_or_the_wait_ends(
) -> None:
    rig, out, wall = session(rig__wait_for_controller_s=5.0)
    for present in (False, False, True):
        wall.advance(1.0)
        assert rig.diagnostics().message == "waiting for a controller"
        rig.controller_present(present)
        rig.tick()
        assert rig.stepper.step_count == 0 and rig.loop.waiting_for_controller != present
    wall.advance(0.004)
    rig.tick()
    assert rig.stepper.step_count == 4  # the clock started when the controller appeared
    rtf = rig.diagnostics(whole_run=True).values["real_time_factor_achieved"]
    assert float(rtf) == pytest.approx(1.0)  # the wait is not the run's
    assert out.logs[-1] == ("info", "a controller publishes pitch commands: the clock starts")

    rig, out, wall = session(rig__wait_for_controller_s=2.0)
    wall.advance(1.9)
    rig.controller_present(False)
    assert rig.loop.waiting_for_controller
    wall.advance(0.1)
    rig.controller_present(False)  # nobody came: it runs without one, and says so
    assert not rig.loop.waiting_for_controller and out.logs[-1][0] == "warn"
    wall.advance(0.002)
    rig.tick()
    assert rig.stepper.step_count == 2
    rig, _, wall = session(rig__wait_for_controller_s=2.0, rig__lockstep=True)
    assert not rig.loop.waiting_for_controller  # lockstep waits for answers anyway


def test_a_command_delay_makes_every_answer_act_its_states_step_plus_the_delay() -> None:
    """rig.command_delay_ms = 5: the answer to the 10 ms state, arriving at 10 ms, acts from
    15 ms, exactly as one arriving at 15 ms acts without a delay (in the middle of a stretch
    the law would take in one call); one arriving after its due step acts at once, counted."""
    def run(delay_ms: float, lag_ms: int) -> tuple[RigSession, Collector]:
        """Answers to the 10 and 60 ms states, ``lag_ms`` after them; a tick every 10 ms
        and when an answer arrives."""
        rig, out, wall = session(rig__command_delay_ms=delay_ms, rig__publish_rate_hz=100.0)
        answers = {10 + lag_ms: (10, 0.02), 60 + lag_ms: (60, -0.01)}
        for ms in range(1, 100):
            wall.advance(1e-3)
            if ms % 10 == 0 or ms in answers:
                rig.tick()
            if ms in answers:
                stamp_ms, theta = answers[ms]
                rig.intake.pitch_stamped(theta, stamp_ms * 10**6)
        rig.tick()
        return rig, out

    delayed, out_delayed = run(5.0, 0)
    at_once, out_at_once = run(0.0, 5)
    assert delayed.stepper.step_count == at_once.stepper.step_count == 99
    np.testing.assert_array_equal(out_delayed.phi, out_at_once.phi)
    assert np.ptp(out_delayed.phi) > 0  # the commands moved the blade
    assert delayed.tally.counts.late_commands == 0 and delayed.tally.counts.accepted == 2

    delayed.intake.pitch_stamped(0.0, 90 * 10**6)  # the 90 ms state, answered at 99 ms
    assert delayed.tally.counts.late_commands == 1 and delayed.tally.counts.accepted == 3
    assert delayed.diagnostics().values["late_commands"] == "1"


def test_runtime_parameters_apply_and_read_only_ones_are_refused() -> None:
    rig, _, _ = session()
    assert rig.set_parameters({"airspeed_mps": 14.0, "use_sim_time": True}).ok
    assert rig.stepper.input("airspeed_mps") == 14.0
    refused = rig.set_parameters({"case": "A"})
    assert not refused.ok and "read-only" in refused.message
    bad = rig.set_parameters({"airspeed_mps": -1.0, "theta0_deg": 2.0})
    assert not bad.ok and "airspeed_mps" in bad.message
    assert rig.values["theta0_deg"] == 1.0  # all or nothing
    assert rig.set_parameters({"rig.real_time_factor": 4.0}).ok
    assert rig.tick_period_s == pytest.approx(1e-3)


def test_a_bad_value_is_refused_before_anything_runs() -> None:
    with pytest.raises(ConfigError, match=r"rig\.real_time_factor"):
        session(rig__real_time_factor=-1.0)


def test_the_session_records_what_it_publishes_and_accepts(tmp_path: Path) -> None:
    rig, out, wall = session(rig__record=True, rig__bag_dir=str(tmp_path), rig__bag_name="run")
    rig.intake.airspeed(13.0)
    for _ in range(100):
        wall.advance(1e-3)
        rig.tick()
    assert rig.close() is not None and rig.close() is None
    bag = read_bag(tmp_path / "run")
    counts = {t: sum(1 for m in bag.messages if m.topic == t) for t in bag.topics}
    assert counts["/joint_states"] == len(out.samples) == 101 and counts["/airspeed"] == 1
    assert bag.config_values() == rig.values


def test_pacer_counts_due_steps_catch_up_and_loss() -> None:
    pacer = Pacer(dt=1e-3, real_time_factor=2.0, max_catchup_steps=10)
    assert pacer.due(0.0, 0) == 0  # anchors
    assert pacer.due(0.0025, 0) == 5  # 2.5 ms of wall = 5 ms of sim at factor 2
    assert pacer.due(0.1, 5) == 10 and pacer.reanchors == 1
    assert pacer.lost_s == pytest.approx((195 - 10) * 0.5e-3)
    with pytest.raises(InputError):
        pacer.set_real_time_factor(math.nan, 0.0, 0)
    fast = Pacer(dt=1e-3, real_time_factor=0.0)
    assert fast.due(0.0, 0) == fast.as_fast_chunk


def test_servo_tracks_a_step_within_its_limits() -> None:
    spec = ServoSpec(bandwidth_hz=40.0, damping=0.7, rate_limit_radps=1.0,
                     position_limit_rad=0.1)
    servo = Servo(spec, 1e-3)
    servo.reset(0.0)
    servo.set_command(0.5)  # clipped to the position limit
    assert servo.command == 0.1
    rates = []
    for _ in range(500):
        servo.step()
        rates.append(servo.theta_dot)
    assert max(rates) <= 1.0 and servo.theta == pytest.approx(0.1, abs=1e-6)
    with pytest.raises(InputError):
        Servo(ServoSpec(bandwidth_hz=0.0), 1e-3)


def test_recording_starts_and_stops_on_request_into_new_bags(tmp_path: Path) -> None:
    rig, _, wall = session(rig__bag_dir=str(tmp_path), rig__bag_name="first")
    assert not rig.recording and not rig.set_recording(False).ok
    assert rig.set_recording(True).ok and rig.recorder.bag is not None
    assert rig.recorder.bag.path == tmp_path / "first"
    for _ in range(50):
        wall.advance(1e-3)
        rig.tick()
    stopped = rig.set_recording(False)
    assert stopped.ok and "closed" in stopped.message and not rig.recording
    assert rig.set_recording(True).ok  # a second bag, named by the time: never overwritten
    assert rig.recorder.bag is not None and rig.recorder.bag.path.name.startswith("rig-")
    rig.close()
    first = read_bag(tmp_path / "first")
    assert sum(1 for m in first.messages if m.topic == "/joint_states") == 50
    assert rig.diagnostics().values["recording"] == "false"


@pytest.mark.parametrize("policy", ["stop", "hold"])
def test_a_run_with_a_duration_ends_at_divergence_and_says_so(policy: str) -> None:
    rig, out, wall = session(case="A", airspeed_mps=30.0, rig__on_divergence=policy,
                             rig__duration_s=60.0, rig__real_time_factor=0.0)
    while not rig.loop.finished:  # ends by itself, long before 60 s
        wall.advance(1e-3)
        rig.tick()
    ending = rig.loop.ending
    assert ending is not None and (ending.name, ending.status) == ("diverged", 3)
    assert 0 < rig.loop.ended_at_s < 60.0 and rig.loop.ended_at_s == rig.stepper.time
    final = rig.diagnostics(whole_run=True).values
    assert final["ended"] == "diverged" and float(final["ended_at_s"]) == pytest.approx(
        rig.loop.ended_at_s, abs=1e-6)
    assert any(level == "error" and "the run ends (diverged)" in text for level, text in out.logs)


def test_a_run_ends_at_its_duration() -> None:
    rig, _, wall = session(rig__duration_s=0.05)
    assert rig.diagnostics().values["ended"] == ""
    while not rig.loop.finished:
        wall.advance(1e-3)
        rig.tick()
    ending = rig.loop.ending
    assert ending is not None and (ending.name, ending.status) == ("duration", 0)
    assert rig.stepper.step_count == 50


@pytest.mark.parametrize("mode", ["lockstep", "waiting"])
def test_a_controller_that_never_answers_ends_the_run_at_the_first_answer_deadline(
        mode: str) -> None:
    extra = ({"rig__lockstep": True} if mode == "lockstep" else
             {"rig__wait_for_controller_s": 120.0})
    rig, _, wall = session(rig__first_answer_timeout_s=10.0, rig__duration_s=2.0, **extra)
    for _ in range(99):
        wall.advance(0.1)
        if mode == "waiting":
            rig.controller_present(False)
        rig.tick()
    assert not rig.loop.finished  # 9.9 s of wall time: still waiting
    wall.advance(0.2)
    rig.tick()
    ending = rig.loop.ending
    assert ending is not None and (ending.name, ending.status) == ("no_answer", 4)
    assert rig.stepper.step_count == 0


def test_a_first_answer_meets_the_deadline_even_when_it_is_refused() -> None:
    rig, _, wall = session(rig__lockstep=True, rig__first_answer_timeout_s=1.0,
                           rig__publish_rate_hz=100.0, rig__real_time_factor=0.0)
    rig.intake.pitch_stamped(math.nan, 0)  # alive, if unusable: the period runs, held
    assert rig.stepper.step_count == 10 and rig.tally.counts.rejected == 1
    for _ in range(5):
        wall.advance(0.5)
        rig.tick()
        rig.intake.pitch_stamped(0.0, rig.stepper.step_count * 1_000_000)
    assert not rig.loop.finished and rig.stepper.step_count == 60


@pytest.mark.parametrize("fault", [{"kind": "dropout", "at_s": 0.05, "for_s": 0.1},
                                   {"kind": "packet_loss", "probability": 0.5, "at_s": 0.05},
                                   {"kind": "frozen_stamp", "at_s": 0.05, "for_s": 0.1}])
def test_lockstep_does_not_wait_for_a_state_the_bench_dropped(fault: dict[str, object]) -> None:
    import json

    rig, _, wall = session(rig__lockstep=True, rig__publish_rate_hz=100.0,
                           rig__real_time_factor=0.0, rig__faults=json.dumps([fault]))
    answered = 0
    for _ in range(2000):  # a controller that answers every state it receives, at once
        wall.advance(1e-4)  # far below rig.lockstep_timeout_s (1 s) in all
        rig.tick()
        sample = rig.broadcast.last_sample
        if rig.turns.awaiting and sample is not None and sample.stamp_ns // 1_000_000 < 300:
            rig.intake.pitch_stamped(0.0, sample.stamp_ns)
            answered += 1
    assert rig.stepper.step_count >= 300 and rig.tally.counts.lockstep_timeouts == 0
    dropped = rig.tally.counts.unanswerable_states
    assert dropped > 0 and answered + dropped >= 30


def test_a_command_delay_in_lockstep_acts_where_it_does_free_running() -> None:
    """The same fixed loop delay in lockstep: the answer to each state acts at its step + the
    delay, as a free-running answer that arrives on time does, so the two trajectories agree
    step for step, whatever the lockstep rig's speed."""
    def answer(stamp_ns: int) -> float:
        return 0.02 * math.sin(stamp_ns * 1e-8)

    free, out_free, wall = session(rig__command_delay_ms=20.0, rig__publish_rate_hz=100.0)
    free.intake.pitch_stamped(answer(0), 0)
    for ms in range(1, 201):
        wall.advance(1e-3)
        free.tick()
        if ms % 10 == 0:  # each state answered as it is published, on time
            free.intake.pitch_stamped(answer(ms * 10**6), ms * 10**6)
    lock, out_lock, _ = session(rig__command_delay_ms=20.0, rig__publish_rate_hz=100.0,
                                rig__lockstep=True, rig__real_time_factor=0.0)
    while lock.stepper.step_count <= 200:
        stamp = lock.stepper.step_count * 10**6
        lock.intake.pitch_stamped(answer(stamp), stamp)

    def phi(out: Collector) -> list[float]:
        return [s.joints.position[1] for s in out.samples if s.stamp_ns <= 2 * 10**8]

    assert len(phi(out_lock)) == 21 and phi(out_lock) == phi(out_free)
    assert lock.tally.counts.late_commands == free.tally.counts.late_commands == 0
    assert np.ptp(phi(out_lock)) > 0
