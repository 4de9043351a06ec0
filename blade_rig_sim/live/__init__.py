"""The live view.

The running rig shown and steered over the Foxglove WebSocket protocol (:mod:`.server`), to the
Foxglove app or to the package's own browser dashboard (static files in ``dashboard/``, served on
loopback by :mod:`.http`), on our own protocol server (:mod:`.wsserver`, which checks who connects).
Pure Python on websockets: no rclpy; the ROS node wires it to its
:class:`~blade_rig_sim.rig.session.RigSession`.
"""
