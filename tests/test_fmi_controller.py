"""A controller FMU in the loop, across processes: a real rig, the FMU node, real bags.

The PD law of the packaged controller, compiled from C against fmpy's FMI 2.0 headers and
built with pythonfmu, suppresses the flutter LCO as the packaged controller does (lockstep,
same run); a crashing or hanging FMU ends its controller only, and an FMU the rig cannot take
is refused before anything starts.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.testing import Bench
from blade_rig_sim.testing.bench import RunError
from blade_rig_sim.testing.domains import lease
from tests.fmus import c_pd_fmu, python_pd_fmu

FLUTTER = {"case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
           "freq_hz": 0.0, "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}
RUN = {"start_time_s": 4.0, "dwell_s": 12.0, **FLUTTER}


@pytest.fixture(scope="module")
def blade_rig_module(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Bench]:
    """One bench for the module's runs, on a ROS domain of its own."""
    tmp = tmp_path_factory.mktemp("bench")
    (tmp / "ros-logs").mkdir()
    with lease() as domain:
        yield Bench(tmp, {"ROS_DOMAIN_ID": str(domain.domain),
                          "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                          "ROS_LOG_DIR": str(tmp / "ros-logs")})


@pytest.fixture(scope="module")
def packaged_pd(blade_rig_module: Bench) -> float:
    result = blade_rig_module.run({"type": "pd", "kd": 0.0025, "start_time_s": 4.0}, **RUN)
    assert result.ok and result.mu_pp_after is not None
    return result.mu_pp_after


@pytest.mark.integration
@pytest.mark.parametrize("build", [c_pd_fmu, python_pd_fmu], ids=["gcc", "pythonfmu"])
def test_the_pd_law_as_an_fmu_suppresses_as_the_packaged_controller_does(
        build: object, blade_rig_module: Bench, packaged_pd: float, tmp_path: Path) -> None:
    fmu = build(tmp_path / "pd.fmu")  # type: ignore[operator]
    result = blade_rig_module.run({"type": "fmu", "fmu": str(fmu), "start_time_s": 4.0}, **RUN)
    assert result.ok, result.line()
    assert result.mu_pp_before == pytest.approx(2.202, abs=1e-3)
    assert result.mu_pp_after == pytest.approx(packaged_pd, rel=0.01)
    assert result.counts.get("lockstep_timeouts", 0) == 0


@pytest.mark.integration
@pytest.mark.parametrize("fault", ["CRASH_AT_S", "HANG_AT_S"])
def test_an_fmu_that_crashes_or_hangs_ends_its_controller_only(
        fault: str, blade_rig_module: Bench, tmp_path: Path) -> None:
    fmu = c_pd_fmu(tmp_path / "bad.fmu", **{fault: 5.0})
    with pytest.raises(RunError, match=r"the controller exited \(status 1\) before the run "
                       r"ended.*the rig had reached t = 5\.0\d* s of 12 s") as caught:
        blade_rig_module.run({"type": "fmu", "fmu": str(fmu), "start_time_s": 4.0,
                              "step_deadline_s": 0.5}, name=f"bad-{fault}", **RUN)
    assert "rig_node" not in str(caught.value).split(";")[0]
    run = blade_rig_module.directory / f"bad-{fault}"
    assert any(run.glob("*.mcap")) or any(run.rglob("*.mcap"))  # the rig's bag is kept
    log = (run / f"bad-{fault}-controller.log").read_text()
    why = "killed by SIGSEGV" if fault == "CRASH_AT_S" else "did not return within 0.5 s"
    assert "the controller FMU failed, no more answers" in log and why in log
    assert '"fmu_failures": 1' in log


@pytest.mark.integration  # gcc builds the FMU
@pytest.mark.parametrize("mapping, message", [
    ("inputs: {phi: {signal: alpha}}\n", "no rig signal 'alpha'"),
    ("inputs: {omega: phi}\n", "has no variable 'omega'"),
    ("inputs: {theta_cmd: phi}\n", "'theta_cmd' is 'output'"),
    ("inputs: {phi: {signal: phi, unit: deg, scale: 57.3}}\n", "is in 'rad'"),
    ("output: {variable: kp}\n", "'kp' is 'parameter'"),
    ("parameters: {phi: 1.0}\n", "not a parameter"),
    ("inputs: {phi: {signal: phi, scale: .inf}}\n", "must be finite"),
])
def test_a_mapping_the_fmu_cannot_take_is_refused_before_the_rig_starts(
        mapping: str, message: str, tmp_path: Path) -> None:
    fmu = c_pd_fmu(tmp_path / "pd.fmu")
    (tmp_path / "map.yaml").write_text(mapping)
    bench = Bench(tmp_path / "runs", {})
    with pytest.raises(InputError, match=message):
        bench.run({"type": "fmu", "fmu": str(fmu), "mapping": str(tmp_path / "map.yaml")})
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


@pytest.mark.integration  # the host is a process
@pytest.mark.parametrize("version", [2, 3])
def test_the_host_steps_fmi_2_and_3_fmus_as_they_step_themselves(version: int,
                                                                 tmp_path: Path) -> None:
    from blade_rig_sim.fmi.archive import open_fmu
    from blade_rig_sim.fmi.blade import BladeUnit
    from blade_rig_sim.fmi.export import export_fmu
    from blade_rig_sim.fmi.host import FmuHost

    fmu = export_fmu({"case": "A"}, tmp_path / "blade.fmu", fmi_version=version)  # type: ignore[arg-type]
    info = open_fmu(fmu, tmp_path / "x")
    v = info.variables
    unit = BladeUnit({"case": "A"})
    with FmuHost(info, [v["theta_cmd"].value_reference, v["U"].value_reference],
                 [v["phi"].value_reference], {}, step_deadline_s=60.0) as host:
        for k in range(50):
            (phi,) = host.step(k * 0.01, 0.01, [0.0, 12.0])
            unit.do_step(0.01, theta_cmd=0.0, airspeed_mps=12.0, command_on=False)
            assert phi == unit.outputs()["phi"]


@pytest.mark.integration  # the verb as a user runs it
def test_the_verb_refuses_an_fmu_it_cannot_take_in_one_line(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys
    import zipfile

    bad = tmp_path / "me.fmu"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("modelDescription.xml", '<fmiModelDescription fmiVersion="2.0">'
                   '<ModelExchange modelIdentifier="m"/><ModelVariables/>'
                   '</fmiModelDescription>')
    env = {**os.environ, "ROS_LOG_DIR": str(tmp_path), "ROS_DOMAIN_ID": "0",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for fmu, why in ((bad, "no co-simulation"), (tmp_path / "none.fmu", "no such FMU file")):
        done = subprocess.run([sys.executable, "-m", "blade_rig_sim", "fmu", "controller",
                               str(fmu)], capture_output=True, text=True, env=env,
                              timeout=120, check=False)
        assert done.returncode == 2, done.stderr
        lines = [x for x in done.stderr.splitlines() if x.strip()]
        assert len(lines) == 1 and why in lines[0], done.stderr
