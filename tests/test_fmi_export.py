"""The blade as a co-simulation FMU: the unit it runs, and the FMU read by fmpy elsewhere.

The FMU is validated and run by fmpy in a virtual environment of its own (fmpy, numpy and
numba; no blade_rig_sim), so it runs on the package source it carries; 10 s of case C through
it equal ``simulate()`` of the same configuration bit for bit, in FMI 2.0 and 3.0.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.fmi.blade import BladeUnit, checked_values, steps_of
from blade_rig_sim.fmi.export import FMU_NEEDS, export_fmu
from blade_rig_sim.stepping.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]


def _run_unit(unit: BladeUnit, step_s: float, n: int,
              **inputs: float | bool) -> dict[str, np.ndarray]:
    rows = [unit.outputs()]
    for _ in range(n):
        assert unit.do_step(step_s, **inputs)  # type: ignore[arg-type]
        rows.append(unit.outputs())
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("step_s, every", [(0.001, 1), (0.01, 10)])
def test_the_unit_without_a_command_is_simulate_bit_for_bit(step_s: float, every: int) -> None:
    unit = BladeUnit({"case": "C", "airspeed_mps": 13.0})
    ref = simulate(unit.config, 2.0)
    got = _run_unit(unit, step_s, round(2.0 / step_s), theta_cmd=0.0, airspeed_mps=13.0,
                    command_on=False)
    for name, label in (("beta", "beta"), ("phi", "phi"), ("phi_dot", "phi_dot")):
        assert np.array_equal(got[name], ref.state(label)[::every]), name
    assert np.array_equal(got["cl"], ref.output("cl_section")[::every])
    assert np.array_equal(got["alpha_tip"], ref.output("alpha_4")[::every])


def test_a_command_drives_the_pitch_through_the_servo() -> None:
    unit = BladeUnit({"case": "A", "theta_s_deg": 0.0, "rig.servo.rate_limit_radps": 1.0})
    got = _run_unit(unit, 0.01, 100, theta_cmd=0.05, airspeed_mps=12.0, command_on=True)
    theta = got["theta_con"]
    assert theta[0] == pytest.approx(np.radians(1.0))  # the law's θ0 until the command acts
    assert np.max(np.diff(theta)) <= 1.0 * 0.01 + 1e-12  # the servo's rate limit
    assert theta[-1] == pytest.approx(0.05, abs=1e-4)


@pytest.mark.parametrize("step_s", [0.0015, 0.0, -0.01, float("nan"), 0.0004])
def test_a_step_that_is_not_whole_rk4_steps_is_refused(step_s: float) -> None:
    with pytest.raises(InputError, match="communication step"):
        steps_of(step_s, 0.001)
    unit = BladeUnit({})
    with pytest.raises(InputError):
        unit.do_step(step_s, theta_cmd=0.0, airspeed_mps=12.0, command_on=False)
    assert unit.time == 0.0


def test_inputs_and_parameters_are_checked() -> None:
    unit = BladeUnit({})
    for bad in (0.0, -3.0, 101.0, float("inf")):
        with pytest.raises(InputError, match="airspeed_mps"):
            unit.do_step(0.001, theta_cmd=0.0, airspeed_mps=bad, command_on=False)
    with pytest.raises(InputError, match="theta_cmd"):
        unit.do_step(0.001, theta_cmd=float("nan"), airspeed_mps=12.0, command_on=True)
    assert unit.time == 0.0
    with pytest.raises(InputError, match=r"no parameter 'rig\.qos'"):
        checked_values({"rig.qos": "sensor"})
    with pytest.raises(InputError, match="airspeed_mps"):
        checked_values({"airspeed_mps": 0.0})


# --- the FMU, in an environment of its own -------------------------------------------------

_IMPORTER = textwrap.dedent("""
    import json, sys
    import numpy as np
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu
    fmu, out, step = sys.argv[1], sys.argv[2], float(sys.argv[3])
    try:
        import blade_rig_sim  # noqa: F401
        sys.exit("blade_rig_sim is importable here: not an environment of its own")
    except ImportError:
        pass
    lines = []
    def log(*args):  # FMI 2: (env, name, status, category, message); FMI 3 without the name
        message = args[-1]
        lines.append(message.decode() if isinstance(message, bytes) else str(message))
    problems = validate_fmu(fmu)
    error = None
    try:
        r = simulate_fmu(fmu, stop_time=10.0, output_interval=step, logger=log,
                         debug_logging=True)
        np.savez(out, **{n: r[n] for n in r.dtype.names})
    except Exception as exc:
        error = str(exc)
    print(json.dumps({"problems": problems, "error": error, "log": lines[-3:]}))
""")


@pytest.fixture(scope="module")
def importer_python(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A Python with what the FMU needs and fmpy (pinned), and without blade_rig_sim."""
    venv = tmp_path_factory.mktemp("importer") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "-c",
                    str(ROOT / "requirements.txt"), *FMU_NEEDS, "fmpy"], check=True)
    return py


def _import(py: Path, fmu: Path, tmp: Path, step: float) -> tuple[dict[str, object], Path]:
    out = tmp / f"run-{step}.npz"
    done = subprocess.run([str(py), "-c", _IMPORTER, str(fmu), str(out), str(step)],
                          check=False, capture_output=True, text=True, timeout=600,
                          cwd=tmp)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), out


@pytest.mark.integration
@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_validates_and_runs_case_c_as_simulate_does(
        version: int, importer_python: Path, tmp_path: Path) -> None:
    values = {"case": "C", "airspeed_mps": 12.0}
    fmu = export_fmu(values, tmp_path / "blade.fmu", fmi_version=version)  # type: ignore[arg-type]
    report, out = _import(importer_python, fmu, tmp_path, 0.01)
    assert report["problems"] == [] and report["error"] is None, report
    got = np.load(out)
    ref = simulate(BladeUnit(values).config, 10.0)
    assert got["time"][-1] == pytest.approx(10.0)
    for name, ours in (("beta", ref.state("beta")), ("phi", ref.state("phi")),
                       ("phi_dot", ref.state("phi_dot")), ("cl", ref.output("cl_section")),
                       ("cm", ref.output("cm_section"))):
        assert np.array_equal(got[name], ours[::10]), name  # bit for bit


@pytest.mark.integration
@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_refuses_a_step_of_a_step_and_a_half(
        version: int, importer_python: Path, tmp_path: Path) -> None:
    fmu = export_fmu({}, tmp_path / "blade.fmu", fmi_version=version)  # type: ignore[arg-type]
    report, out = _import(importer_python, fmu, tmp_path, 0.0015)
    assert any("not a whole number of RK4 steps" in line for line in report["log"]), report
    if report["error"] is None:  # FMI 2 via pythonfmu: fmi2Discard, the run ends where it is
        assert np.load(out)["time"][-1] == 0.0
    else:
        assert "fmi3DoStep" in str(report["error"])
