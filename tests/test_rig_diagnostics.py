"""The diagnostics room on its own: a window's figures, its motion, the run's latencies."""

from __future__ import annotations

import pytest

from blade_rig_sim.rig.diagnostics import MOTION_STATIC_PTP_RAD, LatencyHistogram, Window


def test_a_window_measures_until_it_is_rolled_and_the_run_keeps_its_latencies() -> None:
    w = Window(wall0=10.0)
    assert w.motion(diverged=False) == "unknown" and w.latency_percentiles(False) == (0.0, 0.0)
    w.note_phi(0.01)
    w.note_phi(0.01 + MOTION_STATIC_PTP_RAD / 2)
    assert w.motion(diverged=False) == "static" and w.motion(diverged=True) == "diverged"
    w.note_phi(0.02)
    assert w.motion(diverged=False) == "oscillating"
    for ms in (1.0, 2.0, 3.0):
        w.note_latency(ms * 1e-3)
    assert w.latency_percentiles(False)[0] == pytest.approx(2e-3)
    assert w.motion(diverged=False) == "oscillating"  # reading changed nothing
    w.roll(11.0, 1000, 0.5)
    assert (w.wall0, w.steps0, w.lost0) == (11.0, 1000, 0.5)
    assert w.motion(diverged=False) == "unknown" and w.latency_percentiles(False) == (0.0, 0.0)
    assert w.latency_percentiles(True)[1] == pytest.approx(3e-3, abs=2 * LatencyHistogram.BIN_S)


def test_the_run_histogram_is_bounded_and_its_percentiles_are_bin_edges() -> None:
    h = LatencyHistogram()
    assert h.percentile(50) == 0.0
    for s in (5e-6, 1e-3, 7.0):  # 7 s lands in the last bin: memory stays bounded
        h.add(s)
    assert h.percentile(0) == pytest.approx(h.BIN_S)
    assert h.percentile(100) == pytest.approx(h.BINS * h.BIN_S)
