"""The scene in Foxglove's own schemas, as JSON: SceneUpdate and FrameTransforms.

Each part is an entity in its own frame, ``frame_locked``, kept until replaced (lifetime 0), so
that the parts that move only with their frames (:func:`~.geometry.parts`) are sent once, to a
new subscriber and after a change of the geometry, and every picture afterwards carries the
frames' transforms and the few parts drawn anew (:func:`~.geometry.moving_parts`). Field by
field as the schemas in the npm package ``@foxglove/schemas`` have them (a test validates).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from blade_rig_sim.scene.geometry import Pose, Primitive, Transform, Vector

__all__ = ["FRAME_TRANSFORMS", "SCENE_UPDATE", "frame_transforms", "scene_update", "time"]


#: The schema names Foxglove knows the two channels by.
SCENE_UPDATE, FRAME_TRANSFORMS = "foxglove.SceneUpdate", "foxglove.FrameTransforms"
_LIFETIME = {"sec": 0, "nsec": 0}
_LINE_LIST = 2
_ARROW_HEAD = 0.25  # of an arrow's length
_KINDS = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def time(stamp_ns: int) -> dict[str, int]:
    """A Foxglove time (``sec``, ``nsec``).

    Parameters
    ----------
    stamp_ns : int
        The time [ns].
    """
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _vector(v: Vector) -> dict[str, float]:
    return {"x": v[0], "y": v[1], "z": v[2]}


def _pose(p: Pose) -> dict[str, Any]:
    x, y, z, w = p.orientation
    return {"position": _vector(p.position), "orientation": {"x": x, "y": y, "z": z, "w": w}}


def _color(c: tuple[float, float, float, float]) -> dict[str, float]:
    return {"r": c[0], "g": c[1], "b": c[2], "a": c[3]}


def _primitive(p: Primitive) -> tuple[str, dict[str, Any]]:
    """The list of an entity it goes in, and the primitive."""
    base = {"pose": _pose(p.pose), "color": _color(p.color)}
    if p.shape == "triangles":
        return "triangles", {**base, "points": [_vector(v) for v in p.points], "colors": [],
                             "indices": []}
    if p.shape == "lines":
        return "lines", {**base, "type": _LINE_LIST, "thickness": p.size[0],
                         "scale_invariant": False, "points": [_vector(v) for v in p.points],
                         "colors": [], "indices": []}
    if p.shape == "arrow":
        length, shaft, head = p.size
        return "arrows", {**base, "shaft_length": length * (1 - _ARROW_HEAD),
                          "shaft_diameter": shaft, "head_length": length * _ARROW_HEAD,
                          "head_diameter": head}
    if p.shape == "cylinder":
        return "cylinders", {**base, "size": _vector(p.size), "bottom_scale": 1.0,
                             "top_scale": 1.0}
    return "texts", {**base, "billboard": True, "font_size": p.size[0], "scale_invariant": False,
                     "text": p.text}


def scene_update(parts: Iterable[Primitive], stamp_ns: int) -> dict[str, Any]:
    """A ``foxglove.SceneUpdate`` with one entity per part's entity id.

    Parameters
    ----------
    parts : iterable of Primitive
        The parts.
    stamp_ns : int
        The picture's stamp [ns].
    """
    entities: dict[str, dict[str, Any]] = {}
    for part in parts:
        entity = entities.setdefault(part.entity, {
            "timestamp": time(stamp_ns), "frame_id": part.frame, "id": part.entity,
            "lifetime": _LIFETIME, "frame_locked": True, "metadata": [],
            **{kind: [] for kind in _KINDS}})
        kind, primitive = _primitive(part)
        entity[kind].append(primitive)
    return {"deletions": [], "entities": list(entities.values())}


def frame_transforms(frames: Iterable[Transform], stamp_ns: int) -> dict[str, Any]:
    """A ``foxglove.FrameTransforms`` of the frames' poses.

    Parameters
    ----------
    frames : iterable of Transform
        The frames' poses in their parents.
    stamp_ns : int
        Their stamp [ns].
    """
    return {"transforms": [
        {"timestamp": time(stamp_ns), "parent_frame_id": t.parent, "child_frame_id": t.child,
         "translation": _vector(t.pose.position), "rotation": _pose(t.pose)["orientation"]}
        for t in frames]}
