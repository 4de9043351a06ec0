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
        """Publish a sample.

        Parameters
        ----------
        sample : RigSample
            The step's streams.
        fresh : bool
            True at a new step; false for the last one again (a held or lockstep rig).
        """

    def diagnostics(self, report: Diagnostics) -> None:
        """Publish a diagnostics report.

        Parameters
        ----------
        report : Diagnostics
            The report.
        """

    def log(self, level: Level, text: str) -> None:
        """Log a line.

        Parameters
        ----------
        level : {"info", "warn", "error"}
            Its level.
        text : str
            The line.
        """

    def event(self, text: str) -> None:
        """An event of the run, for :data:`~blade_rig_sim.protocol.EVENTS_TOPIC`.

        Parameters
        ----------
        text : str
            The event as JSON.
        """

    def config(self, text: str) -> None:
        """The run's parameters after a change: every door announces through it.

        Published on :data:`~blade_rig_sim.protocol.CONFIG_TOPIC`.

        Parameters
        ----------
        text : str
            The parameters as one JSON object.
        """


@dataclass(frozen=True)
class Outcome:
    """The answer to a request (a service call, a parameter change)."""

    ok: bool
    message: str
