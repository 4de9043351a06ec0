"""The HIL bench's sensors and faults, each against its definition, from bags the rig recorded.

A session with a fake wall clock (no ROS, no wall time) records into ``tmp_path``; the tests
read the bag back and compare what ``/joint_states`` measured with the truth beside it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.signal import welch

from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import BagContents, read_bag
from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.protocol import (
    AERO,
    AIRSPEED_JOINTS,
    EVENTS_TOPIC,
    JOINT_STATES,
    POINCARE,
    SAMPLE_TOPICS,
    SCENE,
    TRUTH_AIRSPEED,
    TRUTH_JOINT_STATES,
)
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.inputs import AIRSPEED_FLOOR_MPS
from blade_rig_sim.rig.sensors import PRESETS, REALISTIC, ChannelSpec, SensorChain, SensorSpec
from blade_rig_sim.rig.servo import Servo, ServoSpec
from tests.test_session import Collector, session

DT = 1e-3


def recorded(tmp_path: Path, steps: int, fault_list: list[dict[str, Any]] | None = None,
             **values: Any) -> tuple[Any, Collector, BagContents]:
    """A session run ``steps`` steps in fake real time, recording; its bag read back."""
    if fault_list is not None:
        values["rig__faults"] = json.dumps(fault_list)
    rig, out, wall = session(rig__record=True, rig__bag_dir=str(tmp_path), rig__bag_name="run",
                             **values)
    for _ in range(steps):
        wall.advance(DT)
        rig.tick()
    rig.close()
    return rig, out, read_bag(tmp_path / "run")


def series(bag: BagContents, topic: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A JointState topic's stamps [s], positions and velocities (one row a message)."""
    joints = AIRSPEED_JOINTS if topic == TRUTH_AIRSPEED.name else ("flap", "pitch")
    cols = cdr.decode_joint_states([m.data for m in bag.messages if m.topic == topic], joints)
    return cols["t"], cols["position"], cols["velocity"]


def events(bag: BagContents) -> list[dict[str, Any]]:
    """The bag's fault events."""
    found = [json.loads(cdr.decode(m.data, cdr.STRING).data)  # type: ignore[attr-defined]
             for m in bag.messages if m.topic == EVENTS_TOPIC]
    return [e for e in found if e["event"] == "fault"]


def test_a_rig_asked_for_no_sensors_or_faults_publishes_and_records_as_before(
        tmp_path: Path) -> None:
    rig, out, bag = recorded(tmp_path, 50)
    assert not rig.disturb.active
    drawn = {POINCARE.name, SCENE.name}  # what the rig draws of its samples, with or without
    assert all([topic for topic, _ in s.messages if topic not in drawn] == list(SAMPLE_TOPICS)
               for s in out.samples)
    assert TRUTH_JOINT_STATES.name not in bag.topics and TRUTH_AIRSPEED.name not in bag.topics


def test_the_noise_has_the_psd_it_is_given(tmp_path: Path) -> None:
    psd = {"flap": 4e-8, "pitch": 1e-8}
    _, _, bag = recorded(tmp_path, 16384, rig__sensors__flap__noise_psd=psd["flap"],
                         rig__sensors__pitch__noise_psd=psd["pitch"])
    t, measured, _ = series(bag, "/joint_states")
    t_true, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    assert np.array_equal(t, t_true)
    for i, channel in enumerate(("flap", "pitch")):
        _, p = welch(measured[:, i] - truth[:, i], fs=1 / DT, nperseg=512)
        band = p[1:-1]  # one-sided: S from 0 to the Nyquist frequency, flat
        assert band.mean() == pytest.approx(psd[channel], rel=0.05)
        low, high = np.array_split(band, 2)
        assert low.mean() / high.mean() == pytest.approx(1.0, abs=0.1)


def test_an_encoder_reads_whole_counts_from_the_bag(tmp_path: Path) -> None:
    counts = 4096
    quantum = 2 * math.pi / counts
    _, _, bag = recorded(tmp_path, 400, rig__sensors__pitch__counts_per_rev=counts)
    _, measured, _ = series(bag, "/joint_states")
    _, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    phi = measured[:, 1]
    assert np.allclose(phi / quantum, np.round(phi / quantum), rtol=0, atol=1e-9)
    assert np.max(np.abs(phi - truth[:, 1])) <= quantum / 2 + 1e-12
    levels = np.unique(np.round(phi / quantum))
    assert levels.size > 20 and np.min(np.diff(levels)) == 1  # the motion spans many counts
    assert np.array_equal(measured[:, 0], truth[:, 0])  # the flap has no encoder set


def test_filters_sampling_rates_and_delay_are_what_they_say() -> None:
    period = 1e-3
    first = SensorChain(SensorSpec(pitch=ChannelSpec(filter="first_order", cutoff_hz=50.0)),
                        period)
    first.measure(0, [0.0, 0.0], [0.0, 0.0])
    a = 1 - math.exp(-2 * math.pi * 50.0 * period)
    assert first.measure(1_000_000, [0.0, 1.0], [0.0, 0.0])[0][1] == pytest.approx(a)

    butter = SensorChain(SensorSpec(pitch=ChannelSpec(filter="butterworth", cutoff_hz=100.0)),
                         period)
    k = np.arange(4000)
    out = [butter.measure(int(i * 1e6), [0.0, math.sin(2 * math.pi * 100.0 * i * period)],
                          [0.0, 0.0])[0][1] for i in k]
    assert np.max(np.abs(out[2000:])) == pytest.approx(math.sqrt(0.5), rel=0.02)  # −3 dB
    dc = SensorChain(SensorSpec(pitch=ChannelSpec(filter="butterworth", cutoff_hz=100.0)),
                     period)
    assert all(dc.measure(int(i * 1e6), [0.0, 0.3], [0.0, 0.0])[0][1] == pytest.approx(0.3)
               for i in range(50))  # starts settled: no transient

    held = SensorChain(SensorSpec(sample_rate_hz=250.0, rates="differentiated"), period)
    angles = [held.measure(int(i * 1e6), [0.0, 0.01 * i], [0.0, 0.0]) for i in range(12)]
    assert [m[0][1] for m in angles] == pytest.approx([0.0] * 4 + [0.04] * 4 + [0.08] * 4)
    assert angles[4][1][1] == pytest.approx(0.04 / 4e-3)  # Δφ over the sample period

    late = SensorChain(SensorSpec(delay_ms=3.0), period)
    delayed = [late.measure(int(i * 1e6), [0.0, float(i)], [0.0, 0.0])[0][1]
               for i in range(10)]
    assert delayed == [0.0, 0.0, 0.0, 0.0, *range(1, 7)]
    with pytest.raises(InputError, match="below half the publish rate"):
        SensorChain(SensorSpec(flap=ChannelSpec(filter="first_order", cutoff_hz=600.0)), period)


def test_a_dropout_is_a_gap_in_the_bag_and_its_events_say_when(tmp_path: Path) -> None:
    _, _, bag = recorded(tmp_path, 500, [{"kind": "dropout", "at_s": 0.2, "for_s": 0.1}])
    t, _, _ = series(bag, "/joint_states")
    t_true, _, _ = series(bag, TRUTH_JOINT_STATES.name)
    gaps = np.diff(t)
    assert t_true.size == 501 and t.size == 401
    assert np.count_nonzero(gaps > 1.5 * DT) == 1
    assert t[np.argmax(gaps)] == pytest.approx(0.199) and np.max(gaps) == pytest.approx(0.101)
    assert [(e["phase"], e["t_s"]) for e in events(bag)] == [("start", 0.2), ("end", 0.3)]


def test_gusts_shape_the_airspeed_the_blade_sees(tmp_path: Path) -> None:
    gusts = [{"kind": "gust_1cos", "at_s": 0.1, "for_s": 0.2, "amplitude_mps": 2.0},
             {"kind": "gust_step", "at_s": 0.4, "for_s": 0.1, "amplitude_mps": -1.0}]
    _, _, bag = recorded(tmp_path, 600, gusts, airspeed_mps=12.0)
    t, u, _ = series(bag, TRUTH_AIRSPEED.name)
    in_1cos = (t >= 0.1 - 1e-9) & (t < 0.3 - 1e-9)
    expected = np.where(in_1cos, 12.0 + 1.0 * (1 - np.cos(2 * np.pi * (t - 0.1) / 0.2)), 12.0)
    expected[(t >= 0.4 - 1e-9) & (t < 0.5 - 1e-9)] = 11.0
    np.testing.assert_allclose(u[:, 0], expected, rtol=0, atol=1e-9)
    assert u[:, 0].max() == pytest.approx(14.0)


def test_vertical_gusts_are_recorded_as_the_blade_sees_them(tmp_path: Path) -> None:
    gusts = [{"kind": "gust_w_step", "at_s": 0.1, "for_s": 0.1, "amplitude_mps": 0.5},
             {"kind": "gust_w_1cos", "at_s": 0.3, "amplitude_mps": 1.0, "gradient_m": 1.2}]
    _, _, bag = recorded(tmp_path, 600, gusts, airspeed_mps=12.0, gust_w_mps=-0.2)
    t, u, _ = series(bag, TRUTH_AIRSPEED.name)
    expected = np.full(t.size, -0.2)  # the steady vertical gust (the parameter) under them all
    expected[(t >= 0.1 - 1e-9) & (t < 0.2 - 1e-9)] += 0.5
    s = 12.0 * (t - 0.3)  # CS-25: the distance penetrated, over 2H = 2.4 m (0.2 s at 12 m/s)
    in_gust = (s >= -1e-9) & (s <= 2.4)
    expected[in_gust] += 0.5 * (1 - np.cos(np.pi * s[in_gust] / 1.2))
    np.testing.assert_allclose(u[:, 1], expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(u[:, 0], 12.0)  # U untouched
    assert u[:, 1].max() == pytest.approx(0.8, abs=1e-6)


def test_a_vertical_gust_adds_about_w_over_u_to_every_strips_angle_of_attack(
        tmp_path: Path) -> None:
    still = {"case": "A", "airspeed_mps": 12.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
             "freq_hz": 0.0, "initial__phi_rad": 0.0, "initial__phi_dot_radps": 0.0}
    _, _, bag = recorded(tmp_path, 3, [{"kind": "gust_w_step", "amplitude_mps": 0.12}], **still)
    msgs = [m.data for m in bag.messages if m.topic == AERO.name]
    cols = cdr.decode_joint_states(msgs, [f"strip_{i}" for i in range(1, 5)])
    alpha = cols["position"][0]  # at rest, θ = 0, β' = 0: α = atan2(w, U) on every strip
    np.testing.assert_allclose(alpha, math.atan2(0.12, 12.0), rtol=0, atol=1e-15)
    assert alpha[0] == pytest.approx(0.12 / 12.0, rel=1e-4)  # w/U, small angles


def test_vertical_dryden_turbulence_has_its_spectrum_variance_and_correlation() -> None:
    sigma, scale, airspeed, n = 1.0, 6.0, 12.0, 400_000  # 400 s: 800 times L/U
    fault = faults.parse(json.dumps([{"kind": "dryden_w", "intensity_mps": sigma,
                                      "scale_m": scale, "seed": 5}]))[0]
    gust, state = faults.KINDS["dryden_w"].gust, {}
    assert gust is not None
    w = np.array([gust(fault, k * 1_000_000 * 1e-9, airspeed, state) for k in range(n)])
    assert w.var() == pytest.approx(sigma**2, rel=0.02)
    f, psd = welch(w, fs=1 / DT, nperseg=16384)  # one-sided, per Hz
    x = scale * 2 * np.pi * f / airspeed
    phi_w = sigma**2 * scale / (np.pi * airspeed) * (1 + 3 * x**2) / (1 + x**2) ** 2
    band = (f > 0.2) & (f < 20.0)
    ratio = psd[band] / (2 * np.pi * phi_w[band])  # Φ_w is per rad/s: 2π of it per Hz
    assert ratio.mean() == pytest.approx(1.0, rel=0.02)
    t_l = scale / airspeed  # R_w(τ) = σ² (1 − τ/(2T)) e^(−τ/T), T = L_w/U
    for lag in (50, 250, 500):
        r = np.dot(w[lag:], w[:-lag]) / (n - lag)
        expected = sigma**2 * (1 - lag * DT / (2 * t_l)) * math.exp(-lag * DT / t_l)
        assert r == pytest.approx(expected, abs=0.03)


@pytest.mark.parametrize(("kind", "longitudinal", "spectrum", "variance"), [
    ("von_karman_w", False,
     lambda x: (1 + 8 / 3 * (1.339 * x) ** 2) / (1 + (1.339 * x) ** 2) ** (11 / 6), 0.962),
    ("von_karman", True, lambda x: 2 / (1 + (1.339 * x) ** 2) ** (5 / 6), 0.969),
])
def test_von_karman_turbulence_has_its_spectrum_where_its_approximation_holds(
        kind: str, longitudinal: bool, spectrum: Any, variance: float) -> None:
    sigma, scale, airspeed, n = 1.0, 6.0, 12.0, 400_000  # 400 s: 800 times L/U
    fault = faults.parse(json.dumps([{"kind": kind, "intensity_mps": sigma, "scale_m": scale,
                                      "seed": 5}]))[0]
    assert (fault.target == "airspeed") == longitudinal
    gust, state = faults.KINDS[kind].gust, {}
    assert gust is not None
    w = np.array([gust(fault, k * 1_000_000 * 1e-9, airspeed, state) for k in range(n)])
    assert w.var() == pytest.approx(variance * sigma**2, rel=0.03)  # MIL-HDBK-1797's forms
    f, psd = welch(w, fs=1 / DT, nperseg=16384)  # one-sided, per Hz
    x = scale * 2 * np.pi * f / airspeed  # L ω / U
    phi = sigma**2 * scale / (np.pi * airspeed) * spectrum(x)  # von Kármán's own, per rad/s
    band = (x > 0.6) & (x < 10.0)  # within 3 % of it up to L ω/U = 10 (50 of Welch's bins)
    assert (psd[band] / (2 * np.pi * phi[band])).mean() == pytest.approx(1.0, rel=0.04)
    beyond = (x > 30.0) & (x < 100.0)  # where the rational form falls faster than ω^(-5/3)
    assert (psd[beyond] / (2 * np.pi * phi[beyond])).mean() < 0.9


@pytest.mark.parametrize(("kind", "column"), [("dryden_w", 1), ("von_karman_w", 1),
                                              ("von_karman", 0)])
def test_the_bag_records_the_turbulence_the_rig_sampled(tmp_path: Path, kind: str,
                                                         column: int) -> None:
    spec = {"kind": kind, "intensity_mps": 2.0, "scale_m": 3.0, "seed": 9}
    _, _, bag = recorded(tmp_path, 2000, [spec], airspeed_mps=12.0, case="A")
    t, u, _ = series(bag, TRUTH_AIRSPEED.name)
    fault, state = faults.parse(json.dumps([spec]))[0], {}
    gust = faults.KINDS[kind].gust
    assert gust is not None
    # the rig samples it at each publish (1 kHz), from the fault's start at t = 0
    expected = [gust(fault, k * 1_000_000 * 1e-9, 12.0, state) for k in range(t.size)]
    np.testing.assert_allclose(u[:, column] - (12.0 if column == 0 else 0.0), expected,
                               rtol=0, atol=1e-12)
    assert np.std(u[:, column]) > 0.5


def test_dryden_turbulence_has_its_intensity_and_scale(tmp_path: Path) -> None:
    sigma, scale, airspeed = 1.0, 3.0, 12.0
    _, _, bag = recorded(tmp_path, 20000, [{"kind": "dryden", "intensity_mps": sigma,
                                            "scale_m": scale, "seed": 3}],
                         airspeed_mps=airspeed, case="A", theta_s_deg=0.0, freq_hz=0.0)
    _, u, _ = series(bag, TRUTH_AIRSPEED.name)
    g = u[1:, 0] - airspeed  # the first-order Gauss–Markov process of Dryden's filter
    a = math.exp(-airspeed * DT / scale)
    a_fit = float(np.dot(g[1:], g[:-1]) / np.dot(g[:-1], g[:-1]))
    assert a_fit == pytest.approx(a, abs=2e-3)  # the time constant L_u/U
    innovation = g[1:] - a * g[:-1]
    assert innovation.std() == pytest.approx(sigma * math.sqrt(1 - a * a), rel=0.03)


def test_sensor_faults_stick_clip_freeze_and_lose(tmp_path: Path) -> None:
    plan = [{"kind": "stuck", "channel": "pitch", "at_s": 0.1, "for_s": 0.1},
            {"kind": "saturated", "channel": "flap", "limit_rad": 1e-3, "at_s": 0.0},
            {"kind": "frozen_stamp", "at_s": 0.3, "for_s": 0.05},
            {"kind": "packet_loss", "probability": 0.3, "at_s": 0.4, "for_s": 1.0}]
    _, _, bag = recorded(tmp_path, 1500, plan)
    t, measured, rates = series(bag, "/joint_states")
    t_true, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    stuck = (t_true >= 0.1 - 1e-9) & (t_true < 0.2 - 1e-9)
    by_stamp = dict(zip(np.round(t, 6), range(t.size), strict=False))
    held = [by_stamp[round(x, 6)] for x in t_true[stuck]]
    assert np.all(measured[held, 1] == truth[np.argmax(stuck) - 1, 1])  # the reading at onset
    assert np.all(rates[held, 1] == 0.0) and np.ptp(truth[stuck, 1]) > 1e-3
    assert np.max(np.abs(measured[:, 0])) <= 1e-3 < np.max(np.abs(truth[:, 0]))
    frozen = t[(t > 0.299 - 1e-9) & (t < 0.35)]
    assert frozen.size == 51 and np.all(frozen == pytest.approx(0.299))
    lossy = (t_true >= 0.4 - 1e-9) & (t_true < 1.4 - 1e-9)
    got = np.count_nonzero((t >= 0.4 - 1e-9) & (t < 1.4 - 1e-9))
    assert 1 - got / np.count_nonzero(lossy) == pytest.approx(0.3, abs=0.04)


def test_servo_faults_change_the_servo_as_they_say() -> None:
    def response(command: float = 0.1, **fault: Any) -> tuple[Servo, list[float]]:
        servo = Servo(ServoSpec(), DT)
        servo.reset(0.0)
        servo.impair(**fault)
        servo.set_command(command)
        path = []
        for _ in range(400):
            servo.over_step()
            servo.step()
            path.append(servo.theta)
        return servo, path

    _, healthy = response()
    assert healthy[-1] == pytest.approx(0.1, abs=1e-6)
    _, stuck = response(stuck_at=0.02)
    assert set(stuck) == {0.02}
    slow, limited = response(rate_limit_radps=0.5)
    assert max(np.diff(limited)) <= 0.5 * DT + 1e-12 and slow.theta_dot <= 0.5
    _, banded = response(dead_band_rad=0.04)
    assert 0.1 - 0.02 <= banded[-1] < 0.1 - 1e-3  # it stops short, within half the band
    _, unmoved = response(0.015, dead_band_rad=0.04)
    assert set(unmoved) == {0.0}

    def rise(path: list[float]) -> int:
        return int(np.argmax(np.asarray(path) > 0.09))

    _, sluggish = response(bandwidth_hz=10.0)
    assert rise(sluggish) / rise(healthy) == pytest.approx(4.0, rel=0.15)


def test_a_stuck_servo_holds_the_pitch_whatever_is_commanded() -> None:
    rig, out, wall = session(rig__faults=json.dumps([{"kind": "servo_stuck", "at_s": 0.05,
                                                      "position_rad": 0.01}]))
    for k in range(200):
        rig.intake.pitch_command(0.05 * math.sin(k / 10))
        wall.advance(DT)
        rig.tick()
    theta = [s.pitch.position[0] for s in out.samples if s.stamp_ns > 60_000_000]
    assert theta and set(theta) == {0.01}


def test_a_freeplay_grows_while_it_lasts_and_a_reset_restores_it() -> None:
    rig, _, wall = session(case="A", rig__faults=json.dumps(
        [{"kind": "freeplay_growth", "rate_degps": 2.0, "at_s": 0.1, "for_s": 0.25}]))
    from blade_rig_sim.model.kernel import P_PHIA

    def kernel_width() -> float:  # what the kernel steps with [deg]
        return math.degrees(float(rig.stepper.p[P_PHIA]))

    width = []
    for _ in range(500):
        wall.advance(DT)
        rig.tick()
        width.append(kernel_width())
    assert width[50] == pytest.approx(1.0) and width[225] == pytest.approx(1.0 + 2.0 * 0.126)
    assert width[-1] == pytest.approx(1.5) and rig.disturb.phi_a_deg == pytest.approx(1.5)
    rig.reset()
    assert kernel_width() == pytest.approx(1.0)
    with pytest.raises(InputError, match="case with freeplay"):
        session(case="B", rig__faults='[{"kind": "freeplay_growth", "rate_degps": 1.0}]')


def test_faults_set_at_run_time_start_then_and_bad_ones_are_refused_in_a_line() -> None:
    rig, out, wall = session(airspeed_mps=12.0)
    for _ in range(100):
        wall.advance(DT)
        rig.tick()
    assert rig.set_parameters({"rig.faults": '[{"kind": "gust_step", "amplitude_mps": 1.5}]'}).ok
    wall.advance(DT)
    rig.tick()
    assert rig.stepper.input("airspeed_mps") == 13.5
    started = json.loads(out.events[-1])
    assert started["phase"] == "start" and started["t_s"] == pytest.approx(0.1)
    for bad, why in (("[{", "not JSON"), ('{"kind": "dropout"}', "JSON list"),
                     ('[{"kind": "meteor"}]', "kind must be one of"),
                     ('[{"kind": "gust_step"}]', "needs amplitude_mps"),
                     ('[{"kind": "stuck", "channel": "lag"}]',
                      "channel: got 'lag', expected one of"),
                     ('[{"kind": "dropout", "at_s": -1}]', "at_s: -1 s is outside [0, 1e+07]"),
                     ('[{"kind": []}]', "kind must be one of"),  # unhashable: a TypeError
                     ('[{"kind": "dropout", "at_s": 1e300}]', "at_s: 1e+300 s is outside"),
                     ('[{"kind": "dropout", "for_s": 1e300}]', "for_s: 1e+300 s is outside"),
                     ('[{"kind": "dropout", "at_s": %s}]' % ("9" * 400),
                      "at_s: got an integer of 1329 bits"),
                     ('[{"kind": "gust_step", "amplitude_mps": %s}]' % ("9" * 400),
                      "amplitude_mps: got an integer of 1329 bits"),
                     ('[{"kind": "dropout", "%s": 1}]' % ("x" * 10_000), "unknown field(s) 'xxx"),
                     ("[" + ",".join(['{"kind": "dropout"}'] * 20_000) + "]",
                      "characters long; at most 65536"),
                     ('[{"kind": "gust_1cos", "amplitude_mps": 1}]', "needs a positive for_s"),
                     ('[{"kind": "dropout", "speed": 1}]', "unknown field"),
                     ('[{"kind": "packet_loss", "probability": 2}]',
                      "probability: 2 is outside [0, 1]")):
        outcome = rig.set_parameters({"rig.faults": bad, "airspeed_mps": 14.0})
        assert not outcome.ok and why in outcome.message and "\n" not in outcome.message
        assert len(outcome.message) < 300, outcome.message[:300]  # nothing echoed whole
    assert rig.stepper.input("airspeed_mps") == 13.5  # all or nothing: U kept too
    assert rig.set_parameters({"rig.faults": ""}).ok
    wall.advance(DT)
    rig.tick()
    assert rig.stepper.input("airspeed_mps") == 12.0 and json.loads(out.events[-1])["phase"] \
        == "end"
    with pytest.raises(InputError, match="not JSON"):
        session(rig__faults="nope")


def test_a_preset_gives_its_values_and_a_set_value_overrides_it() -> None:
    realistic = SensorSpec.from_values({"rig.sensors.preset": "realistic"})
    assert realistic.pitch.counts_per_rev == PRESETS["realistic"][
        "rig.sensors.pitch.counts_per_rev"] and not realistic.perfect
    mine = SensorSpec.from_values({"rig.sensors.preset": "realistic",
                                   "rig.sensors.delay_ms": 3.0})
    assert mine.delay_ms == 3.0 and mine.flap == realistic.flap
    assert SensorSpec.from_values({}).perfect
    with pytest.raises(ConfigError, match=r"rig\.sensors\.preset"):
        session(rig__sensors__preset="ideal")


def test_the_analysis_reads_the_truth_and_can_read_the_measurement(tmp_path: Path) -> None:
    _, out, _ = recorded(tmp_path, 300, rig__sensors__pitch__noise_psd=1e-6)
    truth = load_recording(tmp_path / "run")
    measured = load_recording(tmp_path / "run", measured=True)
    np.testing.assert_array_equal(truth.phi, [s.joints.position[1] for s in out.samples])
    assert np.std(measured.phi - truth.phi) == pytest.approx(math.sqrt(1e-6 * 500), rel=0.15)


def test_the_fault_list_parses_what_the_docs_show() -> None:
    parsed = faults.parse('[{"kind": "dryden", "intensity_mps": 1.0, "scale_m": 2.0, '
                          '"at_s": 1.0, "for_s": 2.0}]', now_s=5.0)
    (fault,) = parsed
    assert (fault.at_s, fault.end_s, fault.get("seed", 0)) == (1.0, 3.0, 0)
    (now,) = faults.parse('[{"kind": "dropout"}]', now_s=5.0)
    assert now.at_s == 5.0 and math.isinf(now.for_s) and now.as_dict() == {
        "kind": "dropout", "at_s": 5.0}
    assert faults.text_of([{"kind": "dropout"}]) == '[{"kind": "dropout"}]'


def test_the_analysis_shows_when_each_fault_acted(tmp_path: Path) -> None:
    from blade_rig_sim.analysis.plots import fault_spans
    from blade_rig_sim.analysis.summary import summarize

    recorded(tmp_path, 400, [{"kind": "dropout", "at_s": 0.1, "for_s": 0.05},
                             {"kind": "gust_step", "at_s": 0.3, "amplitude_mps": 1.0}])
    rec = load_recording(tmp_path / "run")
    assert rec.faults == ((0.1, "start", "dropout"), (0.15, "end", "dropout"),
                          (0.3, "start", "gust_step"))
    assert fault_spans(rec) == [(0.1, 0.15, "dropout"), (0.3, 0.4, "gust_step")]
    assert summarize(rec, lyapunov=False).as_dict()["faults"][0] == {
        "t_s": 0.1, "phase": "start", "kind": "dropout"}


def test_a_fault_list_too_long_for_the_loop_is_refused_in_a_line() -> None:
    with pytest.raises(InputError, match=f"at most {faults.MAX_FAULTS}"):
        faults.parse(json.dumps([{"kind": "dropout"}] * (faults.MAX_FAULTS + 1)))
    assert len(faults.parse(json.dumps([{"kind": "dropout"}] * faults.MAX_FAULTS))) == 64


@pytest.mark.parametrize("faults_", [
    [{"kind": "gust_step", "amplitude_mps": -20.0, "at_s": 0.1, "for_s": 0.2}],
    [{"kind": "dryden", "intensity_mps": 5.0, "scale_m": 10.0}],
])
def test_a_gust_below_zero_airspeed_is_held_said_and_the_rig_keeps_running(
        faults_: list[dict[str, object]]) -> None:
    rig, out, wall = session(airspeed_mps=12.0, rig__faults=json.dumps(faults_))
    seen = []
    for _ in range(8000 if faults_[0]["kind"] == "dryden" else 400):  # dead within 8 s before
        wall.advance(DT)
        rig.tick()
        seen.append(rig.stepper.input("airspeed_mps"))
    assert rig.stepper.step_count == len(seen) and not rig.loop.finished
    assert min(seen) == pytest.approx(AIRSPEED_FLOOR_MPS)
    held = [json.loads(e) for e in out.events if "airspeed_held" in e]
    assert held and held[0]["phase"] == "start" and held[0]["seen_mps"] == AIRSPEED_FLOOR_MPS
    if faults_[0]["kind"] == "gust_step":
        assert [e["phase"] for e in held] == ["start", "end"] and seen[-1] == 12.0
        assert held[0]["wanted_mps"] == pytest.approx(-8.0)


def test_an_airspeed_command_keeps_an_active_gust_from_the_next_step() -> None:
    rig, _, wall = session(airspeed_mps=12.0, rig__publish_rate_hz=100.0,
                           rig__faults=json.dumps([{"kind": "gust_step", "amplitude_mps": 3.0,
                                                    "at_s": 0.0}]))
    wall.advance(DT)
    rig.tick()
    assert rig.stepper.input("airspeed_mps") == 15.0
    rig.intake.airspeed(10.0)  # inside a publish period: the steps left see 13, not 10
    assert rig.stepper.input("airspeed_mps") == 13.0
    rig.intake.airspeed(3.0)  # legal; with a −5 m/s gust it is held, not a dead rig
    assert rig.set_parameters({"rig.faults": json.dumps(
        [{"kind": "gust_step", "amplitude_mps": -5.0}])}).ok
    for _ in range(20):
        wall.advance(DT)
        rig.tick()
    assert rig.stepper.input("airspeed_mps") == AIRSPEED_FLOOR_MPS and rig.stepper.step_count > 20
    assert rig.set_parameters({"airspeed_mps": 9.0}).ok  # a parameter: the same owner
    assert rig.stepper.input("airspeed_mps") == 4.0


def test_sixty_four_growing_freeplays_add_up_in_one_write_a_step() -> None:
    from blade_rig_sim.model.kernel import P_PHIA

    grow = [{"kind": "freeplay_growth", "rate_degps": 0.01, "at_s": 0.0, "for_s": 0.5}] * 64
    rig, _, wall = session(case="A", rig__faults=json.dumps(grow))
    for _ in range(1000):
        wall.advance(DT)
        rig.tick()
    assert rig.disturb.phi_a_deg == pytest.approx(1.0 + 64 * 0.01 * 0.5)
    assert math.degrees(float(rig.stepper.p[P_PHIA])) == pytest.approx(rig.disturb.phi_a_deg)


def test_every_kind_carries_the_effect_of_what_it_acts_on() -> None:
    from blade_rig_sim.rig.faults import KINDS

    for kind in KINDS.values():
        effects = {"sensor": kind.measure, "transport": kind.transport, "servo": kind.servo,
                   "gust": kind.gust, "model": kind.grows or None}
        effect = "gust" if kind.target in ("airspeed", "vertical") else kind.target
        assert effects.pop(effect) is not None, kind.name
        assert not any(effects.values()), kind.name  # one target, one effect


def test_a_bias_step_offsets_one_measured_angle_from_its_start() -> None:
    """The kind added as one entry of rig/faults.py's table, and this test."""
    rig, out, wall = session(rig__faults=json.dumps(
        [{"kind": "bias_step", "channel": "flap", "bias_rad": 0.01, "at_s": 0.1}]))
    for _ in range(200):
        wall.advance(DT)
        rig.tick()
    samples = [s for s in out.samples if s.stamp_ns in (50_000_000, 150_000_000)]
    truth = {s.stamp_ns: s.joints for s in samples}
    measured = {}
    for s in samples:
        data = dict(s.messages)[JOINT_STATES.name]
        measured[s.stamp_ns] = cdr.decode_joint_states([data], ("flap", "pitch"))
    before, after = measured[50_000_000], measured[150_000_000]
    assert before["position"][0, 0] == truth[50_000_000].position[0]
    assert after["position"][0, 0] == truth[150_000_000].position[0] + 0.01
    assert after["position"][0, 1] == truth[150_000_000].position[1]  # the other channel
    assert after["velocity"][0, 0] == truth[150_000_000].velocity[0]  # its rate as it was


def test_a_delay_that_is_not_whole_publish_periods_is_refused_in_one_line() -> None:
    with pytest.raises(InputError, match=r"5 ms is 2\.5 publish periods of 2 ms; .*: 4 or 6 ms"):
        SensorChain(SensorSpec(delay_ms=5.0), 0.002)
    assert SensorChain(SensorSpec(delay_ms=6.0), 0.002).delay_periods == 3
    assert SensorChain(SensorSpec(delay_ms=5.0), 0.001).delay_periods == 5
    rig, _out, _wall = session(rig__sensors__delay_ms=5.0)
    outcome = rig.set_parameters({"rig.publish_rate_hz": 500.0})  # the rig keeps its 1 kHz
    assert not outcome.ok and "2.5 publish periods" in outcome.message
    rig.close()


def test_the_realistic_flap_noise_is_what_its_description_computes() -> None:
    (entry,) = [p for p in REALISTIC if p.key == "rig.sensors.flap.noise_psd"]
    assert entry.value == pytest.approx(math.radians(0.01) ** 2 / 500.0, rel=0.02)
    assert "(1.75e-4 rad)² / 500 Hz" in entry.source


def test_burst_loss_has_the_gilbert_elliott_chains_bursts(tmp_path: Path) -> None:
    p_gb, p_bg = 0.01, 0.2
    _, _, bag = recorded(tmp_path, 60000, [{"kind": "burst_loss", "p_good_bad": p_gb,
                                            "p_bad_good": p_bg}], case="A")
    t, _, _ = series(bag, "/joint_states")
    t_true, _, _ = series(bag, TRUTH_JOINT_STATES.name)
    lost = ~np.isin(np.round(t_true, 6), np.round(t, 6))
    edges = np.diff(np.concatenate(([0], lost.astype(int), [0])))
    bursts = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
    assert t_true.size == 60001
    # bursts begin at the rate π_good · p_gb: ≈ 60000 p_gb p_bg/(p_gb + p_bg) ≈ 570 of them
    assert bursts.size == pytest.approx(60000 * p_gb * p_bg / (p_gb + p_bg), rel=0.15)
    assert lost.mean() == pytest.approx(p_gb / (p_gb + p_bg), rel=0.15)  # the time in bad
    assert bursts.mean() == pytest.approx(1 / p_bg, rel=0.1)  # geometric 1/p_bad_good, ±3 SE
    # geometric: P(length ≥ k + 1 | length ≥ k) = 1 − p_bg for every k
    survive = [np.count_nonzero(bursts >= k + 1) / np.count_nonzero(bursts >= k)
               for k in (1, 2, 3)]
    np.testing.assert_allclose(survive, 1 - p_bg, atol=0.05)


def test_scale_coupling_and_backlash_read_as_their_definitions(tmp_path: Path) -> None:
    plan = [{"kind": "scale_factor", "channel": "flap", "error": 0.02},
            {"kind": "cross_coupling", "channel": "pitch", "coefficient": 0.1},
            {"kind": "backlash", "channel": "pitch", "width_rad": 0.004}]
    _, _, bag = recorded(tmp_path, 1000, plan, case="A", airspeed_mps=12.0)
    _, measured, _ = series(bag, "/joint_states")
    _, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    np.testing.assert_allclose(measured[:, 0], 1.02 * truth[:, 0], rtol=1e-12, atol=0)
    coupled = truth[:, 1] + 0.1 * measured[:, 0]  # the flap as read, scale error and all
    gap = measured[:, 1] - coupled  # the play: within ±w/2 of its input, at both ends in turn
    assert np.all(np.abs(gap) <= 0.002 + 1e-15)
    assert gap.max() == pytest.approx(0.002) and gap.min() == pytest.approx(-0.002)
    moving = np.abs(np.diff(measured[:, 1])) > 0
    assert 0.1 < moving.mean() < 0.99  # it sticks where the pitch turns, and follows between


def test_a_bias_random_walk_has_its_intensity(tmp_path: Path) -> None:
    sigma = 1e-3
    _, _, bag = recorded(tmp_path, 20000, [{"kind": "bias_walk", "channel": "flap",
                                            "sigma_radps": sigma}], case="A")
    _, measured, _ = series(bag, "/joint_states")
    _, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    bias = measured[:, 0] - truth[:, 0]
    assert bias[0] == 0.0  # it starts at nothing
    steps = np.diff(bias)
    assert steps.std() == pytest.approx(sigma * math.sqrt(DT), rel=0.03)  # σ √Δt a reading
    assert abs(np.corrcoef(steps[1:], steps[:-1])[0, 1]) < 0.03  # independent increments


def test_a_growing_freeplay_is_recorded_as_it_grows(tmp_path: Path) -> None:
    grow = [{"kind": "freeplay_growth", "rate_degps": 2.0, "at_s": 0.1, "for_s": 0.25}]
    _, _, bag = recorded(tmp_path, 500, grow, case="A")
    t, u, _ = series(bag, TRUTH_AIRSPEED.name)
    phi_a = np.degrees(u[:, 2])
    expected = 1.0 + 2.0 * np.clip(t - 0.1, 0.0, 0.25)  # 1° growing at 2°/s for 0.25 s
    np.testing.assert_allclose(phi_a, expected, atol=2.0 * DT + 1e-9)  # within one step
    assert phi_a[-1] == pytest.approx(1.5)


def test_a_nonlinearity_and_missed_counts_read_as_their_definitions(tmp_path: Path) -> None:
    count = 2 * math.pi / 16384
    plan = [{"kind": "nonlinearity", "channel": "flap", "cubic_per_rad2": 5.0},
            {"kind": "missed_counts", "channel": "pitch", "probability": 0.05,
             "count_rad": count}]
    _, _, bag = recorded(tmp_path, 2000, plan, case="A", airspeed_mps=12.0)
    _, measured, _ = series(bag, "/joint_states")
    _, truth, rates = series(bag, TRUTH_JOINT_STATES.name)
    np.testing.assert_allclose(measured[:, 0], truth[:, 0] + 5.0 * truth[:, 0] ** 3,
                               rtol=0, atol=1e-15)
    offset = measured[:, 1] - truth[:, 1]  # whole counts, each against the motion
    np.testing.assert_allclose(offset / count, np.round(offset / count), atol=1e-6)
    steps = np.round(np.diff(offset) / count)
    assert set(np.unique(steps)) <= {-1.0, 0.0, 1.0}
    missed = steps != 0
    assert np.all(steps[missed] == -np.sign(rates[1:, 1][missed]))
    assert missed.mean() == pytest.approx(0.05, abs=0.015)


def test_flicker_noise_falls_as_one_over_f() -> None:
    level = 1e-8
    fault = faults.parse(json.dumps([{"kind": "flicker_noise", "channel": "pitch",
                                      "level_rad2_per_hz": level}]))[0]
    effect, bank, rng = faults.KINDS["flicker_noise"].measure, {}, np.random.default_rng(1)
    assert effect is not None
    n = 300_000  # 300 s at 1 kHz: 3 decades below its 1 Hz level
    noise = np.empty(n)
    for k in range(n):
        reading = faults.Reading(k * 1_000_000, [0.0, 0.0], [0.0, 0.0])
        effect(fault, bank, reading, rng)
        noise[k] = reading.angles[1]
    f, psd = welch(noise, fs=1 / DT, nperseg=2**16)
    for at in (0.1, 1.0, 10.0):  # S(f) = level / f, within 10 %, over two decades
        band = (f > at / 1.2) & (f < at * 1.2)
        assert psd[band].mean() == pytest.approx(level / at, rel=0.1)


def test_the_bag_records_flicker_noise_on_its_channel(tmp_path: Path) -> None:
    spec = {"kind": "flicker_noise", "channel": "flap", "level_rad2_per_hz": 1e-8}
    _, _, bag = recorded(tmp_path, 500, [spec], case="A")
    _, measured, _ = series(bag, "/joint_states")
    _, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    noise = measured[:, 0] - truth[:, 0]
    assert np.all(measured[:, 1] == truth[:, 1]) and noise.std() > 1e-5



def test_two_equal_entries_of_a_list_are_two_faults_each_with_its_own_state(
        tmp_path: Path) -> None:
    spec = {"kind": "flicker_noise", "channel": "flap", "level_rad2_per_hz": 1e-8}
    psd = []
    for n in (1, 2):
        _, _, bag = recorded(tmp_path / str(n), 8192, [spec] * n, case="A")
        _, measured, _ = series(bag, "/joint_states")
        _, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
        f, p = welch(measured[:, 0] - truth[:, 0], fs=1 / DT, nperseg=512)
        psd.append(p[(f > 2.0) & (f < 200.0)].mean())
    assert psd[1] / psd[0] == pytest.approx(2.0, rel=0.15)  # independent: twice, not 4 times


def test_a_growing_freeplay_rebuilds_the_scenes_fixed_parts_only_for_a_scene(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from blade_rig_sim.rig import pictures

    built: list[Any] = []
    scene = pictures.MarkerScene
    monkeypatch.setattr(pictures, "MarkerScene", lambda g: built.append(g) or scene(g))
    grow = [{"kind": "freeplay_growth", "rate_degps": 0.1, "at_s": 0.0}]
    rig, out, wall = session(case="A", rig__faults=json.dumps(grow), rig__scene_rate_hz=30.0)
    for _ in range(1000):
        wall.advance(DT)
        rig.tick()
    scenes = sum(1 for s in out.samples for topic, _ in s.messages if topic == SCENE.name)
    assert 25 <= scenes <= 35 and len(built) <= scenes + 1  # not one a step (1.4 ms each)
    assert built[-1].phi_a_rad == pytest.approx(math.radians(rig.disturb.phi_a_deg), rel=0.01)


def binomial_ok(count: float, n: int, p: float) -> bool:
    """``count`` of ``n`` draws of chance ``p`` within 4.5 standard deviations."""
    return abs(count - n * p) <= 4.5 * math.sqrt(n * p * (1 - p))


def joint_messages(bag: BagContents) -> list[Any]:
    return [m for m in bag.messages if m.topic == "/joint_states"]


def test_duplication_sends_a_message_twice_back_to_back(tmp_path: Path) -> None:
    n, p = 20000, 0.2
    _, _, bag = recorded(tmp_path, n, [{"kind": "duplicate", "probability": p}], case="A")
    sent = joint_messages(bag)
    t, _, _ = series(bag, "/joint_states")
    twice = np.flatnonzero(np.diff(t) == 0)
    assert all(sent[i].data == sent[i + 1].data for i in twice)  # the same message again
    assert np.unique(np.round(t, 9)).size == n + 1 and binomial_ok(len(sent) - (n + 1), n + 1, p)


def test_reordering_holds_a_message_behind_the_next(tmp_path: Path) -> None:
    n, p = 20000, 0.1
    _, _, bag = recorded(tmp_path, n, [{"kind": "reorder", "probability": p}], case="A")
    steps = np.round(series(bag, "/joint_states")[0] / DT).astype(int)
    assert np.unique(steps).size >= n  # every message arrives (the last may be on its way)
    drops = np.flatnonzero(np.diff(steps) < 0)
    assert set(np.diff(steps)[drops]) <= {-1, -2, -3}  # behind the next one, no further
    # a run of held messages is overtaken once: runs start at the chance p (1 − p)
    assert binomial_ok(drops.size, n, p * (1 - p))


def test_delay_jitter_delays_uniformly_and_reorders(tmp_path: Path) -> None:
    n, top = 20000, 3
    _, _, bag = recorded(tmp_path, n, [{"kind": "delay_jitter", "max_periods": top}], case="A")
    sent = joint_messages(bag)
    logged = (np.array([m.log_time_ns for m in sent]) - sent[0].log_time_ns) / 1e6
    stamps = np.round(series(bag, "/joint_states")[0] / DT)
    delay = np.round(logged - stamps + (sent[0].log_time_ns - bag.messages[0].log_time_ns) / 1e6)
    counts = np.bincount(delay.astype(int), minlength=top + 1)
    assert counts.size == top + 1  # never more than max_periods
    assert all(binomial_ok(c, len(sent), 1 / (top + 1)) for c in counts)
    assert np.count_nonzero(np.diff(stamps) < 0) > n / 10  # unequal delays reorder


def test_clock_jitter_reads_the_angle_off_its_instant_by_rate_times_epsilon(
        tmp_path: Path) -> None:
    sigma_us = 200.0
    _, _, bag = recorded(tmp_path, 8000, [{"kind": "clock_jitter", "sigma_us": sigma_us}])
    _, measured, _ = series(bag, "/joint_states")
    _, truth, truth_rate = series(bag, TRUTH_JOINT_STATES.name)
    moving = np.abs(truth_rate[:, 1]) > 0.5  # φ' well away from 0
    eps = (measured[moving, 1] - truth[moving, 1]) / truth_rate[moving, 1]
    assert eps.std() == pytest.approx(sigma_us * 1e-6, rel=0.05)
    assert abs(eps.mean()) < 4 * sigma_us * 1e-6 / math.sqrt(eps.size)
    assert np.allclose(measured[:, 0] - truth[:, 0],
                       (measured[:, 1] - truth[:, 1]) * truth_rate[:, 0] / np.where(
                           truth_rate[:, 1] == 0, np.inf, truth_rate[:, 1]), atol=1e-9)


def test_each_channel_samples_on_its_own_clock_with_its_own_delay(tmp_path: Path) -> None:
    _, _, bag = recorded(tmp_path, 400, rig__sensors__flap__sample_rate_hz=250.0,
                         rig__sensors__flap__delay_ms=2.0)
    t, measured, _ = series(bag, "/joint_states")
    t_true, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    steps = np.round(t / DT).astype(int)
    assert np.array_equal(t, t_true) and np.array_equal(measured[:, 1], truth[:, 1])  # φ: ideal
    sampled = np.maximum((steps - 2) // 4 * 4, 0)  # the last 4 ms sample at least 2 ms back
    np.testing.assert_array_equal(measured[2:, 0], truth[sampled[2:], 0])


def test_a_sample_instant_stamp_shows_a_measurements_age(tmp_path: Path) -> None:
    _, _, bag = recorded(tmp_path, 300, rig__sensors__delay_ms=3.0, rig__sensors__stamp="sample")
    t, measured, _ = series(bag, "/joint_states")
    t_true, truth, _ = series(bag, TRUTH_JOINT_STATES.name)
    truth_at = dict(zip(np.round(t_true / DT).astype(int), truth[:, 1], strict=True))
    stamps = np.round(t / DT).astype(int)
    assert stamps[-1] == round(t_true[-1] / DT) - 3  # published 3 ms after it was sampled
    assert all(measured[k, 1] == truth_at[s] for k, s in enumerate(stamps))
    with pytest.raises(InputError, match=r"stamp = sample needs one clock for both channels"):
        SensorChain(SensorSpec(stamp="sample", pitch=ChannelSpec(delay_ms=2.0)), DT)
    with pytest.raises(InputError, match=r"rig\.sensors\.pitch\.delay_ms = 2\.5 ms is 2\.5"):
        SensorChain(SensorSpec(pitch=ChannelSpec(delay_ms=2.5)), DT)
