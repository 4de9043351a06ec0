"""M trajectories of one model over the compiled kernel, advanced in parallel.

:class:`BatchStepper` steps each row from its own initial state and operating point, for
sweeps, maps and Lyapunov companions; it can also sample chosen state columns and their time
derivatives at every step (:class:`SampleBuffer`), which is what section finding needs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from blade_rig_sim.errors import InputError
from blade_rig_sim.model import codegen, kernel
from blade_rig_sim.model.arithmetic import Arithmetic
from blade_rig_sim.model.params import SimConfig
from blade_rig_sim.stepping.packing import (
    checked_arithmetic,
    checked_inputs,
    initial_state,
    operating_inputs,
    packed_parameters,
    read_only,
)
from blade_rig_sim.stepping.protocol import FloatArray, SteppedSystem
from blade_rig_sim.stepping.stepper import Stepper, SteppingBase

__all__ = ["STEPPERS", "BatchStepper", "SampleBuffer"]


class SampleBuffer:
    """State columns and their time derivatives at every step of one batch advance.

    ``x[m, i]``, ``dx[m, i]`` are at the start of step ``step0 + i`` of
    :meth:`BatchStepper.advance`, valid for ``i < count[m]`` (a row that diverges keeps the
    samples of the steps it completed).

    Parameters
    ----------
    labels : sequence of str
        The sampled state columns' names.
    columns : sequence of int
        Their indices in the state.
    rows : int
        The batch's rows.
    capacity : int
        The most steps it holds.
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


class BatchStepper(SteppingBase):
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
        ``exact`` (the default) steps every row bit for bit as
        :class:`~blade_rig_sim.stepping.stepper.Stepper` does; ``fused`` lets the compiler fuse
        multiplies and adds into FMA instructions, about 1.2× faster, the last bits different
        (:data:`~blade_rig_sim.model.arithmetic.ARITHMETIC`).

    Examples
    --------
    >>> import numpy as np
    >>> from blade_rig_sim.model.presets import preset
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
        self._views = (read_only(self._q), read_only(self._div_step))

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
        """Move the live rows to ``state`` (M, n) at the current time.

        Parameters
        ----------
        state : array_like
            One state per live row.
        """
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

        Parameters
        ----------
        state : array_like or None, optional
            One state for every row (or one per row); None: the configured one.
        beta : array_like or None, optional
            β per row [rad], over ``state``.
        beta_dot : array_like or None, optional
            β' per row [rad/s].
        phi : array_like or None, optional
            φ per row [rad].
        phi_dot : array_like or None, optional
            φ' per row [rad/s].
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
        """A batch with these inputs, time and dead rows, its live rows at ``state``.

        Parameters
        ----------
        state : array_like
            The live rows' states.
        """
        twin = self.select(np.arange(self.size))
        twin.set_state(state)
        return twin

    def select(self, rows: npt.ArrayLike) -> BatchStepper:
        """A new batch of the ``rows`` (indices) of this one, as they are now.

        It has their states, inputs and divergence, at this time.

        Parameters
        ----------
        rows : array_like
            The row indices.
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
        """Set the operating point per row (scalars broadcast); takes effect at the next step.

        Parameters
        ----------
        **inputs : array_like
            Values by input name (:data:`~blade_rig_sim.stepping.protocol.INPUT_NAMES`), one per
            row or one for all.
        """
        for col, values in checked_inputs(inputs).items():
            self._u[:, col] = self._column(values)

    def _column(self, values: npt.ArrayLike) -> FloatArray:
        arr = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.size,))
        if not np.all(np.isfinite(arr)):
            raise InputError("batch inputs must be finite")
        return arr

    def sample_buffer(self, labels: Sequence[str], capacity: int) -> SampleBuffer:
        """A buffer for :meth:`advance` to sample the state columns ``labels`` into.

        Parameters
        ----------
        labels : sequence of str
            The state columns to sample.
        capacity : int
            The most steps it holds.
        """
        unknown = [x for x in labels if x not in self.state_labels]
        if unknown:
            raise InputError(f"unknown state labels {unknown}")
        columns = [self.state_labels.index(x) for x in labels]
        return SampleBuffer(labels, columns, self.size, capacity)

    def step(self) -> None:
        """One step of every live row."""
        self.advance(1)

    def advance(self, nsteps: int, *, record: SampleBuffer | None = None) -> None:
        """Advance every live row ``nsteps`` steps; with ``record``, sample into it.

        Parameters
        ----------
        nsteps : int
            How many steps.
        record : SampleBuffer or None, optional
            The buffer to sample into; None: no samples.
        """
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
