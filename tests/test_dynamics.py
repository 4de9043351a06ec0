"""The right-hand side and the steppers: frequencies, equilibria, ONERA limits, RK4 order,
batched = single, inputs between steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_rig_sim.model import codegen
from blade_rig_sim.model.airfoil import static_curves
from blade_rig_sim.model.flutter import natural_frequencies_hz
from blade_rig_sim.model.freeplay import static_equilibria
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.batch import BatchStepper
from blade_rig_sim.stepping.packing import operating_inputs, packed_parameters
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.stepping.stepper import Stepper

STEADY = {"theta_s_deg": 0.0, "freq_hz": 0.0, "theta0_deg": 0.0}


def spectrum_peaks(x: np.ndarray, dt: float, count: int) -> list[float]:
    """Frequencies [Hz] of the ``count`` largest local maxima of |FFT(x)| (Hann window)."""
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    freqs = np.fft.rfftfreq(x.size, dt)
    peaks = [i for i in range(1, spec.size - 1) if spec[i - 1] < spec[i] >= spec[i + 1]]
    best = sorted(peaks, key=lambda i: spec[i], reverse=True)[:count]
    return sorted(float(freqs[i]) for i in best)


def test_free_vibration_in_vacuum_is_15_and_30_hz() -> None:
    cfg = preset("B", airspeed_mps=1.0, structure__lock_number=0.0, structure__I_y=0.0,
                 initial__beta_rad=0.01, initial__phi_rad=0.01, initial__phi_dot_radps=0.0,
                 **STEADY)
    np.testing.assert_allclose(natural_frequencies_hz(cfg.model, 1e-6), [15.0, 30.0], rtol=1e-9)
    traj = simulate(cfg, 10.0)
    assert spectrum_peaks(traj.beta, cfg.dt_s, 1) == pytest.approx([15.0], abs=0.1)
    assert spectrum_peaks(traj.phi, cfg.dt_s, 1) == pytest.approx([30.0], abs=0.1)


def test_coupled_frequencies_at_low_airspeed_match_eigenvalues() -> None:
    cfg = preset("A", airspeed_mps=0.5, freeplay__phi_a_deg=0.0, initial__beta_rad=0.01,
                 initial__phi_rad=0.01, initial__phi_dot_radps=0.0, **STEADY)
    expected = natural_frequencies_hz(cfg.model, 0.5)
    assert expected[0] == pytest.approx(14.6, abs=0.05)  # inertial coupling Ī_y and added mass
    traj = simulate(cfg, 20.0)
    assert spectrum_peaks(traj.phi, cfg.dt_s, 2) == pytest.approx(list(expected), abs=0.1)


@pytest.mark.parametrize(("theta0_deg", "airspeed"), [(0.0, 10.0), (3.0, 10.0), (0.0, 9.0)])
def test_static_equilibria_are_reached_by_integration(theta0_deg: float, airspeed: float) -> None:
    cfg = preset("A", airspeed_mps=airspeed, theta0_deg=theta0_deg, theta_s_deg=0.0,
                 freq_hz=0.0, initial__phi_rad=0.03, initial__phi_dot_radps=0.0)
    traj = simulate(cfg, 20.0)
    equilibria = static_equilibria(cfg.model, airspeed, math.radians(theta0_deg))
    final = traj.phi[-1]
    assert np.std(traj.phi[-2000:]) < 1e-6
    assert min(abs(final - e) for e in equilibria) < 1e-3 * abs(final)
    if (theta0_deg, airspeed) == (0.0, 10.0):
        assert final / cfg.model.freeplay.phi_a_rad == pytest.approx(1.0372, abs=2e-4)


def held_alpha_aero(alpha_deg: float, airspeed: float) -> tuple[SimConfig, np.ndarray, np.ndarray]:
    """Case B with the structure held at β = φ = 0 and θ0 = α: the aero states' derivative."""
    # in vacuum (γ = 0) the held structure feels no load, so β'' = φ'' = 0 exactly
    cfg = preset("B", airspeed_mps=airspeed, theta0_deg=alpha_deg, theta_s_deg=0.0, freq_hz=0.0,
                 structure__lock_number=0.0)
    return cfg, packed_parameters(cfg), operating_inputs(cfg)


def aero_derivative(q: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    dq = np.empty_like(q)
    codegen.compiled_for(p).eval_rhs(0.0, 0.0, q, p, u, dq, dq[:0], False)
    assert np.all(dq[[0, 2]] == 0.0)
    return dq


@pytest.mark.parametrize("alpha_deg", [5.0, 12.0, 14.0, 18.0, 28.0, -20.0])
def test_onera_at_held_alpha_converges_to_the_static_curves(alpha_deg: float) -> None:
    cfg, p, u = held_alpha_aero(alpha_deg, 15.0)
    q = np.zeros(cfg.model.n_states)
    h = 1e-3
    for _ in range(3000):  # 3 s ≫ the slowest aero time constant (t_τ/λ ≈ 20 ms)
        k1 = aero_derivative(q, p, u)
        k2 = aero_derivative(q + h / 2 * k1, p, u)
        k3 = aero_derivative(q + h / 2 * k2, p, u)
        k4 = aero_derivative(q + h * k3, p, u)
        q += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    static = static_curves(math.atan(np.radians(alpha_deg)))  # α = atan(U_P/U_T) = atan θ0
    strips = q[4:].reshape(4, 6)
    np.testing.assert_allclose(strips[:, 0] + strips[:, 1], float(static.cl), atol=1e-9)
    np.testing.assert_allclose(strips[:, 3] + strips[:, 4], float(static.cm), atol=1e-9)


def test_stall_model_frequency_is_34_hz_at_28_deg() -> None:
    """§4.2: the undamped stall frequency is √r·U/(2πb), √r = 0.2 + 0.1ΔC_l²; 34.02 Hz at 28°
    and U = 20.4 m/s. The kernel's frequency is checked at its own held α (atan θ0)."""
    def undamped_hz(dcl: float) -> float:
        return (0.2 + 0.1 * dcl**2) * 20.4 / (2 * math.pi * 0.05)

    assert undamped_hz(float(static_curves(np.radians(28.0)).dcl)) == pytest.approx(34.02, abs=0.01)
    cfg, p, u = held_alpha_aero(28.0, 20.4)
    dcl = float(static_curves(math.atan(np.radians(28.0))).dcl)
    q = np.zeros(cfg.model.n_states)
    q[5] = -dcl  # at the static stall state
    jac = np.empty((2, 2))
    base = aero_derivative(q, p, u)
    for col, idx in enumerate((5, 6)):  # C_lb,1 and C_lb,1'
        dq = q.copy()
        dq[idx] += 1e-6
        jac[:, col] = (aero_derivative(dq, p, u)[[5, 6]] - base[[5, 6]]) / 1e-6
    kernel_hz = math.sqrt(np.linalg.det(jac)) / (2 * math.pi)
    assert kernel_hz == pytest.approx(undamped_hz(dcl), rel=1e-6)


def test_rk4_is_fourth_order_on_a_smooth_case() -> None:
    cfg = preset("B", airspeed_mps=15.0, theta0_deg=2.0, theta_s_deg=1.0, freq_hz=11.0,
                 initial__phi_rad=0.02, initial__phi_dot_radps=0.0)
    duration = 0.4

    def final(dt: float) -> np.ndarray:
        return simulate(cfg.with_values(dt_s=dt), duration).states[-1, :4]

    ref = final(1e-4)
    errors = [np.max(np.abs(final(dt) - ref)) for dt in (2e-3, 1e-3, 5e-4)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7), orders


def test_batch_equals_single_bit_for_bit() -> None:
    cfg = preset("C")
    phis = np.array([0.1, -0.3, 0.05])
    speeds = np.array([12.0, 16.0, 9.0])
    batch = BatchStepper(cfg, 3)
    batch.reinit(phi=phis)
    batch.set_inputs(airspeed_mps=speeds)
    batch.advance(700)
    batch.advance(1300)
    for m in range(3):
        single = simulate(cfg.with_values(initial__phi_rad=float(phis[m]),
                                          airspeed_mps=float(speeds[m])), 2.0)
        np.testing.assert_array_equal(batch.current_state()[m], single.states[-1])


def test_stepper_equals_simulate_and_inputs_apply_at_the_next_step() -> None:
    cfg = preset("C")
    a, b = Stepper(cfg), Stepper(cfg)
    for _ in range(500):
        a.step()
        b.step()
    np.testing.assert_array_equal(a.current_state(), simulate(cfg, 0.5).states[-1])
    b.set_inputs(airspeed_mps=14.0)
    # nothing happens until the next step
    np.testing.assert_array_equal(a.current_state(), b.current_state())
    a.step()
    b.step()
    assert not np.array_equal(a.current_state(), b.current_state())
    c, twin = Stepper(cfg), Stepper(cfg)
    for _ in range(500):
        c.step()
        twin.step()
    c.set_external(0.01, 0.5)
    c.step()
    twin.step()
    applied = c.outputs()[-3] - twin.outputs()[-3]  # θ_con of the outputs
    assert applied == pytest.approx(0.01, abs=1e-12)


def test_divergence_stops_the_stepper_and_marks_when() -> None:
    cfg = preset("A", airspeed_mps=26.0, **STEADY)
    s = Stepper(cfg)
    while s.step():
        pass
    assert s.diverged and s.diverged_at is not None
    assert abs(s.current_state()[3]) > math.pi / 2 or abs(s.current_state()[1]) > math.pi / 4
    steps = s.diverged_at
    assert not s.step() and s.step_count == steps  # stays put


def test_batch_marks_diverged_rows_and_freezes_them() -> None:
    cfg = preset("A", **STEADY)
    batch = BatchStepper(cfg, 2)
    batch.set_inputs(airspeed_mps=[14.0, 26.0])
    batch.advance(3000)
    assert batch.div_step[0] == -1 and 0 < batch.div_step[1] < 3000
    frozen = batch.current_state()[1].copy()
    batch.advance(10)
    np.testing.assert_array_equal(batch.current_state()[1], frozen)



def test_freely_decaying_states_never_turn_subnormal() -> None:
    """Unforced ONERA states decay towards zero; subnormals would slow the kernel ~5×."""
    cfg = preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)
    phi, phi_dot = np.meshgrid(np.linspace(-0.8, 0.8, 8), np.linspace(-80, 80, 8))
    batch = BatchStepper(cfg, phi.size)
    batch.reinit(phi=phi.ravel(), phi_dot=phi_dot.ravel())
    batch.advance(25_000)  # without the flush, ~40 % of these rows hold subnormals by now
    q = batch.current_state()[batch.alive]
    assert q.size and not np.any((q != 0) & (np.abs(q) < np.finfo(np.float64).tiny))
    assert np.any(q[:, 4:] == 0.0)  # decayed stall states were flushed to zero
