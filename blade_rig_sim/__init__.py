"""blade_rig_sim: the Tang & Dowell helicopter blade section as a ROS 2 wind-tunnel rig.

The package is layered by folder; which layer may import which is the one table of
``tests/test_layers.py``, which fails on any other import, and the docs' *Architecture* page
is written from it. The pure core (``model``, ``stepping``, ``bags``, ``rig``, ``analysis``,
``report``, ``control``) imports no rclpy; rclpy appears only in ``ros``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    #: The package's version: ``package.xml``'s, which ``setup.py`` installs.
    __version__ = version("blade_rig_sim")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+source"
