"""The rig layer, pure (no rclpy): everything the rig decides.

A :mod:`.session` wires one run's parts and answers its requests; its :mod:`.loop` decides what
each tick does and how the run ends, :mod:`.turns` whose turn it is in lockstep, and
:mod:`.pacing` keeps sim time to the wall clock. Commands are judged (:mod:`.commands`) and taken
at their doors (:mod:`.intake`); every counter and warning is a finding (:mod:`.findings`). The
one writer of the kernel's inputs is :mod:`.inputs`, with the pitch law (:mod:`.pitch`) through
the servo (:mod:`.servo`). Sensors (:mod:`.sensors`; the pitot and the servo's position
sensor beside them: :mod:`.instruments`) and faults (:mod:`.faults`; the gust models in
:mod:`.gusts`, the stateful sensor errors in :mod:`.sensor_errors`, the bus to ``/joint_states``
in :mod:`.transport`) act through
:mod:`.disturbances`. A sample and its encoding: :mod:`.samples`; what the rig draws of it (the
section point, the 3D scene): :mod:`.pictures`; what a run says, to its outputs (:mod:`.outputs`)
and its bag (:mod:`.own_bag`): :mod:`.broadcast`; its diagnostics: :mod:`.diagnostics`. The rig's
parameters (:mod:`.parameters`), their changes (:mod:`.changes`) and its command line
(:mod:`.arguments`); a test's script of changes, each when its trigger fires (:mod:`.script`).
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
