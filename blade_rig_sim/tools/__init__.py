"""The front ends.

``blade-rig`` (:mod:`.cli`, its verbs :mod:`.verbs` and their shared :mod:`.options`), run
sheets (:mod:`.runsheet`, their index: :mod:`.sheet_index`), bring-up (:mod:`.bringup`), the
checked fields of the YAML documents users write (:mod:`.documents`), the bag info page
(:mod:`.baginfo`), and the child processes they start (:mod:`.processes`) under one supervisor
(:mod:`.supervisor`). The top of the layers: the
only place where errors become exit statuses.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
