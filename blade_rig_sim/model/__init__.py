"""The model layer (MODEL.md §1–§6).

Parameters (:mod:`.params` over the table of :mod:`.parameter_table`; the presets and files a
user starts from: :mod:`.presets`; ROS parameter files read safely: :mod:`.parameter_files`;
named ONERA sets: :mod:`.onera_sets`), the NACA 0012 curves (:mod:`.airfoil`), the one
compiled right-hand side with its integrators (:mod:`.kernel`: its physics as source in
:mod:`.kernel_source`, in the plain arithmetic of :mod:`.elementary`, rounded as
:mod:`.arithmetic` says, rendered and cached by :mod:`.codegen`, compiled at install by
:mod:`.warmup`), and the freeplay (:mod:`.freeplay`) and flutter (:mod:`.flutter`) analyses.

Imports numpy, scipy, numba and PyYAML only; nothing above it (no ROS, no plotting).
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
