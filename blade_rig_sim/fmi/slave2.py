"""The exported FMU's FMI 2.0 face (pythonfmu).

The variables of :mod:`.variables` over an :class:`~blade_rig_sim.fmi.blade.Exchange`.
This file is the FMU's script: :func:`~blade_rig_sim.fmi.export.export_fmu` builds it with
pythonfmu, and the importer's Python runs it from the FMU's resources folder.
"""

from __future__ import annotations

from typing import Any

from pythonfmu import (
    Boolean,
    DefaultExperiment,
    Fmi2Causality,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

from blade_rig_sim.fmi.blade import Exchange
from blade_rig_sim.fmi.variables import DESCRIPTION, INPUTS, OUTPUTS, PARAMETER_SPECS

__all__ = ["BladeSection"]

_TYPES: dict[type, Any] = {float: Real, int: Integer, bool: Boolean, str: String}


class BladeSection(Fmi2Slave):  # type: ignore[misc]  # pythonfmu has no type hints
    """The blade section of Tang & Dowell as an FMI 2.0 co-simulation slave.

    Parameters
    ----------
    **kwargs : object
        pythonfmu's (``instance_name``, ``resources`` …).
    """

    author = "blade_rig_sim"
    description = DESCRIPTION

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        x = self.x = Exchange(str(self.resources))
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=10.0, step_size=float(x.values["dt_s"]))
        for key, spec in PARAMETER_SPECS.items():
            self.register_variable(_TYPES[spec.kind](
                key, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                description=spec.doc, getter=lambda k=key: x.values[k],
                setter=lambda v, k=key: x.values.__setitem__(k, v)))
        for s in INPUTS:
            self.register_variable((Real if s.kind == "real" else Boolean)(
                s.name, causality=Fmi2Causality.input, description=s.description,
                variability=(Fmi2Variability.continuous if s.kind == "real"
                             else Fmi2Variability.discrete),
                getter=lambda n=s.name: x.signals[n],
                setter=lambda v, n=s.name: x.signals.__setitem__(n, v)))
        for s in OUTPUTS:
            self.register_variable(Real(s.name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        description=s.description,
                                        getter=lambda n=s.name: x.out[n]))

    def exit_initialization_mode(self) -> None:
        """Build the blade from the parameters as the importer set them."""
        error = self.x.start()
        if error:
            self.log(error, Fmi2Status.error)
            raise RuntimeError(error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step; False (an error, logged in one line) when refused.

        Parameters
        ----------
        current_time : float
            The step's start [s].
        step_size : float
            The communication step [s].
        """
        error = self.x.step(current_time, step_size)
        if error:
            self.log(error, Fmi2Status.error)
        return error is None
