"""The swashplate actuator between an external pitch command and the blade (a rig's servo).

A stepwise command cannot be differentiated twice, but the model needs θ_con' and θ_con''
(eqs. 5, 6, D1). As on a real rig, commands go through a second-order servo

    θ'' = ω_n² (θ_cmd − θ) − 2 ζ ω_n θ',   ``|θ'|`` ≤ rate limit,   ``|θ|`` ≤ position limit,

stepped exactly (zero-order-hold discretisation of the linear part) at the physics dt. Its
state gives θ_con, θ_con', θ_con'' smoothly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from blade_rig_sim.errors import InputError

__all__ = ["Servo", "ServoSpec"]


@dataclass(frozen=True, kw_only=True)
class ServoSpec:
    """The pitch servo: bandwidth [Hz], damping ratio, rate limit [rad/s], position limit [rad]."""

    bandwidth_hz: float = 40.0
    damping: float = 0.7
    rate_limit_radps: float = 10.0
    position_limit_rad: float = math.radians(20.0)

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> ServoSpec:
        """The servo of a rig's (validated) ``rig.servo.*`` parameters.

        Parameters
        ----------
        values : mapping
            The rig's validated values.
        """
        def f(key: str) -> float:
            return float(values[f"rig.servo.{key}"])  # type: ignore[arg-type]

        return cls(bandwidth_hz=f("bandwidth_hz"), damping=f("damping"),
                   rate_limit_radps=f("rate_limit_radps"),
                   position_limit_rad=math.radians(f("position_limit_deg")))


class Servo:
    """Second-order rate- and position-limited servo, stepped at a fixed dt.

    Parameters
    ----------
    spec : ServoSpec
        Its bandwidth, damping and limits.
    dt : float
        The step [s].
    """

    def __init__(self, spec: ServoSpec, dt: float) -> None:
        if spec.bandwidth_hz <= 0 or spec.damping <= 0 or dt <= 0:
            raise InputError("servo bandwidth, damping and dt must be positive")
        self.spec = spec
        self.dt = dt
        self.theta = 0.0
        self.theta_dot = 0.0
        self.command = 0.0
        self._pending: tuple[float, float] | None = None  # _next() as over_step found it
        self.impair()

    def impair(self, *, bandwidth_hz: float | None = None, rate_limit_radps: float | None = None,
               dead_band_rad: float = 0.0, stuck_at: float | None = None) -> None:
        """A servo fault from now on: a bandwidth dropped, a rate limit lowered, a dead band.

        Or stuck at a position; no arguments restore the servo its
        :class:`~blade_rig_sim.rig.servo.ServoSpec` describes.

        Parameters
        ----------
        bandwidth_hz : float or None, optional
            The new bandwidth [Hz]; None: unchanged.
        rate_limit_radps : float or None, optional
            The new rate limit [rad/s]; None: unchanged.
        dead_band_rad : float, optional
            The dead band [rad] (0: none).
        stuck_at : float or None, optional
            The position it sticks at [rad]; None: not stuck.
        """
        self.bandwidth_hz = bandwidth_hz or self.spec.bandwidth_hz
        self.rate_limit = rate_limit_radps or self.spec.rate_limit_radps
        self.dead_band = dead_band_rad
        self.stuck_at = stuck_at
        wn = 2 * math.pi * self.bandwidth_hz
        a = np.array([[0.0, 1.0], [-wn * wn, -2 * self.spec.damping * wn]])
        aug = np.zeros((3, 3))
        aug[:2, :2] = a
        aug[1, 2] = wn * wn
        phi = expm(aug * self.dt)
        self._ad = phi[:2, :2]
        self._bd = phi[:2, 2]
        self._pending = None

    def reset(self, theta: float, theta_dot: float = 0.0) -> None:
        """Start from (θ, θ') with the command held at θ (no jump when it takes over).

        Parameters
        ----------
        theta : float
            The pitch θ [rad].
        theta_dot : float, optional
            Its rate [rad/s].
        """
        self.theta = self._clip_pos(theta)
        self.theta_dot = self._clip_rate(theta_dot)
        self.command = self.theta
        self._pending = None

    def _clip_pos(self, x: float) -> float:
        lim = self.spec.position_limit_rad
        return min(max(x, -lim), lim)

    def _clip_rate(self, x: float) -> float:
        lim = self.rate_limit
        return min(max(x, -lim), lim)

    def set_command(self, theta_cmd: float) -> None:
        """A new θ_cmd [rad], clipped to the position limit.

        Parameters
        ----------
        theta_cmd : float
            The command [rad].
        """
        self.command = self._clip_pos(theta_cmd)
        self._pending = None

    def _next(self) -> tuple[float, float]:
        """(θ, θ') one step on, limits (and a fault) applied."""
        if self.stuck_at is not None:
            return self.stuck_at, 0.0
        drive = self.command
        if self.dead_band:  # an error within half the band drives nothing
            error = drive - self.theta
            drive = self.theta + math.copysign(max(abs(error) - 0.5 * self.dead_band, 0.0), error)
        x = self._ad @ np.array([self.theta, self.theta_dot]) + self._bd * drive
        theta, theta_dot = float(x[0]), self._clip_rate(float(x[1]))
        slew = self.rate_limit * self.dt
        if abs(theta - self.theta) > slew:  # the position, too, moves at most at the limit
            theta = self.theta + math.copysign(slew, theta - self.theta)
        if abs(theta) > self.spec.position_limit_rad:
            return self._clip_pos(theta), 0.0
        return theta, theta_dot

    def over_step(self) -> tuple[float, float, float]:
        """(θ, θ', ā) for the step about to be taken.

        Ā is the step's mean acceleration (θ'ₖ₊₁ − θ'ₖ)/dt, so that the plant's input polynomial θ +
        τθ' + ½τ²ā ends the step at the servo's own rate. (θ''ₖ held over the step instead is first
        order in dt: a φ step response 22 % off the linear model at 1 ms; this is 0.7 %.).
        """
        self._pending = self._next()  # the step below takes it: computed once a step
        return self.theta, self.theta_dot, (self._pending[1] - self.theta_dot) / self.dt

    def step(self) -> None:
        """Advance the servo one dt."""
        self.theta, self.theta_dot = self._pending or self._next()
        self._pending = None
