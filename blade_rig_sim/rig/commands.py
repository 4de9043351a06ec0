"""Command arbitration, one room: which stamped answers the rig takes, and when a delayed one acts.

A stamped pitch command (``/pitch_command_stamped``) names the state it answers by its header
stamp. :class:`StampRules` judges it against the last state published and the last answer
taken: a stamp between two steps answers no state; a later one than published is *future*;
the same again a *duplicate*; an older one *stale* (in lockstep anything but the state the rig
waits for). :class:`DelayLine` holds taken answers until their step when the rig runs with a
fixed command delay (``rig.command_delay_ms``). :class:`Judge` judges every command the rig is
given with them, and makes its findings (:mod:`.findings`); the session acts on what it takes.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from blade_rig_sim.bags import cdr
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.protocol import STAMPED_JOINTS
from blade_rig_sim.rig.findings import Tally
from blade_rig_sim.stepping.packing import checked_inputs

__all__ = ["MAX_COMMAND_BYTES", "REFUSALS", "DelayLine", "Judge", "StampRules", "Verdict",
           "stamped_from_cdr", "stamped_from_joint_state"]


#: The largest stamped command taken (one joint's JointState is about 100 bytes) [bytes].
MAX_COMMAND_BYTES = 4096

Verdict = Literal["take", "off_grid", "future", "duplicate", "stale"]


@dataclass
class StampRules:
    """The stamp rules of one run.

    ``dt_ns``: the step; ``lockstep``: answers only the state the rig waits for.
    """

    dt_ns: int
    lockstep: bool
    last_answered_ns: int = -1

    def judge(self, stamp_ns: int, last_published_ns: int) -> Verdict:
        """What a stamped command is, given the last state published.

        ``take`` marks it as the last answer.

        Parameters
        ----------
        stamp_ns : int
            The command's stamp [ns].
        last_published_ns : int
            The stamp of the last state published [ns].
        """
        if stamp_ns % self.dt_ns:
            return "off_grid"
        if stamp_ns > last_published_ns:
            return "future"
        if stamp_ns == self.last_answered_ns:
            return "duplicate"
        if stamp_ns < self.last_answered_ns or (self.lockstep and stamp_ns < last_published_ns):
            return "stale"
        return "take"

    def taken(self, stamp_ns: int) -> None:
        """Mark the state stamped ``stamp_ns`` [ns] as answered.

        Parameters
        ----------
        stamp_ns : int
            The answered state's stamp [ns].
        """
        self.last_answered_ns = stamp_ns

    def restart(self) -> None:
        """Sim time starts again at 0 (a reset): stamps start again too."""
        self.last_answered_ns = -1


@dataclass
class DelayLine:
    """Answers waiting for their step.

    The state's step plus ``delay_steps`` (free-running with ``rig.command_delay_ms``; arrival order
    is stamp order, so the earliest is first).
    """

    delay_steps: int
    dt_ns: int
    waiting: deque[tuple[int, float]] = field(default_factory=deque)

    def due_step(self, stamp_ns: int) -> int:
        """The step at which the answer to the state stamped ``stamp_ns`` acts.

        Parameters
        ----------
        stamp_ns : int
            The answered state's stamp [ns].
        """
        return stamp_ns // self.dt_ns + self.delay_steps

    def hold(self, step: int, theta: float) -> None:
        """Hold θ_cmd ``theta`` [rad] until step ``step``.

        Parameters
        ----------
        step : int
            The step at which it acts.
        theta : float
            The command θ_cmd [rad].
        """
        self.waiting.append((step, theta))

    def next_step(self) -> int | None:
        """The step at which the first waiting answer acts, or None."""
        return self.waiting[0][0] if self.waiting else None

    def release(self, step: int) -> list[float]:
        """The answers due at or before ``step``, in order.

        Parameters
        ----------
        step : int
            The step about to be taken.
        """
        out = []
        while self.waiting and self.waiting[0][0] <= step:
            out.append(self.waiting.popleft()[1])
        return out

    def clear(self) -> None:
        """Drop every held answer (the clock started again)."""
        self.waiting.clear()


def stamped_from_cdr(data: bytes) -> tuple[float, int]:
    """(θ_cmd [rad], stamp [ns]) of a stamped command as it arrives on the wire.

    The wire form is a JointState's CDR, bounded in size before it is decoded: a 100 000-name
    message is refused, not unpacked. Raises :class:`~blade_rig_sim.errors.InputError` (or
    :class:`~blade_rig_sim.errors.BagError`) saying why not.

    Parameters
    ----------
    data : bytes
        The JointState's CDR bytes.
    """
    if len(data) > MAX_COMMAND_BYTES:
        raise InputError(f"{len(data)} bytes, more than the {MAX_COMMAND_BYTES} a command may "
                         "have")
    msg: Any = cdr.decode(data, cdr.JOINT_STATE)
    stamp = msg.header.stamp
    return stamped_from_joint_state(msg.name, msg.position, stamp.sec, stamp.nanosec)


def stamped_from_joint_state(names: Sequence[str], positions: Sequence[float], sec: int,
                             nanosec: int) -> tuple[float, int]:
    """(θ_cmd [rad], stamp [ns]) of a stamped command (a JointState).

    Θ_cmd is the ``theta_cmd`` joint, the stamp a ``builtin_interfaces/Time`` (``nanosec`` below
    10⁹, as ROS defines it). Raises :class:`~blade_rig_sim.errors.InputError` saying why not.

    Parameters
    ----------
    names : sequence of str
        The message's joint names.
    positions : sequence of float
        Its positions.
    sec : int
        Whole seconds of its header stamp.
    nanosec : int
        Nanoseconds past ``sec``.
    """
    if not 0 <= nanosec < 1_000_000_000:
        raise InputError(f"stamp nanosec {nanosec} is not below 10⁹")
    try:
        theta = float(positions[list(names).index(STAMPED_JOINTS[0])])
    except (ValueError, IndexError):
        raise InputError(f"expected the joint {STAMPED_JOINTS[0]!r} with a position, got names "
                         f"{list(names)[:4]} and {len(positions)} position(s)") from None
    return theta, sec * 1_000_000_000 + nanosec


#: What :func:`stamped_from_cdr` raises for a command it refuses.
REFUSALS = (InputError, BagError)


class Judge:
    """What each command is: taken (and as what), or refused, ignored or counted, and why.

    Every finding goes through the run's :class:`~blade_rig_sim.rig.findings.Tally`; what is
    taken is returned for the session to act on (the servo, the law, the bag).

    Parameters
    ----------
    tally : Tally
        The run's counters and warnings.
    dt_ns : int
        The step [ns]: states are stamped on its multiples.
    lockstep : bool
        Whether the rig waits for each state's answer.
    limit_rad : float
        The servo's position limit [rad]; a command beyond it acts at it.
    delay_steps : int
        ``rig.command_delay_ms`` in steps: how long after its state an answer acts.
    """

    def __init__(self, tally: Tally, *, dt_ns: int, lockstep: bool, limit_rad: float,
                 delay_steps: int) -> None:
        self.tally, self.lockstep, self.limit_rad = tally, lockstep, limit_rad
        self.stamps = StampRules(dt_ns, lockstep)
        self.delay = DelayLine(delay_steps, dt_ns)

    def restart(self) -> None:
        """Sim time starts again at 0: no answer is waiting and no stamp has been answered."""
        self.stamps.restart()
        self.delay.clear()

    def swashplate(self, data: Sequence[float]) -> tuple[float, float, float] | None:
        """The law [θ0 rad, θs rad, Ω rad/s] a swashplate command sets, or None: refused.

        Parameters
        ----------
        data : sequence of float
            The command's [θ0 rad, θs rad, Ω rad/s] as it arrived.
        """
        values = list(data)
        try:
            if len(values) != 3:
                raise InputError(f"expected 3 values [θ0, θs, Ω], got {len(values)}")
            checked_inputs({"theta0_rad": values[0], "theta_s_rad": values[1],
                            "omega_radps": values[2]})
        except InputError as exc:
            self.tally.note("rejected", "swashplate command", what="swashplate command",
                            why=exc)
            return None
        return values[0], values[1], values[2]

    def unstamped(self, theta: float) -> float | None:
        """The θ_cmd [rad] an unstamped command acts as, or None: it cannot act.

        In lockstep it answers no state; free-running it must be finite (and acts at most at
        the servo's limit).

        Parameters
        ----------
        theta : float
            The command θ_cmd [rad] as it arrived.
        """
        if self.lockstep:
            self.tally.note("unstamped")
            return None
        return self.position(theta)

    def answers(self, stamp_ns: int, last_published_ns: int) -> bool:
        """Whether a command stamped ``stamp_ns`` answers a state the rig takes an answer for.

        If so the state is answered from now on; if not, the verdict is noted.

        Parameters
        ----------
        stamp_ns : int
            The command's stamp [ns].
        last_published_ns : int
            The stamp of the last state published [ns].
        """
        verdict = self.stamps.judge(stamp_ns, last_published_ns)
        if verdict != "take":
            self.tally.note(verdict, stamp_s=stamp_ns * 1e-9, last_s=last_published_ns * 1e-9,
                            dt_ns=self.stamps.dt_ns)
            return False
        self.stamps.taken(stamp_ns)
        return True

    def position(self, theta: float) -> float | None:
        """θ_cmd [rad] within the servo's limit, as its stop holds it; None if not finite.

        Beyond the limit it is noted (``saturated``) and acts at the limit: a lockstep answer
        still answers its state.

        Parameters
        ----------
        theta : float
            The command θ_cmd [rad] as it arrived.
        """
        if not math.isfinite(theta):
            self.tally.note("rejected", "pitch command", what="pitch command",
                            why="θ_cmd must be a finite number [rad]")
            return None
        limit = self.limit_rad
        if -limit <= theta <= limit:
            return theta
        self.tally.note("saturated", theta=theta, limit=limit)
        return max(-limit, min(limit, theta))

    def acts_now(self, theta: float, stamp_ns: int, step: int) -> bool:
        """Whether a taken answer acts at ``step``; if not it is held for its step.

        With ``rig.command_delay_ms`` it acts at its state's step + the delay; one that comes
        later (free-running) acts at once, noted as late. Lockstep moves on only after the
        answer, so there it is never late.

        Parameters
        ----------
        theta : float
            The command θ_cmd [rad], within the servo's limit.
        stamp_ns : int
            The stamp of the state it answers [ns].
        step : int
            The step about to be taken.
        """
        if not self.delay.delay_steps:
            return True
        due = self.delay.due_step(stamp_ns)
        if due > step:
            self.delay.hold(due, theta)
            return False
        self.tally.note("late")
        return True

    def decoded(self, decode: Callable[..., tuple[float, int]],
                *args: object) -> tuple[float, int] | None:
        """(θ_cmd [rad], stamp [ns]) of a stamped command ``decode(*args)``, or None: refused.

        Parameters
        ----------
        decode : callable
            Decodes the command (:func:`stamped_from_cdr` or :func:`stamped_from_joint_state`).
        *args : object
            What it decodes.
        """
        try:
            return decode(*args)
        except REFUSALS as exc:
            self.tally.note("rejected", "stamped pitch command", what="stamped pitch command",
                            why=exc)
            return None
