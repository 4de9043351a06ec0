"""The rig's recording room on its own: names, log times, segments, offered QoS, errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag, read_bag
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.protocol import EVENTS_TOPIC, RESET_METADATA, SAMPLE_TOPICS
from blade_rig_sim.rig.own_bag import SelfRecording
from blade_rig_sim.rig.parameters import NODE_PARAMETERS, RigSettings

T0_NS = 1_800_000_000 * 10**9
DT_NS = 1_000_000


def recorder(tmp: Path, **values: object) -> tuple[SelfRecording, list[str]]:
    flat = {k: s.default for k, s in NODE_PARAMETERS.items()}
    flat.update({"rig.bag_dir": str(tmp), "rig.bag_name": "run"})
    flat.update({k.replace("__", "."): v for k, v in values.items()})
    said: list[str] = []
    clock = iter(range(T0_NS, T0_NS + 10**12, 10**9))  # each call: one wall second later
    settings = RigSettings.from_values(flat)  # type: ignore[arg-type]
    return SelfRecording(settings, DT_NS, said.append, lambda: next(clock)), said


def test_log_times_are_the_steps_wall_times_and_a_reset_begins_a_segment(tmp_path: Path) -> None:
    rec, said = recorder(tmp_path)
    assert not rec.active and rec.close() is None
    path = rec.start(5, '{"case": "A"}')  # sim time 0 was 5 steps before now
    assert path == tmp_path / "run" and said == [f"recording to {path}"]
    clock = cdr.clock(0, 0)
    for step in (5, 6, 7):
        assert rec.write("/clock", step, clock)
    rec.new_segment('{"event": "reset"}', 0.007)
    assert rec.write("/clock", 0, clock) and rec.messages == 5
    line = rec.close()
    assert line is not None and "/clock 4" in line and not rec.active
    bag = Bag(tmp_path / "run")
    times = [m.log_time_ns for m in bag.messages(["/clock"])]
    assert times[:3] == [T0_NS, T0_NS + DT_NS, T0_NS + 2 * DT_NS]
    events = [m.log_time_ns for m in bag.messages([EVENTS_TOPIC])]
    assert events == [T0_NS + 10**9] == times[3:]  # the new segment starts at its own now
    meta = bag.mcap_metadata()
    assert meta[f"{RESET_METADATA}_1"] == {"log_time_ns": str(T0_NS + 10**9), "segment": "2",
                                           "t_before_s": "0.007000000"}
    assert read_bag(tmp_path / "run").config_values() == {"case": "A"}


def test_a_second_bag_is_named_by_the_time_and_never_overwrites(tmp_path: Path) -> None:
    rec, _ = recorder(tmp_path)
    rec.start(0, "{}")
    rec.close()
    second = rec.start(0, "{}")
    assert second.name.startswith("rig-") and second != tmp_path / "run"
    rec.close()
    again, _ = recorder(tmp_path)
    with pytest.raises(BagError, match="exists already"):
        again.start(0, "{}")


def test_a_name_that_leaves_the_folder_is_refused_at_once(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="plain name"):
        recorder(tmp_path, rig__bag_name="../escape")
    for name in ("run\n2", "\x1b[2Jrun", "\x7f"):  # control characters: one line, always
        with pytest.raises(InputError, match="plain name") as refused:
            recorder(tmp_path, rig__bag_name=name)
        assert "\n" not in str(refused.value)


def test_writes_after_the_bag_is_closed_go_nowhere_and_are_no_error(tmp_path: Path) -> None:
    """(A write error itself, a full disk, is the integration tests' tmpfs.)"""
    rec, _ = recorder(tmp_path)
    rec.start(0, "{}")
    assert rec.close() is not None
    assert rec.write("/clock", 1, cdr.clock(0, 0)) and rec.error == "" and not rec.active
    assert read_bag(tmp_path / "run").messages == []


def test_the_settings_are_every_rig_parameter_but_the_servos_typed() -> None:
    flat = {k: s.default for k, s in NODE_PARAMETERS.items()}
    settings = RigSettings.from_values(flat)  # type: ignore[arg-type]
    names = {f"rig.{name}" for name in vars(settings)}
    assert names == {k for k in NODE_PARAMETERS
                     if not k.startswith(("rig.servo.", "rig.live", "rig.sensors."))}
    assert isinstance(settings.max_catchup_steps, int) and settings.real_time_factor == 1.0


def test_a_sample_is_the_steppers_state_by_name_encoded_once_and_never_non_finite() -> None:
    from blade_rig_sim.bags.cdr import decode
    from blade_rig_sim.model.presets import preset
    from blade_rig_sim.rig.samples import SampleEncoder
    from blade_rig_sim.stepping.stepper import Stepper

    stepper = Stepper(preset("C"))
    stepper.advance(7)
    encoder = SampleEncoder(stepper.output_index, stepper.state_labels,
                            ("strip_1", "strip_2", "strip_3", "strip_4", "section"), DT_NS)
    q, out = stepper.current_state().tolist(), stepper.outputs().tolist()
    sample = encoder.sample(7, q, out)
    assert sample is not None and sample.stamp_ns == 7 * DT_NS
    assert sample.joints.position == [q[1], q[3]]  # β, φ by label
    assert [topic for topic, _ in sample.messages] == list(SAMPLE_TOPICS)
    msg = decode(sample.messages[0][1], cdr.JOINT_STATE)
    assert list(msg.name) == ["flap", "pitch"] and list(msg.position) == [q[1], q[3]]  # type: ignore[attr-defined]
    assert msg.header.stamp.nanosec == 7 * DT_NS  # type: ignore[attr-defined]
    assert encoder.sample(7, [*q[:-1], float("nan")], out) is None
