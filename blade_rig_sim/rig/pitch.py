"""Which pitch law acts on the stepper, one room.

The swashplate law θ0 + θs sin Ωt, or an external θ_cmd through the servo while that is fresh.

:class:`PitchSource` holds the law, the servo and whether an external command acts, and sets
the stepper's inputs to match; the session decides when (a command taken, its age, a lockstep
timeout) and counts what happens.
"""

from __future__ import annotations

from blade_rig_sim.rig.servo import Servo
from blade_rig_sim.stepping.stepper import Stepper

#: The swashplate law: (θ0 [rad], θs [rad], Ω [rad/s]).
Law = tuple[float, float, float]


class PitchSource:
    """The pitch law of one run on ``stepper``: ``law`` until an external command is taken."""

    def __init__(self, stepper: Stepper, servo: Servo, law: Law) -> None:
        self.stepper, self.servo, self.law = stepper, servo, law
        self.external = False  # an external command acts, through the servo
        self.last_command_step = -1  # the step the last external command was taken at
        self._o = stepper.output_index

    def age_s(self) -> float:
        """How old the last external command is [s of sim time]."""
        return (self.stepper.step_count - self.last_command_step) * self.stepper.dt

    def take(self, theta: float) -> None:
        """θ_cmd [rad] from now on; from the law, the servo starts where the law's pitch is."""
        if not self.external:
            out = self.stepper.outputs()
            self.servo.reset(float(out[self._o["theta_con"]]), float(out[self._o["theta_con_dot"]]))
            self.stepper.set_inputs(theta0_rad=0.0, theta_s_rad=0.0, omega_radps=0.0)
            self.external = True
        self.servo.set_command(theta)
        self.last_command_step = self.stepper.step_count

    def set_law(self, law: Law) -> None:
        """A new law; it acts now, or when an external command acting now goes stale."""
        self.law = law
        if self.external:
            self.stepper.set_inputs(theta0_rad=0.0, theta_s_rad=0.0, omega_radps=0.0)
        else:
            self._apply_law()

    def fall_back(self) -> bool:
        """Back to the law; whether an external command acted until now."""
        was = self.external
        self.external = False
        self._apply_law()
        self.stepper.set_external(0.0)
        return was

    def drive(self) -> None:
        """The servo's pitch over the next step, as the stepper's external input."""
        self.stepper.set_external(*self.servo.over_step())

    def step(self) -> bool:
        """One step under the external command (the servo moves with it); False if diverged."""
        ok = self.stepper.step()
        self.servo.step()
        return ok

    def _apply_law(self) -> None:
        theta0, theta_s, omega = self.law
        self.stepper.set_inputs(theta0_rad=theta0, theta_s_rad=theta_s, omega_radps=omega)
