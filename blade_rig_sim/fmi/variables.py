"""The blade FMU's variables, as data: every other part of the export reads this table.

Parameters are the model's own (:data:`~blade_rig_sim.model.parameter_table.PARAMETERS`) and
the pitch servo's (``rig.servo.*``), with their units, ranges and meanings; they are fixed once
the FMU is initialised (a new configuration is a new instance). The inputs are the pitch
command, the airspeed and whether the command acts; the outputs are the blade's state, its
section's aerodynamics and the pitch it is given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from blade_rig_sim.model.parameter_table import PARAMETERS, ParamSpec
from blade_rig_sim.rig.parameters import NODE_PARAMETERS

__all__ = ["DESCRIPTION", "INPUTS", "OUTPUTS", "PARAMETER_SPECS", "Signal"]

#: What the FMU is, as its model description says.
DESCRIPTION = ("Tang & Dowell helicopter blade section (flap beta, pitch phi, NACA 0012 strips, "
               "freeplay and ONERA stall), stepped with RK4 by blade_rig_sim")

#: The servo's parameters: the FMU's pitch command goes through the rig's servo model.
_SERVO_KEYS = tuple(k for k in NODE_PARAMETERS if k.startswith("rig.servo."))
#: Every parameter of the FMU, by its name (the parameter table's key).
PARAMETER_SPECS: dict[str, ParamSpec] = {**PARAMETERS,
                                         **{k: NODE_PARAMETERS[k] for k in _SERVO_KEYS}}


@dataclass(frozen=True)
class Signal:
    """One input or output of the FMU.

    Parameters
    ----------
    name : str
        Its FMI name.
    kind : {"real", "boolean"}
        Its FMI type.
    unit : str
        Its unit (empty: dimensionless).
    description : str
        What it is.
    start : float or bool
        Its value before anything is set (inputs) or computed (outputs).
    """

    name: str
    kind: Literal["real", "boolean"]
    unit: str
    description: str
    start: float | bool = 0.0


#: What an importing tool sets before each communication step.
INPUTS = (
    Signal("theta_cmd", "real", "rad", "pitch command θ_cmd to the servo (acts while "
           "command_on); clipped to the servo's position limit"),
    Signal("U", "real", "m/s", "free-stream airspeed U, in (0, 100]; it starts at the "
           "parameter airspeed_mps's value"),
    Signal("command_on", "boolean", "", "whether θ_cmd drives the pitch through the servo "
           "(else the swashplate law θ0 + θs sin Ωt acts, as simulate() runs it)", False),
)

#: What the FMU computes at each communication point.
OUTPUTS = (
    Signal("beta", "real", "rad", "flap angle β"),
    Signal("beta_dot", "real", "rad/s", "flap rate β'"),
    Signal("phi", "real", "rad", "elastic pitch angle φ"),
    Signal("phi_dot", "real", "rad/s", "elastic pitch rate φ'"),
    Signal("cl", "real", "", "the section's lift coefficient C_l"),
    Signal("cm", "real", "", "the section's moment coefficient C_m"),
    Signal("alpha_tip", "real", "rad", "angle of attack α of the tip strip"),
    Signal("theta_con", "real", "rad", "pitch θ_con the blade is given (the law's or the "
           "servo's)"),
)

