"""Typed, immutable model parameters (MODEL.md §2, §3, §4, §5) and their YAML loader.

One table, :data:`PARAMETERS`, names every parameter of the model with its default, type, unit,
allowed range and meaning. The YAML loader, the command line and the ROS node all validate
against it, so an out-of-range value is refused with the same message everywhere.

The YAML file is a ROS 2 parameters file: ``{node or '/**': {ros__parameters: {...}}}``, nested
mappings flattened with dots (``structure.radius_m``). Keys under ``rig.`` belong to the ROS node
and are validated there; every other key must be one of :data:`PARAMETERS`.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Mapping
from dataclasses import KW_ONLY, dataclass, field
from pathlib import Path
from typing import Literal

import yaml

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.files import read_text

Case = Literal["A", "B", "C"]
Forcing = Literal["inertial", "spring", "aero"]
Aero = Literal["quasi_steady", "onera"]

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
    def kind(self) -> type:
        return type(self.default)

    def range_text(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind in (str, bool):
            return f"any {self.kind.__name__}"
        left = "(" if self.lo_open else "["
        special = "".join(f"{x:g} or " for x in self.also)
        return f"{special}{left}{self.lo:g}, {self.hi:g}]"

    def validate(self, value: object) -> ParamValue:
        """Return ``value`` converted to this parameter's type, or raise :class:`ConfigError`."""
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
        if kind is int:
            if not isinstance(value, int) and not float(value).is_integer():
                raise ConfigError(self.key, f"got {_short(value)}, expected an integer")
            value = int(value)
        else:
            value = float(value)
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
        return self.I_y / self.I_beta

    @property
    def If_bar(self) -> float:  # noqa: N802
        return self.I_f / self.I_beta

    @property
    def K_phi(self) -> float:  # noqa: N802
        """Pitch stiffness over I_β, K_φ = ω_φ² Ī_f [1/s²] (Nomenclature)."""
        return self.omega_phi**2 * self.If_bar

    @property
    def c_bar(self) -> float:
        return self.chord_m / self.radius_m

    @property
    def y_ac_bar(self) -> float:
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


@dataclass(frozen=True, kw_only=True)
class OperatingPoint:
    """The inputs a tunnel operator sets: airspeed and the swashplate law θ0 + θs sin Ωt (10)."""

    airspeed_mps: float
    theta0_rad: float = 0.0
    theta_s_rad: float = 0.0
    omega_radps: float = 0.0

    @classmethod
    def from_values(cls, values: Mapping[str, object]) -> OperatingPoint:
        """The operating point of the flat parameters (``airspeed_mps``, ``theta0_deg``,
        ``theta_s_deg``, ``freq_hz``): the one conversion of degrees and Hz to rad, rad/s."""
        def f(key: str) -> float:
            return float(values[key])  # type: ignore[arg-type]

        return cls(airspeed_mps=f("airspeed_mps"), theta0_rad=math.radians(f("theta0_deg")),
                   theta_s_rad=math.radians(f("theta_s_deg")),
                   omega_radps=2 * math.pi * f("freq_hz"))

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
        """A new config with some flat keys changed (``theta0_deg=3``; dots as ``__``)."""
        flat = dict(self.values)
        flat.update({k.replace("__", "."): v for k, v in overrides.items()})
        return config_from_values(flat)


def defaults() -> dict[str, ParamValue]:
    """The default flat parameter mapping."""
    return {k: s.default for k, s in PARAMETERS.items()}


def validate_values(values: Mapping[str, object]) -> dict[str, ParamValue]:
    """Validate a flat mapping of model keys (missing keys take their default)."""
    out = defaults()
    for key, value in values.items():
        if key.startswith(NODE_PREFIX):
            continue
        spec = PARAMETERS.get(key)
        if spec is None:
            raise ConfigError(key, "unknown parameter" + _did_you_mean(key))
        out[key] = spec.validate(value)
    _check_consistency(out)
    return out


def whole_steps(duration_s: float, dt_s: float, what: str) -> int:
    """The number of ``dt_s`` steps in ``duration_s`` (rounded): the one rule for every
    duration (a run, the rig's ``rig.duration_s``, a run sheet's dwell). A positive duration
    that rounds to no step is refused: it would otherwise read as "no limit"."""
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
    """Build a :class:`SimConfig` from a flat mapping, validating every key."""
    v = validate_values(values)

    def f(key: str) -> float:
        return float(v[key])

    deg = math.radians
    structure = Structure(
        **{k.removeprefix("structure."): f(k) for k in v if k.startswith("structure.")}
    )
    airfoil = Airfoil(**{k.removeprefix("airfoil."): f(k) for k in v if k.startswith("airfoil.")})
    onera = Onera(**{k.removeprefix("onera."): f(k) for k in v if k.startswith("onera.")})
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


def flatten(tree: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    """Flatten nested mappings with dotted keys, as ROS 2 parameter files do."""
    out: dict[str, object] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


#: Aliases one YAML document may use: enough for any hand-written file, too few for an alias
#: bomb, whose expansion (by flattening or printing) would be exponential in them.
MAX_YAML_ALIASES = 16


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing documents with more than ``MAX_YAML_ALIASES`` aliases."""

    aliases = 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_YAML_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_YAML_ALIASES} aliases")
        node: yaml.Node | None = super().compose_node(parent, index)
        return node


def read_yaml(path: str | Path, what: str = "config") -> object:
    """A YAML file's document; a missing, unreadable, oversized, non-UTF-8, malformed or
    alias-bombed file (or one that is not a regular file) is one ConfigError."""
    path = Path(path)
    try:
        text = read_text(path, what)
    except InputError as exc:
        raise ConfigError(what, str(exc).removeprefix(f"{what}: ")) from None
    loader = _BoundedLoader(text)
    try:
        return loader.get_single_data()
    except yaml.YAMLError as exc:
        raise ConfigError(what, f"{path} is not valid YAML: {exc}") from None
    finally:
        loader.dispose()


def read_parameter_file(path: str | Path, node_name: str = "rig_node") -> dict[str, object]:
    """Read a ROS 2 parameters YAML file: the ``/**`` section, then ``node_name``'s, flattened."""
    path = Path(path)
    doc = read_yaml(path)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise ConfigError("config", f"{path}: expected a mapping of node names")
    flat: dict[str, object] = {}
    for section in ("/**", node_name, f"/{node_name}"):
        body = doc.get(section)
        if body is None:
            continue
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict):
            raise ConfigError("config", f"{path}: section '{section}' has no ros__parameters")
        flat.update(flatten(body["ros__parameters"]))
    if not flat and doc:
        raise ConfigError("config", f"{path}: no '/**' or '{node_name}' section")
    return flat


def load_config(
    path: str | Path | None = None, overrides: Mapping[str, object] | None = None, *,
    onera: Mapping[str, float] | None = None,
) -> SimConfig:
    """Load and validate a parameters file (default: the packaged ``config/rig.yaml``).

    Precedence: the file, then ``onera`` (the values of a named ONERA set,
    :meth:`~blade_rig_sim.model.onera_sets.OneraSet.values`), then ``overrides``.
    """
    from blade_rig_sim.resources import default_config_path

    values = read_parameter_file(path if path is not None else default_config_path())
    values.update(onera or {})
    values.update(overrides or {})
    return config_from_values(values)


#: Overrides for an unforced run at θ0 = 0 starting with φ' = 0 (the paper's autonomous cases).
UNFORCED: dict[str, ParamValue] = {
    "theta_s_deg": 0.0, "freq_hz": 0.0, "theta0_deg": 0.0, "initial__phi_dot_radps": 0.0}


def preset(case: Case, **overrides: ParamValue) -> SimConfig:
    """The paper's defaults for one case, with flat-key overrides (dots written as ``__``)."""
    flat: dict[str, object] = dict(defaults())
    flat["case"] = case
    flat.update({k.replace("__", "."): v for k, v in overrides.items()})
    return config_from_values(flat)


__all__ = [
    "PARAMETERS",
    "RUNTIME_KEYS",
    "Airfoil",
    "Freeplay",
    "InitialState",
    "Model",
    "Onera",
    "OperatingPoint",
    "ParamSpec",
    "SimConfig",
    "Structure",
    "config_from_values",
    "defaults",
    "load_config",
    "preset",
    "read_parameter_file",
    "validate_values",
]
