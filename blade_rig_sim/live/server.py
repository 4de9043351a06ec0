"""The running rig on the Foxglove WebSocket protocol.

Served by :mod:`.wsserver`, for the Foxglove app and the package's browser dashboard alike.

Channels (JSON, with JSON schemas, so that Foxglove and a browser decode them without CDR):
``/joint_states``, ``/aero/coefficients``, ``/pitch/applied`` and ``/blade_rig/poincare`` (the
external-clock section points as they happen, JointState layout), ``/diagnostics``,
``/blade_rig/config``, the 3D scene in Foxglove's own schemas (``/blade_rig/scene``, a
``foxglove.SceneUpdate``, and ``/blade_rig/transforms``, a ``foxglove.FrameTransforms``), and two
of the live view's own: ``/blade_rig/samples`` (every step, in batches) and ``/blade_rig/motion``
(the §7.3 class of the recent section points, once a second).

The view is fed from the step loop, decimated to at most ``rate_hz`` messages a wall second,
and costs nothing beyond one comparison per sample while no client is subscribed. Clients steer
the rig through the rig's own runtime parameters (``setParameters``) and services (``reset``,
``pause``, ``step``, ``record``): each request is queued and carried out by the rig's own loop
(:meth:`LiveView.serve`), with the session's validation; a refused value comes back unchanged
with a warning status naming the reason. Only the dashboard's own origin, those of
``rig.live_allowed_origins`` and native clients (no ``Origin``) may connect
(:class:`~blade_rig_sim.live.wsserver.Access`).
"""

from __future__ import annotations

import math
import queue
import time
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from blade_rig_sim import protocol
from blade_rig_sim.analysis.classify import classify_motion
from blade_rig_sim.errors import ConfigError
from blade_rig_sim.live.http import DashboardServer
from blade_rig_sim.live.wsserver import WARNING, Access, FoxgloveServer, ServiceSpec
from blade_rig_sim.protocol import JOINTS, LIVE_CHANNELS, PITCH_JOINTS, POINCARE_JOINTS
from blade_rig_sim.rig.diagnostics import Diagnostics
from blade_rig_sim.rig.outputs import Outcome
from blade_rig_sim.rig.parameters import ALL_PARAMETERS
from blade_rig_sim.rig.samples import JointValues, RigSample
from blade_rig_sim.rig.session import RigSession
from blade_rig_sim.scene import foxglove
from blade_rig_sim.scene.geometry import Geometry, moving_parts, parts, transforms

__all__ = ["CHANNELS", "CONFIG_SCHEMA", "DIAGNOSTICS_SCHEMA", "JOINT_STATE_SCHEMA",
           "LOOPBACK_NAMES", "MOTION_PERIOD_S", "MOTION_SCHEMA", "NAMED_ORIGINS", "PHI_HISTORY",
           "SAMPLES", "SAMPLES_SCHEMA", "SCENE_PERIOD_S", "SCENE_SCHEMA", "SECTION_HISTORY",
           "TRANSFORMS_SCHEMA", "LiveView",
           "allowed_origins", "host_names"]


#: Names by which a browser on this machine reaches a loopback server.
LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")
#: Named choices for ``rig.live_allowed_origins`` (the Foxglove web app).
NAMED_ORIGINS = {"foxglove": "https://app.foxglove.dev"}


def allowed_origins(setting: str) -> frozenset[str]:
    """The origins of ``rig.live_allowed_origins``.

    Comma-separated ``scheme://host[:port]`` (http or https, nothing after the authority), or a name
    of :data:`NAMED_ORIGINS`.

    Parameters
    ----------
    setting : str
        The comma-separated origins.
    """
    out = set()
    for item in (part.strip() for part in setting.split(",")):
        if not item:
            continue
        origin = NAMED_ORIGINS.get(item, item)
        parts = urlsplit(origin)
        if parts.scheme not in ("http", "https") or not parts.netloc or parts.path \
                or parts.query or parts.fragment or "@" in parts.netloc:
            raise ConfigError("rig.live_allowed_origins",
                              f"{item!r} is not an origin (scheme://host[:port]) or one of "
                              f"{', '.join(NAMED_ORIGINS)}")
        out.add(origin.lower())
    return frozenset(out)


def host_names(host: str) -> frozenset[str]:
    """The ``Host`` names (without port) by which the live view is reached on ``host``.

    Parameters
    ----------
    host : str
        The address the live view binds.
    """
    return frozenset({*LOOPBACK_NAMES, f"[{host}]" if ":" in host else host})


#: Section points kept for the live class, and how often it is published [s of wall time].
SECTION_HISTORY = 400
MOTION_PERIOD_S = 1.0
#: How often the scene's fixed parts are sent again, for clients that came since [s of wall time].
SCENE_PERIOD_S = 1.0
#: Samples of φ kept for the live class's static test.
PHI_HISTORY = 2000

_NUMBERS = {"type": "array", "items": {"type": "number"}}
JOINT_STATE_SCHEMA = {
    "type": "object", "title": "sensor_msgs/JointState (JSON)",
    "properties": {
        "header": {"type": "object", "properties": {
            "stamp": {"type": "object", "properties": {
                "sec": {"type": "integer"}, "nanosec": {"type": "integer"}}},
            "frame_id": {"type": "string"}}},
        "name": {"type": "array", "items": {"type": "string"}},
        "position": _NUMBERS, "velocity": _NUMBERS, "effort": _NUMBERS,
    },
}
DIAGNOSTICS_SCHEMA = {
    "type": "object", "title": "blade_rig diagnostics",
    "properties": {"level": {"type": "string"}, "message": {"type": "string"},
                   "values": {"type": "object", "additionalProperties": {"type": "string"}}},
}
SAMPLES_SCHEMA = {
    "type": "object", "title": "every step of the rig, a batch",
    "properties": {**{k: _NUMBERS for k in ("t", "beta", "phi", "beta_dot", "phi_dot",
                                             "theta_con")},
                   "alpha": {"type": "array", "items": _NUMBERS},
                   "cl": {"type": "array", "items": _NUMBERS}},
}
MOTION_SCHEMA = {
    "type": "object", "title": "live motion class (§7.3, recent section points)",
    "properties": {"class": {"type": "string"}, "section_points": {"type": "integer"}},
}
CONFIG_SCHEMA = {"type": "object", "title": "the rig's parameters",
                 "additionalProperties": True}
#: Foxglove knows its own schemas by name; these say where they are defined.
SCENE_SCHEMA = {"type": "object", "title": foxglove.SCENE_UPDATE,
                "$comment": "https://docs.foxglove.dev/docs/sdk/schemas/scene-update"}
TRANSFORMS_SCHEMA = {"type": "object", "title": foxglove.FRAME_TRANSFORMS,
                     "$comment": "https://docs.foxglove.dev/docs/sdk/schemas/frame-transforms"}
_SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    protocol.JOINT_STATES.name: ("sensor_msgs/JointState", JOINT_STATE_SCHEMA),
    protocol.AERO.name: ("sensor_msgs/JointState", JOINT_STATE_SCHEMA),
    protocol.PITCH_APPLIED.name: ("sensor_msgs/JointState", JOINT_STATE_SCHEMA),
    protocol.DIAGNOSTICS.name: ("blade_rig/Diagnostics", DIAGNOSTICS_SCHEMA),
    protocol.CONFIG.name: ("blade_rig/Config", CONFIG_SCHEMA),
    protocol.LIVE_SAMPLES: ("blade_rig/Samples", SAMPLES_SCHEMA),
    protocol.LIVE_POINCARE: ("sensor_msgs/JointState", JOINT_STATE_SCHEMA),
    protocol.LIVE_SCENE: (foxglove.SCENE_UPDATE, SCENE_SCHEMA),
    protocol.LIVE_TRANSFORMS: (foxglove.FRAME_TRANSFORMS, TRANSFORMS_SCHEMA),
    protocol.LIVE_MOTION: ("blade_rig/Motion", MOTION_SCHEMA),
}
#: The channels of :data:`~blade_rig_sim.protocol.LIVE_CHANNELS`, with their JSON schemas.
CHANNELS = {topic: _SCHEMAS[topic] for topic in LIVE_CHANNELS}
_BOOL_REQUEST = {"type": "object", "properties": {"data": {"type": "boolean"}}}
_EMPTY_REQUEST = {"type": "object", "properties": {}}
_RESPONSE = {"type": "object", "properties": {"success": {"type": "boolean"},
                                              "message": {"type": "string"}}}


SAMPLES = protocol.LIVE_SAMPLES


def _empty_batch() -> dict[str, list[Any]]:
    return {k: [] for k in ("t", "beta", "phi", "beta_dot", "phi_dot", "theta_con", "alpha",
                            "cl")}


def _add(batch: dict[str, list[Any]], sample: RigSample) -> None:
    """One sample into a batch of :data:`SAMPLES` (strips without the section's mean)."""
    j, a = sample.joints, sample.aero
    batch["t"].append(sample.stamp_ns * 1e-9)
    batch["beta"].append(j.position[0])
    batch["phi"].append(j.position[1])
    batch["beta_dot"].append(j.velocity[0])
    batch["phi_dot"].append(j.velocity[1])
    batch["theta_con"].append(sample.pitch.position[0])
    batch["alpha"].append(a.position[:-1])
    batch["cl"].append(a.velocity[:-1])


def _joint_message(stamp_ns: int, names: tuple[str, ...], v: JointValues) -> dict[str, Any]:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""},
            "name": list(names), "position": v.position, "velocity": v.velocity,
            "effort": v.effort}


class LiveView:
    """The Foxglove server and the dashboard's file server of one rig session.

    Parameters
    ----------
    session : RigSession
        The rig session it shows.
    apply : callable
        The rig's one path for parameter changes (the node's); returns the outcome.
    host : str
        The address both servers bind.
    port : int
        The Foxglove WebSocket server's port (0: any free one).
    http_port : int
        The dashboard's port (0: any free one).
    rate_hz : float
        The most samples a second sent to clients.
    allowed : str, optional
        Further origins allowed to connect, comma-separated (``rig.live_allowed_origins``).
    wall : callable, optional
        The wall clock [s] the sending rate is kept by.
    """

    def __init__(self, session: RigSession, apply: Callable[[dict[str, Any]], Outcome], *,
                 host: str, port: int, http_port: int, rate_hz: float, allowed: str = "",
                 wall: Callable[[], float] = time.monotonic) -> None:
        self.session = session
        #: The rig's one path for parameter changes (the node's: rclpy's store, the session)
        self.apply = apply
        self.host = host
        self.wall = wall
        self.min_interval_s = 1.0 / rate_hz
        self._requests: queue.SimpleQueue[tuple[Callable[[], object], Future[Any]]] = (
            queue.SimpleQueue())
        self._last_sent = -math.inf
        self._last_parts = -math.inf
        self._geometry: Geometry | None = None
        self._section: deque[tuple[float, float]] = deque(maxlen=SECTION_HISTORY)
        self._phi: deque[float] = deque(maxlen=PHI_HISTORY)
        self._last_motion = -math.inf
        self._batch: dict[str, list[Any]] = _empty_batch()
        extra = allowed_origins(allowed)  # a bad setting is refused before anything binds
        names = host_names(host)
        try:
            self.http = DashboardServer(host, http_port, port, names,
                                        session.pictures.geometry.drawing())
        except OSError as exc:
            raise ConfigError("rig.live_http_port",
                              f"cannot serve on {host}:{http_port}: {exc.strerror}") from None
        try:
            self.server = FoxgloveServer(
                name="blade_rig_sim", host=host, port=port,
                access=Access(hosts=names, origins=extra | frozenset(
                    f"http://{h}:{self.http.port}" for h in names)),  # the dashboard's own
                handlers=self,
                channels=CHANNELS, services=self._services())
        except OSError as exc:
            self.http.stop()
            raise ConfigError("rig.live_port", f"cannot serve on {host}:{port}: "
                              f"{exc.strerror or exc}") from None
        self.port = self.server.port
        self.http.ws_port = self.port
        self.channels = {topic: self.server.channel(topic) for topic in CHANNELS}

    @property
    def urls(self) -> tuple[str, str]:
        """(the dashboard's address, the Foxglove WebSocket's)."""
        return f"http://{self.host}:{self.http.port}/", f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        """Stop the dashboard's HTTP server and the WebSocket server."""
        self.http.stop()
        self.server.stop()

    # --- feeding the view (the rig's loop) -------------------------------------------------------
    def config_changed(self) -> None:
        """A parameter changed (from any door).

        The config channel and every client's parameters follow (the rig's loop).
        """
        self.channels[protocol.CONFIG.name].log(dict(self.session.values))
        self.server.publish_parameters(self.get_parameters())

    def subscribed(self, topic: str, delta: int) -> None:
        """A channel's first subscriber came, or its last left (the server's thread).

        Parameters
        ----------
        topic : str
            The channel's topic.
        delta : int
            +1: a first subscriber came; −1: the last left.
        """
        if topic == protocol.CONFIG.name and delta > 0:  # Foxglove channels are not latched
            self.channels[topic].log(dict(self.session.values))
        if topic == protocol.LIVE_SCENE and delta > 0:  # the fixed parts with the next sample
            self._last_parts = -math.inf

    @property
    def watched(self) -> bool:
        """Whether any client subscribes to a channel now."""
        return bool(self.server.watched)

    def offer(self, sample: RigSample) -> None:
        """A fresh sample of the rig (every publish).

        Sections always, every sample into the batch, the batch and the JointState channels at most
        ``rate_hz`` times a second.

        Parameters
        ----------
        sample : RigSample
            The rig's sample.
        """
        if not self.watched:
            return
        self._note_section(sample)
        samples = self.channels[SAMPLES]
        if samples.watched:
            _add(self._batch, sample)
        now = self.wall()
        if now - self._last_sent < self.min_interval_s:
            return
        self._last_sent = now
        if self._batch["t"]:
            samples.log(self._batch, sample.stamp_ns)
            self._batch = _empty_batch()
        t = sample.stamp_ns
        self.channels[protocol.JOINT_STATES.name].log(_joint_message(t, JOINTS, sample.joints))
        self.channels[protocol.AERO.name].log(
            _joint_message(t, self.session.aero_names, sample.aero))
        self.channels[protocol.PITCH_APPLIED.name].log(
            _joint_message(t, PITCH_JOINTS, sample.pitch))
        self._draw(sample, now)
        if now - self._last_motion >= MOTION_PERIOD_S:
            self._last_motion = now
            self._publish_motion()

    def _note_section(self, sample: RigSample) -> None:
        """The sample's section point (:class:`~blade_rig_sim.rig.pictures.SectionClock`)."""
        self._phi.append(sample.joints.position[1])
        if sample.section is None:
            return
        tk, phi_k, phi_dot_k = sample.section
        self._section.append((phi_k, phi_dot_k))
        self.channels[protocol.LIVE_POINCARE].log(_joint_message(
            round(tk * 1e9), POINCARE_JOINTS, JointValues([phi_k], [phi_dot_k], [])))

    def _draw(self, sample: RigSample, now: float) -> None:
        """The scene: its frames and moving parts, its fixed ones once a period (or when new)."""
        scene, frames = (self.channels[protocol.LIVE_SCENE],
                         self.channels[protocol.LIVE_TRANSFORMS])
        view = sample.view
        if view is None or not (scene.watched or frames.watched):
            return
        geometry = self.session.pictures.geometry
        frames.log(foxglove.frame_transforms(transforms(view), view.stamp_ns))
        drawn = moving_parts(geometry, view)
        if now - self._last_parts >= SCENE_PERIOD_S or geometry is not self._geometry:
            self._last_parts, self._geometry = now, geometry
            drawn = parts(geometry) + drawn
        scene.log(foxglove.scene_update(drawn, view.stamp_ns))

    def _publish_motion(self) -> None:
        if len(self._phi) < 2:
            return
        points = np.array(self._section).reshape(-1, 2)
        result = classify_motion(
            diverged=self.session.loop.halted, phi_std_rad=float(np.std(self._phi)),
            clock="external" if self.session.pitch.law[2] > 0 else "none",
            section_phi=points[:, 0], section_phi_dot=points[:, 1])
        self.channels[protocol.LIVE_MOTION].log(
            {"class": result.motion, "section_points": int(points.shape[0])})

    def diagnostics(self, report: Diagnostics) -> None:
        """Send a diagnostics report on the diagnostics channel.

        Parameters
        ----------
        report : Diagnostics
            The diagnostics report.
        """
        self.channels[protocol.DIAGNOSTICS.name].log(
            {"level": report.level, "message": report.message, "values": report.values})

    # --- steering the rig (requests from clients, carried out by the rig's loop) ------------------
    def serve(self) -> None:
        """Carry out the queued client requests; the rig's loop calls this every tick."""
        while True:
            try:
                call, done = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                done.set_result(call())
            except Exception as exc:  # the client gets the error; the rig keeps running
                done.set_exception(exc)

    def _submit(self, call: Callable[[], object]) -> Future[Any]:
        """``call`` carried out by the rig's loop; its result or error, later."""
        done: Future[Any] = Future()
        self._requests.put((call, done))
        return done

    def get_parameters(self, names: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """The values of ``names`` (default: all the rig's); unknown names are left out.

        Parameters
        ----------
        names : sequence of str or None, optional
            The parameters to read; None: all the rig's.
        """
        values = self.session.values
        keys = [k for k in (names or ALL_PARAMETERS) if k in ALL_PARAMETERS]
        return [{"name": k, "value": values[k]} for k in keys]

    def set_parameters(self, changes: dict[str, Any]) -> Future[list[dict[str, Any]]]:
        """Apply ``changes`` in the rig's loop, all or none; the future holds the values after.

        Parameters
        ----------
        changes : dict
            New values by parameter name.
        """
        def apply() -> list[dict[str, Any]]:
            outcome = self.apply(changes)
            if not outcome.ok:
                self.server.publish_status(f"refused: {outcome.message}", WARNING)
            return self.get_parameters(list(changes))

        return self._submit(apply)

    def _services(self) -> list[ServiceSpec]:
        """The node's services (:data:`~blade_rig_sim.protocol.SERVICES`), answered here too."""
        def service(spec: protocol.Service) -> ServiceSpec:
            method: Callable[..., Outcome] = getattr(self.session, spec.action)

            def answer(body: dict[str, Any]) -> dict[str, Any]:
                outcome = method(_flag(body)) if spec.takes_flag else method()
                return {"success": outcome.ok, "message": outcome.message}

            return ServiceSpec(spec.name.replace("~/", f"/{protocol.NODE_NAME}/"),
                               _BOOL_REQUEST if spec.takes_flag else _EMPTY_REQUEST,
                               _RESPONSE, lambda body: self._submit(lambda: answer(body)))

        return [service(spec) for spec in protocol.SERVICES]


def _flag(body: dict[str, Any]) -> bool:
    value = body.get("data")
    if not isinstance(value, bool):
        raise ValueError('expected {"data": true} or {"data": false}')
    return value
