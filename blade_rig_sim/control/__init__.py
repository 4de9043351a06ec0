"""The control layer: controller design on the rig's linearised model (python-control).

The linear model and its checks (:mod:`.linear`); the model-based flutter suppressor
(:mod:`.design`). No ROS here.
"""
