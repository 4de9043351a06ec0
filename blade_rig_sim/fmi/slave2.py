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
from blade_rig_sim.fmi.variables import DESCRIPTION

__all__ = ["BladeSection"]

_TYPES: dict[str, Any] = {"real": Real, "integer": Integer, "boolean": Boolean, "string": String}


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
        for d in x.declarations():
            extra = {"setter": d.setter} if d.setter is not None else {}
            self.register_variable(_TYPES[d.kind](
                d.name, causality=getattr(Fmi2Causality, d.causality),
                variability=getattr(Fmi2Variability, d.variability),
                description=d.description, getter=d.getter, **extra))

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
