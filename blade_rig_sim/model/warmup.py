"""The install-time compile of the presets' kernels.

Run as ``python -m blade_rig_sim.model.warmup`` by ``make venv``, so that the first run after an
install does not wait for the compiler.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from blade_rig_sim.model.arithmetic import Arithmetic
from blade_rig_sim.model.codegen import compiled_for
from blade_rig_sim.model.kernel import FloatArray, Kernel

if TYPE_CHECKING:
    from blade_rig_sim.model.params import Case, Model

__all__ = ["warm_up"]


def warm_up() -> None:
    """Compile, or load from the cache, every kernel entry point the presets use.

    The presets use 4 strips, ONERA and linear aerodynamics; sweeps run the batch in fused
    arithmetic, everything else in exact. numba compiles on one core, so the single-trajectory
    entry points and each batch (which share no compiled function) compile in processes of
    their own, on every core.
    """
    from concurrent.futures import ProcessPoolExecutor

    cases: tuple[Case, ...] = ("C", "A")  # the big one first
    arithmetics: tuple[Arithmetic, ...] = ("exact", "fused")
    for case in cases:  # written (and announced) here, once, not by each process
        for arithmetic in arithmetics:
            _preset_kernel(case, arithmetic)
    jobs: list[tuple[Case, Arithmetic, bool]] = [
        (case, arithmetic, True) for case in cases for arithmetic in arithmetics]
    jobs += [(case, "exact", False) for case in cases]
    with ProcessPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 1)) as pool:
        list(pool.map(_warm_up_kernel, jobs))


def _preset_kernel(case: Case, arithmetic: Arithmetic) -> tuple[Model, FloatArray, Kernel]:
    """A preset's model, its packed parameters and its kernel in ``arithmetic``.

    The kernel is imported, not yet compiled.
    """
    import math

    from blade_rig_sim.model.kernel import pack
    from blade_rig_sim.model.presets import preset

    model = preset(case).model
    p = pack(model, phi_max_rad=math.pi / 2, beta_max_rad=math.pi / 4)
    return model, p, compiled_for(p, arithmetic)


def _warm_up_kernel(job: tuple[Case, Arithmetic, bool]) -> None:
    """The batch entry point of a preset's kernel, or every other one, called once."""
    case, arithmetic, batch = job
    import numpy as np

    from blade_rig_sim.model.kernel import N_INPUTS, U_AIRSPEED, n_outputs

    model, p, kern = _preset_kernel(case, arithmetic)
    ns, no = model.n_states, n_outputs(model.n_strips)
    q, dq, out = np.zeros(ns), np.zeros(ns), np.zeros(no)
    u = np.zeros(N_INPUTS)
    u[U_AIRSPEED] = 10.0
    if batch:
        rows = np.tile(u, (2, 1))
        samples = np.zeros((2, 1, 1))
        kern.advance_batch(0, 1e-3, 1, np.zeros((2, ns)), p, rows, np.full(2, -1),
                           np.zeros(1, dtype=np.int64), samples, samples.copy())
        return
    kern.eval_rhs(0.0, 0.0, q, p, u, dq, out, True)
    kern.outputs(0.0, q, p, u, dq, out)
    kern.rk4_step(0.0, 1e-3, q, p, u)
    kern.check_state(q, p)
    kern.advance(0, 1e-3, 1, q, p, u)
    kern.run(0, 1e-3, 1, q, p, u, np.zeros((2, ns)), np.zeros((2, ns)), np.zeros((2, no)))


if __name__ == "__main__":
    warm_up()
