"""The stepping layer.

One protocol (:mod:`.protocol`) implemented by the single stepper (:mod:`.stepper`) and the
batched one (:mod:`.batch`), over the kernel's vectors (:mod:`.packing`); whole runs
(:mod:`.simulate`, as :mod:`.trajectory`), and the interpolant between two steps
(:mod:`.interpolation`). Above the model, below every consumer: the rig,
sweeps, Lyapunov estimation and re-simulation.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
