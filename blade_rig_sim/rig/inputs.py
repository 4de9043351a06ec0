"""The one owner of the rig's kernel inputs: what the blade sees at the next step.

Four doors change them: the set point U (``airspeed_mps`` from a parameter, ``/airspeed`` or
the live view), the gusts (``rig.faults``), the swashplate law (the law's parameters,
``/swashplate``) and an external pitch command (through the servo). They compose here, and
only here, in one order:

1. the airspeed the blade sees, U_set + gust, held from below at :data:`AIRSPEED_FLOOR_MPS`
   (or at U_set, if that is lower) and from above at the parameter's top (a held value is
   announced once, at its start and its end, so the rig keeps running and says what it did);
2. the vertical gust the blade sees, w_set (the parameter ``gust_w_mps``) + the vertical
   gusts, held within the parameter's range (±50 m/s);
3. the law's inputs (θ0, θs, Ω): the law, or zeros while an external command acts;
4. the external pitch input (θ, θ', θ'' over the next step): the servo's, or zero.

A change from any door takes effect at the next step, the others' contributions kept: a new
set point keeps an active gust on top of it.
"""

from __future__ import annotations

from collections.abc import Callable

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.params import PARAMETERS
from blade_rig_sim.stepping.packing import checked_inputs
from blade_rig_sim.stepping.stepper import Stepper

__all__ = ["AIRSPEED_FLOOR_MPS", "KernelInputs", "Law"]

#: The swashplate law: (θ0 [rad], θs [rad], Ω [rad/s]).
Law = tuple[float, float, float]
#: The least airspeed the blade is stepped at [m/s]: U + gust below it is held there.
AIRSPEED_FLOOR_MPS = 0.1
_AIRSPEED, _GUST_W = PARAMETERS["airspeed_mps"], PARAMETERS["gust_w_mps"]


class KernelInputs:
    """The stepper's inputs, composed from the set point, the gusts, the law and the servo.

    Parameters
    ----------
    stepper : Stepper
        The rig's stepper, whose inputs nothing else writes.
    airspeed_mps : float
        The set point U [m/s].
    law : tuple of float
        The swashplate law.
    on_held : callable
        Called with (held, wanted, seen [m/s]) when U + gust starts (True) or stops (False)
        being held at the floor or the top.
    """

    def __init__(self, stepper: Stepper, *, airspeed_mps: float, law: Law,
                 on_held: Callable[[bool, float, float], None]) -> None:
        self.stepper = stepper
        self.airspeed_set = airspeed_mps
        self.gust_mps = 0.0
        #: The steady vertical gust (the parameter) and the vertical gusts' sum [m/s].
        self.gust_w_set = stepper.input("gust_w_mps")
        self.gust_w_mps = 0.0
        self.law = law
        self.external = False
        self.held = False
        self._on_held = on_held
        self._apply_airspeed()
        self._apply_law()

    @property
    def airspeed_seen(self) -> float:
        """The airspeed the blade sees at the next step [m/s]."""
        return self.stepper.input("airspeed_mps")

    def set_airspeed(self, airspeed_mps: float) -> None:
        """A new set point U [m/s]; the active gusts stay on top of it.

        Raises
        ------
        InputError
            For a set point outside ``airspeed_mps``'s range; nothing changes then.

        Parameters
        ----------
        airspeed_mps : float
            The set point U [m/s].
        """
        checked_inputs({"airspeed_mps": airspeed_mps})
        self.airspeed_set = float(airspeed_mps)
        self._apply_airspeed()

    def set_gust(self, gust_mps: float) -> None:
        """The sum of the active gusts now [m/s].

        Parameters
        ----------
        gust_mps : float
            The active gusts' sum [m/s].
        """
        if gust_mps != self.gust_mps:
            self.gust_mps = gust_mps
            self._apply_airspeed()

    def set_vertical(self, gust_w_mps: float) -> None:
        """A new steady vertical gust w [m/s] (the parameter); the vertical gusts stay on top.

        Parameters
        ----------
        gust_w_mps : float
            The steady vertical gust [m/s], up positive.
        """
        self.gust_w_set = float(gust_w_mps)
        self._apply_vertical()

    def set_gust_w(self, gust_w_mps: float) -> None:
        """The sum of the active vertical gusts now [m/s].

        Parameters
        ----------
        gust_w_mps : float
            The active vertical gusts' sum [m/s].
        """
        if gust_w_mps != self.gust_w_mps:
            self.gust_w_mps = gust_w_mps
            self._apply_vertical()

    @property
    def gust_w_seen(self) -> float:
        """The vertical gust the blade sees at the next step [m/s]."""
        return self.stepper.input("gust_w_mps")

    def set_law(self, law: Law) -> None:
        """A new swashplate law: it acts now, or when the external command stops acting.

        Parameters
        ----------
        law : tuple of float
            The swashplate law.
        """
        self.law = law
        self._apply_law()

    def set_external(self, acting: bool) -> None:
        """Whether an external command acts (the law's inputs zero) or the law does.

        Parameters
        ----------
        acting : bool
            Whether an external command acts.
        """
        self.external = acting
        self._apply_law()
        if not acting:
            self.stepper.set_external(0.0)

    def drive(self, theta: float, theta_dot: float, theta_ddot: float) -> None:
        """The servo's pitch over the next step [rad, rad/s, rad/s²], while a command acts.

        Parameters
        ----------
        theta : float
            The servo's pitch [rad].
        theta_dot : float
            Its rate [rad/s].
        theta_ddot : float
            Its acceleration [rad/s²].
        """
        self.stepper.set_external(theta, theta_dot, theta_ddot)

    def _apply_airspeed(self) -> None:
        wanted = self.airspeed_set + self.gust_mps
        seen = min(max(wanted, min(AIRSPEED_FLOOR_MPS, self.airspeed_set)), _AIRSPEED.hi)
        if seen != self.stepper.input("airspeed_mps"):
            self.stepper.set_inputs(airspeed_mps=seen)
        held = seen != wanted
        if held != self.held:
            self.held = held
            self._on_held(held, wanted, seen)

    def _apply_vertical(self) -> None:
        seen = min(max(self.gust_w_set + self.gust_w_mps, _GUST_W.lo), _GUST_W.hi)
        if seen != self.stepper.input("gust_w_mps"):
            self.stepper.set_inputs(gust_w_mps=seen)

    def _apply_law(self) -> None:
        theta0, theta_s, omega = (0.0, 0.0, 0.0) if self.external else self.law
        try:
            self.stepper.set_inputs(theta0_rad=theta0, theta_s_rad=theta_s, omega_radps=omega)
        except InputError as exc:  # a law is checked by its door first
            raise AssertionError(f"an unchecked swashplate law reached the kernel: {exc}") \
                from None
