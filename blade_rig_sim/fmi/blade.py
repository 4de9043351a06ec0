"""The blade as a co-simulation unit: what the exported FMU runs, free of any FMI library.

:class:`BladeUnit` is the rig's own stepping, composed as the rig composes it: a
:class:`~blade_rig_sim.stepping.stepper.Stepper`, the one owner of its inputs
(:class:`~blade_rig_sim.rig.inputs.KernelInputs`) and the pitch servo
(:class:`~blade_rig_sim.rig.pitch.PitchSource`, :class:`~blade_rig_sim.rig.servo.Servo`). A
communication step of h is h / dt RK4 steps of the configuration's dt, and only a whole number
of them: anything else is refused, never rounded. With ``command_on`` false the swashplate
law acts and a run is, bit for bit, :func:`~blade_rig_sim.stepping.simulate.simulate` of the
same configuration; with it, θ_cmd drives the pitch through the servo, as a controller's
command does on the rig.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import BladeRigError, InputError
from blade_rig_sim.fmi.variables import INPUTS, OUTPUTS, PARAMETER_SPECS
from blade_rig_sim.model.parameter_table import PARAMETERS, ParamValue
from blade_rig_sim.model.params import config_from_values
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.pitch import PitchSource
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.stepping.stepper import Stepper

__all__ = ["CONFIGURATION_FILE", "WHOLE_TOLERANCE", "BladeUnit", "Declaration", "Exchange",
           "checked_values", "steps_of"]

#: How far a communication step may be from a whole number of RK4 steps [steps]: rounding of
#: the importer's own time arithmetic, not a fraction of a step.
WHOLE_TOLERANCE = 1e-6


def checked_values(values: Mapping[str, object]) -> dict[str, ParamValue]:
    """Every FMU parameter's value, the defaults where ``values`` has none.

    Parameters
    ----------
    values : mapping
        Values by parameter name (the parameter table's keys and ``rig.servo.*``).

    Raises
    ------
    InputError
        For a name the FMU does not have, or a value its parameter refuses.
    """
    unknown = sorted(set(values) - set(PARAMETER_SPECS))
    if unknown:
        raise InputError(f"the blade FMU has no parameter {unknown[0]!r}")
    try:
        return {k: spec.validate(values.get(k, spec.default))
                for k, spec in PARAMETER_SPECS.items()}
    except BladeRigError as exc:
        raise InputError(str(exc)) from None


def steps_of(step_s: float, dt_s: float) -> int:
    """The RK4 steps in a communication step, which must be a whole number of them.

    Parameters
    ----------
    step_s : float
        The communication step [s].
    dt_s : float
        The RK4 step [s].

    Raises
    ------
    InputError
        For a step that is not positive or not a whole number of RK4 steps.
    """
    if not math.isfinite(step_s) or step_s <= 0:
        raise InputError(f"the communication step must be positive, got {step_s!r} s")
    ratio = step_s / dt_s
    n = round(ratio)
    if n < 1 or abs(ratio - n) > WHOLE_TOLERANCE:
        raise InputError(f"the communication step {step_s:g} s is not a whole number of RK4 "
                         f"steps of {dt_s:g} s ({ratio:.6g} steps); use a multiple of dt_s")
    return n


class BladeUnit:
    """One configured blade, stepped a communication step at a time.

    Parameters
    ----------
    values : mapping
        Values by parameter name (:func:`checked_values`): the model's and the servo's.
    """

    def __init__(self, values: Mapping[str, object]) -> None:
        checked = checked_values(values)
        self.config = config_from_values({k: checked[k] for k in PARAMETERS})
        self.stepper = Stepper(self.config)
        op = self.config.operating
        self.inputs = KernelInputs(self.stepper, airspeed_mps=op.airspeed_mps, law=op.law,
                                   on_held=lambda held, wanted, seen: None)
        self.pitch = PitchSource(self.inputs, Servo(ServoSpec.from_values(checked),
                                                    self.config.dt_s))
        index, labels = self.stepper.output_index, self.stepper.state_labels
        tip = f"alpha_{self.config.model.n_strips}"
        #: Where each output is: ("state" or "output", its index).
        self._where = {
            **{name: ("state", labels.index(name))
               for name in ("beta", "beta_dot", "phi", "phi_dot")},
            "cl": ("output", index["cl_section"]), "cm": ("output", index["cm_section"]),
            "alpha_tip": ("output", index[tip]), "theta_con": ("output", index["theta_con"]),
        }
        assert set(self._where) == {s.name for s in OUTPUTS}

    @property
    def time(self) -> float:
        """Sim time [s]."""
        return self.stepper.time

    def do_step(self, step_s: float, *, theta_cmd: float, airspeed_mps: float,
                command_on: bool) -> bool:
        """One communication step with the inputs held over it; False once diverged.

        Parameters
        ----------
        step_s : float
            The communication step [s], a whole number of the configuration's dt.
        theta_cmd : float
            The pitch command [rad] (acts with ``command_on``).
        airspeed_mps : float
            The airspeed U [m/s].
        command_on : bool
            Whether θ_cmd drives the pitch (else the swashplate law does).

        Raises
        ------
        InputError
            For a step that is not a whole number of RK4 steps, a U outside (0, 100] m/s or a
            θ_cmd that is not finite; nothing is stepped then.
        """
        n = steps_of(step_s, self.config.dt_s)
        if airspeed_mps != self.inputs.airspeed_set:
            try:
                PARAMETERS["airspeed_mps"].validate(airspeed_mps)
            except BladeRigError as exc:
                raise InputError(str(exc)) from None
        if command_on and not math.isfinite(theta_cmd):
            raise InputError(f"theta_cmd must be finite, got {theta_cmd!r}")
        if airspeed_mps != self.inputs.airspeed_set:
            self.inputs.set_airspeed(airspeed_mps)
        if not command_on:
            self.pitch.fall_back()
            return self.stepper.advance(n)
        self.pitch.take(theta_cmd)
        for _ in range(n):
            self.pitch.drive()
            if not self.pitch.step():
                return False
        return True

    def outputs(self) -> dict[str, float]:
        """The outputs at the current state, by FMI name."""
        state, out = self.stepper.current_state(), self.stepper.outputs()
        return {name: float(state[i] if kind == "state" else out[i])
                for name, (kind, i) in self._where.items()}


#: The configuration an exported FMU carries in its resources folder (parameter values, JSON).
CONFIGURATION_FILE = "blade_configuration.json"
_KINDS: dict[type, str] = {float: "real", int: "integer", bool: "boolean", str: "string"}


@dataclass(frozen=True)
class Declaration:
    """One FMU variable as both FMI faces declare it, with its getter and setter.

    Parameters
    ----------
    name : str
        Its FMI name.
    kind : {"real", "integer", "boolean", "string"}
        Its type.
    causality : {"parameter", "input", "output"}
        Its causality.
    variability : {"fixed", "continuous", "discrete"}
        Its variability.
    description : str
        What it is.
    unit : str
        Its unit ("" for none).
    getter : callable
        Reads its value.
    setter : callable or None
        Writes it (None for an output).
    """

    name: str
    kind: str
    causality: str
    variability: str
    description: str
    unit: str
    getter: Callable[[], Any]
    setter: Callable[[Any], None] | None


def _get(store: dict[str, Any], key: str) -> Callable[[], Any]:
    return lambda: store[key]


def _set(store: dict[str, Any], key: str) -> Callable[[Any], None]:
    return lambda value: store.__setitem__(key, value)


class Exchange:
    """What an FMI slave's variables read and write, and its calls into a :class:`BladeUnit`.

    The FMI 2 and FMI 3 slaves are faces of it: their variables' getters and setters are
    entries of :attr:`values` (parameters), :attr:`signals` (inputs) and :attr:`out`
    (outputs); an error is one line for the FMU's log, never an exception into the importer.

    Parameters
    ----------
    resources : str
        The FMU's resources folder, which holds :data:`CONFIGURATION_FILE`.
    """

    def __init__(self, resources: str) -> None:
        text = (Path(resources) / CONFIGURATION_FILE).read_text(encoding="utf-8")
        self.values: dict[str, ParamValue] = checked_values(json.loads(text))
        self.signals: dict[str, float | bool] = {s.name: s.start for s in INPUTS}
        self.signals["U"] = float(self.values["airspeed_mps"])
        self.out: dict[str, float] = {s.name: 0.0 for s in OUTPUTS}
        self.unit: BladeUnit | None = None

    def declarations(self) -> Iterator[Declaration]:
        """Every FMU variable with its accessors: parameters, inputs, then outputs."""
        for key, spec in PARAMETER_SPECS.items():
            yield Declaration(key, _KINDS[spec.kind], "parameter", "fixed", spec.doc,
                              spec.unit if spec.kind is float else "", _get(self.values, key),
                              _set(self.values, key))
        for s in INPUTS:
            yield Declaration(s.name, s.kind, "input",
                              "continuous" if s.kind == "real" else "discrete", s.description,
                              s.unit, _get(self.signals, s.name), _set(self.signals, s.name))
        for s in OUTPUTS:
            yield Declaration(s.name, "real", "output", "continuous", s.description, s.unit,
                              _get(self.out, s.name), None)

    def start(self) -> str | None:
        """Build the blade from the parameters as set; the error line, or None."""
        try:
            self.unit = BladeUnit(self.values)
        except BladeRigError as exc:
            return f"blade FMU: {exc}"
        self.signals["U"] = self.unit.inputs.airspeed_set
        self.out.update(self.unit.outputs())
        return None

    def step(self, t_s: float, step_s: float) -> str | None:
        """One communication step from ``t_s``; the error line, or None.

        Parameters
        ----------
        t_s : float
            The importer's time at the step's start [s]: it must be the blade's.
        step_s : float
            The communication step [s].
        """
        unit = self.unit
        if unit is None:
            return "blade FMU: doStep before the end of initialisation"
        if abs(t_s - unit.time) > WHOLE_TOLERANCE * unit.config.dt_s:
            return f"blade FMU: doStep at t = {t_s:g} s, but the blade is at {unit.time:g} s"
        try:
            ok = unit.do_step(step_s, theta_cmd=float(self.signals["theta_cmd"]),
                              airspeed_mps=float(self.signals["U"]),
                              command_on=bool(self.signals["command_on"]))
        except BladeRigError as exc:
            return f"blade FMU: {exc}"
        self.out.update(unit.outputs())
        return None if ok else f"blade FMU: the run diverged at t = {unit.time:g} s"
