"""The figures say what they show: one unit convention, a scaled spectrum, no silent blanks."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from blade_rig_sim.analysis.plots import (
    amplitude_spectrum,
    figure_note,
    plot_recording,
    section_note,
)
from blade_rig_sim.analysis.signals import Recording, load_recording
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.simulate import simulate
from blade_rig_sim.tools.cli import main

EPOCH_NS = 1_700_000_000 * 10**9


@pytest.mark.parametrize("amplitude", [0.035, 2.0])
def test_a_sine_of_amplitude_a_shows_a_peak_of_a(amplitude: float) -> None:
    dt, f0 = 1e-3, 12.5  # 12.5 Hz on the 0.1 Hz grid of a 10 s record: no scalloping
    t = np.arange(10_000) * dt
    freq, spectrum = amplitude_spectrum(amplitude * np.sin(2 * math.pi * f0 * t) + 0.3, dt)
    peak = int(np.argmax(spectrum))
    assert freq[peak] == pytest.approx(f0) and spectrum[peak] == pytest.approx(amplitude, rel=1e-3)
    assert spectrum[0] < 1e-6 * amplitude  # the mean is removed


def _notes(folder: Path) -> dict[str, str]:
    return {p.stem: figure_note(p) for p in folder.glob("*.png")}


def test_a_section_without_points_says_why_on_the_figure(tmp_path: Path) -> None:
    """A 5 s run inside the 10 s transient: both sections empty, and each figure says so."""
    cfg = preset("A", airspeed_mps=14.0, theta_s_deg=1.0, freq_hz=10.0, initial__phi_rad=0.01)
    rec = Recording.from_trajectory(simulate(cfg, 5.0))
    plot_recording(rec, tmp_path)
    notes = _notes(tmp_path)
    for name in ("poincare_external", "poincare_internal"):
        assert notes[name].startswith("no section points: the run is 5 s long"), name
    assert notes["time_history"] == "" and notes["spectra"] == ""
    assert section_note(12, rec, 10.0) == ""


def test_analyze_says_in_its_json_which_figures_are_empty_and_why(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = preset("A", airspeed_mps=14.0, initial__phi_rad=0.01)
    run = simulate(cfg, 5.0).save_npz(tmp_path / "short.npz")
    assert main(["analyze", str(run), "--out", str(tmp_path / "out"), "--no-lyapunov"]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert any(w.startswith("poincare_internal.png: no section points: the run is 5 s long")
               for w in summary["warnings"])
    assert "poincare_internal.png: no section points" in capsys.readouterr().err


def test_a_controller_run_marks_its_switch_on(tmp_path: Path) -> None:
    """The first pitch command's sim time, from a bag: where the time history draws its line."""
    with BagWriter(tmp_path / "run") as bag:
        bag.add_topic("/joint_states", cdr.JOINT_STATE)
        bag.add_topic("/pitch_command", cdr.FLOAT64)
        for k in range(3000):  # 3 s at 1 kHz, a slow pitch oscillation
            sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
            phi = 0.01 * math.sin(2 * math.pi * k / 1000)
            bag.write("/joint_states", EPOCH_NS + k * 1_000_000, cdr.joint_state(
                sec, nsec, ["flap", "pitch"], [0.0, phi], [0.0, 0.0], [0.0, 0.0]))
            if k >= 1250:
                bag.write("/pitch_command", EPOCH_NS + k * 1_000_000 + 500, cdr.float64(0.0))
    rec = load_recording(tmp_path / "run")
    assert rec.commanded and rec.commanded_from_s == pytest.approx(1.251)
    assert Recording.from_trajectory(simulate(preset("A"), 0.1)).commanded_from_s is None


def test_the_paper_report_shows_its_progress_when_asked(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from blade_rig_sim.report.paper import build

    build(tmp_path, quick=True, only=["fig2"], progress=True)
    assert "paper" in capsys.readouterr().err  # tqdm's bar, on standard error
    build(tmp_path, quick=True, only=["fig2"])
    assert capsys.readouterr().err == ""  # silent unless asked (the verb asks on a terminal)
