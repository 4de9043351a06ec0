"""The scene as a ROS ``visualization_msgs/msg/MarkerArray``, CDR-encoded for the topic and the bag.

With no ``tf2_msgs`` among the installable wheels, every marker's pose is in the fixed frame
``tunnel``: each frame's pose there is the chain of :func:`~.geometry.transforms`, and a part's
pose is its frame's after its own. Each array is the whole scene, a ``DELETEALL`` first and then
every part, so that RViz or Foxglove showing a bag from any message on draws the rig as it
was then. The points of the parts that move only with their frames are built once per geometry.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

from blade_rig_sim.scene.geometry import (
    FIXED_FRAME,
    Geometry,
    Pose,
    Primitive,
    View,
    moving_parts,
    parts,
    transforms,
)

__all__ = ["MARKER_ARRAY", "MARKER_NAMESPACE", "MarkerScene", "frame_poses"]


MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
MARKER_NAMESPACE = "blade_rig"
_TYPES = {"triangles": 11, "lines": 5, "arrow": 0, "cylinder": 3, "text": 9}  # Marker's
_ADD, _DELETEALL = 0, 3


class _Writer:
    """CDR, little-endian, aligned from the end of the encapsulation header."""

    def __init__(self) -> None:
        self.parts: list[bytes] = [b"\x00\x01\x00\x00"]
        self.size = 0

    def align(self, n: int) -> None:
        pad = -self.size % n
        if pad:
            self.raw(bytes(pad))

    def raw(self, data: bytes) -> None:
        self.parts.append(data)
        self.size += len(data)

    def pack(self, fmt: struct.Struct, *values: Any, align: int = 4) -> None:
        self.align(align)
        self.raw(fmt.pack(*values))

    def string(self, text: bytes) -> None:
        self.pack(_U32, len(text) + 1)
        self.raw(text + b"\x00")

    def header(self, sec: int, nsec: int, frame: bytes) -> None:
        self.pack(_TIME, sec, nsec)
        self.string(frame)


_U32, _TIME, _I3 = struct.Struct("<I"), struct.Struct("<iI"), struct.Struct("<iii")
_F64X10, _F32X4 = struct.Struct("<10d"), struct.Struct("<4f")
_TAIL = struct.Struct("<iIBxxxI")  # lifetime, frame_locked, the points' count
_EMPTY_BLOCK = struct.Struct("<I")


def frame_poses(view: View) -> dict[str, Pose]:
    """Each frame's pose in the fixed frame at ``view``.

    Parameters
    ----------
    view : View
        The state drawn.
    """
    poses = {FIXED_FRAME: Pose()}
    for t in transforms(view):
        poses[t.child] = poses[t.parent].after(t.pose)
    return poses


class MarkerScene:
    """The MarkerArray of each picture of one geometry.

    Written field by field with :mod:`struct` (the type store's serializer took 0.9 ms for the
    scene's 600 points; the same bytes, tested against it).

    Parameters
    ----------
    geometry : Geometry
        The rig's dimensions.
    """

    def __init__(self, geometry: Geometry) -> None:
        self.geometry = geometry
        self._parts = parts(geometry)
        self._points = {id(p): _points(p) for p in self._parts}

    def encode(self, view: View) -> bytes:
        """The CDR of the scene at ``view``.

        Parameters
        ----------
        view : View
            The state drawn.
        """
        sec, nsec = divmod(view.stamp_ns, 1_000_000_000)
        poses = frame_poses(view)
        drawn: Sequence[Primitive] = (*self._parts, *moving_parts(self.geometry, view))
        out = _Writer()
        out.pack(_U32, len(drawn) + 1)
        self._marker(out, sec, nsec, 0, Pose(), None)
        for k, part in enumerate(drawn, start=1):
            self._marker(out, sec, nsec, k, poses[part.frame].after(part.pose), part)
        return b"".join(out.parts)

    def _marker(self, out: _Writer, sec: int, nsec: int, k: int, pose: Pose,
                part: Primitive | None) -> None:
        if part is None:
            kind, action, scale, color, text = 0, _DELETEALL, (0.0, 0.0, 0.0), (0.0,) * 4, ""
            points = b""
        else:
            kind, action, color, text = _TYPES[part.shape], _ADD, part.color, part.text
            points = self._points.get(id(part)) or _points(part)
            scale = {"triangles": (1.0, 1.0, 1.0), "lines": (part.size[0], 0.0, 0.0),
                     "text": (0.0, 0.0, part.size[0])}.get(part.shape, part.size)
        out.header(sec, nsec, _FRAME)
        out.string(_NAMESPACE)
        out.pack(_I3, k, kind, action)
        out.pack(_F64X10, *pose.position, *pose.orientation, *scale, align=8)
        out.pack(_F32X4, *color)
        out.pack(_TAIL, 0, 0, 0, len(points) // 24)
        if points:
            out.align(8)
            out.raw(points)
        out.pack(_EMPTY_BLOCK, 0)  # colors
        out.string(b"")  # texture_resource
        out.header(sec, nsec, _FRAME)  # texture: its header, format and data
        out.string(b"")
        out.pack(_EMPTY_BLOCK, 0)
        out.pack(_EMPTY_BLOCK, 0)  # uv_coordinates
        out.string(text.encode())
        out.string(b"")  # mesh_resource
        out.string(b"")  # mesh_file: filename and data
        out.pack(_EMPTY_BLOCK, 0)
        out.raw(b"\x00")  # mesh_use_embedded_materials


_FRAME, _NAMESPACE = FIXED_FRAME.encode(), MARKER_NAMESPACE.encode()


def _points(part: Primitive) -> bytes:
    """A part's points as the CDR of their array's elements (geometry_msgs/Point)."""
    return struct.pack(f"<{3 * len(part.points)}d", *(c for v in part.points for c in v))
