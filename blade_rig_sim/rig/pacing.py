"""Real-time-scaled pacing of the physics loop: how many steps are due, and what was lost.

Sim time advances in fixed steps of dt; wall time should advance dt / real_time_factor per
step. The pacer keeps an anchor (wall time, step count) and, at each tick, says how many steps
are due. After a machine stall it catches up at most ``max_catchup_steps`` per tick; when more
than that are due it re-anchors, drops the backlog and adds it to ``lost_s`` — the rig never
drifts silently. No ROS here: the node feeds it ``time.monotonic()``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from blade_rig_sim.errors import InputError

__all__ = ["Pacer"]


@dataclass
class Pacer:
    """Steps due per tick for a given real-time factor (0 = as fast as possible)."""

    dt: float
    real_time_factor: float = 1.0
    max_catchup_steps: int = 200
    as_fast_chunk: int = 100
    lost_s: float = 0.0
    reanchors: int = 0
    catchup_steps: int = 0
    _anchor_wall: float | None = None
    _anchor_steps: int = 0
    _lateness: list[float] = field(default_factory=list)

    def set_real_time_factor(self, factor: float, now: float, steps: int) -> None:
        """Change the real-time factor from step ``steps`` at wall time ``now`` [s].

        Parameters
        ----------
        factor : float
            The new real-time factor.
        now : float
            Wall time [s].
        steps : int
            The steps taken by then.
        """
        if not math.isfinite(factor) or factor < 0:
            raise InputError(f"real_time_factor must be finite and >= 0, got {factor}")
        self.real_time_factor = factor
        self.anchor(now, steps)

    def anchor(self, now: float, steps: int) -> None:
        """Restart the schedule from (now, steps): after a pause, a reset or a rate change.

        Parameters
        ----------
        now : float
            Wall time [s].
        steps : int
            The steps taken by then.
        """
        self._anchor_wall = now
        self._anchor_steps = steps

    @property
    def wall_per_step(self) -> float:
        """Wall seconds per step at the current factor; 0 as fast as possible."""
        return self.dt / self.real_time_factor if self.real_time_factor > 0 else 0.0

    def due(self, now: float, steps: int) -> int:
        """How many steps to take now, given the steps taken so far.

        Parameters
        ----------
        now : float
            Wall time [s].
        steps : int
            The steps taken so far.
        """
        if self.real_time_factor == 0:
            return self.as_fast_chunk
        if self._anchor_wall is None:
            self.anchor(now, steps)
        assert self._anchor_wall is not None
        per = self.wall_per_step
        target = self._anchor_steps + math.floor((now - self._anchor_wall) / per + 1e-9)
        backlog = target - steps
        if backlog <= 0:
            return 0
        # lateness of the oldest due step [s of wall time]
        self._lateness.append(now - (self._anchor_wall + (steps + 1 - self._anchor_steps) * per))
        if backlog > self.max_catchup_steps:
            dropped = backlog - self.max_catchup_steps
            self.lost_s += dropped * per
            self.reanchors += 1
            self.anchor(now, steps + self.max_catchup_steps)
            backlog = self.max_catchup_steps
        if backlog > 1:
            self.catchup_steps += backlog - 1
        return backlog

    def ahead(self, now: float, steps: int) -> bool:
        """Whether ``steps`` taken by ``now`` put sim time ahead of the scaled wall clock.

        Never, as fast as possible; lockstep waits for it as well as for answers.

        Parameters
        ----------
        now : float
            Wall time [s].
        steps : int
            The steps taken by then.
        """
        if self.real_time_factor == 0:
            return False
        if self._anchor_wall is None:
            self.anchor(now, 0)
        assert self._anchor_wall is not None
        return steps > self._anchor_steps + math.floor(
            (now - self._anchor_wall) / self.wall_per_step + 1e-9)

    def lateness_stats(self) -> tuple[float, float, float]:
        """(p50, p99, max) lateness [s] since :meth:`forget_lateness` (reading changes nothing)."""
        if not self._lateness:
            return 0.0, 0.0, 0.0
        arr = np.asarray(self._lateness)
        return float(np.percentile(arr, 50)), float(np.percentile(arr, 99)), float(arr.max())

    def forget_lateness(self) -> None:
        """Start a new window of lateness samples."""
        self._lateness.clear()
