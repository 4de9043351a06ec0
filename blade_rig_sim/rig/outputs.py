"""Where a session's results go, and what it answers a request with.

The ROS node implements :class:`RigOutputs` to put samples, diagnostics, events and the
configuration on topics; a test's collector implements it to look at them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

from blade_rig_sim.rig.diagnostics import Diagnostics
from blade_rig_sim.rig.samples import RigSample

__all__ = ["Level", "Outcome", "RigOutputs"]


#: A log line's level.
Level = Literal["info", "warn", "error"]


class RigOutputs(Protocol):
    """Where a session's results go (the ROS node, or a test's collector)."""

    def publish(self, sample: RigSample, *, fresh: bool) -> None:
        """A sample: ``fresh`` at a new step, else the last one again (hold, lockstep)."""

    def diagnostics(self, report: Diagnostics) -> None:
        """Publish a diagnostics report."""

    def log(self, level: Level, text: str) -> None:
        """Log ``text`` at ``level``."""

    def event(self, text: str) -> None:
        """An event of the run (JSON), for :data:`~blade_rig_sim.protocol.EVENTS_TOPIC`."""

    def config(self, text: str) -> None:
        """The run's parameters (JSON) after a change: every door announces through it.

        Published on :data:`~blade_rig_sim.protocol.CONFIG_TOPIC`.
        """


@dataclass(frozen=True)
class Outcome:
    """The answer to a request (a service call, a parameter change)."""

    ok: bool
    message: str
