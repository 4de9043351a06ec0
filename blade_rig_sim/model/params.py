"""Typed, immutable model parameters (MODEL.md §2, §3, §4, §5), and a configuration from a file.

The values of :data:`~blade_rig_sim.model.parameter_table.PARAMETERS` (the table of every
parameter's default, type, unit, range and meaning) become one typed :class:`SimConfig`.

The YAML file is a ROS 2 parameters file: ``{node or '/**': {ros__parameters: {...}}}``, nested
mappings flattened with dots (``structure.radius_m``). Keys under ``rig.`` belong to the ROS node
and are validated there; every other key must be one of
:data:`~blade_rig_sim.model.parameter_table.PARAMETERS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.parameter_table import (
    NODE_PREFIX,
    PARAMETERS,
    RUNTIME_KEYS,
    ParamSpec,
    ParamValue,
)

Case = Literal["A", "B", "C"]
Forcing = Literal["inertial", "spring", "aero"]
Aero = Literal["quasi_steady", "onera"]


@dataclass(frozen=True, kw_only=True)
class Structure:
    """Table 1: the blade's geometry, inertias and natural frequencies."""

    radius_m: float
    chord_m: float
    omega_beta_hz: float
    omega_phi_hz: float
    lock_number: float
    y_am_m: float
    y_ac_m: float
    I_beta: float
    I_y: float
    I_f: float

    @property
    def semi_chord_m(self) -> float:
        """b, the semi-chord [m]."""
        return self.chord_m / 2

    @property
    def omega_beta(self) -> float:
        """ω_β [rad/s]."""
        return 2 * math.pi * self.omega_beta_hz

    @property
    def omega_phi(self) -> float:
        """ω_φ [rad/s]."""
        return 2 * math.pi * self.omega_phi_hz

    @property
    def Iy_bar(self) -> float:  # noqa: N802 - the paper's symbol
        """Ī_y = I_y/I_β, the flap–pitch inertial coupling [-]."""
        return self.I_y / self.I_beta

    @property
    def If_bar(self) -> float:  # noqa: N802
        """Ī_f = I_f/I_β, the pitch inertia [-]."""
        return self.I_f / self.I_beta

    @property
    def K_phi(self) -> float:  # noqa: N802
        """Pitch stiffness over I_β, K_φ = ω_φ² Ī_f [1/s²] (Nomenclature)."""
        return self.omega_phi**2 * self.If_bar

    @property
    def c_bar(self) -> float:
        """c̄ = c/R, the chord over the radius [-]."""
        return self.chord_m / self.radius_m

    @property
    def y_ac_bar(self) -> float:
        """ȳ_ac = y_ac/c, the aerodynamic centre aft of the pitch axis in chords [-]."""
        return self.y_ac_m / self.chord_m


@dataclass(frozen=True, kw_only=True)
class Airfoil:
    """Table 2: NACA 0012 static curve constants that the user may change (D4)."""

    a0l: float
    a0m: float
    b1: float
    b2: float


@dataclass(frozen=True, kw_only=True)
class Onera:
    """§4: ONERA coefficients, attached flow (s, k_v, λ, α, σ) and stall law (√r, a, e)."""

    s_l: float
    kv_l: float
    lambda_l: float
    alpha_l: float
    sigma_l: float
    s_m: float
    kv_m: float
    lambda_m: float
    alpha_m: float
    sigma_m: float
    sqrt_r0: float
    r2: float
    a0: float
    a2: float
    e2: float


@dataclass(frozen=True, kw_only=True)
class Freeplay:
    """§5.1: pitch freeplay, half-width φ_a, optional centre offset and in-gap moment."""

    phi_a_rad: float
    phi_c_rad: float = 0.0
    preload_moment: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Model:
    """Everything that defines the equations of motion (not the operating point)."""

    case: Case
    forcing: Forcing
    n_strips: int
    structure: Structure
    airfoil: Airfoil
    onera: Onera
    freeplay: Freeplay

    @property
    def aero(self) -> Aero:
        """Case A: quasi-steady linear aerodynamics (D3); cases B and C: ONERA."""
        return "quasi_steady" if self.case == "A" else "onera"

    @property
    def has_freeplay(self) -> bool:
        """Cases A and C have pitch freeplay; case B a linear pitch spring."""
        return self.case != "B"

    @property
    def n_states(self) -> int:
        """4 for case A, 6N + 4 with ONERA (eq. 21)."""
        return 4 if self.aero == "quasi_steady" else 4 + 6 * self.n_strips


#: Each kernel input, the parameter it is set by, and the factor from the parameter's unit to
#: the input's: the one conversion of the operating point's units.
INPUT_UNITS: Mapping[str, tuple[str, float]] = MappingProxyType({
    "airspeed_mps": ("airspeed_mps", 1.0), "theta0_rad": ("theta0_deg", math.pi / 180.0),
    "theta_s_rad": ("theta_s_deg", math.pi / 180.0), "omega_radps": ("freq_hz", 2 * math.pi),
    "gust_w_mps": ("gust_w_mps", 1.0),
})


@dataclass(frozen=True, kw_only=True)
class OperatingPoint:
    """The inputs a tunnel operator sets.

    The airspeed, the swashplate law θ0 + θs sin Ωt (10) and a steady vertical gust w.
    """

    airspeed_mps: float
    theta0_rad: float = 0.0
    theta_s_rad: float = 0.0
    omega_radps: float = 0.0
    gust_w_mps: float = 0.0

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> OperatingPoint:
        """Build the operating point from flat parameters: the one conversion to rad, rad/s.

        Parameters
        ----------
        values : mapping
            Validated flat parameters with ``airspeed_mps`` [m/s], ``theta0_deg`` and
            ``theta_s_deg`` [deg] and ``freq_hz`` [Hz].

        Returns
        -------
        OperatingPoint
            U [m/s], θ0 and θs [rad], Ω [rad/s].
        """
        return cls(**{name: float(values[key]) * factor  # type: ignore[arg-type]
                      for name, (key, factor) in INPUT_UNITS.items()})

    @property
    def law(self) -> tuple[float, float, float]:
        """(θ0 [rad], θs [rad], Ω [rad/s]) of the swashplate law θ0 + θs sin Ωt."""
        return self.theta0_rad, self.theta_s_rad, self.omega_radps


@dataclass(frozen=True, kw_only=True)
class InitialState:
    """Initial structural state; the aerodynamic states start at zero (§1.6)."""

    beta: float = 0.0
    beta_dot: float = 0.0
    phi: float = 0.0
    phi_dot: float = 0.0


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    """A complete, validated run: model, operating point, initial state and integration."""

    model: Model
    operating: OperatingPoint
    initial: InitialState
    dt_s: float = 1e-3
    phi_max_rad: float = math.pi / 2
    beta_max_rad: float = math.pi / 4
    values: Mapping[str, ParamValue] = field(default_factory=dict, compare=False, repr=False)

    def with_values(self, **overrides: ParamValue) -> SimConfig:
        """A new config with some flat keys changed (``theta0_deg=3``; dots as ``__``).

        Only the changed keys are validated again (the rest were when this one was built),
        which is what makes a change between two rig steps cheap.

        Parameters
        ----------
        **overrides : ParamValue
            The new values by flat key (dots written ``__``).
        """
        values = {**self.values, **_validated(dotted(overrides))}
        _check_consistency(values)
        return _built(values)


def dotted(keywords: Mapping[str, object]) -> dict[str, object]:
    """Keyword arguments as flat keys: a nested key's dots written ``__`` become dots again.

    Parameters
    ----------
    keywords : mapping
        Keyword arguments, dots written ``__``.
    """
    return {k.replace("__", "."): v for k, v in keywords.items()}


def defaults() -> dict[str, ParamValue]:
    """The default flat parameter mapping."""
    return {k: s.default for k, s in PARAMETERS.items()}


def validate_values(values: Mapping[str, object]) -> dict[str, ParamValue]:
    """Validate a flat mapping of model keys (missing keys take their default).

    Parameters
    ----------
    values : mapping
        Values by flat model key.
    """
    out = {**defaults(), **_validated(values)}
    _check_consistency(out)
    return out


def _validated(values: Mapping[str, object]) -> dict[str, ParamValue]:
    """Each model key of ``values`` validated on its own (node keys left out)."""
    out: dict[str, ParamValue] = {}
    for key, value in values.items():
        if key.startswith(NODE_PREFIX):
            continue
        spec = PARAMETERS.get(key)
        if spec is None:
            raise ConfigError(key, "unknown parameter" + _did_you_mean(key))
        out[key] = spec.validate(value)
    return out


def whole_steps(duration_s: float, dt_s: float, what: str) -> int:
    """Count the steps of a duration: the one rule for every duration of the package.

    A run, the rig's ``rig.duration_s`` and a run sheet's dwell all go through it. A positive
    duration that rounds to no step is refused: it would otherwise read as "no limit".

    Parameters
    ----------
    duration_s : float
        The duration [s]; 0 means no limit.
    dt_s : float
        The step [s].
    what : str
        The parameter's name, for the error.

    Returns
    -------
    int
        ``round(duration_s / dt_s)``.

    Raises
    ------
    InputError
        When a positive duration is shorter than half a step.

    Examples
    --------
    >>> whole_steps(20.0, 1e-3, "rig.duration_s")
    20000
    >>> whole_steps(0.0004, 1e-3, "rig.duration_s")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    blade_rig_sim.errors.InputError: rig.duration_s = 0.0004 s is shorter than one step ...
    """
    steps = round(duration_s / dt_s)
    if duration_s > 0 and steps < 1:
        raise InputError(f"{what} = {duration_s:g} s is shorter than one step "
                         f"(dt = {dt_s:g} s)")
    return steps


def _did_you_mean(key: str) -> str:
    import difflib

    close = difflib.get_close_matches(key, PARAMETERS, n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_consistency(v: Mapping[str, ParamValue]) -> None:
    iy = float(v["structure.I_y"]) / float(v["structure.I_beta"])
    if_ = float(v["structure.I_f"]) / float(v["structure.I_beta"])
    if if_ - iy * iy <= 0:
        raise ConfigError(
            "structure.I_y",
            f"the inertia matrix is not positive definite (Ī_f − Ī_y² = {if_ - iy * iy:.3g})",
        )
    if abs(float(v["structure.y_ac_m"])) > float(v["structure.chord_m"]):
        raise ConfigError("structure.y_ac_m", "the a.c. offset exceeds the chord")


def config_from_values(values: Mapping[str, object]) -> SimConfig:
    """Build a :class:`SimConfig` from a flat mapping, validating every key.

    Parameters
    ----------
    values : mapping
        Values by flat key.
    """
    return _built(validate_values(values))


#: The table's keys of each parameter group, by field name (``structure.I_y`` → ``I_y``).
_GROUPS = {group: {k.removeprefix(f"{group}."): k for k in PARAMETERS if k.startswith(f"{group}.")}
           for group in ("structure", "airfoil", "onera")}


def _built(v: dict[str, ParamValue]) -> SimConfig:
    """The :class:`SimConfig` of a validated flat mapping."""

    def f(key: str) -> float:
        return float(v[key])

    def group(name: str) -> dict[str, float]:
        return {field: f(key) for field, key in _GROUPS[name].items()}

    deg = math.radians
    structure = Structure(**group("structure"))
    airfoil = Airfoil(**group("airfoil"))
    onera = Onera(**group("onera"))
    model = Model(
        case=v["case"],  # type: ignore[arg-type]  # validated against choices
        forcing=v["forcing"],  # type: ignore[arg-type]
        n_strips=int(v["n_strips"]),
        structure=structure,
        airfoil=airfoil,
        onera=onera,
        freeplay=Freeplay(
            phi_a_rad=deg(f("freeplay.phi_a_deg")),
            phi_c_rad=deg(f("freeplay.phi_c_deg")),
            preload_moment=f("freeplay.preload_moment"),
        ),
    )
    return SimConfig(
        model=model,
        operating=OperatingPoint.from_values(v),
        initial=InitialState(
            beta=f("initial.beta_rad"),
            beta_dot=f("initial.beta_dot_radps"),
            phi=f("initial.phi_rad"),
            phi_dot=f("initial.phi_dot_radps"),
        ),
        dt_s=f("dt_s"),
        phi_max_rad=f("divergence.phi_max_rad"),
        beta_max_rad=f("divergence.beta_max_rad"),
        values=v,
    )

__all__ = [
    "INPUT_UNITS",
    "NODE_PREFIX",
    "PARAMETERS",
    "RUNTIME_KEYS",
    "Airfoil",
    "Freeplay",
    "InitialState",
    "Model",
    "Onera",
    "OperatingPoint",
    "ParamSpec",
    "ParamValue",
    "SimConfig",
    "Structure",
    "config_from_values",
    "defaults",
    "dotted",
    "validate_values",
    "whole_steps",
]
