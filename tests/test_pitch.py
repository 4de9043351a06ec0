"""The pitch source on its own: which law acts on a stepper, the swashplate's or a command's."""

from __future__ import annotations

import math

from blade_rig_sim.model.presets import preset
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.stepping.stepper import Stepper

LAW = (math.radians(2.0), math.radians(1.5), 2 * math.pi * 10.0)


def source() -> PitchSource:
    cfg = preset("A", airspeed_mps=8.0, theta0_deg=2.0, theta_s_deg=1.5, freq_hz=10.0)
    stepper = Stepper(cfg)
    servo = Servo(ServoSpec(bandwidth_hz=20.0, damping=0.7, rate_limit_radps=10.0,
                            position_limit_rad=0.3), stepper.dt)
    inputs = KernelInputs(stepper, airspeed_mps=8.0, law=LAW, on_held=lambda *_: None)
    return PitchSource(inputs, servo)


def test_a_command_replaces_the_law_and_the_servo_starts_where_the_law_was() -> None:
    pitch = source()
    pitch.stepper.advance(25)  # a quarter period in: the law's pitch is θ0 + θs
    out = pitch.stepper.outputs()
    law_pitch = float(out[pitch.stepper.output_index["theta_con"]])
    pitch.take(0.0)
    assert pitch.external and pitch.last_command_step == 25
    assert [pitch.stepper.input(k) for k in ("theta0_rad", "theta_s_rad")] == [0.0, 0.0]
    assert pitch.servo.over_step()[0] == law_pitch  # no jump at the hand-over
    pitch.stepper.advance(10)
    assert math.isclose(pitch.age_s(), 0.01)


def test_a_new_law_waits_for_the_command_to_end_and_fall_back_says_if_one_acted() -> None:
    pitch = source()
    pitch.take(0.01)
    pitch.set_law((0.05, 0.0, 0.0))
    assert pitch.stepper.input("theta0_rad") == 0.0  # the command still acts
    assert pitch.fall_back() is True
    assert pitch.stepper.input("theta0_rad") == 0.05 and not pitch.external
    assert pitch.fall_back() is False
