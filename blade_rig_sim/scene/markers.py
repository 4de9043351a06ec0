"""The scene as a ROS ``visualization_msgs/msg/MarkerArray``, CDR-encoded for the topic and the bag.

With no ``tf2_msgs`` among the installable wheels, every marker's pose is in the fixed frame
``tunnel``: each frame's pose there is the chain of :func:`~.geometry.transforms`, and a part's
pose is its frame's after its own. Each array is the whole scene, a ``DELETEALL`` first and then
every part, so that RViz or Foxglove showing a bag from any message on draws the rig as it
was then. The points of the parts that move only with their frames are built once per geometry.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence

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


#: A Marker's fields in CDR order: a struct code, its alignment, and ``s`` for a string (its
#: length, then its bytes and NUL) or ``q`` for a sequence of points (its count, then 8-aligned
#: bytes). The values :meth:`MarkerScene._marker` gives follow this order.
_FIELDS: tuple[tuple[str, int], ...] = (
    ("iI", 4), ("s", 4),  # header: stamp, frame_id
    ("s", 4), ("iii", 4),  # ns; id, type, action
    ("10d", 8), ("4f", 4),  # pose and scale; color
    ("iIB", 4), ("q", 4),  # lifetime, frame_locked; points
    ("I", 4), ("s", 4),  # colors (none); texture_resource
    ("iI", 4), ("s", 4), ("s", 4), ("I", 4),  # texture: header, format, data (none)
    ("I", 4), ("s", 4), ("s", 4),  # uv_coordinates (none); text; mesh_resource
    ("s", 4), ("I", 4), ("B", 1),  # mesh_file: filename, data (none); embedded materials
)


@functools.lru_cache(maxsize=1024)
def _layout(phase: int, text_bytes: int, point_bytes: int) -> struct.Struct:
    """The struct of one marker that starts at ``phase`` (its offset mod 8 from the CDR origin).

    With the frame and namespace strings and a text and points of these lengths; every padding
    byte CDR puts between the fields is in it.
    """
    fmt: list[str] = ["<"]
    offset = phase
    strings = iter((len(_FRAME), len(_NAMESPACE), 0, len(_FRAME), 0, text_bytes, 0, 0))

    def put(code: str, align: int) -> None:
        nonlocal offset
        pad = -offset % align
        fmt.append(f"{pad}x{code}" if pad else code)
        offset += pad + struct.calcsize(f"<{code}")

    for code, align in _FIELDS:
        if code == "s":
            put("I", 4)
            put(f"{next(strings) + 1}s", 1)
        elif code == "q":
            put("I", 4)
            if point_bytes:
                put(f"{point_bytes}s", 8)
        else:
            put(code, align)
    return struct.Struct("".join(fmt))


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

    Each marker is one :mod:`struct` pack of a layout cached by where it starts, its text's and
    its points' lengths: 0.17 ms for the scene's 19 markers and 700 points, where the type
    store's serializer took 0.8 ms (the same bytes, tested against it).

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
        out = [_ENCAPSULATION, _U32.pack(len(drawn) + 1)]
        size = 4
        for k, part in enumerate((None, *drawn)):
            data = self._marker(size % 8, sec, nsec, k, poses, part)
            out.append(data)
            size += len(data)
        return b"".join(out)

    def _marker(self, phase: int, sec: int, nsec: int, k: int, poses: dict[str, Pose],
                part: Primitive | None) -> bytes:
        if part is None:  # DELETEALL
            kind, action, pose, scale, color, text, points = (
                0, _DELETEALL, Pose(), (0.0, 0.0, 0.0), (0.0,) * 4, b"", b"")
        else:
            kind, action, color, text = _TYPES[part.shape], _ADD, part.color, part.text.encode()
            pose = poses[part.frame].after(part.pose)
            points = self._points.get(id(part)) or _points(part)
            scale = {"triangles": (1.0, 1.0, 1.0), "lines": (part.size[0], 0.0, 0.0),
                     "text": (0.0, 0.0, part.size[0])}.get(part.shape, part.size)
        z = b""
        return _layout(phase, len(text), len(points)).pack(
            sec, nsec, len(_FRAME) + 1, _FRAME, len(_NAMESPACE) + 1, _NAMESPACE, k, kind, action,
            *pose.position, *pose.orientation, *scale, *color, 0, 0, 0,
            len(points) // 24, *((points,) if points else ()), 0, 1, z,
            sec, nsec, len(_FRAME) + 1, _FRAME, 1, z, 0, 0, len(text) + 1, text, 1, z, 1, z, 0, 0)


_FRAME, _NAMESPACE = FIXED_FRAME.encode(), MARKER_NAMESPACE.encode()
_ENCAPSULATION, _U32 = b"\x00\x01\x00\x00", struct.Struct("<I")


def _points(part: Primitive) -> bytes:
    """A part's points as the CDR of their array's elements (geometry_msgs/Point)."""
    return struct.pack(f"<{3 * len(part.points)}d", *(c for v in part.points for c in v))
