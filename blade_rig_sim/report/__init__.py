"""The report layer: the paper's figures and claims, from sweeps of the batched stepper.

Sweeps and maps (:mod:`.sweeps`, locally or on a trusted dask cluster: :mod:`.cluster`), searches
that refine where the class changes (:mod:`.refine`) and where a claim that differs does hold
(:mod:`.searches`, :mod:`.nearest`), bifurcation diagrams (:mod:`.bifurcation` along the axes of
:mod:`.axes`; the paper's lines: :mod:`.lines`), the ONERA calibration (:mod:`.calibration`),
the claims of case A (:mod:`.case_a`), B (:mod:`.case_b`, with stall's limiting:
:mod:`.limiting`) and C (:mod:`.case_c`), what a report collects (:mod:`.collect`), its figures
(:mod:`.figures`) and ``blade-rig paper`` (:mod:`.paper`).
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
