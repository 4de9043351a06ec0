"""The table of the model's parameters.

One :class:`ParamSpec` per key (default, type, unit, allowed range, meaning; MODEL.md §2–§5). The
YAML loader, the command line and the ROS node all validate against :data:`PARAMETERS`, so an
out-of-range value is refused with the same message everywhere.
"""

from __future__ import annotations

import builtins
import math
import reprlib
from dataclasses import KW_ONLY, dataclass

from blade_rig_sim.errors import ConfigError

__all__ = ["NODE_PREFIX", "PARAMETERS", "RUNTIME_KEYS", "ParamSpec", "ParamValue"]


#: A parameter's value: a flag, a number or a name.
ParamValue = bool | float | int | str

#: Prefix of the keys that belong to the ROS node, not to the model.
NODE_PREFIX = "rig."


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its default, type, allowed values, unit and meaning."""

    key: str
    default: ParamValue
    doc: str
    _: KW_ONLY
    unit: str = ""
    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    also: tuple[float, ...] = ()  # special values allowed outside [lo, hi] (0 = as fast as …)
    runtime: bool = False  # may change between steps without a reset

    @property
    def kind(self) -> builtins.type:  # the builtin, not one of the attributes named type
        """The parameter's Python type (that of its default)."""
        return type(self.default)

    def range_text(self) -> str:
        """The allowed values in words, for error messages and the docs."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind in (str, bool):
            return f"any {self.kind.__name__}"
        left = "(" if self.lo_open else "["
        special = "".join(f"{x:g} or " for x in self.also)
        return f"{special}{left}{self.lo:g}, {self.hi:g}]"

    def validate(self, value: object) -> ParamValue:
        """Return ``value`` converted to this parameter's type, or raise a ConfigError.

        The :class:`~blade_rig_sim.errors.ConfigError` names the key and the range.

        Parameters
        ----------
        value : object
            What a door gives: a ROS parameter, a YAML value, a JSON number or text.
        """
        kind = self.kind
        if kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(self.key, f"got {_short(value)}, expected true or false")
            return value
        if kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise ConfigError(self.key, f"got {_short(value)}, expected {self.range_text()}")
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind_name = type(value).__name__
            raise ConfigError(self.key, f"got {_short(value)} ({kind_name}), expected a number")
        try:
            as_float = float(value)
        except OverflowError:  # an integer of hundreds of digits: never formatted whole
            bits = value.bit_length() if isinstance(value, int) else 0
            raise ConfigError(self.key, f"got an integer of {bits} bits, expected "
                              f"{self.range_text()}") from None
        if kind is int:
            if not isinstance(value, int) and not as_float.is_integer():
                raise ConfigError(self.key, f"got {_short(value)}, expected an integer")
            value = int(value)
        else:
            value = as_float
        if not math.isfinite(value):
            raise ConfigError(self.key, f"got {_short(value)}, expected a finite number")
        too_low = value <= self.lo if self.lo_open else value < self.lo
        if (too_low or value > self.hi) and value not in self.also:
            unit = f" {self.unit}" if self.unit else ""
            raise ConfigError(self.key, f"{value:g}{unit} is outside {self.range_text()}")
        return value


def _short(value: object) -> str:
    """``repr(value)`` cut to a line: a hostile value (a nested alias bomb) never expands."""
    return reprlib.repr(value)


#: Short for :class:`ParamSpec` in the table below.
_p = ParamSpec
_PI = math.pi
#: Every model parameter, defaults from MODEL.md (Table 1, Table 2, §4, D1, D4).
PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        _p("case", "C", "paper case: A freeplay + linear aero, B linear spring + ONERA, C both",
           choices=("A", "B", "C")),
        _p("forcing", "inertial", "how θ_con excites the blade (D1)",
           choices=("inertial", "spring", "aero")),
        _p("n_strips", 4, "number of equal aerodynamic strips N", lo=1, hi=64),
        _p("airspeed_mps", 12.0, "free-stream airspeed U", unit="m/s", lo=0.0, hi=100.0,
           lo_open=True, runtime=True),
        _p("theta0_deg", 1.0, "collective pitch θ0", unit="deg", lo=-30.0, hi=30.0, runtime=True),
        _p("theta_s_deg", 1.5, "cyclic pitch amplitude θs", unit="deg", lo=0.0, hi=30.0,
           runtime=True),
        _p("freq_hz", 11.0, "cyclic frequency Ω/2π", unit="Hz", lo=0.0, hi=200.0, runtime=True),
        _p("gust_w_mps", 0.0, "vertical gust w (up positive), added to every strip's "
           "perpendicular inflow U_P", unit="m/s", lo=-50.0, hi=50.0, runtime=True),
        _p("initial.beta_rad", 0.0, "initial flap angle β(0)", unit="rad", lo=-_PI, hi=_PI),
        _p("initial.beta_dot_radps", 0.0, "initial flap rate β'(0)", unit="rad/s",
           lo=-1000.0, hi=1000.0),
        _p("initial.phi_rad", 0.1, "initial elastic pitch φ(0)", unit="rad", lo=-_PI, hi=_PI),
        _p("initial.phi_dot_radps", -5.0, "initial pitch rate φ'(0)", unit="rad/s",
           lo=-1000.0, hi=1000.0),
        _p("dt_s", 1e-3, "fixed RK4 step (D8)", unit="s", lo=1e-6, hi=5e-3),
        _p("divergence.phi_max_rad", _PI / 2, "|φ| beyond which a run is divergent (§7.3)",
           unit="rad", lo=0.0, hi=10.0, lo_open=True),
        _p("divergence.beta_max_rad", _PI / 4, "|β| beyond which a run is divergent (§7.3)",
           unit="rad", lo=0.0, hi=10.0, lo_open=True),
        _p("structure.radius_m", 0.5, "blade length R", unit="m", lo=0.0, hi=10.0, lo_open=True),
        _p("structure.chord_m", 0.1, "chord c", unit="m", lo=0.0, hi=2.0, lo_open=True),
        _p("structure.omega_beta_hz", 15.0, "flap natural frequency ω_β/2π", unit="Hz",
           lo=0.0, hi=1000.0, lo_open=True),
        _p("structure.omega_phi_hz", 30.0, "pitch natural frequency ω_φ/2π", unit="Hz",
           lo=0.0, hi=1000.0, lo_open=True),
        _p("structure.lock_number", 1.588, "Lock number γ (0 = vacuum)", lo=0.0, hi=50.0),
        _p("structure.y_am_m", 0.005, "c.g. offset aft of the pitch axis (enters via I_y)",
           unit="m", lo=-1.0, hi=1.0),
        _p("structure.y_ac_m", -0.005, "a.c. offset aft of the pitch axis", unit="m",
           lo=-1.0, hi=1.0),
        _p("structure.I_beta", 3.757e-3, "flap inertia I_β (only ratios enter)", unit="kgf m s²",
           lo=0.0, hi=1e6, lo_open=True),
        _p("structure.I_y", 5.6355e-5, "flap-pitch product of inertia I_y", unit="kgf m s²",
           lo=-1e6, hi=1e6),
        _p("structure.I_f", 0.939e-5, "pitch inertia I_f", unit="kgf m s²", lo=0.0, hi=1e6,
           lo_open=True),
        _p("freeplay.phi_a_deg", 1.0, "freeplay half-width φ_a (cases A and C)", unit="deg",
           lo=0.0, hi=20.0),
        _p("freeplay.phi_c_deg", 0.0, "freeplay centre offset φ_c (structural preload)",
           unit="deg", lo=-20.0, hi=20.0),
        _p("freeplay.preload_moment", 0.0, "constant moment M_0/I_β inside the gap",
           unit="1/s²", lo=-1e4, hi=1e4),
        _p("airfoil.a0l", 5.73, "lift-curve slope a0l (Table 2)", unit="1/rad", lo=0.0, hi=20.0,
           lo_open=True),
        _p("airfoil.a0m", 0.0, "moment-curve slope a0m", unit="1/rad", lo=-5.0, hi=5.0),
        _p("airfoil.b1", -0.0251474, "C_ms cubic coefficient b1 (D4; printed value -0.036618)",
           lo=-1.0, hi=1.0),
        _p("airfoil.b2", 0.00539308, "C_ms cubic coefficient b2 (D4; with printed b1: 0.00921661)",
           lo=-1.0, hi=1.0),
        _p("onera.s_l", 0.09 * 180.0 / _PI, "lift apparent-mass α' coefficient s_l",
           lo=-50.0, hi=50.0),
        _p("onera.kv_l", _PI / 2, "lift apparent-mass θ'' coefficient k_vl", lo=-50.0, hi=50.0),
        _p("onera.lambda_l", 0.17, "lift circulatory pole λ_l", lo=0.0, hi=10.0, lo_open=True),
        _p("onera.alpha_l", 0.53, "lift circulatory feed-through α_l", lo=0.0, hi=10.0),
        _p("onera.sigma_l", 5.73, "lift circulatory θ' coefficient σ_l", lo=-50.0, hi=50.0),
        _p("onera.s_m", -_PI / 4, "moment apparent-mass α' coefficient s_m", lo=-50.0, hi=50.0),
        _p("onera.kv_m", -3 * _PI / 16, "moment apparent-mass θ'' coefficient k_vm",
           lo=-50.0, hi=50.0),
        _p("onera.lambda_m", 0.17, "moment circulatory pole λ_m", lo=0.0, hi=10.0, lo_open=True),
        _p("onera.alpha_m", 0.53, "moment circulatory feed-through α_m", lo=0.0, hi=10.0),
        _p("onera.sigma_m", -_PI / 4, "moment circulatory θ' coefficient σ_m", lo=-50.0, hi=50.0),
        _p("onera.sqrt_r0", 0.2, "stall law √r = √r0 + r2 ΔC²", lo=0.0, hi=10.0, lo_open=True),
        _p("onera.r2", 0.1, "stall law √r = √r0 + r2 ΔC²", lo=0.0, hi=10.0),
        _p("onera.a0", 0.25, "stall law a = a0 + a2 ΔC²", lo=0.0, hi=10.0),
        _p("onera.a2", 0.1, "stall law a = a0 + a2 ΔC²", lo=0.0, hi=10.0),
        _p("onera.e2", -0.6, "stall law e_P = e2 ΔC²", lo=-10.0, hi=10.0),
    )
}

#: The parameters a running rig may change between two steps.
RUNTIME_KEYS = frozenset(k for k, s in PARAMETERS.items() if s.runtime)
