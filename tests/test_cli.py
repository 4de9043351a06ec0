"""`blade-rig simulate` and `blade-rig flutter` as a user runs them, in a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.integration  # real processes, ROS or a browser
REPO = Path(__file__).resolve().parent.parent


def blade_rig(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "blade_rig_sim", *args], env=env,
                          capture_output=True, text=True, timeout=120, check=False)


def test_a_kernel_compiled_at_first_use_says_so_once(tmp_path: Path) -> None:
    # a strip count no preset uses, on an empty cache: the wait for the compiler is announced
    # on stderr (stdout stays the JSON summary), and the next start loads it without a word
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    args = ("simulate", "--case", "A", "--set", "n_strips=3", "--duration", "0.1")
    first, second = blade_rig(*args, env=env), blade_rig(*args, env=env)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stderr.splitlines() == [
        "blade_rig_sim: compiling the kernel for 3 strips, linear aerodynamics, exact arithmetic "
        "(once for this version; up to a minute)"]
    assert second.stderr == ""
    assert json.loads(first.stdout) == json.loads(second.stdout)


def test_simulate_writes_the_trajectory_and_a_json_summary(tmp_path: Path) -> None:
    out = tmp_path / "run.npz"
    res = blade_rig("simulate", "--case", "A", "--U", "14", "--theta0-deg", "0",
                    "--theta-s-deg", "0", "--freq-hz", "0", "--phi0", "0.001", "--phid0", "0",
                    "--duration", "20", "--out", str(out))
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    assert summary["mu"] == pytest.approx(2.70, abs=0.02)
    assert summary["diverged"] is False and summary["t_diverged"] is None
    with np.load(out) as z:
        assert z["t"].size == 20001 and z["phi"].shape == z["t"].shape
        for key in ("beta", "beta_dot", "phi_dot", "alpha_4", "cl_1", "cm_section"):
            assert key in z
        assert np.max(np.abs(z["phi"][14000:])) / np.radians(1) == pytest.approx(summary["mu"])


def test_simulate_reports_divergence() -> None:
    res = blade_rig("simulate", "--case", "A", "--U", "26", "--theta-s-deg", "0", "--duration", "5")
    summary = json.loads(res.stdout)
    assert summary["diverged"] is True and 0 < summary["t_diverged"] < 5
    assert summary["mu"] is None


def test_flutter_command() -> None:
    res = blade_rig("flutter", "--case", "A", "--U", "10")
    data = json.loads(res.stdout)
    assert 24.4 <= data["flutter_speed_mps"] <= 24.8
    assert data["divergence_speed_mps"] == pytest.approx(52.88, abs=0.01)
    assert data["mu"] == pytest.approx(1.98, abs=0.02)
    half = json.loads(blade_rig("flutter", "--case", "A", "--keq-ratio", "0.5").stdout)
    assert half["flutter_speed_mps"] < data["flutter_speed_mps"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["simulate", "--U", "nan"], "'airspeed_mps': got nan, expected a finite number"),
        (["simulate", "--U", "-4"], "'airspeed_mps': -4 m/s is outside (0, 100]"),
        (["simulate", "--U", "fast"], "argument --U: invalid float value: 'fast'"),
        (["simulate", "--case", "Q"], "argument --case: invalid choice: 'Q'"),
        (["simulate", "--set", "onera.sigma=0"], "'onera.sigma': unknown parameter"),
        (["simulate", "--set", "oops"], "--set expects KEY=VALUE"),
        (["simulate", "--duration", "-1"], "duration must be positive"),
        (["simulate", "--config", "/nonexistent.yaml"], "no such file: /nonexistent.yaml"),
        (["flutter", "--keq-ratio", "-1"], "--keq-ratio must be within"),
        (["bogus"], "invalid choice: 'bogus'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], needle: str) -> None:
    res = blade_rig(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_a_reader_that_goes_away_ends_the_output_without_a_traceback() -> None:
    # as `blade-rig bag info BAG | head -7` in `make demo`: the pipe is closed before the
    # verb writes
    proc = subprocess.Popen([sys.executable, "-m", "blade_rig_sim", "bag", "info",
                             str(REPO / "bags" / "sample")], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 141 and err == "", err
