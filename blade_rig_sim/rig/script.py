"""A test's script of a run: what to change, and when, as the run goes.

Each :class:`Step` is a trigger and an action. The triggers: a sim time reached (:func:`at`), an
event of the rig's (:func:`on_event`, matched on its fields: ``on_event("fault", kind="dropout",
phase="start")``) or a condition on the run's state (:func:`when`, a callable given a
:class:`RunState`: ``when(lambda s: s.phi_pp_deg(1.0) < 0.5)``). The actions: faults added from
then on (``.add_faults([...])``, through ``rig.add_faults``: the list's others go on) or runtime
parameters set (``.set(airspeed_mps=13.0)``). Each step fires once, the first time its trigger
holds; :class:`Script` says which steps are due as the states and events come, and keeps what
fired when (:class:`Fired`).

A step acts through the rig's parameters, so it lands at the publish after the rig took the
request: its ``parameters`` or ``fault`` event in the bag has the exact sim time it acted at.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from blade_rig_sim.rig.faults import parse, text_of

__all__ = ["Action", "Fired", "RunState", "Script", "Step", "Trigger", "at", "on_event", "when"]


@dataclass
class RunState:
    """The run as a script sees it: the latest sample and a recent history of φ.

    The true state where the rig publishes it (sensors or faults set), else ``/joint_states``.
    """

    t_s: float = 0.0
    beta: float = 0.0
    phi: float = 0.0
    beta_dot: float = 0.0
    phi_dot: float = 0.0
    history: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=20_000))

    def note(self, t_s: float, position: Sequence[float], velocity: Sequence[float]) -> None:
        """A sample: sim time [s], (β, φ) [rad], (β', φ') [rad/s].

        Parameters
        ----------
        t_s : float
            Its sim time [s].
        position : sequence of float
            (β, φ) [rad].
        velocity : sequence of float
            (β', φ') [rad/s].
        """
        if self.history and t_s < self.history[-1][0]:  # a reset: a new run
            self.history.clear()
        self.t_s, (self.beta, self.phi) = t_s, (float(position[0]), float(position[1]))
        self.beta_dot, self.phi_dot = float(velocity[0]), float(velocity[1])
        self.history.append((t_s, self.phi))

    def phi_pp_deg(self, window_s: float) -> float:
        """φ's peak to peak over the last ``window_s`` of sim time [deg] (inf before a window).

        Parameters
        ----------
        window_s : float
            The window [s].
        """
        if not self.history or self.t_s - self.history[0][0] < window_s - 1e-9:
            return math.inf
        recent = [phi for t, phi in self.history if t >= self.t_s - window_s]
        return math.degrees(max(recent) - min(recent))


@dataclass(frozen=True)
class Trigger:
    """When a step fires: ``at`` a sim time, on an ``event`` matching ``match``, or ``when``."""

    at_s: float | None = None
    event: str | None = None
    match: tuple[tuple[str, Any], ...] = ()
    condition: Callable[[RunState], bool] | None = None
    name: str = ""

    def holds(self, state: RunState, event: Mapping[str, Any] | None) -> bool:
        """Whether it holds for ``state``, or for ``event`` (an event just seen).

        Parameters
        ----------
        state : RunState
            The run now.
        event : mapping or None
            An event of the rig's just seen, or None (a sample).
        """
        if self.event is not None:
            return event is not None and event.get("event") == self.event and all(
                event.get(k) == v for k, v in self.match)
        if event is not None:
            return False
        if self.at_s is not None:
            return state.t_s >= self.at_s
        return self.condition is not None and bool(self.condition(state))

    def add_faults(self, faults: Sequence[Mapping[str, Any]]) -> Step:
        """The step that adds ``faults`` (``rig.faults`` objects; times count from then).

        Parameters
        ----------
        faults : sequence of mapping
            The faults.
        """
        text = text_of([dict(f) for f in faults])
        parse(text)  # a bad list is refused here, in one line, before any run
        return Step(self, Action({"rig.add_faults": text}))

    def set(self, **parameters: Any) -> Step:
        """The step that sets runtime parameters (dots written ``__``).

        Parameters
        ----------
        **parameters
            The parameters' new values.
        """
        return Step(self, Action({k.replace("__", "."): v for k, v in parameters.items()}))


@dataclass(frozen=True)
class Action:
    """What a step does: runtime parameters set on the rig (faults added through one)."""

    parameters: Mapping[str, Any]

    def describe(self) -> str:
        """The action in a few words."""
        added = self.parameters.get("rig.add_faults")
        if added is not None:
            return "add faults " + ", ".join(f["kind"] for f in json.loads(str(added)))
        return "set " + ", ".join(f"{k} = {v}" for k, v in self.parameters.items())


@dataclass(frozen=True)
class Step:
    """One step of a script: its trigger and its action."""

    trigger: Trigger
    action: Action


@dataclass(frozen=True)
class Fired:
    """A step that fired: which, at what sim time it was seen to hold, and the rig's answer."""

    name: str
    action: str
    seen_at_s: float
    ok: bool
    message: str


def at(t_s: float) -> Trigger:
    """A trigger at the first state at or after sim time ``t_s``.

    Parameters
    ----------
    t_s : float
        The sim time [s].
    """
    return Trigger(at_s=float(t_s), name=f"at {t_s:g} s")


def on_event(event: str, **match: Any) -> Trigger:
    """A trigger on the rig's first event named ``event`` with these fields.

    Parameters
    ----------
    event : str
        The event's name (``fault``, ``parameters``, ``reset``, ``airspeed_held``).
    **match
        Fields it must have, with these values (``kind="dropout", phase="start"``).
    """
    words = ", ".join(f"{k}={v}" for k, v in match.items())
    return Trigger(event=event, match=tuple(match.items()),
                   name=f"on {event}" + (f" ({words})" if words else ""))


def when(condition: Callable[[RunState], bool], name: str = "") -> Trigger:
    """A trigger at the first state for which ``condition(state)`` is true.

    Parameters
    ----------
    condition : callable
        Given the :class:`RunState`; true to fire.
    name : str, optional
        What the condition is, for the result.
    """
    return Trigger(condition=condition, name=name or getattr(condition, "__name__", "when"))


class Script:
    """The steps of one run, each fired once, in their order.

    Parameters
    ----------
    steps : sequence of Step
        The steps.
    """

    def __init__(self, steps: Sequence[Step]) -> None:
        self.steps = tuple(steps)
        self.state = RunState()
        self._pending = list(self.steps)
        #: The steps that fired, in order.
        self.fired: list[Fired] = []

    @property
    def done(self) -> bool:
        """Whether every step has fired."""
        return not self._pending

    def sample(self, t_s: float, position: Sequence[float],
               velocity: Sequence[float]) -> list[Step]:
        """A sample of the run: the steps it makes due.

        Parameters
        ----------
        t_s : float
            Its sim time [s].
        position : sequence of float
            (β, φ) [rad].
        velocity : sequence of float
            (β', φ') [rad/s].
        """
        self.state.note(t_s, position, velocity)
        return self._due(None)

    def event(self, event: Mapping[str, Any]) -> list[Step]:
        """An event of the rig's: the steps it makes due.

        Parameters
        ----------
        event : mapping
            The event's JSON object.
        """
        return self._due(event)

    def _due(self, event: Mapping[str, Any] | None) -> list[Step]:
        due = [s for s in self._pending if s.trigger.holds(self.state, event)]
        self._pending = [s for s in self._pending if s not in due]
        return due

    def record(self, step: Step, ok: bool, message: str) -> None:
        """What the rig answered a step's action.

        Parameters
        ----------
        step : Step
            The step.
        ok : bool
            Whether the rig took it.
        message : str
            Its answer.
        """
        self.fired.append(Fired(step.trigger.name, step.action.describe(), self.state.t_s, ok,
                                message))
