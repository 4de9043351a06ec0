"""The diagnostics room on its own: a window's figures, its motion, the run's latencies."""

from __future__ import annotations

import pytest

from blade_rig_sim.rig.diagnostics import (
    MOTION_STATIC_PTP_RAD,
    LatencyHistogram,
    Window,
    run_summary,
    typed,
)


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


def test_the_final_report_has_numbers_as_numbers_and_a_summary_a_person_reads() -> None:
    values = {"sim_time_s": "12.000000", "real_time_factor_set": "0",
              "real_time_factor_achieved": "1.9238", "commands_accepted": "12001",
              "commands_rejected": "0", "commands_saturated": "0", "command_fallbacks": "0",
              "lockstep": "true", "lockstep_timeouts": "0", "command_latency_p50_ms": "0.081",
              "command_latency_p99_ms": "0.310", "recorded_messages": "60005",
              "ended": "duration", "ended_at_s": "12.000000", "motion": "oscillating",
              "qos_incompatible_last": "", "lateness_max_ms": "nan"}
    out = typed(values)
    assert out["commands_accepted"] == 12001 and isinstance(out["commands_accepted"], int)
    assert out["real_time_factor_achieved"] == 1.9238 and out["lockstep"] is True
    assert out["qos_incompatible_last"] is None and out["motion"] == "oscillating"
    assert out["lateness_max_ms"] is None  # JSON holds no NaN
    lines = run_summary(values)
    assert lines[0] == ("the run ended (duration) at t = 12.000 s, real-time factor 1.92 (set 0: "
                        "as fast as possible), lockstep")
    assert lines[1].startswith("commands: 12001 accepted, 0 rejected, 0 saturated, 0 fallbacks")
    assert lines[2] == "recorded 60005 messages"
