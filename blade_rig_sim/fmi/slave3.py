"""The exported FMU's FMI 3.0 face (pythonfmu3).

The variables of :mod:`.variables` over an :class:`~blade_rig_sim.fmi.blade.Exchange`.
This file is the FMU's script for FMI 3.0, as :mod:`.slave2` is for FMI 2.0.
"""

from __future__ import annotations

from typing import Any

from pythonfmu3 import (
    Boolean,
    DefaultExperiment,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Int32,
    String,
    Unit,
)

from blade_rig_sim.fmi.blade import Exchange
from blade_rig_sim.fmi.variables import DESCRIPTION, INPUTS, OUTPUTS, PARAMETER_SPECS

__all__ = ["BladeSection"]

_TYPES: dict[type, Any] = {float: Float64, int: Int32, bool: Boolean, str: String}


class BladeSection(Fmi3Slave):  # type: ignore[misc]  # pythonfmu3 has no type hints
    """The blade section of Tang & Dowell as an FMI 3.0 co-simulation slave.

    Parameters
    ----------
    **kwargs : object
        pythonfmu3's (``instance_name``, ``resources`` …).
    """

    author = "blade_rig_sim"
    description = DESCRIPTION

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        x = self.x = Exchange(str(self.resources))
        self.time = 0.0
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=10.0, step_size=float(x.values["dt_s"]))
        units = {s.unit for s in (*INPUTS, *OUTPUTS)} | {s.unit for s in PARAMETER_SPECS.values()}
        self.register_units([Unit(u) for u in sorted(units - {""})])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for key, spec in PARAMETER_SPECS.items():
            unit = {"unit": spec.unit} if spec.kind is float and spec.unit else {}
            self.register_variable(_TYPES[spec.kind](
                key, causality=Fmi3Causality.parameter, variability=Fmi3Variability.fixed,
                description=spec.doc, getter=lambda k=key: x.values[k],
                setter=lambda v, k=key: x.values.__setitem__(k, v), **unit))
        for s in INPUTS:
            unit = {"unit": s.unit} if s.unit else {}
            self.register_variable((Float64 if s.kind == "real" else Boolean)(
                s.name, causality=Fmi3Causality.input, description=s.description,
                variability=(Fmi3Variability.continuous if s.kind == "real"
                             else Fmi3Variability.discrete),
                getter=lambda n=s.name: x.signals[n],
                setter=lambda v, n=s.name: x.signals.__setitem__(n, v), **unit))
        for s in OUTPUTS:
            unit = {"unit": s.unit} if s.unit else {}
            self.register_variable(Float64(s.name, causality=Fmi3Causality.output,
                                           variability=Fmi3Variability.continuous,
                                           description=s.description,
                                           getter=lambda n=s.name: x.out[n], **unit))

    def exit_initialization_mode(self) -> None:
        """Build the blade from the parameters as the importer set them."""
        error = self.x.start()
        if error:
            self.log(error, Fmi3Status.error)
            raise RuntimeError(error)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        """One communication step; an error status (logged in one line) when refused.

        Parameters
        ----------
        current_time : float
            The step's start [s].
        step_size : float
            The communication step [s].
        """
        error = self.x.step(current_time, step_size)
        if error:
            self.log(error, Fmi3Status.error)
            return Fmi3StepResult(status=Fmi3Status.error)
        self.time = current_time + step_size
        return Fmi3StepResult()
