"""How the compiled kernel rounds, and how many trajectories a block of the batch holds.

Two arithmetics: ``exact`` rounds every operation as written (the single-trajectory stepper,
bit for bit), ``fused`` lets the compiler fuse a multiply and the add of its product into one
FMA; the batched stepper advances blocks of :data:`LANES` trajectories stored as lanes.
"""

from __future__ import annotations

from typing import Literal

__all__ = ["ARITHMETIC", "LANES", "SWEEP_ARITHMETIC", "Arithmetic"]


#: Trajectories per block of the batched stepper: the lane stride of its state arrays.
LANES = 32

#: How a kernel rounds: ``exact``, every operation as written; ``fused``, a multiply and the
#: add of its product fused into one FMA (one rounding instead of two).
Arithmetic = Literal["exact", "fused"]
#: The arithmetics a kernel is compiled in: name → numba's ``fastmath`` flags, rendered into
#: the module's decorators (:mod:`~blade_rig_sim.model.codegen`).
ARITHMETIC: dict[Arithmetic, str] = {"exact": "False", "fused": '{"contract"}'}
#: The arithmetic sweeps run in unless told: fused, whose runs agree with exact ones as one
#: rounding's change does (``benches/bench_arithmetic.py``, the performance guide).
SWEEP_ARITHMETIC: Arithmetic = "fused"
