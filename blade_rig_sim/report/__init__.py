"""The report layer.

Sweeps and maps on the batched stepper (:mod:`.sweeps`, locally or on a dask cluster), the ONERA
calibration (:mod:`.calibration`) and ``blade-rig paper`` (:mod:`.paper`): the paper's figures and
claims.
"""
