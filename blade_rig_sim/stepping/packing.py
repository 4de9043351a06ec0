"""What the steppers hand the compiled kernel: its state, input and constant vectors, checked.

The kernel reads a state vector (eq. 21), an input vector (U, the swashplate law, an external
pitch command) and the model's packed constants. Each input is checked against the range of
the parameter it stands for, through the one conversion of units,
:data:`~blade_rig_sim.model.params.INPUT_UNITS`.
"""

from __future__ import annotations

import math
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from blade_rig_sim.errors import InputError
from blade_rig_sim.model import kernel
from blade_rig_sim.model.arithmetic import ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import INPUT_UNITS, PARAMETERS, SimConfig
from blade_rig_sim.stepping.protocol import INPUT_NAMES, FloatArray

__all__ = ["SCALARS", "ArrayT", "checked_arithmetic", "checked_inputs", "finite",
           "initial_state", "kernel_inputs", "operating_inputs", "packed_parameters",
           "read_only"]


_INPUT_COLUMNS = {
    "airspeed_mps": kernel.U_AIRSPEED, "theta0_rad": kernel.U_THETA0,
    "theta_s_rad": kernel.U_THETA_S, "omega_radps": kernel.U_OMEGA,
    "gust_w_mps": kernel.U_GUST_W,
}
#: Model parameters the kernel reads as one number each: (its index, from the parameter's unit).
SCALARS = {"freeplay.phi_a_deg": (kernel.P_PHIA, math.radians)}


def initial_state(config: SimConfig) -> FloatArray:
    """The state vector of eq. (21) at t = 0: prescribed structural values, zero aero states.

    Parameters
    ----------
    config : SimConfig
        The configuration.
    """
    q = np.zeros(config.model.n_states)
    ic = config.initial
    q[:4] = (ic.beta_dot, ic.beta, ic.phi_dot, ic.phi)
    return q


def kernel_inputs(airspeed_mps: float, *, law: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  external: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  gust_w_mps: float = 0.0) -> FloatArray:
    """Build the kernel's input vector.

    Its entries are U [m/s], the swashplate law (θ0, θs [rad], Ω [rad/s]) and an external
    pitch command (θ [rad], θ' [rad/s], θ'' [rad/s²]) added to the law, and the vertical gust w
    [m/s].

    Parameters
    ----------
    airspeed_mps : float
        The airspeed U [m/s].
    law : tuple, optional
        The swashplate law's (θ0 [rad], θs [rad], Ω [rad/s]).
    external : tuple, optional
        An external command's pitch (θ [rad], θ' [rad/s], θ'' [rad/s²]).
    gust_w_mps : float, optional
        The vertical gust w [m/s], up positive.
    """
    u = np.zeros(kernel.N_INPUTS)
    u[kernel.U_AIRSPEED] = airspeed_mps
    u[kernel.U_THETA0], u[kernel.U_THETA_S], u[kernel.U_OMEGA] = law
    u[kernel.U_EXT_P], u[kernel.U_EXT_V], u[kernel.U_EXT_A] = external
    u[kernel.U_GUST_W] = gust_w_mps
    return u


def operating_inputs(config: SimConfig) -> FloatArray:
    """The kernel input vector for the configured operating point (no external command).

    Parameters
    ----------
    config : SimConfig
        The configuration.
    """
    op = config.operating
    return kernel_inputs(op.airspeed_mps, law=op.law, gust_w_mps=op.gust_w_mps)


def checked_arithmetic(arithmetic: object) -> Arithmetic:
    """``arithmetic`` itself, if it names a kernel arithmetic.

    One of :data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`, else
    :class:`~blade_rig_sim.errors.InputError` in one line.

    Parameters
    ----------
    arithmetic : object
        A value that should be ``exact`` or ``fused``.
    """
    if arithmetic not in ARITHMETIC:
        raise InputError(f"arithmetic must be one of {', '.join(ARITHMETIC)}, "
                         f"got {arithmetic!r}")
    return arithmetic


def packed_parameters(config: SimConfig) -> FloatArray:
    """The model's constants as the kernel reads them (:func:`~blade_rig_sim.model.kernel.pack`).

    Parameters
    ----------
    config : SimConfig
        The configuration.
    """
    return kernel.pack(
        config.model, phi_max_rad=config.phi_max_rad, beta_max_rad=config.beta_max_rad
    )


def finite(name: str, value: float) -> float:
    """``value`` as a float, or :class:`~blade_rig_sim.errors.InputError` if it is not finite.

    Parameters
    ----------
    name : str
        The value's name, for the error message.
    value : float
        The value.
    """
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite, got {value!r}")
    return value


def checked_inputs(inputs: dict[str, npt.ArrayLike]) -> dict[int, FloatArray]:
    """Kernel input columns → values, each checked against its parameter's range.

    Parameters
    ----------
    inputs : dict
        Values by input name.
    """
    out: dict[int, FloatArray] = {}
    for name, values in inputs.items():
        if name not in _INPUT_COLUMNS:
            raise InputError(f"unknown input {name!r}; inputs are {', '.join(INPUT_NAMES)}")
        arr = np.asarray(values, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite")
        param, factor = INPUT_UNITS[name]
        spec = PARAMETERS[param]
        scaled = arr / factor
        low = scaled <= spec.lo if spec.lo_open else scaled < spec.lo
        if np.any(low | (scaled > spec.hi)):
            raise InputError(f"{name}: {param} must be within {spec.range_text()}")
        out[_INPUT_COLUMNS[name]] = arr
    return out


ArrayT = TypeVar("ArrayT", bound=np.ndarray[Any, Any])


def read_only(a: ArrayT) -> ArrayT:
    """A read-only view of ``a``: what a stepper hands out of its own arrays.

    Parameters
    ----------
    a : numpy.ndarray
        The array.
    """
    view: ArrayT = a.view()
    view.flags.writeable = False
    return view
