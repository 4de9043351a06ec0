"""The one stepping interface every consumer of the model uses.

In the spirit of DynamicalSystems.jl: a system is stepped in fixed steps of dt, its state read
with :meth:`~SteppedSystem.current_state`, moved with :meth:`~SteppedSystem.set_state` or sent
back to t = 0 with :meth:`~SteppedSystem.reinit`, its operating point changed with
:meth:`~SteppedSystem.set_inputs` and any model parameter with
:meth:`~SteppedSystem.set_parameter`. The rig, sweeps and maps, Lyapunov estimation and the
re-simulation of recorded runs all go through it; none of them touches a stepper's arrays.

Sim time is always ``step_count × dt``, never accumulated, so that the same steps give the same
state whoever drives them.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.params import ParamValue, SimConfig

__all__ = ["INPUT_NAMES", "FloatArray", "SteppedSystem"]


FloatArray = npt.NDArray[np.float64]

#: The inputs :meth:`SteppedSystem.set_inputs` takes: the operating point (eq. 10).
INPUT_NAMES = ("airspeed_mps", "theta0_rad", "theta_s_rad", "omega_radps", "gust_w_mps")


class SteppedSystem(Protocol):
    """What the single and the batched stepper both are (one row, or M rows)."""

    config: SimConfig
    dt: float

    @property
    def step_count(self) -> int:
        """Steps taken since t = 0."""
        ...

    @property
    def time(self) -> float:
        """Sim time [s] = step count × dt."""
        ...

    def step(self) -> object:
        """Advance one step of dt."""
        ...

    def advance(self, nsteps: int) -> object:
        """Advance ``nsteps`` steps in one compiled call, inputs held.

        Parameters
        ----------
        nsteps : int
            How many steps.
        """
        ...

    def current_state(self) -> FloatArray:
        """The state of eq. (21), read-only: shape (n,), or (M, n) for a batch."""
        ...

    def set_state(self, state: npt.ArrayLike) -> None:
        """Move to ``state`` at the current time (diverged rows stay diverged).

        Parameters
        ----------
        state : array_like
            The new state.
        """
        ...

    def reinit(self, state: npt.ArrayLike | None = None) -> None:
        """Back to t = 0, at the configured initial state or at ``state``.

        Parameters
        ----------
        state : array_like or None, optional
            The state at t = 0; None: the configured one.
        """
        ...

    def set_inputs(self, **inputs: npt.ArrayLike) -> None:
        """Change inputs of :data:`INPUT_NAMES`; they apply from the next step.

        Parameters
        ----------
        **inputs : array_like
            Values by input name.
        """
        ...

    def set_parameter(self, key: str, value: ParamValue) -> None:
        """Change one model parameter (a key of ``PARAMETERS``) from the next step on.

        Parameters
        ----------
        key : str
            The parameter.
        value : ParamValue
            Its new value.
        """
        ...
