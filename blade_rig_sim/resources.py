"""Where the package's share files (``config/``, ``package.xml``) are, however it was installed.

Three layouts are supported, tried in this order:

1. a source checkout or ``pip install -e .``: ``config/`` beside the ``blade_rig_sim`` package;
2. ``colcon build`` or ``pip install .`` with ``AMENT_PREFIX_PATH`` set: the ament index;
3. ``pip install .`` without the ament index: ``<sys.prefix>/share/blade_rig_sim``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from blade_rig_sim.errors import ConfigError

__all__ = ["DEFAULT_CONFIG", "PACKAGE", "default_config_path", "share_dirs", "share_file"]


PACKAGE = "blade_rig_sim"
DEFAULT_CONFIG = "rig.yaml"


def share_dirs() -> list[Path]:
    """Candidate share directories, most specific first."""
    dirs = [Path(__file__).resolve().parent.parent]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        index = Path(prefix) / "share/ament_index/resource_index/packages" / PACKAGE
        if prefix and index.exists():
            dirs.append(Path(prefix) / "share" / PACKAGE)
    dirs.append(Path(sys.prefix) / "share" / PACKAGE)
    return dirs


def share_file(relative: str) -> Path:
    """The first existing ``relative`` path under :func:`share_dirs`.

    Parameters
    ----------
    relative : str
        The path under the package's share directory (``config/rig.yaml``).
    """
    for base in share_dirs():
        candidate = base / relative
        if candidate.exists():
            return candidate
    searched = ", ".join(str(d) for d in share_dirs())
    raise ConfigError("config", f"cannot find {relative} (searched {searched})")


def default_config_path() -> Path:
    """The installed ``config/rig.yaml``."""
    return share_file(f"config/{DEFAULT_CONFIG}")
