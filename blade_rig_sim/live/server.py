"""The running rig on the Foxglove WebSocket protocol (foxglove-sdk), for the Foxglove app and
the package's browser dashboard alike.

Channels (JSON, with JSON schemas, so that Foxglove and a browser decode them without CDR):
``/joint_states``, ``/aero/coefficients``, ``/pitch/applied`` (JointState layout),
``/diagnostics``, ``/blade_rig/config``, and two of the live view's own: ``/blade_rig/poincare``
(the external-clock section points as they happen: sin Ωt = 0, cos Ωt > 0) and
``/blade_rig/motion`` (the §7.3 class of the recent section points, once a second).

The view is fed from the step loop, decimated to at most ``rate_hz`` messages a wall second,
and costs nothing beyond one comparison per sample while no client is subscribed. Clients steer
the rig through the rig's own runtime parameters (``setParameters``) and services (``reset``,
``pause``, ``step``, ``record``): each request is queued and carried out by the rig's own loop
(:meth:`LiveView.serve`), with the session's validation; a refused value comes back unchanged
with a warning status naming the reason.
"""

from __future__ import annotations

import json
import math
import queue
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any

import foxglove
import numpy as np
from foxglove import Capability, MessageSchema, Parameter, Schema, Service, ServiceSchema
from foxglove.websocket import Client, ServerListener, ServiceRequest, StatusLevel

from blade_rig_sim.analysis.classify import classify_motion
from blade_rig_sim.analysis.sections import hermite
from blade_rig_sim.errors import ConfigError
from blade_rig_sim.live.http import DashboardServer
from blade_rig_sim.rig.parameters import ALL_PARAMETERS
from blade_rig_sim.rig.session import (
    JOINTS,
    PITCH_JOINTS,
    Diagnostics,
    JointValues,
    Outcome,
    RigSample,
    RigSession,
)

#: How long a client's request may wait for the rig's loop to carry it out [s].
REQUEST_TIMEOUT_S = 2.0
#: Section points kept for the live class, and how often it is published [s of wall time].
SECTION_HISTORY = 400
MOTION_PERIOD_S = 1.0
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
POINCARE_SCHEMA = {
    "type": "object", "title": "external-clock section point",
    "properties": {"t": {"type": "number"}, "phi": {"type": "number"},
                   "phi_dot": {"type": "number"}},
}
MOTION_SCHEMA = {
    "type": "object", "title": "live motion class (§7.3, recent section points)",
    "properties": {"class": {"type": "string"}, "section_points": {"type": "integer"}},
}
CONFIG_SCHEMA = {"type": "object", "title": "the rig's parameters",
                 "additionalProperties": True}
_BOOL_REQUEST = {"type": "object", "properties": {"data": {"type": "boolean"}}}
_EMPTY_REQUEST = {"type": "object", "properties": {}}
_RESPONSE = {"type": "object", "properties": {"success": {"type": "boolean"},
                                              "message": {"type": "string"}}}


def _json_schema(name: str, schema: dict[str, Any]) -> MessageSchema:
    return MessageSchema(encoding="json", schema=Schema(
        name=name, encoding="jsonschema", data=json.dumps(schema).encode()))


def _joint_message(stamp_ns: int, names: tuple[str, ...], v: JointValues) -> dict[str, Any]:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""},
            "name": list(names), "position": v.position, "velocity": v.velocity,
            "effort": v.effort}


class _Listener(ServerListener):
    def __init__(self, view: LiveView) -> None:
        self.view = view

    def on_subscribe(self, client: Client, channel: Any) -> None:
        self.view.subscribed(channel.topic, +1)

    def on_unsubscribe(self, client: Client, channel: Any) -> None:
        self.view.subscribed(channel.topic, -1)

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self.view.parameters(param_names)

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        return self.view.set_parameters(parameters)


class LiveView:
    """The Foxglove server and the dashboard's file server of one rig session."""

    def __init__(self, session: RigSession, *, host: str, port: int, http_port: int,
                 rate_hz: float, wall: Callable[[], float] = time.monotonic) -> None:
        self.session = session
        self.host = host
        self.wall = wall
        self.min_interval_s = 1.0 / rate_hz
        self._requests: queue.SimpleQueue[tuple[Callable[[], object], Future[object]]] = (
            queue.SimpleQueue())
        self._subscribers: dict[str, int] = {}
        self._last_sent = -math.inf
        self._previous: tuple[float, float, float] | None = None  # t, φ, φ' of the last sample
        self._next_k = -1.0
        self._section: deque[tuple[float, float]] = deque(maxlen=SECTION_HISTORY)
        self._phi: deque[float] = deque(maxlen=PHI_HISTORY)
        self._last_motion = -math.inf
        try:
            self.server = foxglove.start_server(
                name="blade_rig_sim", host=host, port=port, server_listener=_Listener(self),
                capabilities=[Capability.Parameters, Capability.Services],
                supported_encodings=["json"], services=self._services())
        except RuntimeError as exc:  # foxglove's own error type derives from it
            raise ConfigError("rig.live_port", f"cannot serve on {host}:{port}: {exc}") from None
        self.port = int(self.server.port)
        self.channels = {
            "/joint_states": foxglove.Channel("/joint_states", schema=JOINT_STATE_SCHEMA),
            "/aero/coefficients": foxglove.Channel("/aero/coefficients",
                                                   schema=JOINT_STATE_SCHEMA),
            "/pitch/applied": foxglove.Channel("/pitch/applied", schema=JOINT_STATE_SCHEMA),
            "/diagnostics": foxglove.Channel("/diagnostics", schema=DIAGNOSTICS_SCHEMA),
            "/blade_rig/config": foxglove.Channel("/blade_rig/config", schema=CONFIG_SCHEMA),
            "/blade_rig/poincare": foxglove.Channel("/blade_rig/poincare",
                                                    schema=POINCARE_SCHEMA),
            "/blade_rig/motion": foxglove.Channel("/blade_rig/motion", schema=MOTION_SCHEMA),
        }
        try:
            self.http = DashboardServer(host, http_port, self.port)
        except OSError as exc:
            self.server.stop()
            raise ConfigError("rig.live_http_port",
                              f"cannot serve on {host}:{http_port}: {exc.strerror}") from None

    @property
    def urls(self) -> tuple[str, str]:
        """(the dashboard's address, the Foxglove WebSocket's)."""
        return f"http://{self.host}:{self.http.port}/", f"ws://{self.host}:{self.port}"

    def stop(self) -> None:
        self.http.stop()
        self.server.stop()

    # --- feeding the view (the rig's loop) -------------------------------------------------------
    def subscribed(self, topic: str, delta: int) -> None:
        self._subscribers[topic] = max(0, self._subscribers.get(topic, 0) + delta)
        if topic == "/blade_rig/config" and delta > 0:  # Foxglove channels are not latched
            self.channels[topic].log(dict(self.session.values))

    @property
    def watched(self) -> bool:
        return any(self._subscribers.values())

    def offer(self, sample: RigSample) -> None:
        """A fresh sample of the rig (every publish): sections always, channels decimated."""
        if not self.watched:
            self._previous = None
            return
        self._track(sample)
        now = self.wall()
        if now - self._last_sent < self.min_interval_s:
            return
        self._last_sent = now
        t = sample.stamp_ns
        self.channels["/joint_states"].log(_joint_message(t, JOINTS, sample.joints))
        self.channels["/aero/coefficients"].log(
            _joint_message(t, self.session.aero_names, sample.aero))
        self.channels["/pitch/applied"].log(_joint_message(t, PITCH_JOINTS, sample.pitch))
        if now - self._last_motion >= MOTION_PERIOD_S:
            self._last_motion = now
            self._publish_motion()

    def _track(self, sample: RigSample) -> None:
        """External-clock section points, between consecutive samples (Hermite in φ)."""
        t = sample.stamp_ns * 1e-9
        phi, phi_dot = sample.joints.position[1], sample.joints.velocity[1]
        self._phi.append(phi)
        omega = self.session.swashplate[2]
        prev, self._previous = self._previous, (t, phi, phi_dot)
        if prev is None or omega <= 0.0 or t <= prev[0]:
            return
        period = 2.0 * math.pi / omega
        if self._next_k < 0.0 or self._next_k * period <= prev[0]:
            self._next_k = math.floor(prev[0] / period) + 1.0
        tk = self._next_k * period
        if tk > t:
            return
        self._next_k += 1.0
        h = t - prev[0]
        s = (tk - prev[0]) / h
        phi_k = float(hermite(prev[1], prev[2], phi, phi_dot, s, h))
        phi_dot_k = prev[2] + s * (phi_dot - prev[2])  # φ'' is not published: linear
        self._section.append((phi_k, phi_dot_k))
        self.channels["/blade_rig/poincare"].log({"t": tk, "phi": phi_k, "phi_dot": phi_dot_k})

    def _publish_motion(self) -> None:
        if len(self._phi) < 2:
            return
        points = np.array(self._section).reshape(-1, 2)
        result = classify_motion(
            diverged=self.session.halted, phi_std_rad=float(np.std(self._phi)),
            clock="external" if self.session.swashplate[2] > 0 else "none",
            section_phi=points[:, 0], section_phi_dot=points[:, 1])
        self.channels["/blade_rig/motion"].log(
            {"class": result.motion, "section_points": int(points.shape[0])})

    def diagnostics(self, report: Diagnostics) -> None:
        self.channels["/diagnostics"].log(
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

    def _submit(self, call: Callable[[], object]) -> object:
        done: Future[object] = Future()
        self._requests.put((call, done))
        try:
            return done.result(timeout=REQUEST_TIMEOUT_S)
        except FutureTimeout:
            raise TimeoutError("the rig did not answer in time") from None

    def parameters(self, names: list[str] | None = None) -> list[Parameter]:
        values = self.session.values
        keys = [k for k in (names or ALL_PARAMETERS) if k in ALL_PARAMETERS]
        return [Parameter(k, value=values[k]) for k in keys]

    def set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        changes = {p.name: p.get_value() for p in parameters}
        try:
            outcome = self._submit(lambda: self.session.set_parameters(changes))
        except TimeoutError as exc:
            outcome = Outcome(False, str(exc))
        if isinstance(outcome, Outcome) and not outcome.ok:
            self.server.publish_status(f"refused: {outcome.message}", StatusLevel.Warning)
        return self.parameters(list(changes))

    def _services(self) -> list[Service]:
        def service(name: str, request: dict[str, Any],
                    action: Callable[[dict[str, Any]], Outcome]) -> Service:
            def handle(req: ServiceRequest) -> bytes:
                body = json.loads(req.payload or b"{}")
                if not isinstance(body, dict):
                    raise ValueError("the request must be a JSON object")
                outcome = self._submit(lambda: action(body))
                assert isinstance(outcome, Outcome)
                return json.dumps({"success": outcome.ok, "message": outcome.message}).encode()

            schema = ServiceSchema(name=f"blade_rig/{name}",
                                   request=_json_schema(f"{name}_request", request),
                                   response=_json_schema(f"{name}_response", _RESPONSE))
            return Service(name=f"/rig_node/{name}", schema=schema, handler=handle)

        s = self.session
        return [
            service("reset", _EMPTY_REQUEST, lambda _b: s.reset()),
            service("step", _EMPTY_REQUEST, lambda _b: s.step_paused()),
            service("pause", _BOOL_REQUEST, lambda b: s.pause(_flag(b))),
            service("record", _BOOL_REQUEST, lambda b: s.set_recording(_flag(b))),
        ]


def _flag(body: dict[str, Any]) -> bool:
    value = body.get("data")
    if not isinstance(value, bool):
        raise ValueError('expected {"data": true} or {"data": false}')
    return value
