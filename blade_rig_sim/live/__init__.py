"""The live view.

The running rig shown and steered over the Foxglove WebSocket protocol (:mod:`.server`), to the
Foxglove app or to the package's own browser dashboard (static files in ``dashboard/``, served on
loopback by :mod:`.http`), on our own protocol server (:mod:`.wsserver`, which checks who connects).
Pure Python on websockets: no rclpy; the ROS node wires it to its
:class:`~blade_rig_sim.rig.session.RigSession`.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
