"""Property-based tests (hypothesis): whatever a user or a file throws at the parameter table,
the command line and the bag readers, the answer is a value or one of the package's errors."""

from __future__ import annotations

import contextlib
import functools
import io
import math
import shutil
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import bag_info, read_bag
from blade_rig_sim.bags.repair import repair
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.errors import BladeRigError, ConfigError
from blade_rig_sim.model.params import PARAMETERS
from blade_rig_sim.rig.parameters import NODE_PARAMETERS
from blade_rig_sim.tools.cli import main as cli

SPECS = {**PARAMETERS, **NODE_PARAMETERS}
ANYTHING = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=400, deadline=None)
@given(key=st.sampled_from(sorted(SPECS)), value=ANYTHING)
def test_a_parameter_is_validated_or_refused_with_a_config_error(key: str, value: object) -> None:
    spec = SPECS[key]
    try:
        got = spec.validate(value)
    except ConfigError as exc:
        assert exc.key == key and len(str(exc)) < 300
        return
    assert type(got) is spec.kind
    if spec.choices:
        assert got in spec.choices
    if spec.kind in (int, float):
        assert isinstance(got, (int, float)) and math.isfinite(got)
        assert got in spec.also or spec.lo <= got <= spec.hi


def run_cli(args: list[str]) -> int:
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            return cli(args)
        except SystemExit as exc:  # argparse's own usage errors
            return int(exc.code or 0)


NUMBER_TEXT = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.integers(-10**9, 10**9).map(str), st.text(max_size=6))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(option=st.sampled_from(["--U", "--theta0-deg", "--theta-s-deg", "--freq-hz", "--phi0",
                               "--phid0", "--dt", "--case", "--method", "--set"]),
       value=NUMBER_TEXT, duration=st.sampled_from(["0.05", "-1", "nan", "1e-12", "abc"]))
def test_simulate_with_any_option_exits_0_or_2(option: str, value: str, duration: str) -> None:
    assert run_cli(["simulate", "--duration", duration, option, value]) in (0, 2)


@settings(max_examples=40, deadline=None)
@given(ratio=NUMBER_TEXT, airspeed=NUMBER_TEXT)
def test_flutter_with_any_numbers_exits_0_or_2(ratio: str, airspeed: str) -> None:
    assert run_cli(["flutter", "--keq-ratio", ratio, "--U", airspeed]) in (0, 2)


@functools.cache
def small_bag() -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        with BagWriter(Path(tmp) / "b", flush_interval_s=0.05) as w:
            w.add_topic("/joint_states", cdr.JOINT_STATE)
            w.add_metadata("blade_rig_config", {"values": '{"case": "A"}'})
            for i in range(400):
                w.write("/joint_states", i * 1_000_000, cdr.joint_state(
                    0, i * 1_000_000, ["flap", "pitch"], [0.0, 0.01 * i], [0.0, 0.0],
                    [0.0, 0.0]))
        return (Path(tmp) / "b" / "b_0.mcap").read_bytes()


@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_damaged_bags_are_read_or_refused_with_a_bag_error(data: st.DataObject) -> None:
    blob = bytearray(small_bag())
    cut = data.draw(st.integers(0, len(blob)))
    for _ in range(data.draw(st.integers(0, 4))):
        i = data.draw(st.integers(0, len(blob) - 1))
        blob[i] = data.draw(st.integers(0, 255))
    tmp = Path(tempfile.mkdtemp())
    try:
        bag = tmp / "b"
        bag.mkdir()
        (bag / "b_0.mcap").write_bytes(bytes(blob[:cut]))
        for read in (read_bag, bag_info, load_recording, repair):
            with contextlib.suppress(BladeRigError):
                read(bag)
    finally:
        shutil.rmtree(tmp)


def _reference_joint_state(sec: int, nanosec: int, names: list[str], position: list[float],
                           velocity: list[float], effort: list[float]) -> bytes:
    """The rosbags type store's serialisation, which the packed encoder must reproduce."""
    t = cdr.TYPESTORE.types
    header = t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](
        sec=sec, nanosec=nanosec), frame_id="")
    msg = t[cdr.JOINT_STATE](header=header, name=names, **{
        k: np.asarray(v, dtype=np.float64)
        for k, v in (("position", position), ("velocity", velocity), ("effort", effort))})
    return bytes(cdr.TYPESTORE.serialize_cdr(msg, cdr.JOINT_STATE))


_ARRAY = st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=7)


@settings(max_examples=300, deadline=None)
@given(sec=st.integers(-2**31, 2**31 - 1), nanosec=st.integers(0, 2**32 - 1),
       names=st.lists(st.text(max_size=9), max_size=6), position=_ARRAY, velocity=_ARRAY,
       effort=_ARRAY)
def test_packed_joint_states_are_the_type_stores_bytes(
    sec: int, nanosec: int, names: list[str], position: list[float], velocity: list[float],
    effort: list[float],
) -> None:
    """Any names (any UTF-8, any length), any array lengths and values: the same bytes."""
    assert cdr.joint_state(sec, nanosec, names, position, velocity, effort) == \
        _reference_joint_state(sec, nanosec, names, position, velocity, effort)
    assert cdr.clock(sec, nanosec) == bytes(cdr.TYPESTORE.serialize_cdr(
        cdr.TYPESTORE.types[cdr.CLOCK](clock=cdr.TYPESTORE.types["builtin_interfaces/msg/Time"](
            sec=sec, nanosec=nanosec)), cdr.CLOCK))


RUN_NEEDS = {
    "name": st.one_of(st.from_regex(r"[a-z][a-z0-9_-]{0,6}", fullmatch=True),
                      st.integers(-5, 50), st.text(max_size=8)),
    "dwell_s": st.one_of(st.floats(0.001, 100.0), st.floats(allow_nan=True, allow_infinity=True),
                         st.integers(-2, 10), st.sampled_from([0.0004, 2.0e7, 1e-9, "abc"])),
}
RUN_FIELDS = {
    "airspeed_mps": st.one_of(st.floats(1.0, 30.0), ANYTHING),
    "theta0_deg": ANYTHING,
    "free_running": ANYTHING,
    "controller": st.one_of(st.none(), st.just({"kd": 0.0025}), st.just({"type": "bogus"}),
                            st.dictionaries(st.sampled_from(["kd", "kp", "gain"]), ANYTHING,
                                            max_size=2)),
    "rig": st.one_of(st.just({}), st.dictionaries(
        st.sampled_from(["real_time_factor", "command_delay_ms", "duration_s", "bogus"]),
        ANYTHING, max_size=2)),
}


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(runs=st.lists(st.fixed_dictionaries(RUN_NEEDS, optional=RUN_FIELDS), min_size=1,
                     max_size=3))
def test_a_run_sheet_is_checked_whole_before_any_run(tmp_path: Path,
                                                     runs: list[dict[str, object]]) -> None:
    """Any sheet is either refused with one InputError before anything runs, or every run's
    rig parameters, those the sheet sets too, pass the rig's own rules."""
    import yaml

    from blade_rig_sim.errors import InputError
    from blade_rig_sim.rig.parameters import check_rig_values
    from blade_rig_sim.tools.runsheet import load_sheet, rig_parameters

    sheet_path = tmp_path / "sheet.yaml"
    sheet_path.write_text(yaml.safe_dump({"output": "out", "runs": [
        {k: v for k, v in run.items() if v is not None} for run in runs]}))
    try:
        sheet = load_sheet(sheet_path)
    except InputError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert not (tmp_path / "out").exists()
    for run in sheet.runs:
        check_rig_values({**SPEC_DEFAULTS, **rig_parameters(sheet, run)})


SPEC_DEFAULTS = {k: s.default for k, s in SPECS.items()}
