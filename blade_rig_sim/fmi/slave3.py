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
from blade_rig_sim.fmi.variables import DESCRIPTION

__all__ = ["BladeSection"]

_TYPES: dict[str, Any] = {"real": Float64, "integer": Int32, "boolean": Boolean, "string": String}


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
        declared = list(x.declarations())
        self.register_units([Unit(u) for u in sorted({d.unit for d in declared} - {""})])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous))
        for d in declared:
            extra: dict[str, Any] = {"setter": d.setter} if d.setter is not None else {}
            if d.unit and d.kind == "real":
                extra["unit"] = d.unit
            self.register_variable(_TYPES[d.kind](
                d.name, causality=getattr(Fmi3Causality, d.causality),
                variability=getattr(Fmi3Variability, d.variability),
                description=d.description, getter=d.getter, **extra))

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
