"""The rig layer, pure (no rclpy).

The session that decides everything the rig does (:mod:`.session`), its pacing against the wall
clock (:mod:`.pacing`), the pitch servo (:mod:`.servo`) and its parameters (:mod:`.parameters`).
"""
