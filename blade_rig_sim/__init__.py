"""blade_rig_sim: the Tang & Dowell helicopter blade section as a ROS 2 wind-tunnel rig.

The layers, each a folder, import only from those before them (``tests/test_layers.py``):

``model`` → ``stepping`` → ``rig`` | ``bags`` → ``analysis`` → ``report`` | ``ros`` → ``tools``

``model``, ``stepping``, ``bags``, ``analysis``, ``rig`` and ``report`` are pure Python on
numpy, scipy and numba; rclpy appears only in ``ros``, matplotlib only in ``analysis.plots``
and ``report``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    #: The package's version: ``package.xml``'s, which ``setup.py`` installs.
    __version__ = version("blade_rig_sim")
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+source"
