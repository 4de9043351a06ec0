"""The ROS layer (the only one that imports rclpy).

The rig node wired to a :class:`~blade_rig_sim.rig.session.RigSession` (:mod:`.node`), the
recorder of the graph's topics (:mod:`.graph_recorder`), the replay (:mod:`.replay`), the example
controller (:mod:`.controller`), the flutter suppressor's node (:mod:`.suppressor`) and a
controller FMU's (:mod:`.fmu_controller`), the runner of a test's script beside a run
(:mod:`.script_runner`), the
message classes a name may select (:mod:`.interfaces`), the shared QoS profiles (:mod:`.qos`) and
the one spin loop and process lifecycle (:mod:`.spinning`).
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
