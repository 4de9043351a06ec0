"""A test's script of a run: what to change, and when, as the run goes.

Each :class:`Step` is a trigger and an action. The triggers: a sim time reached (:func:`at`), an
event of the rig's (:func:`on_event`, matched on its fields: ``on_event("fault", kind="dropout",
phase="start")``) or a condition on the run's state (:func:`when`, a callable given a
:class:`RunState`: ``when(lambda s: s.phi_pp_deg(1.0) < 0.5)``). The actions: faults added from
then on (``.add_faults([...])``, through ``rig.add_faults``: the list's others go on) or runtime
parameters set (``.set(airspeed_mps=13.0)``). Each step fires once, the first time its trigger
holds; :class:`Script` says which steps are due as the states and events come, and keeps what
fired when (:class:`Fired`). A run sheet's line writes the same steps as data
(:func:`timeline`): ``{at_s: 4.0, set: {airspeed_mps: 12.0}}``, ``{on_event: {event: fault,
kind: dropout, phase: start}, add_faults: [...]}``.

A step acts through the rig's parameters, so it lands at the publish after the rig took the
request: its ``parameters`` or ``fault`` event in the bag has the exact sim time it acted at.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.parameter_files import flatten
from blade_rig_sim.rig.faults import parse, text_of
from blade_rig_sim.rig.parameters import ALL_PARAMETERS

__all__ = ["MAX_STEPS", "Action", "Fired", "RunState", "Script", "Step", "Trigger", "at",
           "on_event", "timeline", "when"]

#: The most steps one run's script takes.
MAX_STEPS = 64
_FAULT_LISTS = ("rig.faults", "rig.add_faults")  # parameters that take a list of faults
_TRIGGERS, _ACTIONS = {"at_s", "on_event"}, {"set", "add_faults"}  # a timeline entry's keys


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
        start = self.t_s - window_s
        recent = list(itertools.takewhile(lambda s: s[0] >= start, reversed(self.history)))
        phis = [phi for _, phi in recent]  # the window alone, from the newest back: not the
        return math.degrees(max(phis) - min(phis))  # whole history at every sample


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
        return Step(self, Action.of({"rig.add_faults": [dict(f) for f in faults]}))

    def set(self, **parameters: Any) -> Step:
        """The step that sets runtime parameters (dots written ``__``).

        Parameters
        ----------
        **parameters
            The parameters' new values.
        """
        return Step(self, Action.of({k.replace("__", "."): v for k, v in parameters.items()}))


@dataclass(frozen=True)
class Action:
    """What a step does: runtime parameters set on the rig (faults added through one)."""

    parameters: Mapping[str, Any]

    @classmethod
    def of(cls, parameters: Mapping[str, Any], where: str = "script") -> Action:
        """Runtime parameters checked as the rig declares them, before any run starts.

        A fault list (``rig.faults``, ``rig.add_faults``) may be given as the list itself.

        Parameters
        ----------
        parameters : mapping
            Dotted parameter names and their values.
        where : str, optional
            What names the step in an error.

        Raises
        ------
        InputError
            In one line, naming the parameter: one the rig does not have or does not change
            as it runs, or a value it would refuse.
        """
        if not parameters:
            raise InputError(f"{where}: sets nothing")
        checked: dict[str, Any] = {}
        for key, value in parameters.items():
            spec = ALL_PARAMETERS.get(key)
            if spec is None or not spec.runtime:
                raise InputError(f"{where}: {key} is not a parameter the rig changes as it runs")
            listed = key in _FAULT_LISTS and isinstance(value, list)
            try:
                checked[key] = spec.validate(text_of(value) if listed else value)
            except ConfigError as exc:
                raise InputError(f"{where}: {exc}") from None
            if key in _FAULT_LISTS:
                parse(str(checked[key]))  # a bad list is refused here, in one line
        return cls(checked)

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


def timeline(entries: object, where: str) -> tuple[Step, ...]:
    """A run sheet's ``timeline``: its steps, each checked, in one line for anything amiss.

    Each entry has one trigger, ``at_s`` (a sim time [s]) or ``on_event`` (the event's name
    and the fields it must have), and one action, ``set`` (runtime parameters, nested or
    dotted) or ``add_faults`` (a ``rig.faults`` list, its times counted from then).

    Parameters
    ----------
    entries : object
        The line's ``timeline``, as YAML gives it.
    where : str
        What names the line in an error.
    """
    if not isinstance(entries, list) or not 0 < len(entries) <= MAX_STEPS:
        raise InputError(f"{where}: a list of 1 to {MAX_STEPS} steps")
    steps = []
    for i, entry in enumerate(entries, 1):
        here = f"{where}[{i}]"
        keys = set(entry) if isinstance(entry, dict) else set()
        if not isinstance(entry, dict) or len(keys) != 2 or not (
                len(keys & _TRIGGERS) == 1 and len(keys & _ACTIONS) == 1):
            raise InputError(f"{here}: one of at_s or on_event, and one of set or add_faults")
        if "at_s" in entry:
            t_s = entry["at_s"]
            if isinstance(t_s, bool) or not isinstance(t_s, int | float) or not (
                    math.isfinite(t_s) and t_s >= 0):
                raise InputError(f"{here}: at_s must be a sim time, a number >= 0 [s]")
            trigger = at(t_s)
        else:
            match = entry["on_event"]
            if not (isinstance(match, dict) and isinstance(match.get("event"), str)
                    and all(isinstance(k, str) for k in match)):
                raise InputError(f"{here}: on_event is a mapping with the event's name (event) "
                                 "and the fields it must have")
            trigger = on_event(**match)
        if "set" in entry:
            if not isinstance(entry["set"], dict):
                raise InputError(f"{here}: set is a mapping of runtime parameters")
            steps.append(Step(trigger, Action.of(flatten(entry["set"]), here)))
        elif not isinstance(entry["add_faults"], list):
            raise InputError(f"{here}: add_faults is a list of faults, as rig.faults")
        else:
            steps.append(Step(trigger, Action.of({"rig.add_faults": entry["add_faults"]}, here)))
    return tuple(steps)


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
