"""The message classes a name from a bag or a peer may select: a fixed table.

A type name (``pkg/msg/Type``) from a bag file or from the graph only picks an entry of the
interface packages imported here, by explicit imports; it never makes the process import
anything by name. The entry must be a generated ROS message class (its metaclass is
``Metaclass_<Type>``), so no other attribute of a module can be selected.
"""

from __future__ import annotations

import re
from functools import cache
from types import ModuleType
from typing import Any

from blade_rig_sim.errors import BladeRigError

__all__ = ["interface_modules", "message_class"]


_TYPE_NAME = re.compile(r"([a-z][a-z0-9_]*)/msg/([A-Z][A-Za-z0-9]*)")


@cache
def interface_modules() -> dict[str, ModuleType]:
    """The ``msg`` modules of the interface packages installed with ROS."""
    import action_msgs.msg
    import actionlib_msgs.msg
    import builtin_interfaces.msg
    import diagnostic_msgs.msg
    import geometry_msgs.msg
    import lifecycle_msgs.msg
    import nav_msgs.msg
    import rcl_interfaces.msg
    import rosgraph_msgs.msg
    import sensor_msgs.msg
    import service_msgs.msg
    import shape_msgs.msg
    import std_msgs.msg
    import stereo_msgs.msg
    import trajectory_msgs.msg
    import type_description_interfaces.msg
    import unique_identifier_msgs.msg
    import visualization_msgs.msg

    modules = (action_msgs, actionlib_msgs, builtin_interfaces, diagnostic_msgs, geometry_msgs,
               lifecycle_msgs, nav_msgs, rcl_interfaces, rosgraph_msgs, sensor_msgs,
               service_msgs, shape_msgs, std_msgs, stereo_msgs, trajectory_msgs,
               type_description_interfaces, unique_identifier_msgs, visualization_msgs)
    return {m.__name__: m.msg for m in modules}


def message_class(msgtype: str) -> Any:
    """``pkg/msg/Type`` → its rclpy message class, from :func:`interface_modules` only.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Type``.
    """
    match = _TYPE_NAME.fullmatch(msgtype)
    module = interface_modules().get(match.group(1)) if match else None
    if match is None or module is None:
        raise BladeRigError(f"message type {msgtype!r} is not one of the installed "
                            "interface packages")
    cls = getattr(module, match.group(2), None)
    if not isinstance(cls, type) or type(cls).__name__ != f"Metaclass_{match.group(2)}":
        raise BladeRigError(f"message type {msgtype!r} is not installed")
    return cls
