"""The rig's sensors: what a controller measures of the blade, before ``/joint_states``.

Each angle (β at the flap hinge, φ on the pitch shaft) goes through one chain, in this order::

    true angle + bias + drift·t + white noise  →  anti-alias filter  →  sample and hold
    →  quantisation  →  (rate: a rate sensor, or the difference of two samples)  →  delay

- **Noise** is white with a one-sided PSD ``S`` [rad²/Hz]: at the publish rate f it is drawn
  with variance S·f/2, so that its measured PSD is S up to f/2 whatever the rate.
- **Filter**: none, first order, or a second-order Butterworth at ``cutoff_hz``, discretised at
  the publish period (the rig's analog front end runs at the rate it is published at).
- **Sampling**: at ``sample_rate_hz`` in sim time (0: every publish); between samples the last
  sample is held, as a DAQ's register is. Each channel has its own clock: a channel's
  ``sample_rate_hz`` and ``delay_ms`` other than 0 override the shared ``rig.sensors.*`` ones.
- **Quantisation**: to the nearest count of an encoder with ``counts_per_rev`` counts
  (a step of 2π/counts rad); 0 is none.
- **Rates**: from a rate sensor (the true rate with white noise of ``rate_noise_psd``
  [(rad/s)²/Hz]), or by differentiation: (y_k − y_{k−1})/T_s of two successive samples, as a
  rig without rate gyros has them.
- **Delay**: ``delay_ms``, in whole publish periods, from sampling to publishing; one that is not
  a whole number of periods is refused, in one line naming the two nearest.
- **Stamp**: ``rig.sensors.stamp`` ``publish`` (the default: the publish's sim time, as the
  message is sent) or ``sample`` (the sample instant of what it carries, so that a controller
  sees the age of a delayed, held measurement; both channels must then share one clock).

The instruments beside the angles (a pitot, the servo's position sensor) are
:mod:`.instruments`'; the chain reads them too. The defaults are perfect sensors (the chain is
not built and nothing changes).
``rig.sensors.preset`` names a set of values (:data:`PRESETS`: the documented ``realistic``
rig); a ``rig.sensors.*`` value other than its default overrides the preset's. The rig's
parameters for it are :data:`SENSOR_PARAMETERS`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.parameter_table import ParamSpec, ParamValue
from blade_rig_sim.protocol import JOINTS
from blade_rig_sim.rig.instruments import (
    INSTRUMENT_PARAMETERS,
    Instruments,
    InstrumentSpec,
    quantised,
)

__all__ = ["CHANNELS", "FILTERS", "PRESETS", "RATE_SOURCES", "REALISTIC", "SENSOR_PARAMETERS",
           "STAMPS", "ChannelSpec", "Measurement", "PresetValue", "SensorChain", "SensorSpec"]


#: The measured channels, as the joints of ``/joint_states`` name them.
CHANNELS = JOINTS
FILTERS = ("none", "first_order", "butterworth")
RATE_SOURCES = ("sensor", "differentiated")
STAMPS = ("publish", "sample")


@dataclass(frozen=True, kw_only=True)
class ChannelSpec:
    """One angle's sensor (β or φ): units in the names, perfect by default."""

    noise_psd: float = 0.0  # one-sided, of the angle [rad²/Hz]
    rate_noise_psd: float = 0.0  # one-sided, of a rate sensor's rate [(rad/s)²/Hz]
    bias_rad: float = 0.0
    drift_radps: float = 0.0
    counts_per_rev: int = 0
    filter: str = "none"
    cutoff_hz: float = 200.0
    sample_rate_hz: float = 0.0  # this channel's own clock (0: the shared one's)
    delay_ms: float = 0.0  # and its own delay (0: the shared one)

    @property
    def quantum_rad(self) -> float:
        """The quantisation step 2π/counts [rad] (0: none)."""
        return 2 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0


@dataclass(frozen=True)
class PresetValue:
    """One value of a preset and where it comes from."""

    key: str
    value: ParamValue
    source: str


#: The ``realistic`` rig: a wind-tunnel flap–pitch rig's sensors. They are typical datasheet
#: figures for the parts named, not measurements of one rig.
REALISTIC = (
    PresetValue("rig.sensors.pitch.counts_per_rev", 16384,
                "a 4096-line optical encoder on the pitch shaft read in quadrature: "
                "0.022° a count"),
    PresetValue("rig.sensors.flap.noise_psd", 6e-11,
                "a strain-gauge bridge at the flap flexure: 0.01° rms over a 500 Hz band, "
                "(1.75e-4 rad)² / 500 Hz (one-sided: σ² = S · 500 Hz)"),
    PresetValue("rig.sensors.flap.bias_rad", 8.7e-4, "the bridge's zero after calibration: "
                "0.05°"),
    PresetValue("rig.sensors.flap.drift_radps", 1.5e-6,
                "thermal drift of a bridge amplifier: 0.05° over a 10-minute run"),
    PresetValue("rig.sensors.flap.counts_per_rev", 786432,
                "a 16-bit ADC over ±15° of flap: 8.0e-6 rad a count, 2π/8.0e-6 counts a turn"),
    PresetValue("rig.sensors.flap.filter", "butterworth",
                "the DAQ's anti-alias filter in front of its ADC, second order"),
    PresetValue("rig.sensors.flap.cutoff_hz", 200.0,
                "well above the 15 and 30 Hz modes, below the 500 Hz Nyquist frequency"),
    PresetValue("rig.sensors.rates", "differentiated",
                "no rate gyros: β', φ' are differences of successive samples"),
    PresetValue("rig.sensors.sample_rate_hz", 1000.0, "the DAQ's 1 kHz frame"),
    PresetValue("rig.sensors.delay_ms", 1.0,
                "one DAQ frame between sampling and the sample on the bus"),
    PresetValue("rig.sensors.airspeed.lag_s", 0.02,
                "a pitot-static probe on 1 m of 1.6 mm tubing to a differential pressure "
                "transducer: τ ≈ 20 ms"),
    PresetValue("rig.sensors.airspeed.noise_psd", 2e-5,
                "the transducer's noise: 0.1 m/s rms over a 500 Hz band, (0.1 m/s)² / 500 Hz"),
    PresetValue("rig.sensors.servo.counts_per_rev", 36864,
                "a 12-bit readout of the actuator's LVDT over ±20° of pitch: 40°/4096 = "
                "0.0098° a count"),
)
#: Named sensor sets: the rig's values for each (``perfect`` is the defaults).
PRESETS: dict[str, dict[str, ParamValue]] = {
    "perfect": {},
    "realistic": {v.key: v.value for v in REALISTIC},
}


#: Each channel's parameters: (field, default, meaning, unit, lo, hi, choices).
_CHANNEL_KEYS: tuple[tuple[str, ParamValue, str, str, float, float, tuple[str, ...]], ...] = (
    ("noise_psd", 0.0, "white noise on the angle, one-sided PSD", "rad²/Hz", 0.0, 1.0, ()),
    ("rate_noise_psd", 0.0, "white noise on a rate sensor's rate, one-sided PSD",
     "(rad/s)²/Hz", 0.0, 100.0, ()),
    ("bias_rad", 0.0, "constant offset of the angle", "rad", -0.5, 0.5, ()),
    ("drift_radps", 0.0, "drift of the angle's offset", "rad/s", -0.1, 0.1, ()),
    ("counts_per_rev", 0, "encoder counts per revolution: a quantisation step of 2π/counts "
     "(0 = none)", "", 0, 2**31 - 1, ()),
    ("filter", "none", "anti-alias filter of the angle", "", 0.0, 0.0, FILTERS),
    ("cutoff_hz", 200.0, "the filter's −3 dB frequency (below half the publish rate)", "Hz",
     0.0, 1e6, ()),
    ("sample_rate_hz", 0.0, "this channel's sample rate (0 = `rig.sensors.sample_rate_hz`)",
     "Hz", 0.0, 1e6, ()),
    ("delay_ms", 0.0, "this channel's transport delay (0 = `rig.sensors.delay_ms`)", "ms", 0.0,
     1000.0, ()),
)
_SYMBOL = {"flap": "β", "pitch": "φ"}



def _channel_spec(channel: str, name: str, default: ParamValue, doc: str, unit: str, lo: float,
                  hi: float, choices: tuple[str, ...]) -> ParamSpec:
    key = f"rig.sensors.{channel}.{name}"
    text = f"{_SYMBOL[channel]} sensor: {doc}"
    if choices:
        return ParamSpec(key, default, text, choices=choices)
    return ParamSpec(key, default, text, unit=unit, lo=lo, hi=hi, lo_open=name == "cutoff_hz")


#: The sensors' parameters (``rig.sensors.*``), part of the rig's table.
SENSOR_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("rig.sensors.preset", "perfect", "a named set of sensor values (the HIL "
                  "guide); a `rig.sensors.*` value other than its default overrides it",
                  choices=tuple(PRESETS)),
        *(_channel_spec(ch, *row) for ch in CHANNELS for row in _CHANNEL_KEYS),
        ParamSpec("rig.sensors.rates", "sensor", "β', φ' from a rate sensor (the true rate "
                  "with its noise) or differentiated from successive measured angles",
                  choices=RATE_SOURCES),
        ParamSpec("rig.sensors.sample_rate_hz", 0.0, "the sensors' sample rate in sim time; "
                  "between samples the last is held (0 = every publish)", unit="Hz", lo=0.1,
                  hi=1e6, also=(0.0,)),
        ParamSpec("rig.sensors.delay_ms", 0.0, "transport delay from sampling to publishing "
                  "(whole publish periods)", unit="ms", lo=0.0, hi=1000.0),
        ParamSpec("rig.sensors.stamp", "publish", "the stamp of a measurement: the publish "
                  "instant, or the sample instant of what it carries (both channels on one "
                  "clock)", choices=STAMPS),
        ParamSpec("rig.sensors.seed", 0, "seed of the sensor noise (and of packet loss)",
                  lo=0, hi=2**31 - 1),
    )
} | INSTRUMENT_PARAMETERS


@dataclass(frozen=True, kw_only=True)
class SensorSpec:
    """Both channels' sensors, what they share (rates, sampling, delay, seed), the instruments."""

    flap: ChannelSpec = field(default_factory=ChannelSpec)
    pitch: ChannelSpec = field(default_factory=ChannelSpec)
    instruments: InstrumentSpec = field(default_factory=InstrumentSpec)
    rates: str = "sensor"
    sample_rate_hz: float = 0.0
    delay_ms: float = 0.0
    stamp: str = "publish"
    seed: int = 0

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> SensorSpec:
        """From the rig's validated values (``rig.sensors.*``; a missing key is its default).

        A key at its default takes the value of ``rig.sensors.preset``'s set, if it has one.

        Parameters
        ----------
        values : mapping
            The rig's validated values.
        """
        preset = PRESETS[str(values.get("rig.sensors.preset", "perfect"))]

        def get(key: str) -> Any:
            spec = SENSOR_PARAMETERS[key]
            value = values.get(key, spec.default)
            if value == spec.default:
                value = preset.get(key, spec.default)
            return spec.kind(value)

        shared = {f.name: get(f"rig.sensors.{f.name}") for f in fields(cls)
                  if f.name not in (*CHANNELS, "instruments")}

        def channel(ch: str) -> ChannelSpec:
            return ChannelSpec(**{f.name: get(f"rig.sensors.{ch}.{f.name}")
                                  for f in fields(ChannelSpec)})

        return cls(flap=channel("flap"), pitch=channel("pitch"),
                   instruments=InstrumentSpec.from_values(get), **shared)

    def channel(self, name: str) -> ChannelSpec:
        """One channel's sensor, by its joint's name.

        Parameters
        ----------
        name : str
            The joint's name (``flap`` or ``pitch``).
        """
        spec: ChannelSpec = getattr(self, name)
        return spec

    @property
    def perfect(self) -> bool:
        """Whether these sensors and instruments read the truth exactly, at every publish."""
        def ideal(c: ChannelSpec) -> bool:
            return c == ChannelSpec(cutoff_hz=c.cutoff_hz)

        return (ideal(self.flap) and ideal(self.pitch) and self.rates == "sensor"
                and self.sample_rate_hz == 0.0 and self.delay_ms == 0.0
                and self.instruments.perfect)


class _Filter:
    """One angle's anti-alias filter, discretised at the publish period ``period_s``."""

    def __init__(self, spec: ChannelSpec, period_s: float) -> None:
        self.kind = spec.filter
        nyquist = 0.5 / period_s
        if self.kind != "none" and not spec.cutoff_hz < nyquist:
            raise InputError(f"a sensor filter's cutoff ({spec.cutoff_hz:g} Hz) must be below "
                             f"half the publish rate ({nyquist:g} Hz)")
        self._a = 1.0 - math.exp(-2 * math.pi * spec.cutoff_hz * period_s)
        if self.kind == "butterworth":  # the bilinear transform, prewarped at the cutoff
            k = math.tan(math.pi * spec.cutoff_hz * period_s)  # (scipy's butter(2, …), which
            norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)  # takes 1.5 s to import)
            self._b0 = k * k * norm
            self._b1, self._b2 = 2.0 * self._b0, self._b0
            self._a1 = 2.0 * (k * k - 1.0) * norm
            self._a2 = (1.0 - math.sqrt(2.0) * k + k * k) * norm
        self._y: float | None = None
        self._z1 = self._z2 = 0.0

    def __call__(self, x: float) -> float:
        if self.kind == "none":
            return x
        if self._y is None:  # start settled at the first input: no start-up transient
            self._y = x
            self._z1 = x - self._b0 * x if self.kind == "butterworth" else 0.0
            self._z2 = (self._b2 - self._a2) * x if self.kind == "butterworth" else 0.0
            return x
        if self.kind == "first_order":
            self._y += self._a * (x - self._y)
            return self._y
        y = self._b0 * x + self._z1  # direct form II, transposed
        self._z1 = self._b1 * x - self._a1 * y + self._z2
        self._z2 = self._b2 * x - self._a2 * y
        self._y = y
        return y


#: One measurement: the angles (β, φ) and their rates (β', φ') [rad, rad/s], and the sim time
#: [ns] each channel's sample was taken at.
Measurement = tuple[list[float], list[float], list[int]]


class _Clock:
    """One channel's sampling and delay (its own, or the shared ones), its hold and delay line."""

    def __init__(self, name: str, own: ChannelSpec, shared: SensorSpec, period_s: float) -> None:
        def setting(field_name: str) -> tuple[float, str]:
            value = getattr(own, field_name)
            key = f"rig.sensors.{name}.{field_name}" if value else f"rig.sensors.{field_name}"
            return float(value or getattr(shared, field_name)), key

        rate, key = setting("sample_rate_hz")
        if rate and rate * period_s > 1.0 + 1e-9:
            raise InputError(f"{key} ({rate:g} Hz) cannot exceed the publish rate "
                             f"({1 / period_s:g} Hz)")
        delay_ms, key = setting("delay_ms")
        periods = delay_ms * 1e-3 / period_s
        self.delay_periods = round(periods)
        if abs(periods - self.delay_periods) > 1e-6:  # never rounded without a word
            ms = period_s * 1e3
            raise InputError(f"{key} = {delay_ms:g} ms is {periods:g} publish periods of "
                             f"{ms:g} ms; a measurement's delay is a whole number of periods: "
                             f"{math.floor(periods) * ms:g} or {math.ceil(periods) * ms:g} ms")
        self.sample_ns = round(1e9 / rate) if rate else 0
        self.reset()

    def reset(self) -> None:
        self.next_ns = 0
        self.held: tuple[float, float, int] | None = None  # angle, rate, when sampled
        self.last: tuple[int, float] | None = None  # the last sample, for a difference
        self.line: deque[tuple[float, float, int]] = deque(maxlen=self.delay_periods + 1)


class SensorChain:
    """The sensors of one run, called at every publish (period ``period_s``) with the truth.

    Parameters
    ----------
    spec : SensorSpec
        The sensors of each channel.
    period_s : float
        The publish period [s].
    """

    def __init__(self, spec: SensorSpec, period_s: float) -> None:
        self.spec = spec
        self.period_s = period_s
        self.channels = (spec.flap, spec.pitch)
        self._clocks = [_Clock(name, c, spec, period_s)
                        for name, c in zip(CHANNELS, self.channels, strict=True)]
        if spec.stamp == "sample" and len({(c.sample_ns, c.delay_periods)
                                           for c in self._clocks}) > 1:
            raise InputError("rig.sensors.stamp = sample needs one clock for both channels "
                             "(the same sample_rate_hz and delay_ms): a message has one stamp")
        self._sigma = [math.sqrt(c.noise_psd / (2 * period_s)) for c in self.channels]
        self._rate_sigma = [math.sqrt(c.rate_noise_psd / (2 * period_s))
                            for c in self.channels]
        self._noisy = any(self._sigma) or any(self._rate_sigma)
        #: The pitot and the servo's position sensor, on the same publish period.
        self.instruments = Instruments(spec.instruments, period_s, spec.seed)
        self.reset()

    @property
    def delay_periods(self) -> int:
        """The longest channel's delay [publish periods]."""
        return max(c.delay_periods for c in self._clocks)

    def reset(self) -> None:
        """Start again (a rig reset): fresh filters, no held sample, empty delay lines."""
        self._rng = np.random.default_rng(self.spec.seed)
        self._filters = [_Filter(c, self.period_s) for c in self.channels]
        for clock in self._clocks:
            clock.reset()
        self.instruments.reset()

    def measure(self, stamp_ns: int, angles: list[float], rates: list[float]) -> Measurement:
        """What the sensors deliver at sim time ``stamp_ns`` for the true angles and rates.

        Parameters
        ----------
        stamp_ns : int
            The publish's sim time [ns].
        angles : list of float
            The true (β, φ) [rad].
        rates : list of float
            The true (β', φ') [rad/s].
        """
        t = stamp_ns * 1e-9
        w = self._rng.standard_normal(4).tolist() if self._noisy else [0.0] * 4
        got: list[tuple[float, float, int]] = []
        for i, (f, x, c, clock) in enumerate(zip(self._filters, angles, self.channels,
                                                  self._clocks, strict=True)):
            analog = f(x + c.bias_rad + c.drift_radps * t + self._sigma[i] * w[i])
            if clock.held is None or stamp_ns >= clock.next_ns:
                clock.next_ns = stamp_ns + clock.sample_ns
                sampled = quantised(analog, c.quantum_rad)
                clock.held = (sampled, self._rate(clock, stamp_ns, sampled,
                                                  rates[i] + self._rate_sigma[i] * w[2 + i]),
                              stamp_ns)
            clock.line.append(clock.held)
            got.append(clock.line[0])
        return [g[0] for g in got], [g[1] for g in got], [g[2] for g in got]

    def _rate(self, clock: _Clock, stamp_ns: int, sampled: float, sensed: float) -> float:
        if self.spec.rates == "sensor":
            return sensed
        last, clock.last = clock.last, (stamp_ns, sampled)
        if last is None:
            return 0.0
        return (sampled - last[1]) / ((stamp_ns - last[0]) * 1e-9)
