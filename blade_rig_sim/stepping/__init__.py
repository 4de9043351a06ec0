"""The stepping layer.

One protocol (:mod:`.protocol`) implemented by the single and the batched stepper (:mod:`.stepper`),
and whole runs (:mod:`.trajectory`). Above the model, below every consumer: the rig, sweeps,
Lyapunov estimation and re-simulation.
"""
