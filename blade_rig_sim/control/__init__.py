"""Controller design on the rig's linearised model (python-control): no ROS here."""
