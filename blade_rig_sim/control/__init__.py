"""The control layer: controller design on the rig's linearised model (python-control).

The linear model and its checks (:mod:`.linear`); the model-based flutter suppressor
(:mod:`.design`). No ROS here.
"""

from blade_rig_sim.faces import face

# every module's public names, from the layer itself (imported when first used)
_names, __getattr__, __dir__ = face(__name__, __file__)
