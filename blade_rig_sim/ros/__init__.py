"""The ROS layer (the only one that imports rclpy).

The rig node wired to a :class:`~blade_rig_sim.rig.session.RigSession` (:mod:`.node`), the recorder,
the replay, the example controller, the shared QoS profiles and the one spin loop and process
lifecycle.
"""
