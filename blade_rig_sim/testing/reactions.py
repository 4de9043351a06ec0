"""What a run's bag says happened: the rig's events, and a controller's reaction to one.

Read from the bag the run recorded (its ``/blade_rig/events``, the pitch commands the rig took,
its ``/clock``), so that a test asserts on what the rig did, at the sim times it did it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.protocol import CLOCK, EVENTS_TOPIC, PITCH_COMMAND, STAMPED_COMMAND

__all__ = ["assert_reacted", "events_of", "reaction_s"]


def events_of(bag: Path) -> list[dict[str, Any]]:
    """The rig's events in a bag, in order (``{"event": …, "t_s": …, …}``).

    Parameters
    ----------
    bag : Path
        The run's bag.
    """
    found = []
    for m in Bag(bag).messages([EVENTS_TOPIC]):
        text: Any = cdr.decode(m.data, cdr.STRING)
        event = json.loads(text.data)
        if isinstance(event, dict):
            found.append(event)
    return found


def _matches(event: Mapping[str, Any], wanted: Mapping[str, Any]) -> bool:
    return all(event.get(k) == v for k, v in wanted.items())


def reaction_s(bag: Path, to: Mapping[str, Any], *, threshold_rad: float = 1e-3) -> float | None:
    """How long after the first event matching ``to`` the controller's command moved [s].

    From the event's sim time to the sim time the rig took the first pitch command that
    differs by more than ``threshold_rad`` from the last one before the event; None when the
    event never came or no command moved after it.

    Parameters
    ----------
    bag : Path
        The run's bag.
    to : mapping
        The event's fields (``{"event": "fault", "kind": "dropout", "phase": "start"}``).
    threshold_rad : float, optional
        How far a command must move to count [rad].
    """
    event = next((e for e in events_of(bag) if _matches(e, to)), None)
    if event is None:
        return None
    t_event = float(event["t_s"])
    base_ns: int | None = None
    before = math.nan
    for m in Bag(bag).messages([CLOCK.name, PITCH_COMMAND.name, STAMPED_COMMAND.name]):
        if m.topic == CLOCK.name:
            stamp: Any = cdr.decode(m.data, cdr.CLOCK)
            clock = stamp.clock
            base_ns = m.log_time_ns - (clock.sec * 1_000_000_000 + clock.nanosec)
            continue
        if base_ns is None:
            continue
        t_s = (m.log_time_ns - base_ns) * 1e-9
        msg: Any = cdr.decode(m.data, m.msgtype)
        value = float(msg.data if m.topic == PITCH_COMMAND.name else msg.position[0])
        if t_s < t_event - 1e-9:
            before = value
        elif math.isnan(before) or abs(value - before) > threshold_rad:
            return t_s - t_event
    return None


def assert_reacted(bag: Path, to: Mapping[str, Any], *, within_ms: float,
                   threshold_rad: float = 1e-3) -> float:
    """Fail unless the controller's command moved within ``within_ms`` of the event ``to``.

    Parameters
    ----------
    bag : Path
        The run's bag.
    to : mapping
        The event's fields (:func:`reaction_s`).
    within_ms : float
        The longest reaction allowed [ms of sim time].
    threshold_rad : float, optional
        How far a command must move to count [rad].

    Returns
    -------
    float
        The reaction [s].
    """
    took = reaction_s(bag, to, threshold_rad=threshold_rad)
    if took is None:
        raise AssertionError(f"no reaction to {dict(to)} in {bag}: the event never came, or no "
                             f"command moved by more than {threshold_rad:g} rad after it")
    if took * 1e3 > within_ms:
        raise AssertionError(f"the controller reacted to {dict(to)} after {took * 1e3:.1f} ms, "
                             f"not within {within_ms:g} ms")
    return took
