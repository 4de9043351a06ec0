"""The rig's command doors: every command topic's message, judged, acted on and recorded.

Each door asks the :class:`~blade_rig_sim.rig.commands.Judge` what a command is; what it
takes goes to the servo (a pitch command), to the swashplate law or to the set-point airspeed,
through the one writer of the kernel's inputs, and into the bag. A stamped answer also tells
the run's :class:`~blade_rig_sim.rig.turns.Turns` that its state is answered, and its
command-to-state latency is measured from that state's publish.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from blade_rig_sim.bags import cdr
from blade_rig_sim.errors import InputError
from blade_rig_sim.protocol import (
    AIRSPEED,
    PITCH_COMMAND,
    STAMPED_COMMAND_TOPIC,
    STAMPED_JOINTS,
    SWASHPLATE,
)
from blade_rig_sim.rig.broadcast import Broadcast
from blade_rig_sim.rig.commands import Judge, stamped_from_cdr, stamped_from_joint_state
from blade_rig_sim.rig.diagnostics import Window
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.turns import Turns

__all__ = ["Intake"]


class Intake:
    """The doors of one run's commands.

    Parameters
    ----------
    judge : Judge
        What each command is.
    turns : Turns
        Whose turn it is: a stamped answer ends the controller's.
    pitch : PitchSource
        Where a taken pitch command acts (through the servo).
    inputs : KernelInputs
        The one writer of the kernel's inputs: the law and the set-point airspeed.
    broadcast : Broadcast
        The bag a taken command is recorded in, and the last state published.
    window : blade_rig_sim.rig.diagnostics.Window
        Where command-to-state latencies are measured.
    wall : callable
        The wall clock [s].
    step : callable
        The step count now.
    on_first_answer : callable
        Called at every answer taken; the loop tells the first from the rest.
    on_answered : callable
        Called when a stamped answer ends the state a lockstep rig waits for.
    """

    def __init__(self, *, judge: Judge, turns: Turns, pitch: PitchSource, inputs: KernelInputs,
                 broadcast: Broadcast, window: Window, wall: Callable[[], float],
                 step: Callable[[], int], on_first_answer: Callable[[], None],
                 on_answered: Callable[[], None]) -> None:
        self.judge, self.turns, self.pitch, self.inputs = judge, turns, pitch, inputs
        self.broadcast, self.window, self._wall, self._step = broadcast, window, wall, step
        self._on_first_answer, self._on_answered = on_first_answer, on_answered

    def swashplate(self, data: Sequence[float]) -> None:
        """A swashplate command: the law from now on.

        It acts after an external command while that is fresh.

        Parameters
        ----------
        data : sequence of float
            [θ0 rad, θs rad, Ω rad/s].
        """
        law = self.judge.swashplate(data)
        if law is None:
            return
        self.pitch.set_law(law)
        self.broadcast.record(SWASHPLATE.name, cdr.float64_array(law))
        self.judge.tally.note("accepted")

    def pitch_command(self, theta: float) -> None:
        """An unstamped pitch command, absolute, through the servo, free-running.

        An unstamped command cannot answer a lockstep state: it is counted and ignored there.

        Parameters
        ----------
        theta : float
            θ_cmd [rad].
        """
        position = self.judge.unstamped(theta)
        if position is None:
            return
        self.window.note_latency(self.turns.waited(self._wall()))
        self.take(position)
        self.broadcast.record(PITCH_COMMAND.name, cdr.float64(position))

    def pitch_stamped(self, theta: float, stamp_ns: int) -> None:
        """A pitch command answering the state with its stamp.

        In lockstep only the state the rig waits for (the last published); free-running any
        state not older than the last one answered. Stale, duplicate and future stamps are
        counted and ignored. With ``rig.command_delay_ms`` it acts at its state's step + the
        delay.

        Parameters
        ----------
        theta : float
            θ_cmd [rad].
        stamp_ns : int
            The stamp of the state it answers [ns of sim time].
        """
        last = self.broadcast.last_sample
        if not self.judge.answers(stamp_ns, last.stamp_ns if last is not None else 0):
            return
        position = self.judge.position(theta)
        if position is None:  # refused; in lockstep the period runs, the last command held
            self._first_answer()
        else:
            published = self.turns.published.get(stamp_ns)
            if published is not None:
                self.window.note_latency(self._wall() - published)
            if self.judge.acts_now(position, stamp_ns, self._step()):
                self.take(position)
            sec, nsec = divmod(stamp_ns, 1_000_000_000)
            self.broadcast.record(STAMPED_COMMAND_TOPIC, cdr.joint_state(
                sec, nsec, STAMPED_JOINTS, [position], [], []))
        if self.turns.answered():
            self._on_answered()

    def pitch_cdr(self, data: bytes) -> None:
        """A stamped command as it arrives on the wire.

        Parameters
        ----------
        data : bytes
            A JointState's CDR, decoded by :func:`~blade_rig_sim.rig.commands.stamped_from_cdr`.
        """
        decoded = self.judge.decoded(stamped_from_cdr, data)
        if decoded is not None:
            self.pitch_stamped(*decoded)

    def pitch_joint_state(self, names: Sequence[str], positions: Sequence[float], sec: int,
                          nanosec: int) -> None:
        """A stamped command as a JointState's fields.

        Read by :func:`~blade_rig_sim.rig.commands.stamped_from_joint_state`.

        Parameters
        ----------
        names : sequence of str
            The joints' names (``theta_cmd`` among them).
        positions : sequence of float
            Their positions [rad].
        sec : int
            The header stamp's seconds.
        nanosec : int
            Its nanoseconds (below 10⁹).
        """
        decoded = self.judge.decoded(stamped_from_joint_state, names, positions, sec, nanosec)
        if decoded is not None:
            self.pitch_stamped(*decoded)

    def airspeed(self, airspeed_mps: float) -> None:
        """Set the airspeed from the airspeed topic; a bad value is refused and counted.

        Gusts ride on it from the next step, and do so already in the steps left of this one.

        Parameters
        ----------
        airspeed_mps : float
            U [m/s].
        """
        try:
            self.inputs.set_airspeed(airspeed_mps)
        except InputError as exc:
            self.judge.tally.note("rejected", "airspeed", what="airspeed", why=exc)
            return
        self.broadcast.record(AIRSPEED.name, cdr.float64(airspeed_mps))
        self.judge.tally.note("accepted")

    def take(self, theta: float) -> None:
        """A pitch command, judged and due, acts now (through the servo).

        Parameters
        ----------
        theta : float
            θ_cmd [rad].
        """
        self.pitch.take(theta)
        self._first_answer()
        self.judge.tally.note("accepted")

    def _first_answer(self) -> None:
        self._on_first_answer()  # the loop decides whether it is the first (Turns.first_answer)
