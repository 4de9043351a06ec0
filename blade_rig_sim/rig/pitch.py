"""Which pitch law acts on the stepper, one room.

The swashplate law θ0 + θs sin Ωt, or an external θ_cmd through the servo while that is fresh.

:class:`PitchSource` holds the servo and whether an external command acts, and tells the
kernel's inputs (:class:`~.inputs.KernelInputs`, their one writer) which acts; the session
decides when (a command taken, its age, a lockstep timeout) and counts what happens.
"""

from __future__ import annotations

from blade_rig_sim.rig.inputs import KernelInputs, Law
from blade_rig_sim.rig.servo import Servo

__all__ = ["Law", "PitchSource"]


class PitchSource:
    """The pitch of one run: the law in ``inputs`` until an external command is taken.

    Parameters
    ----------
    inputs : KernelInputs
        The kernel's inputs (the law's and the servo's pitch go there).
    servo : Servo
        The servo external commands drive.
    """

    def __init__(self, inputs: KernelInputs, servo: Servo) -> None:
        self.inputs, self.stepper, self.servo = inputs, inputs.stepper, servo
        self.last_command_step = -1  # the step the last external command was taken at
        self._o = self.stepper.output_index

    @property
    def external(self) -> bool:
        """Whether an external command acts, through the servo."""
        return self.inputs.external

    @property
    def law(self) -> Law:
        """The swashplate law, acting or waiting."""
        return self.inputs.law

    def age_s(self) -> float:
        """How old the last external command is [s of sim time]."""
        return (self.stepper.step_count - self.last_command_step) * self.stepper.dt

    def take(self, theta: float) -> None:
        """θ_cmd [rad] from now on; from the law, the servo starts where the law's pitch is.

        Parameters
        ----------
        theta : float
            The command θ_cmd [rad].
        """
        if not self.external:
            out = self.stepper.outputs()
            self.servo.reset(float(out[self._o["theta_con"]]), float(out[self._o["theta_con_dot"]]))
            self.inputs.set_external(True)
        self.servo.set_command(theta)
        self.last_command_step = self.stepper.step_count

    def set_law(self, law: Law) -> None:
        """A new law; it acts now, or when an external command acting now goes stale.

        Parameters
        ----------
        law : tuple of float
            The swashplate law.
        """
        self.inputs.set_law(law)

    def fall_back(self) -> bool:
        """Back to the law; whether an external command acted until now."""
        was = self.external
        self.inputs.set_external(False)
        return was

    def drive(self) -> None:
        """The servo's pitch over the next step, as the kernel's external input."""
        self.inputs.drive(*self.servo.over_step())

    def step(self) -> bool:
        """One step under the external command (the servo moves with it); False if diverged."""
        ok = self.stepper.step()
        self.servo.step()
        return ok
