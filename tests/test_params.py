"""Parameter loading and validation: every bad value names its key and the allowed range."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from blade_rig_sim.errors import ConfigError
from blade_rig_sim.model.params import PARAMETERS, config_from_values, defaults
from blade_rig_sim.model.presets import load_config, preset


def write(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "p.yaml"
    path.write_text(body)
    return path


def test_packaged_config_equals_the_table_defaults(repo: Path) -> None:
    cfg = load_config(repo / "config/rig.yaml")
    for key, value in defaults().items():
        assert cfg.values[key] == (pytest.approx(value) if isinstance(value, float) else value), key


def test_default_config_is_found_without_a_path() -> None:
    assert load_config().model.case == "C"


def test_table1_derived_quantities() -> None:
    s = preset("A").model.structure
    assert s.Iy_bar == pytest.approx(0.0150000, rel=1e-5)
    assert s.If_bar == pytest.approx(0.00249933, rel=1e-5)
    assert s.K_phi == pytest.approx(88.803, rel=1e-4)
    assert s.omega_beta**2 == pytest.approx(8882.6, rel=1e-4)


def test_case_presets() -> None:
    assert (preset("A").model.aero, preset("A").model.has_freeplay) == ("quasi_steady", True)
    assert (preset("B").model.aero, preset("B").model.has_freeplay) == ("onera", False)
    assert (preset("C").model.aero, preset("C").model.has_freeplay) == ("onera", True)
    assert preset("A").model.n_states == 4
    assert preset("C").model.n_states == 28


def test_ros_sections_merge_and_node_keys_are_left_to_the_node(tmp_path: Path) -> None:
    path = write(tmp_path, """
/**:
  ros__parameters:
    airspeed_mps: 14.0
    rig:
      real_time_factor: 2.0
rig_node:
  ros__parameters:
    structure: {radius_m: 0.6}
""")
    cfg = load_config(path)
    assert cfg.operating.airspeed_mps == 14.0
    assert cfg.model.structure.radius_m == 0.6


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("airspeed: 3.0", r"parameter 'airspeed': unknown parameter \(did you mean 'airspeed_mps'"),
        ("airspeed_mps: -3.0", r"'airspeed_mps': -3 m/s is outside \(0, 100\]"),
        ("airspeed_mps: .nan", r"'airspeed_mps': got nan, expected a finite number"),
        ("airspeed_mps: fast", r"'airspeed_mps': got 'fast' \(str\), expected a number"),
        ("case: D", r"'case': got 'D', expected one of A, B, C"),
        ("n_strips: 2.5", r"'n_strips': got 2.5, expected an integer"),
        ("onera: {lambda_l: 0.0}", r"'onera.lambda_l': 0 is outside \(0, 10\]"),
        ("structure: {I_y: 1.0e-3}", r"'structure.I_y': the inertia matrix is not positive"),
    ],
)
def test_bad_values_are_refused_with_key_and_range(tmp_path: Path, body: str, match: str) -> None:
    path = write(tmp_path, "/**:\n  ros__parameters:\n    " + body + "\n")
    with pytest.raises(ConfigError, match=match):
        load_config(path)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("a: [1, 2", "is not valid YAML"),
        ("- 1\n- 2\n", "expected a mapping of node names"),
        ("other_node:\n  ros__parameters: {case: A}\n", "no '/\\*\\*' or 'rig_node' section"),
        ("/**:\n  params: {}\n", "has no ros__parameters"),
    ],
)
def test_malformed_files(tmp_path: Path, body: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_config(write(tmp_path, body))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.yaml")


def test_every_parameter_is_documented_and_its_default_valid() -> None:
    for key, spec in PARAMETERS.items():
        assert spec.doc, key
        assert spec.validate(spec.default) == spec.default


def test_with_values_keeps_validation() -> None:
    cfg = preset("A")
    assert cfg.with_values(theta0_deg=3.0).operating.theta0_rad == pytest.approx(math.radians(3))
    with pytest.raises(ConfigError, match="theta0_deg"):
        cfg.with_values(theta0_deg=99.0)
    # only the changed keys are validated again, but the whole set is still checked together,
    # and the result is the configuration built from scratch
    with pytest.raises(ConfigError, match="not positive definite"):
        cfg.with_values(structure__I_y=10.0)
    changed = {"freeplay.phi_a_deg": 0.7, "onera.sigma_m": -0.2}
    assert cfg.with_values(**changed) == config_from_values({**cfg.values, **changed})
