"""QoS profiles shared by the ROS adapters (node, recorder, replay)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

#: Late joiners still get the last message: the run's configuration.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Commands must not be lost: reliable, and deep enough for a second of 1 kHz commands to
#: wait out a stall of the rig's loop.
COMMANDS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: Lossless streams for recorders and replay (a deep history for bursts).
RELIABLE_STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
#: Receive anything, whatever the publisher offers.
ANY_STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
