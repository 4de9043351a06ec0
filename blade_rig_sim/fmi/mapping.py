"""How a controller FMU is wired to the rig.

Its inputs come from the rig's signals and its output is the pitch command, each with a
scale and an offset, units checked where the FMU declares them.

A mapping is a small document (YAML or JSON)::

    inputs:                      # FMU variable: the rig signal it reads
      phi: phi                   # shorthand: {signal: phi}
      phi_dot: {signal: phi_dot}
      phi_deg: {signal: phi, scale: 57.29577951308232, unit: deg}
    output: {variable: theta_cmd, scale: 1.0, offset: 0.0}
    parameters: {kp: 0.5}        # FMU parameters set before initialisation

An FMU input gets ``scale · signal + offset``; the command is ``scale · output + offset``
[rad]. Where the FMU declares a unit, it must be the signal's (or, with ``unit``, the one
the entry states it converts to); a variable the FMU does not have, an input that is not an
input, an output that is not an output, or one that is not a real is refused in one line.
Without a mapping, the FMU's inputs named as rig signals read them and its output
``theta_cmd`` is the command.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from blade_rig_sim.errors import InputError
from blade_rig_sim.fmi.archive import FmuInfo, Variable

__all__ = ["REAL_TYPES", "SIGNALS", "Link", "Wiring", "read_mapping", "wire"]

#: The rig's signals a controller FMU may read, with their units: the state's time, the
#: measured flap and pitch and their rates (``/joint_states``), and the swashplate law at the
#: state's time (from ``/blade_rig/config`` and ``/swashplate``).
SIGNALS: dict[str, str] = {"t": "s", "beta": "rad", "beta_dot": "rad/s", "phi": "rad",
                           "phi_dot": "rad/s", "theta_law": "rad"}
#: The FMI types of a real number.
REAL_TYPES = ("Real", "Float64", "Float32")


@dataclass(frozen=True)
class Link:
    """One variable of the FMU and what it is on the rig's side.

    Parameters
    ----------
    variable : Variable
        The FMU's variable.
    signal : str
        The rig signal (an input's; ``theta_cmd`` for the output).
    scale : float
        The factor applied.
    offset : float
        The offset added after it.
    """

    variable: Variable
    signal: str
    scale: float = 1.0
    offset: float = 0.0


@dataclass(frozen=True)
class Wiring:
    """A checked mapping: the FMU's inputs, its output and the parameters set on it.

    Parameters
    ----------
    inputs : tuple of Link
        The FMU's inputs, each from a rig signal.
    output : Link
        The FMU's output that is the pitch command.
    parameters : dict
        Values by value reference, set before initialisation.
    """

    inputs: tuple[Link, ...]
    output: Link
    parameters: dict[int, float]

    def input_values(self, signals: Mapping[str, float]) -> list[float]:
        """The FMU's input values for the rig's signals now.

        Parameters
        ----------
        signals : mapping
            The rig signals by name (:data:`SIGNALS`).
        """
        return [link.scale * signals[link.signal] + link.offset for link in self.inputs]

    def command(self, output: float) -> float:
        """The pitch command [rad] the FMU's output value stands for.

        Parameters
        ----------
        output : float
            The output variable's value.
        """
        return self.output.scale * output + self.output.offset


def read_mapping(path: str | Path) -> object:
    """A mapping document from a YAML or JSON file (checked by :func:`wire`).

    Parameters
    ----------
    path : str or Path
        The file.
    """
    from blade_rig_sim.model.parameter_files import read_yaml

    return read_yaml(path, "FMU mapping")


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"FMU mapping: {where} must be a number, got {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:
        raise InputError(f"FMU mapping: {where} is too large") from None
    if not math.isfinite(number):
        raise InputError(f"FMU mapping: {where} must be finite")
    return number


def _entry(value: object, key: str, where: str) -> dict[str, object]:
    """A mapping entry: a name alone is ``{key: name}``."""
    if isinstance(value, str):
        return {key: value}
    if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
        raise InputError(f"FMU mapping: {where} must be a name or a mapping")
    unknown = sorted(set(value) - {key, "scale", "offset", "unit"})
    if unknown:
        raise InputError(f"FMU mapping: {where} has no field {unknown[0][:40]!r}")
    return dict(value)


def _link(info: FmuInfo, name: str, entry: dict[str, object], key: str, causality: str,
          rig_unit: str, where: str) -> Link:
    var = info.variables.get(name)
    if var is None:
        raise InputError(f"FMU mapping: {info.path.name} has no variable {name[:80]!r}")
    if var.causality != causality:
        raise InputError(f"FMU mapping: {name!r} is {var.causality!r} in {info.path.name}, "
                         f"not {causality!r}")
    if var.type not in REAL_TYPES:
        raise InputError(f"FMU mapping: {name!r} is a {var.type}, not a real")
    unit = entry.get("unit", rig_unit)
    if not isinstance(unit, str):
        raise InputError(f"FMU mapping: {where}'s unit must be text")
    if var.unit and var.unit != unit:
        raise InputError(f"FMU mapping: {name!r} is in {var.unit!r} in {info.path.name}, but "
                         f"the mapping gives it {unit!r} (state the unit and scale it)")
    signal = entry[key]
    assert isinstance(signal, str)
    return Link(var, signal, _number(entry.get("scale", 1.0), f"{where}.scale"),
                _number(entry.get("offset", 0.0), f"{where}.offset"))


def wire(info: FmuInfo, doc: object | None) -> Wiring:
    """The checked wiring of a controller FMU (``doc`` None: by the signals' names).

    Parameters
    ----------
    info : FmuInfo
        The checked FMU (:func:`~blade_rig_sim.fmi.archive.open_fmu`).
    doc : object or None
        The mapping document (:func:`read_mapping`); None: every FMU input named as a rig
        signal reads it, and the output ``theta_cmd`` is the command.

    Raises
    ------
    InputError
        One line naming the entry that cannot be wired.
    """
    if doc is None:
        doc = {"inputs": {v.name: v.name for v in info.variables.values()
                          if v.causality == "input" and v.name in SIGNALS},
               "output": "theta_cmd"}
    if not isinstance(doc, Mapping) or not all(isinstance(k, str) for k in doc):
        raise InputError("FMU mapping: expected a mapping with inputs, output, parameters")
    unknown = sorted(set(doc) - {"inputs", "output", "parameters"})
    if unknown:
        raise InputError(f"FMU mapping: no section {unknown[0][:40]!r}")
    inputs_doc = doc.get("inputs", {})
    if not isinstance(inputs_doc, Mapping):
        raise InputError("FMU mapping: inputs must map FMU variables to rig signals")
    inputs = []
    for name, value in inputs_doc.items():
        entry = _entry(value, "signal", f"inputs.{name}")
        signal = entry["signal"]
        if signal not in SIGNALS:
            raise InputError(f"FMU mapping: inputs.{name}: no rig signal {str(signal)[:40]!r} "
                             f"(one of {', '.join(SIGNALS)})")
        inputs.append(_link(info, str(name), entry, "signal", "input", SIGNALS[str(signal)],
                            f"inputs.{name}"))
    out_entry = _entry(doc.get("output", "theta_cmd"), "variable", "output")
    out_name = out_entry.pop("variable", "theta_cmd")
    if not isinstance(out_name, str):
        raise InputError("FMU mapping: output.variable must be a name")
    output = _link(info, out_name, {**out_entry, "signal": "theta_cmd"}, "signal", "output",
                   "rad", "output")
    params_doc = doc.get("parameters", {})
    if not isinstance(params_doc, Mapping):
        raise InputError("FMU mapping: parameters must map FMU parameters to numbers")
    parameters = {}
    for name, value in params_doc.items():
        var = info.variables.get(str(name))
        if var is None or var.causality not in ("parameter", "tunable"):
            raise InputError(f"FMU mapping: parameters.{str(name)[:80]}: not a parameter of "
                             f"{info.path.name}")
        if var.type not in REAL_TYPES:
            raise InputError(f"FMU mapping: parameters.{name} is a {var.type}, not a real")
        parameters[var.value_reference] = _number(value, f"parameters.{name}")
    return Wiring(tuple(inputs), output, parameters)
