"""The front ends.

``blade-rig`` (:mod:`.cli`), run sheets (:mod:`.runsheet`), bring-up (:mod:`.bringup`) and the child
processes they start (:mod:`.processes`). The top of the layers: the only place where errors become
exit statuses.
"""
