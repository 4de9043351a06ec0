"""The rig's other instruments: a pitot on the airspeed and a position sensor on the servo.

Both are read at every publish and published on
:data:`~blade_rig_sim.protocol.INSTRUMENTS` beside the truth (what a gain-scheduled controller
or a test reads of them); a controller's ``/joint_states`` is not theirs.

- **Pitot**: the probe senses the dynamic pressure q = ½ρU² of the airspeed U the blade sees
  (the set point and the longitudinal gusts; a vertical gust is across its axis), through
  tubing that lags it to first order, τ q_m' = q − q_m (``lag_s`` = τ; 0: no lag); the reading
  is U_m = √(2 q_m/ρ) + bias + white noise (one-sided PSD ``noise_psd`` [(m/s)²/Hz]). ρ
  cancels: the lag acts on U², the reading is its square root. Discretised exactly at the
  publish period T, q_m ← q_m + (1 − e^(−T/τ)) (q − q_m), started settled at the first U.
- **Servo position** (an LVDT or a potentiometer on the actuator): θ_con + bias + white noise
  (one-sided PSD ``noise_psd`` [rad²/Hz]), quantised to ``counts_per_rev``.

White noise of one-sided PSD S is drawn at the publish rate f with variance S·f/2, as the
angles' is. Perfect by default: the truth.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from blade_rig_sim.model.parameter_table import ParamSpec

__all__ = ["INSTRUMENTS", "INSTRUMENT_PARAMETERS", "InstrumentSpec", "Instruments", "PitotSpec",
           "PositionSpec", "quantised"]


@dataclass(frozen=True, kw_only=True)
class PitotSpec:
    """The pitot on the airspeed: its tubing's lag, its noise and bias (perfect by default)."""

    lag_s: float = 0.0
    noise_psd: float = 0.0  # one-sided, of U [(m/s)²/Hz]
    bias_mps: float = 0.0


@dataclass(frozen=True, kw_only=True)
class PositionSpec:
    """The servo's position sensor: its noise, bias and counts (perfect by default)."""

    noise_psd: float = 0.0  # one-sided, of θ_con [rad²/Hz]
    bias_rad: float = 0.0
    counts_per_rev: int = 0


#: The instruments by the joint of :data:`~blade_rig_sim.protocol.INSTRUMENTS` each reads.
INSTRUMENTS: dict[str, type[PitotSpec] | type[PositionSpec]] = {
    "airspeed": PitotSpec, "servo": PositionSpec}

#: The instruments' parameters (``rig.sensors.airspeed.*``, ``rig.sensors.servo.*``).
INSTRUMENT_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("rig.sensors.airspeed.lag_s", 0.0, "pitot: first-order lag of the dynamic "
                  "pressure in its tubing, time constant τ (0 = none)", unit="s", lo=0.0,
                  hi=10.0),
        ParamSpec("rig.sensors.airspeed.noise_psd", 0.0, "pitot: white noise on the airspeed "
                  "read, one-sided PSD", unit="(m/s)²/Hz", lo=0.0, hi=100.0),
        ParamSpec("rig.sensors.airspeed.bias_mps", 0.0, "pitot: constant offset of the airspeed "
                  "read", unit="m/s", lo=-10.0, hi=10.0),
        ParamSpec("rig.sensors.servo.noise_psd", 0.0, "servo position sensor: white noise on "
                  "θ_con, one-sided PSD", unit="rad²/Hz", lo=0.0, hi=1.0),
        ParamSpec("rig.sensors.servo.bias_rad", 0.0, "servo position sensor: constant offset "
                  "of θ_con", unit="rad", lo=-0.5, hi=0.5),
        ParamSpec("rig.sensors.servo.counts_per_rev", 0, "servo position sensor: counts per "
                  "revolution, a quantisation step of 2π/counts (0 = none)", lo=0,
                  hi=2**31 - 1),
    )
}


@dataclass(frozen=True, kw_only=True)
class InstrumentSpec:
    """Both instruments."""

    airspeed: PitotSpec = field(default_factory=PitotSpec)
    servo: PositionSpec = field(default_factory=PositionSpec)

    @classmethod
    def from_values(cls, get: Callable[[str], Any]) -> InstrumentSpec:
        """From the rig's values, each read by ``get(key)`` (a preset's where it is default).

        Parameters
        ----------
        get : callable
            The value of a ``rig.sensors.*`` key.
        """
        made: dict[str, Any] = {name: kind(**{f.name: get(f"rig.sensors.{name}.{f.name}")
                                              for f in fields(kind)})
                                for name, kind in INSTRUMENTS.items()}
        return cls(**made)

    @property
    def perfect(self) -> bool:
        """Whether both read the truth."""
        return self == InstrumentSpec()


class Instruments:
    """The instruments of one run, read at every publish (period ``period_s``).

    Parameters
    ----------
    spec : InstrumentSpec
        The instruments.
    period_s : float
        The publish period [s].
    seed : int
        The sensors' seed (the instruments draw from a stream of their own).
    """

    def __init__(self, spec: InstrumentSpec, period_s: float, seed: int) -> None:
        self.spec, self._seed = spec, seed
        pitot, servo = spec.airspeed, spec.servo
        self._a = 1.0 - math.exp(-period_s / pitot.lag_s) if pitot.lag_s else 1.0
        self._sigma = (math.sqrt(pitot.noise_psd / (2 * period_s)),
                       math.sqrt(servo.noise_psd / (2 * period_s)))
        self._quantum = 2 * math.pi / servo.counts_per_rev if servo.counts_per_rev else 0.0
        self.reset()

    def reset(self) -> None:
        """Start again (a rig reset): the tubing settles at the next airspeed."""
        self._rng = np.random.default_rng([self._seed, 3])
        self._q: float | None = None  # the lagged U² (the dynamic pressure over ½ρ)

    def read(self, airspeed_mps: float, theta_con_rad: float) -> list[float]:
        """What the pitot and the servo's position sensor read now: [U_m m/s, θ_con rad].

        Parameters
        ----------
        airspeed_mps : float
            The airspeed the blade sees [m/s].
        theta_con_rad : float
            The servo's position θ_con [rad].
        """
        w = self._rng.standard_normal(2) if any(self._sigma) else (0.0, 0.0)
        q = airspeed_mps * abs(airspeed_mps)
        self._q = q if self._q is None else self._q + self._a * (q - self._q)
        u = math.copysign(math.sqrt(abs(self._q)), self._q)
        theta = theta_con_rad + self.spec.servo.bias_rad + self._sigma[1] * float(w[1])
        return [u + self.spec.airspeed.bias_mps + self._sigma[0] * float(w[0]),
                quantised(theta, self._quantum)]


def quantised(x: float, quantum: float) -> float:
    """``x`` to the nearest count of ``quantum`` (0: as it is); every instrument's rule.

    Parameters
    ----------
    x : float
        The value.
    quantum : float
        The count's size.
    """
    return quantum * round(x / quantum) if quantum else x
