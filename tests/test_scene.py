"""The rig drawn: the scene's geometry and encodings (unit tests), and across processes the live
view's scene read by Foxglove's own npm client and validated against Foxglove's own schemas, the
scene and the section points in the rig's bag and in ``blade-rig record``'s, read by rosbags and
the MCAP readers."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from blade_rig_sim.analysis.sections import external_section
from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.analysis.summary import summarize
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.bags.writer import TYPESTORE
from blade_rig_sim.model.params import config_from_values, defaults
from blade_rig_sim.protocol import JOINT_STATES, PITCH_APPLIED, POINCARE, SCENE
from blade_rig_sim.rig.pictures import SectionClock
from blade_rig_sim.scene.foxglove import scene_update
from blade_rig_sim.scene.geometry import (
    Geometry,
    Pose,
    View,
    moving_parts,
    naca0012_outline,
    parts,
    transforms,
)
from blade_rig_sim.scene.markers import MARKER_ARRAY, MarkerScene, frame_poses
from tests.rig_harness import rig

JS = Path(__file__).resolve().parent / "js"
GEOMETRY = Geometry.of(config_from_values(defaults()).model)
VIEW = View(1_250_000_000, 0.05, -0.02, 0.03, [0.1, 0.12, 0.15, 0.25], 12.0, 1.5)


def expected_blade(beta: float, theta: float) -> np.ndarray:
    """The blade's orientation in the tunnel: about x by β, then about the turned y by θ."""
    return np.array([math.sin(beta / 2) * math.cos(theta / 2),
                     math.cos(beta / 2) * math.sin(theta / 2),
                     math.sin(beta / 2) * math.sin(theta / 2),
                     math.cos(beta / 2) * math.cos(theta / 2)])


# --- unit tests ----------------------------------------------------------------------------------
def test_the_outline_is_naca_0012_and_the_pitch_axis_is_where_table_1_puts_it() -> None:
    xz = np.array(naca0012_outline())
    assert xz[:, 0].min() == 0.0 and xz[:, 0].max() == 1.0
    assert 2 * xz[:, 1].max() == pytest.approx(0.12, abs=0.003)  # 12 % thick
    assert GEOMETRY.axis_chords == pytest.approx(0.30)  # ¼ c + 5 mm on a 0.1 m chord
    le = GEOMETRY.section_point(0.0, 0.0, 0.5)
    assert le == pytest.approx((-0.03, 0.5, 0.0))


def test_the_frames_turn_as_the_specification_signs_them() -> None:
    up = View(0, 0.1, 0.0, 0.0, [0.0] * 4, 10.0, 0.0)
    tip = frame_poses(up)["blade"].after(Pose((0.0, 0.5, 0.0))).position
    assert tip[2] == pytest.approx(0.5 * math.sin(0.1))  # flap β > 0 lifts the tip
    nose_up = View(0, 0.0, 0.02, 0.03, [0.0] * 4, 10.0, 0.0)
    le = frame_poses(nose_up)["blade"].after(Pose(GEOMETRY.section_point(0.0, 0.0, 0.0)))
    assert le.position[2] == pytest.approx(0.03 * math.sin(0.05))  # θ_con + φ > 0: nose up
    chain = transforms(VIEW)
    assert [(t.parent, t.child) for t in chain] == [
        ("tunnel", "flap_hinge"), ("flap_hinge", "pitch_servo"), ("pitch_servo", "blade")]
    np.testing.assert_allclose(frame_poses(VIEW)["blade"].orientation,
                               expected_blade(VIEW.beta, VIEW.theta_con + VIEW.phi), atol=1e-15)


def test_the_marker_array_is_the_type_stores_bytes_with_every_part() -> None:
    data = MarkerScene(GEOMETRY).encode(VIEW)
    array = TYPESTORE.deserialize_cdr(data, MARKER_ARRAY)
    assert bytes(TYPESTORE.serialize_cdr(array, MARKER_ARRAY)) == data
    markers = array.markers
    assert markers[0].action == 3  # DELETEALL, then the whole scene
    drawn = parts(GEOMETRY) + moving_parts(GEOMETRY, VIEW)
    assert len(markers) == 1 + len(drawn)
    assert {m.header.frame_id for m in markers} == {"tunnel"}
    assert all((m.header.stamp.sec, m.header.stamp.nanosec) == (1, 250_000_000) for m in markers)
    blade = markers[1]
    assert blade.type == 11 and len(blade.points) % 3 == 0
    q = blade.pose.orientation
    np.testing.assert_allclose([q.x, q.y, q.z, q.w],
                               expected_blade(VIEW.beta, VIEW.theta_con + VIEW.phi), atol=1e-15)
    assert any("tip α 14.3°" in m.text for m in markers)


def test_a_case_b_scene_has_no_freeplay_and_a_stalled_strip_shows() -> None:
    b = Geometry.of(config_from_values({**defaults(), "case": "B"}).model)
    ids = {p.entity for p in parts(b) + moving_parts(b, VIEW)}
    assert "freeplay_gap" not in ids and "gap_needle" not in ids
    update = scene_update(moving_parts(GEOMETRY, VIEW), VIEW.stamp_ns)
    tufts = {e["id"]: e["arrows"][0]["color"] for e in update["entities"] if "tuft" in e["id"]}
    assert tufts["tuft_4"]["r"] > tufts["tuft_1"]["r"]  # 14° is past the linear lift curve
    for entity in update["entities"]:
        assert entity["timestamp"] == {"sec": 1, "nsec": 250_000_000} and entity["frame_locked"]


def test_the_section_clock_finds_each_period_between_samples_and_after_a_reset() -> None:
    clock, omega, dt = SectionClock(), 2 * math.pi * 10.0, 1e-3
    points = []
    for k in range(1, 301):
        t = k * dt + 0.0003  # the period's multiples fall between samples
        found = clock.point(t, math.sin(3 * t), 3 * math.cos(3 * t), omega)
        points += [found] if found else []
    assert [round(p[0], 12) for p in points] == [round(0.1 * n, 12) for n in (1, 2, 3)]
    for tk, phi, _ in points:
        assert phi == pytest.approx(math.sin(3 * tk), abs=1e-9)  # the Hermite cubic
    clock.restart()
    again = [clock.point(k * dt + 0.0003, 0.0, 0.0, omega) for k in range(1, 120)]
    assert sum(p is not None for p in again) == 1  # t = 0.1 s once more


# --- across processes ----------------------------------------------------------------------------
FORCED = ("case:=C", "airspeed_mps:=12.0", "theta0_deg:=2.0", "theta_s_deg:=2.0", "freq_hz:=8.0",
          "rig.qos:=reliable")


def node_client(port: int, seconds: float) -> dict:
    assert shutil.which("node"), "Node.js is not installed (make installs it)"
    assert (JS / "node_modules/@foxglove/ws-protocol").is_dir(), "make installs tests/js"
    out = subprocess.run(["node", str(JS / "scene_client.mjs"), f"ws://127.0.0.1:{port}",
                          str(seconds)], capture_output=True, text=True, timeout=60 + seconds,
                         cwd=JS, check=False)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@pytest.mark.integration
def test_foxgloves_own_client_sees_a_valid_scene_that_follows_the_joints() -> None:
    from tests.test_live import live_rig

    with live_rig(*FORCED) as (_, ws_port, _):
        seen = node_client(ws_port, 4.0)
    assert seen["schemas"]["/blade_rig/scene"] == {"name": "foxglove.SceneUpdate",
                                                   "encoding": "json"}
    assert seen["schemas"]["/blade_rig/transforms"]["name"] == "foxglove.FrameTransforms"
    assert seen["invalid"] == []  # every message, against @foxglove/schemas
    assert seen["counts"]["/blade_rig/scene"] > 50 and seen["counts"]["/blade_rig/transforms"] > 50
    entities = {e["id"]: e for e in seen["entities"]}
    for i in range(1, 5):
        assert entities[f"strip_{i}"]["frame"] == "blade" and entities[f"strip_{i}"]["locked"]
        assert entities[f"strip_{i}"]["kinds"] == ["triangles"]
    assert {"flap_hinge", "pitch_axis", "freeplay_gap", "flow", "tuft_4", "gap_needle"} <= set(
        entities)
    joints = {j["stamp"]: j["position"] for j in seen["joints"]}
    pitch = {p["stamp"]: p["position"][0] for p in seen["pitch"]}
    matched = 0
    for frame in seen["transforms"]:
        if frame["stamp"] not in joints or frame["stamp"] not in pitch:
            continue
        beta, phi = joints[frame["stamp"]]
        f = frame["frames"]
        angle = {k: 2 * math.atan2(f[k]["rotation"][axis], f[k]["rotation"]["w"])
                 for k, axis in (("flap_hinge", "x"), ("pitch_servo", "y"), ("blade", "y"))}
        assert angle["flap_hinge"] == pytest.approx(beta, abs=1e-12)
        assert angle["pitch_servo"] == pytest.approx(pitch[frame["stamp"]], abs=1e-12)
        assert angle["blade"] == pytest.approx(phi, abs=1e-12)
        matched += 1
    assert matched > 50
    betas = [j[0] for j in joints.values()]
    assert max(betas) - min(betas) > 1e-3  # and the blade moved


@pytest.mark.integration
def test_the_scene_and_the_section_are_in_both_bags_and_the_analysis_is_unaffected(
        tmp_path: Path) -> None:
    with rig(*FORCED, "rig.record:=true", f"rig.bag_dir:={tmp_path}", "rig.bag_name:=own",
             "rig.duration_s:=3.0") as (proc, probe):
        assert probe.spin_until(lambda: proc.poll() is not None, 60), "the run did not end"
        assert proc.returncode == 0
    own = tmp_path / "own"
    bag = Bag(own)
    scenes = list(bag.messages([SCENE.name]))
    assert 80 <= len(scenes) <= 92  # 30 Hz of 3 s of sim time
    joints = {}
    for m in bag.messages([JOINT_STATES.name, PITCH_APPLIED.name]):
        js = cdr.decode(m.data, cdr.JOINT_STATE)
        key = (js.header.stamp.sec, js.header.stamp.nanosec)
        joints.setdefault(key, {})[m.topic] = list(js.position)
    for m in scenes:  # rosbags decodes each, and the blade is where the joints were
        array = TYPESTORE.deserialize_cdr(m.data, MARKER_ARRAY)
        blade = array.markers[1]
        stamp = (blade.header.stamp.sec, blade.header.stamp.nanosec)
        beta, phi = joints[stamp][JOINT_STATES.name]
        theta_con = joints[stamp][PITCH_APPLIED.name][0]
        q = blade.pose.orientation
        np.testing.assert_allclose([q.x, q.y, q.z, q.w],
                                   expected_blade(beta, theta_con + phi), atol=1e-12)
    file = bag.files[0].path  # the MCAP readers decode the scene from the bag's own schema
    with file.open("rb") as f:
        decoded = [msg for _, channel, _, msg in make_reader(
            f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[SCENE.name])]
    assert len(decoded) == len(scenes) and decoded[0].markers[0].action == 3

    rec = load_recording(own)  # the section points recorded are the analysis' own
    section = external_section(rec, transient_s=0.0)
    recorded = [cdr.decode(m.data, cdr.JOINT_STATE) for m in bag.messages([POINCARE.name])]
    t = np.array([p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in recorded])
    phi = np.array([p.position[0] for p in recorded])
    assert t.size >= 20 and np.allclose(np.diff(t), 1 / 8.0, atol=1e-9)
    shared = np.isin(np.round(section.t, 6), np.round(t, 6))
    assert shared.sum() >= t.size - 2
    np.testing.assert_allclose(np.sort(section.phi[shared]),
                               np.sort(phi[np.isin(np.round(t, 6), np.round(section.t, 6))]),
                               atol=1e-6)
    assert summarize(rec).as_dict()["class"] != "unknown"  # the analysis reads the bag as before


@pytest.mark.integration
def test_blade_rig_record_records_the_scene(tmp_path: Path) -> None:
    with rig(*FORCED) as (_, probe):
        assert probe.spin_until(lambda: len(probe.joints) > 50, 30)
        recorder = subprocess.Popen(
            [sys.executable, "-m", "blade_rig_sim", "record", SCENE.name, JOINT_STATES.name,
             "-o", str(tmp_path / "graph")],
            env=dict(os.environ, ROS_DOMAIN_ID=str(probe.node.context.get_domain_id())),
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # counted from when the recorder is on the graph: its start-up is no part of the run
        assert probe.spin_until(lambda: probe.node.count_subscribers(SCENE.name) > 0, 60)
        n = len(probe.joints)
        assert probe.spin_until(lambda: len(probe.joints) > n + 3000, 60)
        recorder.send_signal(signal.SIGINT)
        out, err = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, err
    report = json.loads(out)["topics"]
    assert report[SCENE.name]["written"] > 30
    first = next(iter(Bag(tmp_path / "graph").messages([SCENE.name])))
    assert first.msgtype == MARKER_ARRAY
    assert len(TYPESTORE.deserialize_cdr(first.data, MARKER_ARRAY).markers) > 10


def test_a_scene_is_drawn_without_foxglove(tmp_path: Path) -> None:
    from blade_rig_sim.analysis.scene_picture import plot_scene

    markers = TYPESTORE.deserialize_cdr(MarkerScene(GEOMETRY).encode(VIEW), MARKER_ARRAY).markers
    out = plot_scene(markers, tmp_path / "scene.png", "a test")
    assert out.stat().st_size > 20_000


def test_a_held_rig_offers_its_last_scene_again_but_no_clock_and_no_section_point() -> None:
    from tests.test_session import session

    rig, out, wall = session(case="A", airspeed_mps=30.0, rig__on_divergence="hold",
                             freq_hz=50.0, theta_s_deg=1.0, rig__scene_rate_hz=1000.0)
    for _ in range(2000):
        wall.advance(1e-3)
        rig.tick()
    assert rig.loop.halted and out.repeated
    assert any(s.section is not None for s in out.samples)  # points while it ran
    last = out.samples[-1]
    for again in out.repeated:
        topics = [t for t, _ in again.messages]
        assert "/clock" not in topics and POINCARE.name not in topics and again.section is None
        assert topics == [t for t, _ in last.messages if t not in ("/clock", POINCARE.name)]
        assert SCENE.name in topics  # the scene is the rig as it is: shown again
