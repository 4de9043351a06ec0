"""blade_rig_sim: the Tang & Dowell helicopter blade section as a ROS 2 wind-tunnel rig.

The pure core (``params``, ``airfoil``, ``kernel``, ``stepper``, ``freeplay``, ``flutter``) needs
only numpy, scipy and numba; the ROS adapters live in their own modules and import rclpy.
"""

__version__ = "0.1.0"
