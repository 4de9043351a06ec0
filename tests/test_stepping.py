"""The one stepping protocol: both steppers implement it, and its verbs do what they say."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.batch import STEPPERS, BatchStepper
from blade_rig_sim.stepping.protocol import SteppedSystem
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.stepping.stepper import Stepper

CFG = preset("C")


MAKERS: dict[str, Callable[[SimConfig], SteppedSystem]] = {
    "Stepper": Stepper, "BatchStepper": lambda config: BatchStepper(config, 1)}


def test_every_stepper_is_tested_through_the_protocol() -> None:
    assert set(MAKERS) == {cls.__name__ for cls in STEPPERS}


@pytest.mark.parametrize("cls", MAKERS.values(), ids=MAKERS.keys())
def test_every_verb_of_the_protocol_does_the_same_on_both_steppers(
        cls: Callable[[SimConfig], SteppedSystem]) -> None:
    """Their signatures are mypy's (stepper.STEPPERS); here the verbs act alike: one row of a
    batch steps as the single stepper does, through the protocol alone."""
    system = cls(CFG)
    ref = simulate(CFG, 0.05)
    assert system.step_count == 0 and system.time == 0.0
    system.step()
    system.advance(49)
    assert system.step_count == 50 and system.time == pytest.approx(0.05)
    np.testing.assert_array_equal(np.reshape(system.current_state(), -1), ref.states[-1])
    system.set_state(np.reshape(ref.states[10], np.shape(system.current_state())))
    np.testing.assert_array_equal(np.reshape(system.current_state(), -1), ref.states[10])
    system.reinit()
    assert system.step_count == 0
    np.testing.assert_array_equal(np.reshape(system.current_state(), -1), ref.states[0])
    system.set_inputs(airspeed_mps=13.0)
    system.set_parameter("theta0_deg", 2.0)
    system.advance(50)
    other = simulate(preset("C", airspeed_mps=13.0, theta0_deg=2.0), 0.05)
    np.testing.assert_array_equal(np.reshape(system.current_state(), -1), other.states[-1])


def test_batch_samples_are_the_states_and_derivatives_at_step_starts() -> None:
    ref = simulate(CFG, 0.3)
    batch = BatchStepper(CFG, 2)
    buf = batch.sample_buffer(("phi", "phi_dot"), 300)
    batch.advance(300, record=buf)
    cols = [ref.state_labels.index(x) for x in ("phi", "phi_dot")]
    for m in range(2):
        np.testing.assert_array_equal(buf.x[m], ref.states[:300, cols])
        np.testing.assert_array_equal(buf.dx[m], ref.derivs[:300, cols])
    assert buf.step0 == 0 and list(buf.count) == [300, 300]
    np.testing.assert_array_equal(batch.current_state()[0], ref.states[-1])
    with pytest.raises(InputError, match="exceed"):
        batch.advance(301, record=buf)


def test_a_diverging_row_keeps_only_the_samples_of_its_completed_steps() -> None:
    batch = BatchStepper(preset("A", theta_s_deg=0.0, freq_hz=0.0), 2)
    batch.set_inputs(airspeed_mps=[14.0, 30.0])
    buf = batch.sample_buffer(("phi",), 3000)
    batch.advance(3000, record=buf)
    died = int(batch.div_step[1])
    assert buf.count[0] == 3000 and buf.count[1] == died - 1


def test_set_parameter_repacks_and_equals_a_fresh_stepper() -> None:
    a, b = Stepper(CFG), Stepper(CFG.with_values(onera__sigma_m=-0.3, airspeed_mps=14.0))
    a.set_parameter("onera.sigma_m", -0.3)
    a.set_parameter("airspeed_mps", 14.0)
    assert a.input("airspeed_mps") == 14.0
    a.advance(200)
    b.advance(200)
    np.testing.assert_array_equal(a.current_state(), b.current_state())
    with pytest.raises(InputError, match="build a new stepper"):
        a.set_parameter("n_strips", 8)
    with pytest.raises(ConfigError, match="airspeed_mps"):
        a.set_parameter("airspeed_mps", -1.0)


def test_a_forked_batch_continues_identically_and_independently() -> None:
    batch = BatchStepper(CFG, 3)
    batch.set_inputs(airspeed_mps=[10.0, 12.0, 40.0])
    batch.advance(300)  # the U = 40 row diverges
    assert list(batch.alive) == [True, True, False]
    twin = batch.fork(batch.current_state())
    assert twin.step_count == 300 and list(twin.alive) == [True, True, False]
    batch.advance(100)
    twin.advance(100)
    np.testing.assert_array_equal(batch.current_state(), twin.current_state())
    moved = twin.current_state().copy()
    moved[:, 3] += 1e-3
    twin.set_state(moved)
    assert not np.array_equal(batch.current_state()[:2], twin.current_state()[:2])


def test_state_views_are_read_only_and_moves_are_checked() -> None:
    s = Stepper(CFG)
    with pytest.raises(ValueError, match="read-only"):
        s.current_state()[0] = 1.0
    with pytest.raises(InputError, match="finite"):
        s.set_state(np.full(s.current_state().shape, np.nan))
    with pytest.raises(InputError, match="theta0_rad"):
        s.set_inputs(theta0_rad=1.0)  # 57°, beyond θ0's ±30°
    with pytest.raises(InputError, match="unknown input"):
        s.set_inputs(pitch=0.0)
    batch = BatchStepper(CFG, 3)
    with pytest.raises(InputError, match="airspeed_mps"):
        batch.set_inputs(airspeed_mps=[10.0, 0.0, 12.0])
