"""A picture of a bag's 3D scene (``/blade_rig/scene``) without Foxglove or RViz.

The rig's MarkerArray at a moment, drawn with matplotlib's 3D axes: triangle lists as faces, line
lists as segments, arrows, cylinders as their axes and texts, each marker placed by its pose in the
fixed frame, in its colour; the axes equal in every direction, as a 3D panel shows them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from blade_rig_sim.analysis.signals import FloatArray
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.bags.writer import TYPESTORE
from blade_rig_sim.errors import BagError
from blade_rig_sim.files import atomic_output
from blade_rig_sim.protocol import SCENE

__all__ = ["plot_scene", "scene_at"]


_TRIANGLES, _LINES, _ARROW, _CYLINDER, _TEXT = 11, 5, 0, 3, 9


def scene_at(bag: Path, t_s: float) -> Sequence[Any]:
    """The markers of the bag's first scene at or after sim time ``t_s``.

    Parameters
    ----------
    bag : Path
        A bag the rig recorded with its scene.
    t_s : float
        The sim time wanted [s] (the markers' stamp).
    """
    for message in Bag(bag).messages([SCENE.name]):
        markers: Any = getattr(TYPESTORE.deserialize_cdr(message.data, message.msgtype),
                               "markers", ())
        stamp = markers[0].header.stamp
        if stamp.sec + stamp.nanosec * 1e-9 >= t_s - 1e-9:
            return list(markers)
    raise BagError(f"{bag}: no {SCENE.name} at or after t = {t_s:g} s")


def _placed(marker: Any, points: FloatArray) -> FloatArray:
    """``points`` (rows of x, y, z in the marker's frame) in the fixed frame."""
    q, p = marker.pose.orientation, marker.pose.position
    u, w = np.array([q.x, q.y, q.z]), q.w
    t = 2 * np.cross(u, points)
    turned = points + w * t + np.cross(u, t)
    result: FloatArray = turned + np.array([p.x, p.y, p.z])
    return result


def plot_scene(markers: Sequence[Any], path: Path, title: str = "") -> Path:
    """Draw ``markers`` (a ``visualization_msgs/MarkerArray``'s) into a PNG at ``path``.

    Parameters
    ----------
    markers : sequence
        The markers, decoded.
    path : Path
        The PNG to write.
    title : str, optional
        The figure's title.
    """
    fig = plt.figure(figsize=(8.0, 6.0))
    ax = fig.add_subplot(projection="3d")
    corners: list[FloatArray] = [np.zeros((1, 3))]
    for m in markers:
        color = (m.color.r, m.color.g, m.color.b, m.color.a)
        pts = np.array([[v.x, v.y, v.z] for v in m.points]).reshape(-1, 3)
        if m.type == _TRIANGLES and len(pts):
            faces = _placed(m, pts).reshape(-1, 3, 3)
            ax.add_collection3d(Poly3DCollection(faces, facecolor=color, edgecolor="none"))
            corners.append(faces.reshape(-1, 3))
        elif m.type == _LINES and len(pts):
            ax.add_collection3d(Line3DCollection(_placed(m, pts).reshape(-1, 2, 3), colors=[color],
                                                 linewidths=2))
        elif m.type in (_ARROW, _CYLINDER):
            along = np.array([[1.0, 0, 0]]) if m.type == _ARROW else np.array([[0, 0, 1.0]])
            length = m.scale.x if m.type == _ARROW else m.scale.z
            start = (_placed(m, np.zeros((1, 3))) if m.type == _ARROW
                     else _placed(m, -along * length / 2))[0]
            end = _placed(m, along * (length if m.type == _ARROW else length / 2))[0]
            ax.plot(*zip(start, end, strict=True), color=color, linewidth=3 if m.type else 1.5)
            corners.append(np.array([start, end]))
        elif m.type == _TEXT:
            p = m.pose.position
            ax.text(p.x, p.y, p.z, m.text, fontsize=7, color="0.15")
    box = np.vstack(corners)
    lo, hi = box.min(axis=0), box.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1e-3)
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x downstream [m]")
    ax.set_ylabel("y along the span [m]")
    ax.set_zlabel("z up [m]")
    ax.view_init(elev=22, azim=-128)
    if title:
        ax.set_title(title, fontsize=9)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path
