"""The rig drawn in 3D: its frames, and its parts as primitives, from the parameter table.

Axes are ROS's (REP 103), in the fixed frame ``tunnel``: x downstream along the free stream, y
along the span from the flap hinge to the tip, z up. The frames chain as the specification's
kinematics do (MODEL.md §1.1, §1.2, §1.4):

* ``flap_hinge``: the hinge at r = 0, turned by the flap angle β about x (β > 0 lifts the tip,
  +y towards +z);
* ``pitch_servo``: turned by the servo's θ_con about the pitch axis y (nose up: the leading
  edge, at −x, towards +z);
* ``blade``: turned by the elastic pitch φ about the same axis, so that the chord stands at
  θ = θ_con + φ (eq. 10).

The blade is a NACA 0012 outline extruded over each of the N strips, its pitch axis
``0.25 − y_ac/c`` chords behind the leading edge (0.30 c with Table 1's numbers). A tuft behind
each strip shows the flow the strip meets (at its α, orange past the linear range of the lift
curve), an arrow upstream the free stream U + w (gusts included) with its value, a line at the
tip the servo's chord θ_con, and, in cases A and C, the freeplay gap ±φ_a about φ_c as a wedge
at the tip with a needle at φ, both drawn with their angles magnified (the gap is a degree).

Pure geometry: :class:`Primitive` values in their frames, which :mod:`.foxglove` and
:mod:`.markers` encode.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from blade_rig_sim.model.airfoil import LIFT_POLY_START_DEG
from blade_rig_sim.model.params import Model

__all__ = ["FIXED_FRAME", "FLOW_SCALE_M_PER_MPS", "FRAMES", "GAP_DRAWN_DEG", "OUTLINE_POINTS",
           "Color", "Geometry", "Pose", "Primitive", "Quaternion", "Shape", "Transform", "Vector",
           "View", "about_x", "about_y", "compose", "moving_parts", "naca0012_outline", "parts",
           "rotate", "transforms"]


Vector = tuple[float, float, float]
#: (x, y, z, w), a unit quaternion.
Quaternion = tuple[float, float, float, float]
#: (r, g, b, a), each in [0, 1].
Color = tuple[float, float, float, float]
#: The frames, each the child of the one before it.
FRAMES = ("tunnel", "flap_hinge", "pitch_servo", "blade")
FIXED_FRAME = FRAMES[0]
#: Points on each surface of the outline (the leading and trailing edges shared).
OUTLINE_POINTS = 12
#: Length of the flow arrow per m/s of airspeed [m].
FLOW_SCALE_M_PER_MPS = 0.01
#: The freeplay wedge's half-angle as drawn [deg]: the gap's angles are magnified to it.
GAP_DRAWN_DEG = 20.0
_IDENTITY: Quaternion = (0.0, 0.0, 0.0, 1.0)
_BLADE: Color = (0.55, 0.62, 0.72, 1.0)
_BLADE_ALT: Color = (0.45, 0.52, 0.62, 1.0)
_ATTACHED: Color = (0.20, 0.60, 0.90, 1.0)
_STALLED: Color = (1.00, 0.45, 0.05, 1.0)
_AXIS: Color = (0.15, 0.15, 0.15, 1.0)
_FLOW: Color = (0.30, 0.75, 0.35, 1.0)
_GAP: Color = (1.00, 0.80, 0.20, 0.45)
_NEEDLE: Color = (0.80, 0.10, 0.10, 1.0)
_COMMAND: Color = (0.40, 0.20, 0.70, 1.0)
_TEXT: Color = (0.95, 0.95, 0.95, 1.0)


def about_x(angle: float) -> Quaternion:
    """The rotation by ``angle`` [rad] about x.

    Parameters
    ----------
    angle : float
        The angle [rad], right-handed.
    """
    return (math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2))


def about_y(angle: float) -> Quaternion:
    """The rotation by ``angle`` [rad] about y.

    Parameters
    ----------
    angle : float
        The angle [rad], right-handed.
    """
    return (0.0, math.sin(angle / 2), 0.0, math.cos(angle / 2))


def compose(a: Quaternion, b: Quaternion) -> Quaternion:
    """The rotation ``a`` after ``b`` (the Hamilton product a b).

    Parameters
    ----------
    a : Quaternion
        The outer rotation.
    b : Quaternion
        The inner rotation.
    """
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotate(q: Quaternion, v: Vector) -> Vector:
    """The vector ``v`` turned by ``q``.

    Parameters
    ----------
    q : Quaternion
        The rotation.
    v : Vector
        The vector.
    """
    x, y, z, w = q
    tx, ty, tz = 2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])
    return (v[0] + w * tx + y * tz - z * ty, v[1] + w * ty + z * tx - x * tz,
            v[2] + w * tz + x * ty - y * tx)


@dataclass(frozen=True, slots=True)
class Pose:
    """A position and an orientation in a frame."""

    position: Vector = (0.0, 0.0, 0.0)
    orientation: Quaternion = _IDENTITY

    def after(self, inner: Pose) -> Pose:
        """``inner`` (a pose in the frame this pose places) in this pose's frame.

        Parameters
        ----------
        inner : Pose
            A pose in the frame this one places.
        """
        p = rotate(self.orientation, inner.position)
        return Pose((self.position[0] + p[0], self.position[1] + p[1], self.position[2] + p[2]),
                    compose(self.orientation, inner.orientation))


@dataclass(frozen=True, slots=True)
class Transform:
    """The pose of frame ``child`` in frame ``parent``."""

    parent: str
    child: str
    pose: Pose


Shape = Literal["triangles", "lines", "arrow", "cylinder", "text"]


@dataclass(frozen=True, slots=True)
class Primitive:
    """One drawn part, in its frame.

    ``points`` are a triangle list or line segments (in pairs) for those shapes; an arrow points
    along its pose's x, ``size`` = (length, shaft diameter, head diameter); a cylinder's axis is
    its pose's z, ``size`` = (diameter, diameter, length); a text's ``size`` is its height.
    """

    entity: str
    frame: str
    shape: Shape
    pose: Pose
    color: Color
    size: Vector = (0.0, 0.0, 0.0)
    points: tuple[Vector, ...] = ()
    text: str = ""


def naca0012_outline(n: int = OUTLINE_POINTS) -> tuple[tuple[float, float], ...]:
    """The NACA 0012 section as a closed loop of (x, z) in chords, x from the leading edge.

    The trailing edge first, along the upper surface to the leading edge and back along the
    lower one, cosine-spaced; the four-digit thickness law with the closed-trailing-edge
    coefficient (−0.1036), 12 % thick.

    Parameters
    ----------
    n : int, optional
        Points on each surface.
    """
    def half(x: float) -> float:
        return 0.6 * (0.2969 * math.sqrt(x) - 0.1260 * x - 0.3516 * x ** 2 + 0.2843 * x ** 3
                      - 0.1036 * x ** 4)

    xs = [(1 - math.cos(math.pi * k / n)) / 2 for k in range(n, -1, -1)]  # TE → LE
    upper = [(x, half(x)) for x in xs]
    lower = [(x, -half(x)) for x in reversed(xs[1:-1])]  # LE → TE, the edges not repeated
    return (*upper, *lower)


@dataclass(frozen=True)
class Geometry:
    """The rig's dimensions from its parameter table [m, rad]."""

    radius_m: float
    chord_m: float
    #: The pitch axis behind the leading edge [chords]: the quarter chord less ȳ_ac.
    axis_chords: float
    n_strips: int
    has_freeplay: bool
    phi_a_rad: float
    phi_c_rad: float

    @classmethod
    def of(cls, model: Model) -> Geometry:
        """The geometry of ``model``.

        Parameters
        ----------
        model : Model
            The equations' parameters.
        """
        s = model.structure
        return cls(radius_m=s.radius_m, chord_m=s.chord_m, axis_chords=0.25 - s.y_ac_bar,
                   n_strips=model.n_strips, has_freeplay=model.has_freeplay,
                   phi_a_rad=model.freeplay.phi_a_rad, phi_c_rad=model.freeplay.phi_c_rad)

    @property
    def gap_gain(self) -> float:
        """How many times the freeplay wedge and needle magnify their angles."""
        a = math.degrees(self.phi_a_rad)
        return max(1.0, GAP_DRAWN_DEG / a) if a > 0 else 1.0

    def section_point(self, x_chords: float, z_chords: float, r: float) -> Vector:
        """A point of the blade in the ``blade`` frame.

        Parameters
        ----------
        x_chords : float
            Behind the leading edge [chords].
        z_chords : float
            Above the chord line [chords].
        r : float
            Along the span [m].
        """
        c = self.chord_m
        return ((x_chords - self.axis_chords) * c, r, z_chords * c)

    def strip_edges(self) -> list[float]:
        """The strips' edges along the span [m] (N equal strips, MODEL.md §1.1)."""
        return [self.radius_m * i / self.n_strips for i in range(self.n_strips + 1)]

    def strip_centres(self) -> list[float]:
        """The strips' centres r_i [m]."""
        return [self.radius_m * (i + 0.5) / self.n_strips for i in range(self.n_strips)]

    def drawing(self) -> dict[str, Any]:
        """The dimensions a 2D drawing needs, as JSON-able data (the dashboard's side view).

        The outline (:func:`naca0012_outline`), the pitch axis [chords], the chord and radius
        [m], the freeplay (whether, φ_a and φ_c [rad]) and how much its gauge magnifies.
        """
        return {"outline": [list(p) for p in naca0012_outline()], "axis_chords": self.axis_chords,
                "chord_m": self.chord_m, "radius_m": self.radius_m,
                "has_freeplay": self.has_freeplay, "phi_a_rad": self.phi_a_rad,
                "phi_c_rad": self.phi_c_rad, "gap_gain": self.gap_gain}

    @property
    def tip_face_m(self) -> float:
        """Where the servo's chord line, the wedge and the needle stand along the span [m]."""
        return self.radius_m + 0.1 * self.chord_m


@dataclass(frozen=True, slots=True)
class View:
    """What one picture of the rig shows: its stamp and the state drawn.

    The true state (not a sensor's), the servo's θ_con, each strip's α and the flow (U and w
    as the blade meets them) [rad, m/s].
    """

    stamp_ns: int
    beta: float
    phi: float
    theta_con: float
    alpha: Sequence[float]
    airspeed_mps: float
    gust_w_mps: float


def transforms(view: View) -> tuple[Transform, ...]:
    """The frames' poses at ``view``: flap β, servo θ_con, elastic pitch φ.

    Parameters
    ----------
    view : View
        The state drawn.
    """
    origin = (0.0, 0.0, 0.0)
    return (Transform(FRAMES[0], FRAMES[1], Pose(origin, about_x(view.beta))),
            Transform(FRAMES[1], FRAMES[2], Pose(origin, about_y(view.theta_con))),
            Transform(FRAMES[2], FRAMES[3], Pose(origin, about_y(view.phi))))


def _strip_triangles(g: Geometry, outline: Sequence[tuple[float, float]], r0: float,
                     r1: float, caps: tuple[bool, bool]) -> tuple[Vector, ...]:
    """The strip's skin from r0 to r1 as a triangle list, with the root or tip closed."""
    p = g.section_point
    tris: list[Vector] = []
    n = len(outline)
    for k in range(n):
        (xa, za), (xb, zb) = outline[k], outline[(k + 1) % n]
        a0, b0, a1, b1 = p(xa, za, r0), p(xb, zb, r0), p(xa, za, r1), p(xb, zb, r1)
        tris += [a0, a1, b0, b0, a1, b1]
    for r, closed in zip((r0, r1), caps, strict=True):
        if closed:  # the outline is convex: a fan from the trailing edge
            for k in range(1, n - 1):
                tris += [p(*outline[0], r), p(*outline[k], r), p(*outline[k + 1], r)]
    return tuple(tris)


def _along(axis: Literal["x", "y"]) -> Quaternion:
    """The orientation that turns a cylinder's z onto ``axis``."""
    return about_y(math.pi / 2) if axis == "x" else about_x(-math.pi / 2)


def _wedge(g: Geometry) -> tuple[Vector, ...]:
    """The freeplay gap ±φ_a about φ_c as a fan ahead of the pitch axis, angles magnified."""
    radius, y, steps = 0.6 * g.axis_chords * g.chord_m, g.tip_face_m, 8
    lo = g.gap_gain * (g.phi_c_rad - g.phi_a_rad)
    hi = g.gap_gain * (g.phi_c_rad + g.phi_a_rad)
    rim = [lo + (hi - lo) * k / steps for k in range(steps + 1)]
    edge = [rotate(about_y(a), (-radius, y, 0.0)) for a in rim]
    return tuple(v for k in range(steps) for v in ((0.0, y, 0.0), edge[k], edge[k + 1]))


def parts(g: Geometry) -> tuple[Primitive, ...]:
    """The parts that move only with their frames.

    The blade, the axes, the servo's chord and the freeplay wedge.

    Parameters
    ----------
    g : Geometry
        The rig's dimensions.
    """
    outline = naca0012_outline()
    edges = g.strip_edges()
    blade = tuple(Primitive(
        f"strip_{i + 1}", "blade", "triangles", Pose(), _BLADE if i % 2 == 0 else _BLADE_ALT,
        points=_strip_triangles(g, outline, edges[i], edges[i + 1], (i == 0, i == g.n_strips - 1)))
        for i in range(g.n_strips))
    c, y = g.chord_m, g.tip_face_m
    axes = (
        Primitive("flap_hinge", "tunnel", "cylinder", Pose((0.0, 0.0, 0.0), _along("x")), _AXIS,
                  (0.06 * c, 0.06 * c, 1.5 * c)),
        Primitive("pitch_axis", "flap_hinge", "cylinder",
                  Pose((0.0, y / 2, 0.0), _along("y")), _AXIS, (0.02 * c, 0.02 * c, y)),
        Primitive("servo_chord", "pitch_servo", "lines", Pose(), _COMMAND, (0.004, 0.0, 0.0),
                  points=(g.section_point(0.0, 0.0, y), g.section_point(1.0, 0.0, y))),
    )
    wedge = (Primitive("freeplay_gap", "pitch_servo", "triangles", Pose(), _GAP,
                       points=_wedge(g)),) if g.has_freeplay else ()
    return blade + axes + wedge


def moving_parts(g: Geometry, view: View) -> tuple[Primitive, ...]:
    """The parts drawn anew at every picture: tufts, flow, the gap's needle and the labels.

    Parameters
    ----------
    g : Geometry
        The rig's dimensions.
    view : View
        The state drawn.
    """
    c = g.chord_m
    tufts = tuple(Primitive(
        f"tuft_{i + 1}", "blade", "arrow",
        Pose(g.section_point(1.1, 0.0, r), about_y(-a)),
        _STALLED if abs(math.degrees(a)) > LIFT_POLY_START_DEG else _ATTACHED,
        (0.4 * c, 0.03 * c, 0.08 * c)) for i, (r, a) in enumerate(
            zip(g.strip_centres(), view.alpha, strict=True)))
    u, w = view.airspeed_mps, view.gust_w_mps
    speed = math.hypot(u, w)
    tail = (-3.0 * c, g.radius_m / 2, 0.0)
    flow = (Primitive("flow", "tunnel", "arrow", Pose(tail, about_y(-math.atan2(w, u))), _FLOW,
                      (max(speed, 1e-3) * FLOW_SCALE_M_PER_MPS, 0.05 * c, 0.12 * c)),
            Primitive("flow_label", "tunnel", "text",
                      Pose((tail[0], tail[1], tail[2] + 0.4 * c)), _TEXT, (0.15 * c, 0.0, 0.0),
                      text=f"U {u:.1f} m/s, w {w:+.1f} m/s"))
    y = g.tip_face_m
    labels = (Primitive("tip_label", "blade", "text",
                        Pose(g.section_point(0.5, 1.5, g.radius_m)), _TEXT,
                        (0.15 * c, 0.0, 0.0), text=f"tip α {math.degrees(view.alpha[-1]):.1f}°"),
              Primitive("servo_label", "pitch_servo", "text",
                        Pose(g.section_point(1.4, -0.9, y)), _TEXT, (0.15 * c, 0.0, 0.0),
                        text=f"θ_con {math.degrees(view.theta_con):.1f}°"))
    if not g.has_freeplay:
        return tufts + flow + labels
    radius = 0.75 * g.axis_chords * c
    angle = max(-1.5, min(1.5, g.gap_gain * view.phi))
    needle = Primitive("gap_needle", "pitch_servo", "lines", Pose(), _NEEDLE, (0.003, 0.0, 0.0),
                       points=((0.0, y, 0.0), rotate(about_y(angle), (-radius, y, 0.0))))
    gap = Primitive("gap_label", "pitch_servo", "text", Pose((-radius, y, 0.6 * c)), _TEXT,
                    (0.12 * c, 0.0, 0.0),
                    text=f"φ {math.degrees(view.phi):+.2f}° in ±{math.degrees(g.phi_a_rad):.2f}°"
                         f" (drawn ×{g.gap_gain:.0f})")
    return tufts + flow + labels + (needle, gap)
