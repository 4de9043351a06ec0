"""The linearised rig (blade-rig linearize) against the flutter analysis and the nonlinear
stepper, and the model-based suppressor's design, offline (no ROS) and free-running over DDS."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import control
import numpy as np
import pytest

from blade_rig_sim.control.design import SuppressorLaw, delay_margin, design
from blade_rig_sim.control.linear import linearize
from blade_rig_sim.errors import InputError
from blade_rig_sim.model import flutter
from blade_rig_sim.model.freeplay import describing_function
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.model.presets import load_config
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.stepping.stepper import Stepper

UNFORCED = {"theta0_deg": 0.0, "theta_s_deg": 0.0, "freq_hz": 0.0, "initial.phi_dot_radps": 0.0}


def case_a(u: float, **more: object) -> SimConfig:
    return load_config(None, {"case": "A", "airspeed_mps": u, **UNFORCED, **more})


def structural(lm_eigs: np.ndarray) -> np.ndarray:
    """The eigenvalues without the (default) servo's pair."""
    servo = ServoSpec()
    wn = 2 * math.pi * servo.bandwidth_hz
    pair = np.roots([1.0, 2 * servo.damping * wn, wn * wn])
    keep = [z for z in lm_eigs if min(abs(z - p) for p in pair) > 1e-6 * wn]
    return np.sort_complex(np.array(keep))


@pytest.mark.parametrize("u", [11.0, 20.0, 26.0])
def test_the_eigenvalues_are_the_flutter_analysis(u: float) -> None:
    cfg = case_a(u)
    k_phi = cfg.model.structure.K_phi
    sides = [("outside", k_phi), ("auto", 0.0)]
    mu = flutter.lco_amplitude(cfg.model, u)
    if math.isfinite(mu):  # the limit cycle's describing-function stiffness
        sides.append(("equivalent", float(describing_function(mu)) * k_phi))
    for side, k_eq in sides:
        lm = linearize(cfg, side=side)  # type: ignore[arg-type]
        ref = np.sort_complex(flutter.linear_system(cfg.model, u, k_eq).eigenvalues())
        np.testing.assert_allclose(structural(lm.eigenvalues()), ref, rtol=1e-6, atol=1e-6)
    assert linearize(cfg).operating_point["freeplay_side"] == "inside"
    unstable = u > flutter.flutter_speed(cfg.model)
    assert (np.max(linearize(cfg, side="outside").eigenvalues().real) > 0) == unstable


def test_freeplay_cases_say_which_side_and_why() -> None:
    inside = linearize(case_a(11.0)).operating_point
    assert inside["freeplay_side"] == "inside" and "no pitch spring" in inside["why"]
    biased = case_a(11.0, theta0_deg=4.0)  # the aerodynamic moment pushes φ* past φ_a
    out = linearize(biased).operating_point
    assert out["freeplay_side"] == "outside" and abs(out["phi_eq_deg"]) > 1.0
    with pytest.raises(InputError, match="outside the freeplay"):
        linearize(biased, side="inside")
    with pytest.raises(InputError, match="no freeplay"):
        linearize(load_config(None, {"case": "B"}), side="outside")


def _max_real(model: object) -> float:
    return float(max(np.linalg.eigvals(model.A).real))  # type: ignore[attr-defined]


def test_on_the_freeplay_edge_the_side_must_be_chosen_and_the_label_is_the_models() -> None:
    """θ0 = φ_a = 1° puts φ* on the kink, where central differences mix both slopes (+18.7
    before: a model of neither side); 1e-3° either side is an honest inside or outside."""
    edge = case_a(20.0, theta0_deg=1.0)
    with pytest.raises(InputError, match=r"on the freeplay's edge.*--side inside, outside"):
        linearize(edge)
    near_in = linearize(case_a(20.0, theta0_deg=0.999))
    near_out = linearize(case_a(20.0, theta0_deg=0.999), side="outside")
    assert near_in.operating_point["freeplay_side"] == "inside"
    assert _max_real(near_in) == pytest.approx(68.0, abs=0.1)  # no spring: divergent drift
    assert _max_real(near_out) == pytest.approx(-5.1, abs=0.05)  # the spring's slope: stable
    inside, outside = linearize(edge, side="inside"), linearize(edge, side="outside")
    assert inside.operating_point["freeplay_side"] == "inside"
    assert outside.operating_point["freeplay_side"] == "outside"
    assert _max_real(inside) == pytest.approx(_max_real(near_in), abs=0.05)
    assert _max_real(outside) == pytest.approx(_max_real(near_out), abs=0.05)
    assert linearize(case_a(20.0, theta0_deg=1.001)).operating_point["freeplay_side"] == "outside"
    equivalent = linearize(edge, side="equivalent")
    assert equivalent.operating_point["freeplay_side"] == "equivalent"
    assert _max_real(equivalent) < _max_real(inside)


def _nonlinear_step(cfg: SimConfig, x0: np.ndarray, theta: float, seconds: float) -> np.ndarray:
    """φ(t) of the stepper driven through the rig's servo by a step of θ_cmd at t = 0."""
    stepper, servo = Stepper(cfg), Servo(ServoSpec(), cfg.dt_s)
    stepper.set_inputs(theta0_rad=0.0, theta_s_rad=0.0, omega_radps=0.0)
    stepper.set_state(x0[:-2])
    servo.reset(float(x0[-2]))
    servo.set_command(theta)
    phi = [stepper.current_state()[3]]
    for _ in range(round(seconds / cfg.dt_s)):
        stepper.set_external(*servo.over_step())
        assert stepper.step()
        servo.step()
        phi.append(stepper.current_state()[3])
    return np.array(phi)


@pytest.mark.parametrize(("overrides", "tolerance"), [
    ({"case": "A", "airspeed_mps": 11.0, "freeplay.phi_a_deg": 0.0, **UNFORCED}, 1e-2),
    ({"case": "B", "airspeed_mps": 15.0, **UNFORCED, "theta0_deg": 2.0}, 1e-2),
])
def test_a_small_step_of_the_nonlinear_rig_is_the_linear_models(
    overrides: dict[str, object], tolerance: float
) -> None:
    """A step of 0.05° in θ_cmd about the equilibrium: the stepper's φ(t) over 0.5 s, driven as
    the rig drives it, against the linear model's, within ``tolerance`` of the response's peak
    (the servo's input polynomial over a 1 ms step: 0.7 %; ONERA's nonlinearity at 0.05°)."""
    cfg = load_config(None, overrides)
    lm = linearize(cfg)
    step = math.radians(0.05)
    phi = _nonlinear_step(cfg, lm.x_eq, lm.u_eq + step, 0.5) - lm.x_eq[3]
    t = np.arange(phi.size) * cfg.dt_s
    lin = control.forced_response(lm.to_statespace(), T=t, U=np.full(t.size, step))
    ref = np.asarray(lin.outputs)[1]
    assert np.max(np.abs(phi - ref)) < tolerance * np.max(np.abs(ref))


def test_the_model_is_a_labelled_state_space_and_round_trips(tmp_path: Path) -> None:
    # the default case C (ONERA states per strip), whose θ0 = φ_a puts φ* on the kink
    lm = linearize(load_config(None, {}), side="outside")
    ss = lm.to_statespace()
    assert ss.input_labels == ["theta_cmd"] and ss.output_labels == list(lm.outputs)
    assert ss.state_labels[-2:] == ["theta_con", "theta_con_dot"] and ss.nstates == 4 + 24 + 2
    saved = json.loads(lm.save(tmp_path / "m.json").read_text())
    np.testing.assert_array_equal(np.array(saved["A"]), lm.A)
    with np.load(lm.save(tmp_path / "m.npz")) as z:
        np.testing.assert_array_equal(z["B"], lm.B)
        assert list(z["states"]) == list(lm.states)


def _closed_loop(cfg: SimConfig, delay_steps: int, actual: int, on: float = 3.0,
                 seconds: float = 8.0) -> tuple[float, float]:
    """μ_pp before and after a suppressor designed for ``delay_steps`` switches on, the plant
    getting each command ``actual`` periods late (offline: the stepper and the servo)."""
    law = SuppressorLaw(design(cfg, delay_steps=delay_steps))
    stepper, servo = Stepper(cfg), Servo(ServoSpec(), cfg.dt_s)
    stepper.set_inputs(theta0_rad=0.0, theta_s_rad=0.0, omega_radps=0.0)
    queue: list[float] = [0.0] * actual
    phi = []
    for k in range(round(seconds / cfg.dt_s)):
        x = stepper.current_state()
        command = law.step([x[0], x[1], x[2], x[3], servo.theta, servo.theta_dot],
                           active=k * cfg.dt_s >= on)
        queue.append(command)
        servo.set_command(queue.pop(0))
        stepper.set_external(*servo.over_step())
        assert stepper.step()
        servo.step()
        phi.append(x[3])
    p = np.array(phi) / math.radians(1.0)
    n_on = round(on / cfg.dt_s)
    return 0.5 * np.ptp(p[n_on - 1000:n_on]), 0.5 * np.ptp(p[-2000:])


def test_the_law_is_the_kalman_predict_and_correct_then_the_lqr_on_the_commands_in_flight(
) -> None:
    """The law's fused update against the design's equations written out, step by step: the
    same commands (to rounding) for measurements that are not the model's, with and without
    loop delay, and across states the controller never saw (predicted, the last command
    held). Law and measurements are small, so that the feedback is not at its limit."""
    rng = np.random.default_rng(3)
    unseen = {*range(150, 153), 200, *range(250, 262)}
    for delay in (0, 3):
        s = design(case_a(14.0), delay_steps=delay)
        law = SuppressorLaw(s, math.radians(10.0))
        c = np.eye(s.x_eq.size)[list(s.measured)]
        x, in_flight, applied, elapsed = s.x_eq.copy(), np.zeros(delay), None, 1
        for k in range(400):
            y = rng.normal(scale=1e-3, size=len(s.measured))
            swash = 1e-3 * math.sin(0.05 * k)
            if k in unseen:
                x = s.x_eq + s.A @ (x - s.x_eq) + s.B[:, 0] * applied
                if delay:
                    applied, in_flight = in_flight[0], np.append(in_flight[1:], in_flight[-1])
                elapsed += 1
                continue
            if applied is None:
                x[list(s.measured)] = y
            else:
                x = s.x_eq + s.A @ (x - s.x_eq) + s.B[:, 0] * applied
                x = x + s.L @ (y - c @ x)
            u = float(np.clip(-(s.K @ np.concatenate([x - s.x_eq, in_flight]))[0],
                              -math.radians(10.0), math.radians(10.0)))
            assert abs(u) < math.radians(10.0)
            command = swash + u if k >= 100 else swash
            if delay:
                applied, in_flight = in_flight[0], np.append(in_flight[1:], command)
            else:
                applied = command
            assert law.step(y, swash, active=k >= 100, elapsed=elapsed) == pytest.approx(
                command, rel=1e-9, abs=1e-12), (k, delay)
            elapsed = 1
        np.testing.assert_allclose(law.estimate, x, rtol=1e-9, atol=1e-12)


def test_the_suppressor_design_survives_more_delay_than_it_assumes() -> None:
    cfg = case_a(14.0)
    s = design(cfg, delay_steps=1)
    assert s.operating_point["freeplay_side"] == "equivalent"  # the cycle's own stiffness
    assert delay_margin(s) >= 6  # the linear loop stays stable up to 6 periods late
    before, after = _closed_loop(cfg, delay_steps=4, actual=6)
    assert before > 2.5 and after < before / 100


@pytest.mark.integration
def test_the_cli_linearizes_and_designs(tmp_path: Path) -> None:
    def blade_rig(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "blade_rig_sim", *args],
                              capture_output=True, text=True, timeout=120, check=False)

    res = blade_rig("linearize", "--case", "A", "--U", "14", "--theta0-deg", "0",
                    "--theta-s-deg", "0", "--freq-hz", "0", "--side", "outside",
                    "--out", str(tmp_path / "a.npz"))
    assert res.returncode == 0 and json.loads(res.stdout)["freeplay_side"] == "outside"
    res = blade_rig("suppressor-design", "--case", "A", "--U", "14", "--theta0-deg", "0",
                    "--theta-s-deg", "0", "--freq-hz", "0", "--delay-steps", "2",
                    "--set", "rig.servo.bandwidth_hz=30.0", "--out", str(tmp_path / "g.json"))
    out = json.loads(res.stdout)
    assert res.returncode == 0 and out["servo"]["bandwidth_hz"] == 30.0
    assert out["delay_margin_steps"] >= 2
    for bad, needle in ((("linearize", "--side", "outside", "--out", str(tmp_path / "m.txt")),
                         ".json or .npz"),
                        (("linearize", "--case", "A", "--U", "20"),  # θ0 = φ_a: on the kink
                         "on the freeplay's edge (|φ − φ_c| = φ_a = 1°)"),
                        (("suppressor-design", "--delay-steps", "-1"), "--delay-steps"),
                        (("linearize", "--case", "B", "--side", "inside"), "no freeplay"),
                        (("suppressor-design", "--set", "rig.servo.bandwidth_hz=-1"),
                         "bandwidth")):
        res = blade_rig(*bad)
        assert res.returncode == 2 and needle in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
