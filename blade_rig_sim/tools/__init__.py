"""The front ends.

``blade-rig`` (:mod:`.cli`, its verbs :mod:`.verbs` and their shared :mod:`.options`), run
sheets (:mod:`.runsheet`, their index: :mod:`.sheet_index`), bring-up (:mod:`.bringup`), the
checked fields of the YAML documents users write (:mod:`.documents`), the bag info page
(:mod:`.baginfo`), and the child processes they start (:mod:`.processes`) under one supervisor
(:mod:`.supervisor`). The top of the layers: the
only place where errors become exit statuses.
"""
