"""The analysis layer.

Recorded runs (:mod:`.recording`), amplitudes (:mod:`.amplitude`), Poincaré sections
(:mod:`.sections`), the largest Lyapunov exponent (:mod:`.lyapunov`), the one motion classifier
(:mod:`.classify`), run summaries (:mod:`.summary`) and figures (:mod:`.plots`, the only module here
that imports matplotlib). Defaults: :mod:`.defaults`.
"""
