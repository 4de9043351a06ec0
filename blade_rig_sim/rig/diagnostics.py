"""The rig's diagnostics, one room: what is counted over the run, what is measured over a
window (about a wall second, between two :meth:`Window.roll`), and the report's types.

Reading a window changes nothing; only :meth:`Window.roll` starts a new one, so an error path
can report without shortening the next report's window. The keys and meanings of a report are
:data:`blade_rig_sim.protocol.DIAGNOSTIC_KEYS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Status = Literal["ok", "warn", "error"]
#: φ moving less than this peak to peak within a window is "static" [rad].
MOTION_STATIC_PTP_RAD = 1e-6
#: A running rig is "behind" below this share of its real-time factor.
BEHIND_FRACTION = 0.9


@dataclass(frozen=True)
class Diagnostics:
    level: Status
    message: str
    values: dict[str, str]


@dataclass
class Counters:
    """What the rig counts over the whole run."""

    accepted: int = 0
    rejected: int = 0
    fallbacks: int = 0
    divergences: int = 0
    lockstep_timeouts: int = 0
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
        self.counts[min(max(int(seconds / self.BIN_S), 0), self.BINS - 1)] += 1

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile [s] (the upper edge of its bin); 0 without samples."""
        total = int(self.counts.sum())
        if total == 0:
            return 0.0
        k = int(np.searchsorted(np.cumsum(self.counts), math.ceil(q / 100 * total)))
        return (k + 1) * self.BIN_S


@dataclass
class Window:
    """What one report measures: from (wall time, steps, real time lost) at its start, the
    command latencies and the range of φ seen since; and the whole run's latencies."""

    wall0: float
    steps0: int = 0
    lost0: float = 0.0
    latency: list[float] = field(default_factory=list)
    phi_lo: float = math.inf
    phi_hi: float = -math.inf
    run_latency: LatencyHistogram = field(default_factory=LatencyHistogram)

    def roll(self, now: float, steps: int, lost_s: float) -> None:
        """Start a new window (the run's latencies stay)."""
        self.wall0, self.steps0, self.lost0 = now, steps, lost_s
        self.latency.clear()
        self.phi_lo, self.phi_hi = math.inf, -math.inf

    def note_phi(self, phi: float) -> None:
        self.phi_lo = min(self.phi_lo, phi)
        self.phi_hi = max(self.phi_hi, phi)

    def note_latency(self, seconds: float) -> None:
        self.latency.append(seconds)
        self.run_latency.add(seconds)

    def motion(self, diverged: bool) -> str:
        """``diverged``, ``unknown`` (no sample yet), ``static`` or ``oscillating``."""
        if diverged:
            return "diverged"
        if not math.isfinite(self.phi_lo):
            return "unknown"
        return "static" if self.phi_hi - self.phi_lo < MOTION_STATIC_PTP_RAD else "oscillating"

    def latency_percentiles(self, whole_run: bool) -> tuple[float, float]:
        """(p50, p99) command latency [s], of the window or of the whole run."""
        if whole_run:
            return self.run_latency.percentile(50), self.run_latency.percentile(99)
        lat = np.asarray(self.latency) if self.latency else np.zeros(1)
        return float(np.percentile(lat, 50)), float(np.percentile(lat, 99))
