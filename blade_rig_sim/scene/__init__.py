"""The rig drawn: a 3D scene of the blade, its frames and its flow.

:mod:`.geometry` builds the frames and the parts from the parameter table and a state;
:mod:`.foxglove` encodes them in Foxglove's schemas (``foxglove.SceneUpdate``,
``foxglove.FrameTransforms``) for the live view, :mod:`.markers` as a ROS
``visualization_msgs/msg/MarkerArray`` for the topic and the bag. Pure Python: no rclpy.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
