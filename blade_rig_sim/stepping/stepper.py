"""One trajectory of the blade over the compiled kernel, and what both steppers share.

:class:`Stepper` is what the rig drives: ``step()`` once per physics tick, inputs changeable
between steps, outputs on demand. :class:`SteppingBase` is what it shares with
:class:`~blade_rig_sim.stepping.batch.BatchStepper`: time from the step count, and model
parameters changed between steps.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import numpy.typing as npt

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import check_memory
from blade_rig_sim.model import codegen, kernel
from blade_rig_sim.model.params import (
    INPUT_UNITS,
    PARAMETERS,
    RUNTIME_KEYS,
    ParamValue,
    SimConfig,
)
from blade_rig_sim.stepping.packing import (
    SCALARS,
    checked_inputs,
    finite,
    initial_state,
    operating_inputs,
    packed_parameters,
    read_only,
)
from blade_rig_sim.stepping.protocol import FloatArray
from blade_rig_sim.stepping.trajectory import Trajectory

__all__ = ["Stepper", "SteppingBase"]


#: The runtime parameters and the input each sets: (input name, factor to the input's unit).
_RUNTIME_INPUTS = {param: (name, factor) for name, (param, factor) in INPUT_UNITS.items()}


class SteppingBase(ABC):
    """What both steppers share: time from the step count, and ``set_parameter``.

    A parameter change makes a new validated configuration, re-packed for the kernel.
    """

    config: SimConfig
    dt: float
    p: FloatArray
    _step_count: int

    @property
    def step_count(self) -> int:
        """Steps taken since the start (or the last re-initialisation)."""
        return self._step_count

    @property
    def time(self) -> float:
        """Sim time [s]: the step count times the step, never a running sum."""
        return self._step_count * self.dt

    def set_parameter(self, key: str, value: ParamValue) -> None:
        """Set a model parameter from the next step on: a new validated configuration.

        Parameters
        ----------
        key : str
            A model parameter (:data:`~blade_rig_sim.model.parameter_table.PARAMETERS`) that changes
            neither the number of states nor the step.
        value : ParamValue
            In the parameter's unit, within its range; a runtime one (U, θ0, θs, the
            frequency) also sets its kernel input.

        Raises
        ------
        InputError
            An unknown key, one that changes the states or the step, or a value out of range.
        """
        spec = PARAMETERS.get(key)
        if spec is None:
            raise InputError(f"unknown model parameter {key!r}")
        config = self.config.with_values(**{key: value})
        if config.model.n_states != self.config.model.n_states or config.dt_s != self.dt:
            raise InputError(f"{key} changes the state or the step; build a new stepper")
        self.config = config
        self.p[:] = packed_parameters(config)
        if key in RUNTIME_KEYS:
            name, factor = _RUNTIME_INPUTS[key]
            self.set_inputs(**{name: float(config.values[key]) * factor})

    def set_scalar(self, key: str, value: float) -> None:
        """Set a model parameter the kernel reads as one number, from the next step on.

        Without rebuilding the configuration: for a value that changes at every step (a
        growing freeplay). :attr:`config` keeps the value it was built with.

        Parameters
        ----------
        key : str
            ``freeplay.phi_a_deg``, in a case with freeplay.
        value : float
            In the parameter's unit, within its range.

        Raises
        ------
        InputError
            For another key, a case without freeplay, or a value outside the range.
        """
        index, to_kernel = SCALARS.get(key, (None, None))
        if index is None or to_kernel is None or not self.config.model.has_freeplay:
            raise InputError(f"{key} is not a parameter the kernel takes alone here")
        spec = PARAMETERS[key]
        if not (math.isfinite(value) and spec.lo <= value <= spec.hi):
            raise InputError(f"{key} must be within {spec.range_text()}, got {value!r}")
        self.p[index] = to_kernel(value)

    @abstractmethod
    def set_inputs(self, **inputs: npt.ArrayLike) -> None:
        """Set kernel inputs by name (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`).

        Parameters
        ----------
        **inputs : array_like
            Values by input name.
        """


class Stepper(SteppingBase):
    """One trajectory of the blade, stepped one fixed RK4 step at a time.

    The constructor compiles (or loads from cache) and runs the kernel once, so that no cold
    compile can land inside a real-time loop.

    Parameters
    ----------
    config : SimConfig
        The model, its operating point (U, θ0, θs, Ω), the initial state and the step dt [s].

    Examples
    --------
    >>> from blade_rig_sim.model.presets import preset
    >>> s = Stepper(preset("A", airspeed_mps=14.0, initial__phi_rad=0.1))
    >>> s.step(), s.step_count, round(s.time, 6)
    (True, 1, 0.001)
    >>> s.set_inputs(airspeed_mps=12.0)
    >>> s.input("airspeed_mps")
    12.0
    """

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.dt = config.dt_s
        self.p = packed_parameters(config)
        self._kernel = codegen.compiled_for(self.p)
        self._rk4_step = self._kernel.rk4_step  # bound once: step() is the rig's 1 kHz call
        self._dq = np.empty(config.model.n_states)
        self._out = np.empty(kernel.n_outputs(config.model.n_strips))
        self._u = operating_inputs(config)
        self._q = initial_state(config)
        self._step_count = 0
        self.diverged_at: int | None = None
        self.output_labels = kernel.output_labels(config.model.n_strips)
        #: label → index (strip names ``alpha``, ``cl``, ``cm`` → a slice) into :meth:`outputs`
        self.output_index = kernel.output_index(config.model.n_strips)
        self.state_labels = kernel.state_labels(config.model)
        self._views = (read_only(self._q), read_only(self._out))
        self._warm_up()

    def _warm_up(self) -> None:
        q = self._q.copy()
        self._kernel.rk4_step(0.0, self.dt, q, self.p, self._u)
        self._kernel.advance(0, self.dt, 1, q, self.p, self._u)
        self._kernel.outputs(0.0, self._q, self.p, self._u, self._dq, self._out)

    # --- time and state ---------------------------------------------------------------------
    @property
    def diverged(self) -> bool:
        """Whether the trajectory has left its bounds (MODEL.md §7.3) and stopped."""
        return self.diverged_at is not None

    def current_state(self) -> FloatArray:
        """The state now, read-only (``state_labels``; a batch: one row per trajectory)."""
        return self._views[0]

    def input(self, label: str) -> float:
        """One input now, by its label (``kernel.INPUT_LABELS``: ``airspeed_mps`` …).

        Parameters
        ----------
        label : str
            The input's name.
        """
        return float(self._u[kernel.INPUT_LABELS.index(label)])

    def set_state(self, state: npt.ArrayLike) -> None:
        """Replace the state (``state_labels``, finite), keeping time and inputs.

        Parameters
        ----------
        state : array_like
            The new state.
        """
        self._q[:] = self._checked_state(state)

    def reinit(self, state: npt.ArrayLike | None = None) -> None:
        """Back to t = 0, at ``state`` or at the configured initial state.

        Parameters
        ----------
        state : array_like or None, optional
            The state at t = 0; None: the configured one.
        """
        q = initial_state(self.config) if state is None else self._checked_state(state)
        self._q[:] = q
        self._step_count = 0
        self.diverged_at = None

    def _checked_state(self, state: npt.ArrayLike) -> FloatArray:
        q = np.asarray(state, dtype=np.float64)
        if q.shape != self._q.shape:
            raise InputError(f"state must have shape {self._q.shape}, got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("state must be finite")
        return q

    # --- inputs ------------------------------------------------------------------------------
    def set_inputs(self, **inputs: npt.ArrayLike) -> None:
        """Set the operating point from the next step on.

        The inputs are named as :data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`.

        Parameters
        ----------
        **inputs : float
            Any of ``airspeed_mps`` (U [m/s]), ``theta0_rad`` (θ0 [rad]), ``theta_s_rad``
            (θs [rad]) and ``omega_radps`` (Ω [rad/s]); the others keep their values.

        Raises
        ------
        InputError
            For an unknown name, or a value that is not finite or outside its parameter's
            range (``theta0_rad`` is checked against ``theta0_deg``'s …); nothing is set then.
        """
        for col, value in checked_inputs(inputs).items():
            if value.ndim:
                raise InputError("a single stepper takes scalar inputs")
            self._u[col] = float(value)

    def set_external(self, theta: float, theta_dot: float = 0.0, theta_ddot: float = 0.0) -> None:
        """Set an external pitch command, added to the swashplate law, for the next step.

        It is extrapolated over the step as θ + θ'τ + θ''τ²/2 [rad], so that θ_con' and
        θ_con'' exist (§1.4).

        Parameters
        ----------
        theta : float
            θ at the start of the step [rad].
        theta_dot : float
            θ' [rad/s].
        theta_ddot : float
            θ'' [rad/s²].
        """
        self._u[kernel.U_EXT_P] = finite("theta", theta)
        self._u[kernel.U_EXT_V] = finite("theta_dot", theta_dot)
        self._u[kernel.U_EXT_A] = finite("theta_ddot", theta_ddot)

    # --- stepping ----------------------------------------------------------------------------
    def step(self) -> bool:
        """Advance one step of dt.

        Returns
        -------
        bool
            False once the run has diverged (MODEL.md §7.3); the state then stays put.
        """
        if self.diverged_at is not None:
            return False
        n = self._step_count
        status = self._rk4_step(n * self.dt, self.dt, self._q, self.p, self._u)
        self._step_count = n + 1
        if status != kernel.OK:
            self.diverged_at = n + 1
            return False
        return True

    def advance(self, nsteps: int) -> bool:
        """Advance ``nsteps`` steps in one compiled call, the inputs held.

        Parameters
        ----------
        nsteps : int
            Steps of dt to take.

        Returns
        -------
        bool
            False if the run diverged on the way; it stops at the diverging step.
        """
        if self.diverged_at is not None:
            return False
        taken = self._kernel.advance(self._step_count, self.dt, nsteps, self._q, self.p, self._u)
        self._step_count += taken
        if taken < nsteps or self._kernel.check_state(self._q, self.p) != kernel.OK:
            self.diverged_at = self._step_count
            return False
        return True

    def record(self, nsteps: int) -> Trajectory:
        """Advance ``nsteps`` steps (inputs held), recording every one.

        The trajectory holds the current state first, then each step's; a run that diverges
        ends at the step that did.

        Parameters
        ----------
        nsteps : int
            How many steps.
        """
        n = self._q.size
        check_memory((nsteps + 1) * (2 * n + self._out.size) * 8,
                     f"recording {nsteps * self.dt:g} s")
        states, derivs = np.zeros((nsteps + 1, n)), np.zeros((nsteps + 1, n))
        outs = np.zeros((nsteps + 1, self._out.size))
        step0 = self._step_count
        taken = 0 if self.diverged_at is not None else self._kernel.run(
            step0, self.dt, nsteps, self._q, self.p, self._u, states, derivs, outs)
        self._step_count += taken
        diverged = taken < nsteps or self._kernel.check_state(self._q, self.p) != kernel.OK
        if diverged and self.diverged_at is None:
            self.diverged_at = self._step_count
        end = taken + 1
        return Trajectory(
            t=(step0 + np.arange(end, dtype=np.float64)) * self.dt, states=states[:end],
            derivs=derivs[:end], outputs=outs[:end], state_labels=self.state_labels,
            output_labels=self.output_labels, config=self.config,
            diverged_at=self.time if diverged else None, meta={"method": "rk4"})

    def outputs(self) -> FloatArray:
        """The per-step outputs at the current state.

        Labelled by ``output_labels``.

        They are α_i [rad], C_l,i, C_m,i, the section's C_l, C_m, the aerodynamic flap and
        pitch moments [1/s²] and θ_con [rad], θ_con' [rad/s], θ_con'' [rad/s²]. A read-only
        view, overwritten by the next call.
        """
        self._kernel.outputs(self.time, self._q, self.p, self._u, self._dq, self._out)
        return self._views[1]
