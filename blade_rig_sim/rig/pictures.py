"""What the rig draws of its samples: the external-clock Poincaré section and the 3D scene.

At every publish :class:`Pictures` gives the sample its :class:`~blade_rig_sim.scene.geometry.View`
(the true state, the servo's θ_con, each strip's α and the flow the blade meets), the section
point that fell since the last sample if one did (:class:`SectionClock`), and, at
``rig.scene_rate_hz``, the scene's MarkerArray. The point and the scene go out as messages of the
sample (``/blade_rig/poincare``, ``/blade_rig/scene``), so that the ROS topics, the rig's own bag
and the live view all show the same ones.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from blade_rig_sim.bags import cdr
from blade_rig_sim.model.params import Model
from blade_rig_sim.protocol import POINCARE, POINCARE_JOINTS, SCENE
from blade_rig_sim.rig.samples import RigSample
from blade_rig_sim.scene.geometry import Geometry, View
from blade_rig_sim.scene.markers import MarkerScene
from blade_rig_sim.stepping.interpolation import hermite

__all__ = ["Pictures", "SectionClock", "scene_every"]


def scene_every(scene_rate_hz: float, publish_rate_hz: float) -> int:
    """Publishes between two scenes (0: no scene).

    Parameters
    ----------
    scene_rate_hz : float
        ``rig.scene_rate_hz`` [Hz of sim time].
    publish_rate_hz : float
        The rate samples are published at [Hz of sim time].
    """
    if scene_rate_hz <= 0.0:
        return 0
    return max(1, round(publish_rate_hz / scene_rate_hz))


class SectionClock:
    """The external-clock section points (sin Ωt = 0, cos Ωt > 0) of consecutive samples.

    Each is located between the two samples around it: φ on the cubic Hermite interpolant of
    (φ, φ'), φ' linearly (φ'' is not sampled). A change of Ω or a gap in time starts afresh.
    """

    def __init__(self) -> None:
        self._previous: tuple[float, float, float] | None = None  # t, φ, φ'
        self._next_k = -1.0

    def restart(self) -> None:
        """Forget the last sample and the next point's time (sim time starts again)."""
        self._previous, self._next_k = None, -1.0

    def point(self, t: float, phi: float, phi_dot: float,
              omega: float) -> tuple[float, float, float] | None:
        """The section point since the last sample, as (t, φ, φ'), or None.

        Parameters
        ----------
        t : float
            The sample's sim time [s].
        phi : float
            φ [rad].
        phi_dot : float
            φ' [rad/s].
        omega : float
            The swashplate law's Ω now [rad/s] (≤ 0: no clock).
        """
        prev, self._previous = self._previous, (t, phi, phi_dot)
        if prev is not None and t <= prev[0]:  # time went back: a new run
            self._next_k = -1.0
        if prev is None or omega <= 0.0 or t <= prev[0]:
            return None
        period = 2.0 * math.pi / omega
        if self._next_k < 0.0 or self._next_k * period <= prev[0]:
            self._next_k = math.floor(prev[0] / period) + 1.0
        tk = self._next_k * period
        if tk > t:
            return None
        self._next_k += 1.0
        h = t - prev[0]
        s = (tk - prev[0]) / h
        return (tk, float(hermite(prev[1], prev[2], phi, phi_dot, s, h)),
                prev[2] + s * (phi_dot - prev[2]))


class Pictures:
    """The section point and the scene of each published sample.

    Parameters
    ----------
    model : Model
        The equations' parameters: the geometry drawn.
    every : int
        Publishes between two scenes (:func:`scene_every`; 0: no scene).
    omega : callable
        The swashplate law's Ω now [rad/s].
    phi_a_rad : callable
        The freeplay half-width now [rad] (a growing freeplay's, as it grows).
    """

    def __init__(self, model: Model, every: int, *, omega: Callable[[], float],
                 phi_a_rad: Callable[[], float]) -> None:
        self.every = every
        self._omega, self._phi_a = omega, phi_a_rad
        self.section = SectionClock()
        #: The geometry drawn now (a growing freeplay's wedge as wide as it is).
        self.geometry = Geometry.of(model)
        self._markers = MarkerScene(self.geometry)
        self._count = 0

    def draw(self, sample: RigSample, airspeed_mps: float, gust_w_mps: float) -> RigSample:
        """``sample`` with its view, its section point and its scene, if due.

        Parameters
        ----------
        sample : RigSample
            The published sample.
        airspeed_mps : float
            U as the blade meets it [m/s].
        gust_w_mps : float
            The vertical gust w [m/s].
        """
        phi_a = self._phi_a()
        if phi_a != self.geometry.phi_a_rad:  # a growing freeplay: its wedge grows
            self.geometry = replace(self.geometry, phi_a_rad=phi_a)
        j = sample.joints
        view = View(sample.stamp_ns, j.position[0], j.position[1], sample.pitch.position[0],
                    sample.aero.position[:-1], airspeed_mps, gust_w_mps)
        point = self.section.point(sample.stamp_ns * 1e-9, j.position[1], j.velocity[1],
                                   self._omega())
        extra: tuple[tuple[str, bytes], ...] = ()
        if point is not None:
            stamp = round(point[0] * 1e9)
            sec, nsec = divmod(stamp, 1_000_000_000)
            extra += ((POINCARE.name, cdr.joint_state(sec, nsec, POINCARE_JOINTS, [point[1]],
                                                      [point[2]], [])),)
        if self.every:
            if self._count % self.every == 0:
                if self._markers.geometry is not self.geometry:  # its fixed parts, once a scene
                    self._markers = MarkerScene(self.geometry)
                extra += ((SCENE.name, self._markers.encode(view)),)
            self._count += 1
        return replace(sample, messages=sample.messages + extra, view=view, section=point)
