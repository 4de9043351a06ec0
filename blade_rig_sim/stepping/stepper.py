"""The two implementations of the stepping protocol over the compiled kernel.

:class:`Stepper` is one trajectory: what the rig drives, ``step()`` once per physics tick,
inputs changeable between steps, outputs on demand. :class:`BatchStepper` is M trajectories of
one model, each with its own initial state and operating point, advanced in parallel, for
sweeps, maps and Lyapunov companions; it can also sample chosen state columns and their time
derivatives at every step (:class:`SampleBuffer`), which is what section finding needs.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import check_memory
from blade_rig_sim.model import codegen, kernel
from blade_rig_sim.model.kernel_source import ARITHMETIC, Arithmetic
from blade_rig_sim.model.params import (
    PARAMETERS,
    RUNTIME_KEYS,
    ParamValue,
    SimConfig,
)
from blade_rig_sim.stepping.protocol import INPUT_NAMES, FloatArray, SteppedSystem
from blade_rig_sim.stepping.trajectory import Trajectory

__all__ = ["STEPPERS", "ArrayT", "BatchStepper", "SampleBuffer", "Stepper", "checked_arithmetic",
           "checked_inputs", "finite", "initial_state", "kernel_inputs", "operating_inputs",
           "packed_parameters"]


_INPUT_COLUMNS = {
    "airspeed_mps": kernel.U_AIRSPEED, "theta0_rad": kernel.U_THETA0,
    "theta_s_rad": kernel.U_THETA_S, "omega_radps": kernel.U_OMEGA,
}
#: Each input's parameter (for its allowed range) and the factor from the input's unit to the
#: parameter's.
_INPUT_SPECS = {
    "airspeed_mps": ("airspeed_mps", 1.0), "theta0_rad": ("theta0_deg", 180.0 / math.pi),
    "theta_s_rad": ("theta_s_deg", 180.0 / math.pi), "omega_radps": ("freq_hz", 0.5 / math.pi),
}
#: The runtime parameters and the input each sets: (input name, factor to the input's unit).
_RUNTIME_INPUTS = {param: (name, 1.0 / factor) for name, (param, factor) in _INPUT_SPECS.items()}
#: Model parameters the kernel reads as one number each: (its index, from the parameter's unit).
_SCALARS = {"freeplay.phi_a_deg": (kernel.P_PHIA, math.radians)}


def initial_state(config: SimConfig) -> FloatArray:
    """The state vector of eq. (21) at t = 0: prescribed structural values, zero aero states."""
    q = np.zeros(config.model.n_states)
    ic = config.initial
    q[:4] = (ic.beta_dot, ic.beta, ic.phi_dot, ic.phi)
    return q


def kernel_inputs(airspeed_mps: float, *, law: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  external: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> FloatArray:
    """Build the kernel's input vector.

    Its entries are U [m/s], the swashplate law (θ0, θs [rad], Ω [rad/s]) and an external
    pitch command (θ [rad], θ' [rad/s], θ'' [rad/s²]) added to the law.
    """
    u = np.zeros(kernel.N_INPUTS)
    u[kernel.U_AIRSPEED] = airspeed_mps
    u[kernel.U_THETA0], u[kernel.U_THETA_S], u[kernel.U_OMEGA] = law
    u[kernel.U_EXT_P], u[kernel.U_EXT_V], u[kernel.U_EXT_A] = external
    return u


def operating_inputs(config: SimConfig) -> FloatArray:
    """The kernel input vector for the configured operating point (no external command)."""
    return kernel_inputs(config.operating.airspeed_mps, law=config.operating.law)


def checked_arithmetic(arithmetic: object) -> Arithmetic:
    """``arithmetic`` itself, if it names a kernel arithmetic.

    One of :data:`~blade_rig_sim.model.kernel_source.ARITHMETIC`, else :class:`InputError` in
    one line.
    """
    if arithmetic not in ARITHMETIC:
        raise InputError(f"arithmetic must be one of {', '.join(ARITHMETIC)}, "
                         f"got {arithmetic!r}")
    return arithmetic


def packed_parameters(config: SimConfig) -> FloatArray:
    """The model's constants as the kernel reads them (:func:`~blade_rig_sim.model.kernel.pack`)."""
    return kernel.pack(
        config.model, phi_max_rad=config.phi_max_rad, beta_max_rad=config.beta_max_rad
    )


def finite(name: str, value: float) -> float:
    """``value`` as a float, or :class:`InputError` if it is not finite."""
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite, got {value!r}")
    return value


def checked_inputs(inputs: dict[str, npt.ArrayLike]) -> dict[int, FloatArray]:
    """Kernel input columns → values, each checked against its parameter's range."""
    out: dict[int, FloatArray] = {}
    for name, values in inputs.items():
        if name not in _INPUT_COLUMNS:
            raise InputError(f"unknown input {name!r}; inputs are {', '.join(INPUT_NAMES)}")
        arr = np.asarray(values, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite")
        param, factor = _INPUT_SPECS[name]
        spec = PARAMETERS[param]
        scaled = arr * factor
        low = scaled <= spec.lo if spec.lo_open else scaled < spec.lo
        if np.any(low | (scaled > spec.hi)):
            raise InputError(f"{name}: {param} must be within {spec.range_text()}")
        out[_INPUT_COLUMNS[name]] = arr
    return out


ArrayT = TypeVar("ArrayT", bound=np.ndarray[Any, Any])


def _read_only(a: ArrayT) -> ArrayT:
    view: ArrayT = a.view()
    view.flags.writeable = False
    return view


class _Stepping(ABC):
    """What both steppers share: time from the step count, and ``set_parameter``.

    A parameter change makes a new validated configuration, re-packed for the kernel.
    """

    config: SimConfig
    dt: float
    p: FloatArray
    _step_count: int

    @property
    def step_count(self) -> int:
        return self._step_count

    @property
    def time(self) -> float:
        return self._step_count * self.dt

    def set_parameter(self, key: str, value: ParamValue) -> None:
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
        index, to_kernel = _SCALARS.get(key, (None, None))
        if index is None or to_kernel is None or not self.config.model.has_freeplay:
            raise InputError(f"{key} is not a parameter the kernel takes alone here")
        spec = PARAMETERS[key]
        if not (math.isfinite(value) and spec.lo <= value <= spec.hi):
            raise InputError(f"{key} must be within {spec.range_text()}, got {value!r}")
        self.p[index] = to_kernel(value)

    @abstractmethod
    def set_inputs(self, **inputs: npt.ArrayLike) -> None: ...


class Stepper(_Stepping):
    """One trajectory of the blade, stepped one fixed RK4 step at a time.

    The constructor compiles (or loads from cache) and runs the kernel once, so that no cold
    compile can land inside a real-time loop.

    Parameters
    ----------
    config : SimConfig
        The model, its operating point (U, θ0, θs, Ω), the initial state and the step dt [s].

    Examples
    --------
    >>> from blade_rig_sim.model.params import preset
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
        self._views = (_read_only(self._q), _read_only(self._out))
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
        """One input now, by its label (``kernel.INPUT_LABELS``: ``airspeed_mps`` …)."""
        return float(self._u[kernel.INPUT_LABELS.index(label)])

    def set_state(self, state: npt.ArrayLike) -> None:
        """Replace the state (``state_labels``, finite), keeping time and inputs."""
        self._q[:] = self._checked_state(state)

    def reinit(self, state: npt.ArrayLike | None = None) -> None:
        """Back to t = 0, at ``state`` or at the configured initial state."""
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
        """Set the operating point (:data:`INPUT_NAMES`) from the next step on.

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
        """The per-step outputs at the current state, labelled by :attr:`output_labels`.

        They are α_i [rad], C_l,i, C_m,i, the section's C_l, C_m, the aerodynamic flap and
        pitch moments [1/s²] and θ_con [rad], θ_con' [rad/s], θ_con'' [rad/s²]. A read-only
        view, overwritten by the next call.
        """
        self._kernel.outputs(self.time, self._q, self.p, self._u, self._dq, self._out)
        return self._views[1]


class SampleBuffer:
    """State columns and their time derivatives at every step of one batch advance.

    ``x[m, i]``, ``dx[m, i]`` are at the start of step ``step0 + i`` of
    :meth:`BatchStepper.advance`, valid for ``i < count[m]`` (a row that diverges keeps the
    samples of the steps it completed).
    """

    def __init__(self, labels: Sequence[str], columns: Sequence[int], rows: int,
                 capacity: int) -> None:
        self.labels = tuple(labels)
        self.columns = np.asarray(columns, dtype=np.int64)
        self.x = np.empty((rows, capacity, len(self.columns)))
        self.dx = np.empty_like(self.x)
        self.count = np.zeros(rows, dtype=np.int64)
        self.step0 = 0
        self.steps = 0

    @property
    def capacity(self) -> int:
        """The steps the buffer holds."""
        return int(self.x.shape[1])


_NO_COLUMNS = np.empty(0, dtype=np.int64)
_NO_SAMPLES = np.empty((0, 0, 0))


class BatchStepper(_Stepping):
    """M trajectories of one model, each with its own initial state and inputs (U, θ0, θs, Ω).

    Rows that diverge are frozen and marked with the step after which they did
    (:attr:`div_step`, −1 while alive). Advancing is parallel over rows on all local cores.

    Parameters
    ----------
    config : SimConfig
        The model and step shared by every row; each row starts at its initial state and
        operating point, which :meth:`set_state` and :meth:`set_inputs` change per row.
    m : int
        The number of rows M.
    arithmetic : {"exact", "fused"}
        ``exact`` (the default) steps every row bit for bit as :class:`Stepper` does;
        ``fused`` lets the compiler fuse multiplies and adds into FMA instructions, about 1.2×
        faster, the last bits different (:data:`~blade_rig_sim.model.kernel_source.ARITHMETIC`).

    Examples
    --------
    >>> import numpy as np
    >>> from blade_rig_sim.model.params import preset
    >>> batch = BatchStepper(preset("A", initial__phi_rad=0.1), 3)
    >>> batch.set_inputs(airspeed_mps=np.array([8.0, 12.0, 16.0]))
    >>> batch.advance(1000)
    >>> batch.current_state().shape, bool(batch.alive.all())
    ((3, 4), True)
    """

    def __init__(self, config: SimConfig, m: int, *, arithmetic: Arithmetic = "exact") -> None:
        if m < 1:
            raise InputError(f"batch size must be at least 1, got {m}")
        self.config = config
        self.dt = config.dt_s
        self.arithmetic = checked_arithmetic(arithmetic)
        self.p = packed_parameters(config)
        self._kernel = codegen.compiled_for(self.p, arithmetic)
        self._q = np.tile(initial_state(config), (m, 1))
        self._u = np.tile(operating_inputs(config), (m, 1))
        self._div_step = np.full(m, -1, dtype=np.int64)
        self._step_count = 0
        self.state_labels = kernel.state_labels(config.model)
        self._views = (_read_only(self._q), _read_only(self._div_step))

    @property
    def size(self) -> int:
        """M, the number of rows (trajectories)."""
        return int(self._q.shape[0])

    @property
    def div_step(self) -> npt.NDArray[np.int64]:
        """Per row: the step after which it diverged, −1 while alive (read-only)."""
        return self._views[1]

    @property
    def alive(self) -> npt.NDArray[np.bool_]:
        """Per row, whether it has not diverged."""
        return self._div_step < 0

    def current_state(self) -> FloatArray:
        """The state now, read-only (``state_labels``; a batch: one row per trajectory)."""
        return self._views[0]

    def set_state(self, state: npt.ArrayLike) -> None:
        """Move the live rows to ``state`` (M, n) at the current time."""
        q = np.asarray(state, dtype=np.float64)
        if q.shape != self._q.shape:
            raise InputError(f"state must have shape {self._q.shape}, got {q.shape}")
        alive = self.alive
        if not np.all(np.isfinite(q[alive])):
            raise InputError("states of live rows must be finite")
        self._q[alive] = q[alive]

    def reinit(
        self, state: npt.ArrayLike | None = None, *, beta: npt.ArrayLike | None = None,
        beta_dot: npt.ArrayLike | None = None, phi: npt.ArrayLike | None = None,
        phi_dot: npt.ArrayLike | None = None,
    ) -> None:
        """Back to t = 0 with every row alive.

        The rows start at ``state`` (M, n), or at the configured initial state with the
        structural columns given per row (scalars broadcast).
        """
        if state is not None:
            q = np.asarray(state, dtype=np.float64)
            if q.shape != self._q.shape or not np.all(np.isfinite(q)):
                raise InputError(f"state must be finite, of shape {self._q.shape}")
            self._q[:] = q
        else:
            self._q[:] = initial_state(self.config)
            for col, values in ((0, beta_dot), (1, beta), (2, phi_dot), (3, phi)):
                if values is not None:
                    self._q[:, col] = self._column(values)
        self._div_step[:] = -1
        self._step_count = 0

    def fork(self, state: npt.ArrayLike) -> BatchStepper:
        """A batch with these inputs, time and dead rows, its live rows at ``state``."""
        twin = self.select(np.arange(self.size))
        twin.set_state(state)
        return twin

    def select(self, rows: npt.ArrayLike) -> BatchStepper:
        """A new batch of the ``rows`` (indices) of this one, as they are now.

        It has their states, inputs and divergence, at this time.
        """
        index = np.asarray(rows, dtype=np.intp)
        part = BatchStepper(self.config, index.size, arithmetic=self.arithmetic)
        part.p[:] = self.p
        part._u[:] = self._u[index]
        part._div_step[:] = self._div_step[index]
        part._step_count = self._step_count
        part._q[:] = self._q[index]
        return part

    def set_inputs(self, **inputs: npt.ArrayLike) -> None:
        """Set the operating point per row (scalars broadcast); takes effect at the next step."""
        for col, values in checked_inputs(inputs).items():
            self._u[:, col] = self._column(values)

    def _column(self, values: npt.ArrayLike) -> FloatArray:
        arr = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.size,))
        if not np.all(np.isfinite(arr)):
            raise InputError("batch inputs must be finite")
        return arr

    def sample_buffer(self, labels: Sequence[str], capacity: int) -> SampleBuffer:
        """A buffer for :meth:`advance` to sample the state columns ``labels`` into."""
        unknown = [x for x in labels if x not in self.state_labels]
        if unknown:
            raise InputError(f"unknown state labels {unknown}")
        columns = [self.state_labels.index(x) for x in labels]
        return SampleBuffer(labels, columns, self.size, capacity)

    def step(self) -> None:
        """One step of every live row."""
        self.advance(1)

    def advance(self, nsteps: int, *, record: SampleBuffer | None = None) -> None:
        """Advance every live row ``nsteps`` steps; with ``record``, sample into it."""
        if record is None:
            columns, x, dx = _NO_COLUMNS, _NO_SAMPLES, _NO_SAMPLES
        else:
            if nsteps > record.capacity:
                raise InputError(f"{nsteps} steps exceed the sample buffer ({record.capacity})")
            columns, x, dx = record.columns, record.x, record.dx
            before = self._div_step.copy()
        self._kernel.advance_batch(self._step_count, self.dt, nsteps, self._q, self.p, self._u,
                                   self._div_step, columns, x, dx)
        if record is not None:
            died = (before < 0) & (self._div_step >= 0)
            record.count[:] = np.where(before >= 0, 0, nsteps)
            record.count[died] = self._div_step[died] - self._step_count - 1
            record.step0 = self._step_count
            record.steps = nsteps
        self._step_count += nsteps


#: The two steppers, each a :class:`~blade_rig_sim.stepping.protocol.SteppedSystem`: mypy checks
#: their signatures against the protocol here (the tests step both through it).
STEPPERS: tuple[type[SteppedSystem], ...] = (Stepper, BatchStepper)
