"""The link from the sensors to ``/joint_states``: what a bus does to the messages on it.

A reading leaves the sensors once a publish. The transport faults acting (each a fault kind's
``transport`` effect, in the list's order) say after how many publish periods each copy of it
arrives: sent twice (duplication), held back behind the next one (reordering), delayed by a
random number of periods (delay jitter). :class:`Wire` delivers at each publish every copy that
is due, in the order they arrive: by due publish, then the longer delayed last (it was on its
way longest), then as sent; so unequal delays reorder messages as a real bus does. Each draw is
from the sensors' seeded generator: a run repeats.
"""

from __future__ import annotations

import copy
import heapq
from collections.abc import Callable
from typing import Any

import numpy as np

from blade_rig_sim.faces import with_parameters
from blade_rig_sim.rig.sensor_errors import Fields

__all__ = ["TransportEffect", "Wire", "delay_jitter", "duplicate", "reorder"]

#: Every transport effect's arguments, as each one's docstring states them.
_PARAMETERS = """
Parameters
----------
f : Fields
    The fault.
delays : list of int
    Each copy's delay [publish periods].
rng : numpy.random.Generator
    The draws' generator.
"""
_transport_effect = with_parameters(_PARAMETERS)


#: A transport fault's effect: ``(fault, each copy's delay [publish periods], generator)`` →
#: the copies' delays after it.
TransportEffect = Callable[[Fields, list[int], np.random.Generator], list[int]]


@_transport_effect
def duplicate(f: Fields, delays: list[int], rng: np.random.Generator) -> list[int]:
    """Each copy sent twice, back to back, with the fault's ``probability``."""
    p = float(f.get("probability"))
    return [d for d in delays for _ in range(2 if float(rng.random()) < p else 1)]


@_transport_effect
def reorder(f: Fields, delays: list[int], rng: np.random.Generator) -> list[int]:
    """Each copy held back one publish, behind the next message, with the ``probability``."""
    p = float(f.get("probability"))
    return [d + (1 if float(rng.random()) < p else 0) for d in delays]


@_transport_effect
def delay_jitter(f: Fields, delays: list[int], rng: np.random.Generator) -> list[int]:
    """Each copy delayed by a further 0 to ``max_periods`` publish periods, uniformly."""
    top = int(f.get("max_periods"))
    return [d + int(rng.integers(0, top + 1)) for d in delays]


class Wire:
    """The messages on their way: sent at one publish, delivered at a later one.

    Parameters
    ----------
    rng : numpy.random.Generator
        The transport faults' draws.
    """

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self._queue: list[tuple[int, int, int, Any]] = []
        self._publishes = self._sent = 0

    def restart(self) -> None:
        """Sim time starts again: nothing is on its way."""
        self._queue.clear()
        self._publishes = 0

    def pass_on(self, reading: Any, faults: list[tuple[Fields, TransportEffect]]) -> list[Any]:
        """What arrives at this publish, once ``reading`` is sent through ``faults``.

        Parameters
        ----------
        reading : object or None
            This publish's reading; None: none is sent (it was lost).
        faults : list of tuple
            The acting transport faults and their effects (:data:`TransportEffect`), each as
            (fault, effect), in the list's order.
        """
        now = self._publishes
        self._publishes += 1
        if reading is not None:
            delays = [0]
            for fault, effect in faults:
                delays = effect(fault, delays, self.rng)
            for d in delays:
                self._sent += 1
                heapq.heappush(self._queue, (now + d, d, self._sent,
                                             copy.copy(reading) if d else reading))
        out = []
        while self._queue and self._queue[0][0] <= now:
            out.append(heapq.heappop(self._queue)[-1])
        return out
