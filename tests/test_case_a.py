"""Case A (freeplay, linear aero) against MODEL.md §6, §9.1 and claims A1–A3, A5–A7."""

from __future__ import annotations

import numpy as np
import pytest

from blade_rig_sim.analysis.amplitude import run_amplitude
from blade_rig_sim.model import flutter, freeplay
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.stepping.trajectory import Trajectory

STEADY = {"theta_s_deg": 0.0, "freq_hz": 0.0, "theta0_deg": 0.0, "initial__phi_dot_radps": 0.0}
MODEL_A = preset("A").model


def mu(traj: Trajectory) -> float:
    return run_amplitude(traj.phi, traj.config.model.freeplay.phi_a_rad)[0]


def mu_pp(traj: Trajectory) -> float:
    return run_amplitude(traj.phi, traj.config.model.freeplay.phi_a_rad)[1]


def run_a(airspeed: float, phi0: float, duration: float = 20.0, **kw: object):  # type: ignore[no-untyped-def]
    return simulate(preset("A", airspeed_mps=airspeed, initial__phi_rad=phi0, **STEADY), duration,
                    **kw)


def test_linear_flutter_and_divergence_speeds() -> None:
    assert 24.4 <= flutter.flutter_speed(MODEL_A) <= 24.8
    assert flutter.flutter_speed(MODEL_A, appendix_literal=True) == pytest.approx(24.52, abs=0.01)
    assert flutter.divergence_speed(MODEL_A) == pytest.approx(52.88, abs=0.01)


def test_the_stacked_system_is_the_system_at_each_speed() -> None:
    """The flutter scan's stacked eigenvalues over a speed grid equal the one-speed ones."""
    speeds = np.array([0.05, 7.3, 12.0765, 24.7])
    k = 0.4 * MODEL_A.structure.K_phi
    stacked = flutter.linear_system(MODEL_A, speeds, k).eigenvalues()
    assert stacked.shape == (4, 4)
    for u, lam in zip(speeds, stacked, strict=True):
        one = flutter.linear_system(MODEL_A, float(u), k).eigenvalues()
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(one), rtol=1e-13)


def test_eq20_reconstruction() -> None:
    f = flutter.eq20_coefficients(MODEL_A)
    np.testing.assert_allclose(f, (-0.065978, 9.10746, 131.389, -100.496, 3226.77, -35553.1),
                               rtol=1e-5)
    assert flutter.eq20_flutter_speed(MODEL_A) == pytest.approx(
        flutter.flutter_speed(MODEL_A, appendix_literal=True), abs=1e-6)


def test_describing_function_mu_at_10_mps() -> None:
    assert flutter.lco_amplitude(MODEL_A, 10.0) == pytest.approx(1.98, abs=0.02)


def test_fig3_curve_and_fold() -> None:
    curve = flutter.describing_function_curve(MODEL_A, [1.05, 1.2, 1.46, 1.979, 3.0, 10.0])
    np.testing.assert_allclose(curve.flutter_mps, [16.2, 9.8, 5.9, 9.97, 15.5, 22.2], atol=0.06)
    np.testing.assert_allclose(curve.divergence_mps, [5.9, 14.9, 23.8, 32.8, 40.4, 49.4], atol=0.06)
    # A7: with freeplay the flutter speed lies below the linear one at every amplitude
    assert np.all(curve.flutter_mps < flutter.flutter_speed(MODEL_A))


def test_bistability_near_the_fold() -> None:
    small = run_a(10.3, 0.03)
    large = run_a(10.3, 0.1)
    assert mu(small) == pytest.approx(1.04, abs=0.01) and mu_pp(small) < 1e-3   # A1
    assert 2.0 <= mu(large) <= 2.1 and mu_pp(large) > 1.9                       # A2


@pytest.mark.parametrize(
    ("airspeed", "phi0"), [(12.0, 1e-3), (14.0, 1e-3), (18.0, 0.1), (22.0, 0.1)]
)
def test_lco_between_12_and_22_mps(airspeed: float, phi0: float) -> None:
    traj = run_a(airspeed, phi0)
    assert traj.diverged_at is None
    assert mu_pp(traj) > 2.0  # A3: an LCO, not the static equilibrium


def test_lco_amplitudes_agree_with_the_reference() -> None:
    assert mu(run_a(14.0, 1e-3)) == pytest.approx(2.70, abs=0.02)
    assert mu(run_a(20.0, 0.1)) == pytest.approx(5.72, abs=0.03)  # A5


@pytest.mark.parametrize("airspeed", [24.5, 26.0])
def test_unbounded_above_the_linear_flutter_speed(airspeed: float) -> None:
    traj = run_a(airspeed, 0.1)  # A6
    assert traj.diverged_at is not None and traj.diverged_at < 20.0
    assert np.all(np.isfinite(traj.states))


@pytest.mark.parametrize("method", ["fine", "event"])
def test_verification_methods_agree_on_the_lco_amplitude(method: str) -> None:
    rk4 = mu(run_a(10.5, 0.1))
    assert rk4 == pytest.approx(2.1117, abs=0.003)
    assert mu(run_a(10.5, 0.1, method=method)) == pytest.approx(rk4, rel=0.004)


def test_biased_describing_function_matches_the_closed_form() -> None:
    model = preset("A").model
    phi_a, k_phi = np.radians(1.0), model.structure.K_phi
    phi0, amp = np.radians([0.0, 0.5, 1.3, 3.0]), np.radians([1.2, 0.7, 2.0, 5.0])
    u1 = np.clip((phi_a - phi0) / amp, -1, 1)
    u2 = np.clip((phi_a + phi0) / amp, -1, 1)
    closed = k_phi * (1 - (np.arcsin(u1) + u1 * np.sqrt(1 - u1**2) + np.arcsin(u2)
                           + u2 * np.sqrt(1 - u2**2)) / np.pi)  # §5.3
    _, n1 = freeplay.biased_describing_function(model, phi0, amp)
    np.testing.assert_allclose(n1, closed, rtol=1e-4)


def test_mean_balance_of_a_vanishing_oscillation_is_the_static_equilibrium() -> None:
    model = preset("A").model
    phi0 = freeplay.mean_balance(model, np.radians(3.0), 1e-9, 15.0)
    assert np.degrees(phi0) == pytest.approx(1.350, abs=1e-3)  # §5.2: φ_p+ = 1.350°
    assert np.isnan(freeplay.mean_balance(model, np.radians(3.0), 1e-3, 60.0))  # past U_D


def test_biased_balance_without_bias_is_the_describing_function() -> None:
    model = preset("A").model
    hb = flutter.biased_balance(model, 0.0, np.radians(np.geomspace(1.5, 10.0, 12)),
                                np.arange(5.0, 25.0, 0.1))
    df = flutter.describing_function_curve(model, hb.mu)
    np.testing.assert_allclose(hb.airspeed_mps, df.flutter_mps, atol=0.05)
    np.testing.assert_allclose(hb.phi0_rad, 0.0, atol=1e-9)


def test_fig5_stable_branch_sits_above_fig3s_by_the_mean_deflection() -> None:
    model = preset("A").model
    hb = flutter.biased_balance(model, np.radians(3.0), np.radians(np.geomspace(2.5, 10.0, 8)),
                                np.arange(5.0, 25.0, 0.1))
    df = flutter.describing_function_curve(model, np.geomspace(2.0, 12.0, 30))
    assert np.all(hb.phi0_rad > 0)
    assert np.all(hb.mu > df.stable_lco(hb.airspeed_mps))  # μ = (|φ0| + A)/φ_a, φ0 > 0
