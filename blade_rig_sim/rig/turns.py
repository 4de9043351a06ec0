"""Whose turn it is: the rig's or its controller's (lockstep, and the waits for a controller).

In lockstep, time moves one publish period at a time, and only once the state published last
is answered. Until a controller has ever answered, the last state is offered again every
:data:`HELLO_S` (a late controller still gets it); after that, a period left unanswered for
``rig.lockstep_timeout_s`` runs under the swashplate law. A state the bench lost or froze (a
sensor fault) cannot be answered and is not waited for. Free-running, sim time may be held at
0 until a controller appears (``rig.wait_for_controller_s``), and either way a run may end if
no controller answers within ``rig.first_answer_timeout_s``.

:class:`Turns` decides; it keeps no clock of its own (every method is given the wall time),
does no I/O and counts nothing: the session acts on its answers.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Literal

from blade_rig_sim.rig.parameters import RigSettings

__all__ = ["HELLO_S", "RECENT_PUBLISHES", "Move", "Turns"]


#: Until a lockstep controller first answers, the last sample is re-published this often [s].
HELLO_S = 0.1
#: Stamped states remembered for their command-to-state latency (4 s at 1 kHz).
RECENT_PUBLISHES = 4096

#: What a lockstep tick does: nothing yet, offer the last state again, or run the next period
#: (as answered; past a state no one could answer; or, timed out, under the swashplate law).
Move = Literal["wait", "hello", "advance", "unanswerable", "lockstep_timeout"]


@dataclass
class Turns:
    """The turn-taking of one run (a fresh one: the t = 0 state published, not yet answered).

    Parameters
    ----------
    lockstep : bool
        Whether time waits for each state's answer.
    answer_deadline : float or None
        The wall time [s] the run ends at if no controller has answered (or appeared) by then;
        None: never.
    controller_deadline : float or None
        While sim time is held at 0 for a controller to appear: the wall time [s] the wait
        ends; None: not waiting.
    """

    lockstep: bool
    answer_deadline: float | None = None
    controller_deadline: float | None = None
    #: A published state awaits its answer (lockstep).
    awaiting: bool = False
    #: The last state's ``/joint_states`` went out with its own stamp (not lost, not frozen).
    answerable: bool = True
    #: A controller has answered (or, free-running, appeared).
    ever_answered: bool = False
    #: The wall time of the last publish [s].
    last_publish_wall: float = 0.0
    #: The wall time of each recent publish by its stamp [ns → s].
    published: OrderedDict[int, float] = field(default_factory=OrderedDict)

    @classmethod
    def of(cls, settings: RigSettings, now: float) -> Turns:
        """The turns of a run.

        Parameters
        ----------
        settings : RigSettings
            The run's settings (lockstep, the waits and timeouts).
        now : float
            The wall time the run starts at [s].
        """
        wait, timeout = settings.wait_for_controller_s, settings.first_answer_timeout_s
        lockstep = settings.lockstep
        return cls(lockstep=lockstep, awaiting=lockstep,
                   answer_deadline=(now + timeout if timeout > 0 and (lockstep or wait > 0)
                                    else None),
                   controller_deadline=now + wait if wait > 0 and not lockstep else None)

    def overdue(self, now: float) -> bool:
        """Whether no controller answered by the answer deadline: the run ends.

        Parameters
        ----------
        now : float
            The wall time [s].
        """
        return self.answer_deadline is not None and now > self.answer_deadline

    def waited(self, now: float) -> float:
        """The wall time since the last publish [s].

        Parameters
        ----------
        now : float
            The wall time [s].
        """
        return now - self.last_publish_wall

    def next(self, now: float, timeout_s: float) -> Move:
        """What a lockstep tick does.

        ``hello`` counts as a publish (the next one is :data:`HELLO_S` later); the others that
        run a period leave its state unanswered until :meth:`published_state`.

        Parameters
        ----------
        now : float
            The wall time [s].
        timeout_s : float
            ``rig.lockstep_timeout_s``: how long a silent controller is waited for [s].
        """
        if self.awaiting and not self.answerable:
            self.awaiting = False
            return "unanswerable"
        if not self.awaiting:
            return "advance"
        if not self.ever_answered:
            if self.waited(now) <= HELLO_S:
                return "wait"
            self.last_publish_wall = now
            return "hello"
        if self.waited(now) <= timeout_s:
            return "wait"
        return "lockstep_timeout"

    def period_runs(self) -> None:
        """A lockstep period runs: its last state will await an answer."""
        self.awaiting = True

    def published_state(self, stamp_ns: int | None, now: float, answerable: bool) -> None:
        """A publish happened.

        Parameters
        ----------
        stamp_ns : int or None
            The state's stamp [ns]; None when there was none (it was not finite).
        now : float
            The wall time of the publish [s].
        answerable : bool
            Whether its ``/joint_states`` went out with its own stamp (not lost, not frozen).
        """
        self.last_publish_wall = now
        if stamp_ns is None:
            return
        self.answerable = answerable
        self.published[stamp_ns] = now
        if len(self.published) > RECENT_PUBLISHES:
            self.published.popitem(last=False)

    def answered(self) -> bool:
        """The state awaited is answered; whether one was awaited (lockstep moves on now)."""
        was, self.awaiting = self.awaiting, False
        return self.lockstep and was

    def first_answer(self) -> bool:
        """A controller answered: the deadline is met. Whether it is the first answer."""
        if self.ever_answered:
            return False
        self.ever_answered = True
        self.answer_deadline = None
        return True

    def controller(self, present: bool, now: float) -> Literal["", "appeared", "gave_up"]:
        """While sim time is held for a controller: does the clock start now, and why.

        Parameters
        ----------
        present : bool
            Whether a peer publishes pitch commands now.
        now : float
            The wall time [s].

        Returns
        -------
        str
            ``appeared`` when a peer publishes pitch commands, ``gave_up`` when the wait is
            over without one; empty while it goes on (or when not waiting).
        """
        if self.controller_deadline is None:
            return ""
        if present:
            self.answer_deadline = None
            verdict: Literal["", "appeared", "gave_up"] = "appeared"
        elif now >= self.controller_deadline:
            verdict = "gave_up"
        else:
            return ""
        self.controller_deadline = None
        return verdict

    def restart(self) -> None:
        """Sim time starts again at 0: the stamps remembered are of another segment."""
        self.published.clear()
