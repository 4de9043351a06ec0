"""The analysis layer: recorded runs to numbers and pictures.

A run's signals on one sim-time base, from a bag or a simulated run (:mod:`.signals`; a bag's
topics read into columns: :mod:`.streams`);
amplitudes (:mod:`.amplitude`), Poincaré sections (:mod:`.sections`), the largest Lyapunov
exponent (:mod:`.lyapunov`), the one motion classifier (:mod:`.classify`), run summaries
(:mod:`.summary`) and figures (:mod:`.plots`; a bag's 3D scene drawn without Foxglove:
:mod:`.scene_picture`; the two modules here that import matplotlib).
The analysis' defaults: :mod:`.defaults`.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
