"""The rig's diagnostics, one room.

What is counted over the run, what is measured over a window (about a wall second, between two
:meth:`Window.roll`), and the report's types.

Reading a window changes nothing; only :meth:`Window.roll` starts a new one, so an error path
can report without shortening the next report's window. The keys and meanings of a report are
:data:`~blade_rig_sim.protocol.DIAGNOSTIC_KEYS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from blade_rig_sim.rig.pacing import Pacer

__all__ = ["BEHIND_FRACTION", "MOTION_STATIC_PTP_RAD", "Counters", "Diagnostics",
           "LatencyHistogram", "RunState", "Status", "Window", "report", "run_summary", "typed"]


Status = Literal["ok", "warn", "error"]
#: φ moving less than this peak to peak within a window is "static" [rad].
MOTION_STATIC_PTP_RAD = 1e-6
#: A running rig is "behind" below this share of its real-time factor.
BEHIND_FRACTION = 0.9


@dataclass(frozen=True)
class Diagnostics:
    """One diagnostics report: a level, a line, and its values as text."""

    level: Status
    message: str
    values: dict[str, str]


@dataclass
class Counters:
    """What the rig counts over the whole run."""

    accepted: int = 0
    rejected: int = 0
    saturated: int = 0  # pitch commands beyond the servo's limit, acted on at the limit
    fallbacks: int = 0
    divergences: int = 0
    lockstep_timeouts: int = 0
    unanswerable_states: int = 0  # lockstep: states the bench dropped or froze, not waited for
    parameter_refusals: int = 0
    stale_commands: int = 0  # stamped: older than the state the rig waits for or last took
    duplicate_commands: int = 0  # stamped: a second answer to one state
    future_commands: int = 0  # stamped: a state not yet published
    unstamped_in_lockstep: int = 0  # Float64 commands cannot answer a lockstep state
    late_commands: int = 0  # stamped, free-running: arrived after rig.command_delay_ms
    qos_incompatible: int = 0  # peers whose QoS cannot match the rig's endpoints


class LatencyHistogram:
    """Command latencies of a whole run in 10 µs bins up to 1 s (bounded memory, any length)."""

    BIN_S = 1e-5
    BINS = 100_000

    def __init__(self) -> None:
        self.counts = np.zeros(self.BINS, dtype=np.int64)

    def add(self, seconds: float) -> None:
        """Count one latency of ``seconds`` [s]; beyond the last bin in the last.

        Parameters
        ----------
        seconds : float
            The latency [s].
        """
        self.counts[min(max(int(seconds / self.BIN_S), 0), self.BINS - 1)] += 1

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile [s] (the upper edge of its bin); 0 without samples.

        Parameters
        ----------
        q : float
            The percentile, 0 to 100.
        """
        total = int(self.counts.sum())
        if total == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), math.ceil(q / 100 * total)))
        return (k + 1) * self.BIN_S


@dataclass
class Window:
    """What one report measures.

    From (wall time, steps, real time lost) at its start, the command latencies and the range of φ
    seen since; and the whole run's latencies.
    """

    wall0: float
    steps0: int = 0
    lost0: float = 0.0
    latency: list[float] = field(default_factory=list)
    phi_lo: float = math.inf
    phi_hi: float = -math.inf
    run_latency: LatencyHistogram = field(default_factory=LatencyHistogram)

    def roll(self, now: float, steps: int, lost_s: float) -> None:
        """Start a new window (the run's latencies stay).

        Parameters
        ----------
        now : float
            The wall time the window starts at [s].
        steps : int
            The steps taken by then.
        lost_s : float
            The real time lost to stalls by then [s] (the pacer's count).
        """
        self.wall0, self.steps0, self.lost0 = now, steps, lost_s
        self.latency.clear()
        self.phi_lo, self.phi_hi = math.inf, -math.inf

    def note_phi(self, phi: float) -> None:
        """Widen the window's range of φ [rad].

        Parameters
        ----------
        phi : float
            A sample's φ [rad].
        """
        self.phi_lo = min(self.phi_lo, phi)
        self.phi_hi = max(self.phi_hi, phi)

    def note_latency(self, seconds: float) -> None:
        """Count one command latency [s] in the window and the run.

        Parameters
        ----------
        seconds : float
            The latency [s].
        """
        self.latency.append(seconds)
        self.run_latency.add(seconds)

    def motion(self, diverged: bool) -> str:
        """``diverged``, ``unknown`` (no sample yet), ``static`` or ``oscillating``.

        Parameters
        ----------
        diverged : bool
            Whether the run has diverged.
        """
        if diverged:
            return "diverged"
        if not math.isfinite(self.phi_lo):
            return "unknown"
        return "static" if self.phi_hi - self.phi_lo < MOTION_STATIC_PTP_RAD else "oscillating"

    def latency_percentiles(self, whole_run: bool) -> tuple[float, float]:
        """(p50, p99) command latency [s], of the window or of the whole run.

        Parameters
        ----------
        whole_run : bool
            Of the whole run rather than the window.
        """
        if whole_run:
            return self.run_latency.percentile(50), self.run_latency.percentile(99)
        lat = np.asarray(self.latency) if self.latency else np.zeros(1)
        return float(np.percentile(lat, 50)), float(np.percentile(lat, 99))


@dataclass(frozen=True)
class RunState:
    """What a report reads of the session at one moment, besides its pacer, window and counters."""

    now: float  # wall time [s]
    dt: float  # step [s]
    steps: int  # the stepper's step count (since the last reset)
    sim_time_s: float
    run_steps: int  # steps taken in all, across resets
    run_wall0: float  # wall time the run's clock started [s]
    airspeed_mps: float
    paused: bool
    halted: bool
    finished: bool
    ended: str  # how the run ended (:data:`~blade_rig_sim.protocol.ENDINGS`), "" while it runs
    ended_at_s: float
    lockstep: bool
    waiting_for_controller: bool
    external: bool  # an external command acts
    motion: str  # :meth:`Window.motion`
    recording: bool
    recorded_messages: int
    recording_error: str
    last_qos_problem: str


def _status(s: RunState, pacer: Pacer, window: Window, achieved: float) -> tuple[Status, str]:
    """The report's level and one-line message, the worst condition first."""
    running = not (s.paused or s.halted or s.finished or s.lockstep or s.waiting_for_controller)
    rtf = pacer.real_time_factor
    if s.motion == "diverged":
        return "error", "run diverged"
    if s.recording_error:
        return "error", f"recording stopped: {s.recording_error}"
    if running and s.steps == window.steps0:
        return "warn", "not stepping although running"
    if pacer.lost_s > window.lost0:
        return "warn", (f"lost {pacer.lost_s - window.lost0:.3f} s of real time to stalls "
                        f"({pacer.lost_s:.3f} s in all)")
    if running and rtf > 0 and achieved < BEHIND_FRACTION * rtf:
        return "warn", f"behind: real-time factor {achieved:.3f} of {rtf:g}"
    if s.waiting_for_controller:
        return "ok", "waiting for a controller"
    return "ok", "paused" if s.paused else "running"


def report(s: RunState, pacer: Pacer, window: Window, c: Counters, *,
           whole_run: bool = False) -> Diagnostics:
    """The state of the rig over the current window (timing, commands, motion).

    With ``whole_run`` the achieved real-time factor and the command latency are the run's. Pure:
    reading changes nothing.

    Parameters
    ----------
    s : RunState
        The run's state now.
    pacer : Pacer
        The run's pacing (its stalls).
    window : Window
        The current window.
    c : Counters
        The run's counters.
    whole_run : bool, optional
        The achieved real-time factor and the latency of the whole run.
    """
    achieved = (s.steps - window.steps0) * s.dt / max(s.now - window.wall0, 1e-9)
    if whole_run:
        achieved = s.run_steps * s.dt / max(s.now - s.run_wall0, 1e-9)
    level, message = _status(s, pacer, window, achieved)
    p50, p99, worst = pacer.lateness_stats()
    lat50, lat99 = window.latency_percentiles(whole_run)
    return Diagnostics(level, message, {
        "sim_time_s": f"{s.sim_time_s:.6f}",
        "real_time_factor_set": f"{pacer.real_time_factor:g}",
        "real_time_factor_achieved": f"{achieved:.4f}",
        "lateness_p50_ms": f"{p50 * 1e3:.3f}",
        "lateness_p99_ms": f"{p99 * 1e3:.3f}",
        "lateness_max_ms": f"{worst * 1e3:.3f}",
        "catchup_steps": str(pacer.catchup_steps),
        "reanchors": str(pacer.reanchors),
        "real_time_lost_s": f"{pacer.lost_s:.6f}",
        "commands_accepted": str(c.accepted),
        "commands_rejected": str(c.rejected),
        "commands_saturated": str(c.saturated),
        "command_fallbacks": str(c.fallbacks),
        "parameter_refusals": str(c.parameter_refusals),
        "command_source": "external" if s.external else "swashplate",
        "motion": s.motion,
        "paused": str(s.paused).lower(),
        "airspeed_mps": f"{s.airspeed_mps:g}",
        "recording": str(s.recording).lower(),
        "recorded_messages": str(s.recorded_messages),
        "lockstep": str(s.lockstep).lower(),
        "lockstep_timeouts": str(c.lockstep_timeouts),
        "unanswerable_states": str(c.unanswerable_states),
        "command_latency_p50_ms": f"{lat50 * 1e3:.3f}",
        "command_latency_p99_ms": f"{lat99 * 1e3:.3f}",
        "stale_commands": str(c.stale_commands),
        "duplicate_commands": str(c.duplicate_commands),
        "future_commands": str(c.future_commands),
        "unstamped_in_lockstep": str(c.unstamped_in_lockstep),
        "late_commands": str(c.late_commands),
        "qos_incompatible": str(c.qos_incompatible),
        "qos_incompatible_last": s.last_qos_problem,
        "ended": s.ended,
        "ended_at_s": f"{s.ended_at_s:.6f}" if s.ended else "",
    })


def typed(values: Mapping[str, str]) -> dict[str, object]:
    """A report's values as JSON types (a DiagnosticStatus carries only strings).

    Numbers become numbers (one that is not finite null), ``true``/``false`` booleans, an
    empty value null, and the rest stays text.

    Parameters
    ----------
    values : mapping
        A report's values.
    """
    out: dict[str, object] = {}
    for key, text in values.items():
        if text in ("true", "false"):
            out[key] = text == "true"
        elif text == "":
            out[key] = None
        else:
            try:
                number = float(text)
            except ValueError:
                out[key] = text
                continue
            out[key] = int(text) if text.lstrip("-").isdigit() else (
                number if math.isfinite(number) else None)
    return out


def run_summary(values: Mapping[str, str]) -> list[str]:
    """A whole-run report in a few lines for a person.

    How the run ended, its pace, its commands and its recording.

    Parameters
    ----------
    values : mapping
        A report's values.
    """
    v = values
    ended = (f"ended ({v['ended']}) at t = {float(v['ended_at_s']):.3f} s" if v.get("ended")
             else f"stopped at t = {float(v['sim_time_s']):.3f} s")
    fastest = ": as fast as possible" if v["real_time_factor_set"] == "0" else ""
    lockstep = ", lockstep" if v.get("lockstep") == "true" else ""
    pace = (f"real-time factor {float(v['real_time_factor_achieved']):.3g} (set "
            f"{v['real_time_factor_set']}{fastest}){lockstep}")
    counts = ", ".join(f"{v[k]} {label}" for k, label in (
        ("commands_accepted", "accepted"), ("commands_rejected", "rejected"),
        ("commands_saturated", "saturated"), ("command_fallbacks", "fallbacks"),
        ("lockstep_timeouts", "lockstep timeouts")) if k in v)
    return [f"the run {ended}, {pace}",
            f"commands: {counts}; latency p50 {v.get('command_latency_p50_ms', '–')} ms, "
            f"p99 {v.get('command_latency_p99_ms', '–')} ms",
            f"recorded {v.get('recorded_messages', '0')} messages"]
