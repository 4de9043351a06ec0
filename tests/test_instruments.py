"""The pitot and the servo's position sensor, each against its definition, from recorded bags.

As the angles' sensors are (tests/test_sensors_faults.py): a session with a fake wall clock
records into ``tmp_path``, and ``/blade_rig/instruments`` is read back beside the truth.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import welch

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import BagContents
from blade_rig_sim.protocol import (
    AIRSPEED_JOINTS,
    INSTRUMENT_JOINTS,
    INSTRUMENTS,
    PITCH_APPLIED,
    PITCH_JOINTS,
    TRUTH_AIRSPEED,
)
from blade_rig_sim.rig.sensors import PRESETS, REALISTIC, SensorSpec
from tests.test_sensors_faults import DT, recorded

MOVING = {"theta_s_deg": 3.0, "freq_hz": 5.0}  # a swashplate law that moves the servo


def positions(bag: BagContents, topic: str, joints: tuple[str, ...]) -> tuple[np.ndarray, ...]:
    """A JointState topic's stamps [s] and positions (a column a joint)."""
    cols = cdr.decode_joint_states([m.data for m in bag.messages if m.topic == topic], joints)
    return cols["t"], cols["position"]


def read(bag: BagContents) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, the airspeed and θ_con the instruments read, and the true U and θ_con."""
    t, got = positions(bag, INSTRUMENTS.name, INSTRUMENT_JOINTS)
    t_u, wind = positions(bag, TRUTH_AIRSPEED.name, AIRSPEED_JOINTS)
    t_p, pitch = positions(bag, PITCH_APPLIED.name, PITCH_JOINTS)
    assert np.array_equal(t, t_u) and np.array_equal(t, t_p)
    return t, got, wind[:, 0], pitch[:, 0]


def test_the_pitot_lags_the_dynamic_pressure_to_first_order(tmp_path: Path) -> None:
    tau = 0.05
    step = [{"kind": "gust_step", "at_s": 0.1, "amplitude_mps": 3.0}]
    _, _, bag = recorded(tmp_path, 400, step, airspeed_mps=10.0,
                         rig__sensors__airspeed__lag_s=tau)
    t, got, u, _ = read(bag)
    t0 = t[np.argmax(u > 10.0)]  # the first publish that sees the step
    after = t >= t0 - 1e-12
    # τ q' = q − q_m for q = U² (½ρ cancels), sampled at each publish: one period of lag
    q = np.where(after, 13.0**2 + (10.0**2 - 13.0**2) * np.exp(-(t - t0 + DT) / tau), 10.0**2)
    np.testing.assert_allclose(got[:, 0], np.sqrt(q), rtol=0, atol=1e-9)
    crossing = t[np.argmax(got[:, 0] ** 2 > 10.0**2 + (1 - math.exp(-1)) * (13.0**2 - 10.0**2))]
    assert crossing - t0 == pytest.approx(tau - DT, abs=1.5 * DT)  # q reaches 63 % at τ


def test_the_pitots_noise_and_bias_are_what_they_are_given(tmp_path: Path) -> None:
    psd, bias = 1e-4, 0.3
    _, _, bag = recorded(tmp_path, 16384, airspeed_mps=10.0,
                         rig__sensors__airspeed__noise_psd=psd,
                         rig__sensors__airspeed__bias_mps=bias)
    _, got, u, _ = read(bag)
    error = got[:, 0] - u
    assert error.mean() == pytest.approx(bias, abs=4 * math.sqrt(psd / (2 * DT) / error.size))
    _, p = welch(error - bias, fs=1 / DT, nperseg=512)
    assert p[1:-1].mean() == pytest.approx(psd, rel=0.05)  # one-sided and flat


def test_the_servo_position_sensor_reads_on_its_count_grid_with_its_bias(
        tmp_path: Path) -> None:
    counts, bias = 4096, 0.01
    quantum = 2 * math.pi / counts
    _, _, bag = recorded(tmp_path, 400, rig__sensors__servo__counts_per_rev=counts,
                         rig__sensors__servo__bias_rad=bias, **MOVING)
    _, got, _, theta = read(bag)
    assert np.allclose(got[:, 1] / quantum, np.round(got[:, 1] / quantum), rtol=0, atol=1e-9)
    assert np.max(np.abs(got[:, 1] - (theta + bias))) <= quantum / 2 + 1e-12
    assert np.unique(np.round(got[:, 1] / quantum)).size > 20  # the motion spans many counts


def test_the_servo_position_sensors_noise_has_its_psd(tmp_path: Path) -> None:
    psd = 1e-8
    _, _, bag = recorded(tmp_path, 16384, rig__sensors__servo__noise_psd=psd, **MOVING)
    _, got, _, theta = read(bag)
    _, p = welch(got[:, 1] - theta, fs=1 / DT, nperseg=512)
    assert p[1:-1].mean() == pytest.approx(psd, rel=0.05)


def test_instruments_read_the_truth_unless_set(tmp_path: Path) -> None:
    later = [{"kind": "dropout", "at_s": 1.0}]  # a rig with faults publishes its instruments
    _, _, bag = recorded(tmp_path / "faults", 200, later, **MOVING)
    _, got, u, theta = read(bag)
    assert np.array_equal(got[:, 0], u) and np.array_equal(got[:, 1], theta)
    _, _, ideal = recorded(tmp_path / "ideal", 50)
    assert INSTRUMENTS.name not in ideal.topics  # nothing set: the rig publishes as before


def test_the_realistic_preset_has_a_pitot_and_a_servo_readout() -> None:
    spec = SensorSpec.from_values({"rig.sensors.preset": "realistic"}).instruments
    assert spec.airspeed.lag_s == PRESETS["realistic"]["rig.sensors.airspeed.lag_s"] > 0
    (noise,) = [p for p in REALISTIC if p.key == "rig.sensors.airspeed.noise_psd"]
    assert noise.value == pytest.approx(0.1**2 / 500.0) and "(0.1 m/s)² / 500 Hz" in noise.source
    (counts,) = [p for p in REALISTIC if p.key == "rig.sensors.servo.counts_per_rev"]
    assert 360.0 / int(counts.value) == pytest.approx(40.0 / 4096)  # 12 bits over ±20°
