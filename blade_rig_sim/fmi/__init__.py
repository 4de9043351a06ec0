"""The Functional Mock-up Interface: the blade as an FMU, and a controller FMU in the loop.

:mod:`.variables` is the table of the exported FMU's variables; :mod:`.blade` the blade as a
co-simulation unit (what the FMU runs, free of any FMI library) and :mod:`.slave2` and
:mod:`.slave3` its FMI 2.0 and 3.0 faces; :mod:`.export` writes the FMU. An FMU from elsewhere is
unpacked and checked by :mod:`.archive` before anything of it runs; a controller FMU is wired to
the rig's signals by :mod:`.mapping` and run in a process of its own by :mod:`.host`.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
