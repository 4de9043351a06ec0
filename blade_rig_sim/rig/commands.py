"""Command arbitration, one room: which stamped answers the rig takes, and when a delayed one acts.

A stamped pitch command (``/pitch_command_stamped``) names the state it answers by its header
stamp. :class:`StampRules` judges it against the last state published and the last answer
taken: a stamp between two steps answers no state; a later one than published is *future*;
the same again a *duplicate*; an older one *stale* (in lockstep anything but the state the rig
waits for). :class:`DelayLine` holds taken answers until their step when the rig runs with a
fixed command delay (``rig.command_delay_ms``). Pure: no clock, no I/O; the session acts on the
verdicts (counts, warnings, the servo).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

from blade_rig_sim.bags import cdr
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.protocol import STAMPED_JOINTS

__all__ = ["MAX_COMMAND_BYTES", "REFUSALS", "DelayLine", "StampRules", "Verdict",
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
        """Mark the state stamped ``stamp_ns`` [ns] as answered."""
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
        """The step at which the answer to the state stamped ``stamp_ns`` acts."""
        return stamp_ns // self.dt_ns + self.delay_steps

    def hold(self, step: int, theta: float) -> None:
        """Hold θ_cmd ``theta`` [rad] until step ``step``."""
        self.waiting.append((step, theta))

    def next_step(self) -> int | None:
        """The step at which the first waiting answer acts, or None."""
        return self.waiting[0][0] if self.waiting else None

    def release(self, step: int) -> list[float]:
        """The answers due at or before ``step``, in order."""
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
    message is refused, not unpacked. Raises :class:`InputError` (or :class:`BagError`) saying why
    not.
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
    10⁹, as ROS defines it). Raises :class:`InputError` saying why not.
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
