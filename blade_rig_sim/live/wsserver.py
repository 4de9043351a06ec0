"""A Foxglove WebSocket protocol server that decides who may connect.

It speaks ``foxglove.sdk.v1`` and ``foxglove.websocket.v1``, on ``websockets`` in a thread of its
own.

A browser is a peer like any other: any page the user opens can open a WebSocket to
``127.0.0.1``, and it sends its own origin in the handshake. The handshake is therefore checked
before the protocol starts:

* ``Origin``: absent (a native client: the Foxglove desktop app, Python, ROS tools) or one of
  :attr:`Access.origins` (the dashboard's own, and those the user allows); otherwise 403.
* ``Host``: one of the names the server is reached by (loopback names, the configured host),
  with its port; otherwise 403 (DNS rebinding sends its own name).
* at most :data:`MAX_CLIENTS` at once (503 past that), frames of at most
  :data:`MAX_FRAME_BYTES` from a client (a larger one closes it, 1009), and at most
  :data:`BACKLOG` messages queued for a slow client (older data is dropped for it).

What the protocol carries is the application's: channels (JSON with JSON schemas), parameters
and services, each answered through the :class:`Handlers` it is given; requests that must wait
for the rig's loop are awaited here, never in the rig's thread.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import dataclass, field
from http import HTTPStatus
from typing import Any, Protocol

from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response
from websockets.typing import Origin, Subprotocol

from blade_rig_sim import protocol

__all__ = ["BACKLOG", "ERROR", "INFO", "MAX_CLIENTS", "MAX_FRAME_BYTES", "OP_MESSAGE_DATA",
           "OP_SERVICE_CALL_REQUEST", "OP_SERVICE_CALL_RESPONSE", "REQUEST_TIMEOUT_S",
           "SUBPROTOCOLS", "WARNING", "Access", "ChannelHandle", "FoxgloveServer", "Handlers",
           "ServiceSpec"]


SUBPROTOCOLS = tuple(Subprotocol(p) for p in protocol.SUBPROTOCOLS)
#: Clients connected at once, at most.
MAX_CLIENTS = 16
#: The largest frame a client may send (parameters and service calls are a few hundred
#: bytes) [bytes].
MAX_FRAME_BYTES = 64 << 10
#: Messages queued for one client before its oldest data messages are dropped.
BACKLOG = 1024
#: How long a request may wait for its answer [s].
REQUEST_TIMEOUT_S = 2.0

OP_MESSAGE_DATA, OP_SERVICE_CALL_REQUEST, OP_SERVICE_CALL_RESPONSE = 1, 2, 3
INFO, WARNING, ERROR = 0, 1, 2


@dataclass(frozen=True)
class Access:
    """Who may connect: the ``Host`` names (with the server's port) and browser origins."""

    hosts: frozenset[str]
    origins: frozenset[str]

    def host_ok(self, host: str | None, port: int) -> bool:
        """Whether a ``Host`` header names this server at ``port`` (DNS-rebinding guard).

        Parameters
        ----------
        host : str or None
            The request's ``Host`` header, if any.
        port : int
            The port the server listens on.
        """
        return host is not None and any(host == f"{h}:{port}" for h in self.hosts)


@dataclass(frozen=True)
class ServiceSpec:
    """A service: its name, JSON schemas, and the call that answers a JSON request body."""

    name: str
    request_schema: Mapping[str, Any]
    response_schema: Mapping[str, Any]
    call: Callable[[dict[str, Any]], Future[dict[str, Any]]]


class Handlers(Protocol):
    """What the application answers (called in the server's thread; quick, or a Future)."""

    def subscribed(self, topic: str, delta: int) -> None:
        """Subscribers to ``topic`` changed by ``delta``.

        Parameters
        ----------
        topic : str
            The channel's topic.
        delta : int
            +1: a first subscriber came; −1: the last left.
        """

    def get_parameters(self, names: Sequence[str] | None) -> list[dict[str, Any]]:
        """The values of ``names`` (all when None), as ``{name, value}`` records.

        Parameters
        ----------
        names : sequence of str or None
            The parameters to read; None: all.
        """

    def set_parameters(self, changes: dict[str, Any]) -> Future[list[dict[str, Any]]]:
        """Apply ``changes``; the future holds the parameters' values after.

        Parameters
        ----------
        changes : dict
            New values by parameter name.
        """


@dataclass
class _Channel:
    id: int
    topic: str
    schema_name: str
    schema: str

    def advertised(self) -> dict[str, Any]:
        return {"id": self.id, "topic": self.topic, "encoding": "json",
                "schemaName": self.schema_name, "schema": self.schema,
                "schemaEncoding": "jsonschema"}


@dataclass(eq=False)  # clients are kept in a set, by identity
class _Client:
    ws: ServerConnection
    outbox: asyncio.Queue[str | bytes] = field(default_factory=lambda: asyncio.Queue(BACKLOG))
    subscriptions: dict[int, int] = field(default_factory=dict)  # subscription id → channel

    def put(self, frame: str | bytes, *, data: bool) -> None:
        if self.outbox.full():
            if not data:  # a control message never waits behind data: make room
                self.outbox.get_nowait()
            else:
                return  # a slow client loses data, not the server its memory
        self.outbox.put_nowait(frame)


class ChannelHandle:
    """One channel of a running server: :meth:`log` from any thread.

    Parameters
    ----------
    server : FoxgloveServer
        The running server.
    channel : _Channel
        The channel it advertised.
    """

    def __init__(self, server: FoxgloveServer, channel: _Channel) -> None:
        self._server = server
        self._channel = channel

    @property
    def watched(self) -> bool:
        """Whether any client subscribes to this channel."""
        return self._channel.id in self._server.watched

    def log(self, message: Mapping[str, Any], log_time_ns: int | None = None) -> None:
        """Send ``message`` (JSON) to subscribers, stamped ``log_time_ns`` [ns] or now.

        Parameters
        ----------
        message : mapping
            The message, as JSON-able data.
        log_time_ns : int or None, optional
            Its log time [ns]; None: now.
        """
        if not self.watched:
            return
        payload = json.dumps(message).encode()
        stamp = time.time_ns() if log_time_ns is None else log_time_ns
        self._server.call_soon(self._server.broadcast, self._channel.id, stamp, payload)


class FoxgloveServer:
    """The server, running until :meth:`stop`; raises OSError if it cannot listen.

    Parameters
    ----------
    name : str
        The server's name in its ``serverInfo``.
    host : str
        The address to bind.
    port : int
        The port to bind (0: any free one).
    access : Access
        Which origins and hosts may connect.
    handlers : Handlers
        What clients' requests are handed to.
    channels : mapping
        The channels to advertise: (schema name, JSON schema) by topic.
    services : sequence of ServiceSpec
        The services to advertise.
    """

    def __init__(self, *, name: str, host: str, port: int, access: Access,
                 handlers: Handlers, channels: Mapping[str, tuple[str, Mapping[str, Any]]],
                 services: Sequence[ServiceSpec]) -> None:
        self.name = name
        self.access = access
        self.handlers = handlers
        self._channels = [_Channel(i + 1, topic, schema_name, json.dumps(schema))
                          for i, (topic, (schema_name, schema)) in enumerate(channels.items())]
        self._services = {i + 1: s for i, s in enumerate(services)}
        self._clients: set[_Client] = set()
        #: Channel ids with at least one subscriber (read from the rig's thread).
        self.watched: frozenset[int] = frozenset()
        self._loop = asyncio.new_event_loop()
        self._server: Server | None = None
        started: Future[int] = Future()
        self._thread = threading.Thread(target=self._run, args=(host, port, started),
                                        name="live-view", daemon=True)
        self._thread.start()
        self.port = started.result(timeout=30)

    def channel(self, topic: str) -> ChannelHandle:
        """The handle of the channel advertised for ``topic``.

        Parameters
        ----------
        topic : str
            An advertised channel's topic.
        """
        return ChannelHandle(self, next(c for c in self._channels if c.topic == topic))

    # --- the server's thread -----------------------------------------------------------------
    def _run(self, host: str, port: int, started: Future[int]) -> None:
        asyncio.set_event_loop(self._loop)
        try:
            self._server = self._loop.run_until_complete(self._start(host, port))
        except OSError as exc:
            started.set_exception(exc)
            return
        started.set_result(int(self._server.sockets[0].getsockname()[1]))
        self._loop.run_forever()

    async def _start(self, host: str, port: int) -> Server:
        origins: list[Origin | None] = [None, *(Origin(o) for o in sorted(self.access.origins))]
        return await serve(self._serve, host, port, origins=origins,
                           subprotocols=list(SUBPROTOCOLS), select_subprotocol=_pick,
                           process_request=self._admit,
                           max_size=MAX_FRAME_BYTES, max_queue=16, compression=None,
                           open_timeout=5, logger=None)

    def _admit(self, connection: ServerConnection, request: Request) -> Response | None:
        """The Host check and the client cap, before the handshake completes."""
        port = int(connection.local_address[1])
        hosts = request.headers.get_all("Host")
        if len(hosts) != 1 or not self.access.host_ok(hosts[0], port):
            return _refuse(HTTPStatus.FORBIDDEN, "this server is not reached by that host name")
        if len(self._clients) >= MAX_CLIENTS:
            return _refuse(HTTPStatus.SERVICE_UNAVAILABLE, f"{MAX_CLIENTS} clients already")
        return None

    async def _serve(self, ws: ServerConnection) -> None:
        client = _Client(ws)
        self._clients.add(client)
        writer = asyncio.create_task(self._write(client))
        try:
            self._hello(client)
            async for frame in ws:
                try:
                    if isinstance(frame, str):
                        await self._on_text(client, frame)
                    else:
                        await self._on_binary(client, frame)
                except (ValueError, KeyError, TypeError, struct.error) as exc:
                    self._status(client, ERROR, f"Invalid message: {exc}")
        except ConnectionClosed:
            pass
        finally:
            writer.cancel()
            self._clients.discard(client)
            for channel in client.subscriptions.values():
                self._subscription(channel, -1)

    async def _write(self, client: _Client) -> None:
        try:
            while True:
                await client.ws.send(await client.outbox.get())
        except ConnectionClosed:
            pass

    def _hello(self, client: _Client) -> None:
        client.put(json.dumps({
            "op": "serverInfo", "name": self.name, "capabilities": ["parameters", "services"],
            "supportedEncodings": ["json"], "metadata": {}, "sessionId": str(id(self))}),
            data=False)
        client.put(json.dumps({"op": "advertise",
                               "channels": [c.advertised() for c in self._channels]}), data=False)
        client.put(json.dumps({"op": "advertiseServices", "services": [
            _service_advertised(i, s) for i, s in self._services.items()]}), data=False)

    async def _on_text(self, client: _Client, frame: str) -> None:
        msg = json.loads(frame)
        if not isinstance(msg, dict):
            raise ValueError("not a JSON object")
        op = msg.get("op")
        if op == "subscribe":
            for sub in _list(msg, "subscriptions"):
                sid, cid = int(sub["id"]), int(sub["channelId"])
                if not any(c.id == cid for c in self._channels):
                    self._status(client, WARNING, f"no channel {cid} to subscribe to")
                elif sid not in client.subscriptions:
                    client.subscriptions[sid] = cid
                    self._subscription(cid, +1)
        elif op == "unsubscribe":
            for sid in _list(msg, "subscriptionIds"):
                if int(sid) in client.subscriptions:
                    self._subscription(client.subscriptions.pop(int(sid)), -1)
        elif op == "getParameters":
            names = msg.get("parameterNames")
            self._parameters(client, self.handlers.get_parameters(
                [str(n) for n in names] if isinstance(names, list) else None), msg.get("id"))
        elif op == "setParameters":
            changes = {str(p["name"]): p.get("value") for p in _list(msg, "parameters")}
            values = await self._answer(self.handlers.set_parameters(changes))
            if values is None:
                self._status(client, WARNING, "refused: the rig did not answer in time")
                values = self.handlers.get_parameters(list(changes))
            if msg.get("id") is not None:
                self._parameters(client, values, msg.get("id"))
        else:
            raise ValueError(f"unknown op {op!r}")

    async def _on_binary(self, client: _Client, frame: bytes) -> None:
        if not frame or frame[0] != OP_SERVICE_CALL_REQUEST:
            raise ValueError(f"unknown binary opcode {frame[:1].hex() or 'none'}")
        service_id, call_id, n = struct.unpack_from("<III", frame, 1)
        encoding = frame[13:13 + n].decode("utf-8", "replace")
        service = self._services.get(service_id)
        try:
            if service is None:
                raise ValueError(f"no service {service_id}")
            if encoding != "json":
                raise ValueError(f"encoding {encoding!r} is not json")
            body = json.loads(frame[13 + n:] or b"{}")
            if not isinstance(body, dict):
                raise ValueError("the request must be a JSON object")
            answer = await self._answer(service.call(body))
            if answer is None:
                raise ValueError("the rig did not answer in time")
        except (ValueError, TypeError) as exc:
            client.put(json.dumps({"op": "serviceCallFailure", "serviceId": service_id,
                                   "callId": call_id, "message": str(exc)}), data=False)
            return
        client.put(struct.pack("<BIII", OP_SERVICE_CALL_RESPONSE, service_id, call_id, 4)
                   + b"json" + json.dumps(answer).encode(), data=False)

    async def _answer(self, done: Future[Any]) -> Any:
        """The result of a request carried out elsewhere (the rig's loop), or None in time."""
        try:
            return await asyncio.wait_for(asyncio.wrap_future(done), REQUEST_TIMEOUT_S)
        except TimeoutError:
            return None

    def _subscription(self, channel_id: int, delta: int) -> None:
        count = sum(cid == channel_id for c in self._clients for cid in c.subscriptions.values())
        self.watched = frozenset(cid for c in self._clients for cid in c.subscriptions.values())
        topic = next(c.topic for c in self._channels if c.id == channel_id)
        if (delta > 0 and count == 1) or (delta < 0 and count == 0):
            self.handlers.subscribed(topic, delta)

    def _parameters(self, client: _Client, values: list[dict[str, Any]], rid: object) -> None:
        msg: dict[str, Any] = {"op": "parameterValues", "parameters": values}
        if rid is not None:
            msg["id"] = rid
        client.put(json.dumps(msg), data=False)

    def _status(self, client: _Client, level: int, message: str) -> None:
        client.put(json.dumps({"op": "status", "level": level, "message": message}),
                   data=False)

    # --- from other threads ------------------------------------------------------------------
    def call_soon(self, call: Callable[..., None], *args: Any) -> None:
        """Run ``call(*args)`` in the server's loop, from any thread; not once it closed.

        Parameters
        ----------
        call : callable
            What to run.
        *args : object
            Its arguments.
        """
        if not self._loop.is_closed():
            self._loop.call_soon_threadsafe(call, *args)

    def broadcast(self, channel_id: int, log_time_ns: int, payload: bytes) -> None:
        """Queue a message-data frame for every client subscribed to ``channel_id``.

        Parameters
        ----------
        channel_id : int
            The channel's id.
        log_time_ns : int
            The message's log time [ns].
        payload : bytes
            The message, encoded.
        """
        for client in self._clients:
            for sid, cid in client.subscriptions.items():
                if cid == channel_id:
                    client.put(struct.pack("<BIQ", OP_MESSAGE_DATA, sid, log_time_ns) + payload,
                               data=True)

    def publish_parameters(self, values: list[dict[str, Any]]) -> None:
        """Parameter values sent to every client unasked (after a change from elsewhere).

        Parameters
        ----------
        values : list of dict
            The parameters as ``{name, value}`` records.
        """
        def send() -> None:
            for client in self._clients:
                self._parameters(client, values, None)
        self.call_soon(send)

    def publish_status(self, message: str, level: int = WARNING) -> None:
        """Send a status message to every client.

        Parameters
        ----------
        message : str
            The status text.
        level : int, optional
            0 info, 1 warning, 2 error (the protocol's levels).
        """
        def send() -> None:
            for client in self._clients:
                self._status(client, level, message)
        self.call_soon(send)

    def stop(self) -> None:
        """Close the listening socket and every connection, and end the server's thread."""
        async def close() -> None:
            if self._server is not None:
                self._server.close()
                await self._server.wait_closed()

        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(close(), self._loop).result(timeout=15)
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(timeout=15)


def _pick(_connection: ServerConnection, offered: Sequence[Subprotocol]) -> Subprotocol | None:
    """The first offered subprotocol the server speaks.

    None offered is a native client's plain connection, served all the same.
    """
    return next((p for p in offered if p in SUBPROTOCOLS), None)


def _refuse(status: HTTPStatus, why: str) -> Response:
    body = f"{why}\n".encode()
    return Response(status.value, status.phrase, Headers(
        [("Content-Type", "text/plain"), ("Content-Length", str(len(body)))]), body)


def _list(msg: Mapping[str, Any], key: str) -> list[Any]:
    value = msg.get(key)
    if not isinstance(value, list):
        raise ValueError(f"'{key}' must be a list")
    return value


def _service_advertised(sid: int, s: ServiceSpec) -> dict[str, Any]:
    def part(kind: str, schema: Mapping[str, Any]) -> dict[str, Any]:
        return {"encoding": "json", "schemaName": f"{s.name}_{kind}",
                "schemaEncoding": "jsonschema", "schema": json.dumps(schema)}

    return {"id": sid, "name": s.name, "type": f"blade_rig{s.name}",
            "request": part("request", s.request_schema),
            "response": part("response", s.response_schema),
            "requestSchema": json.dumps(s.request_schema),
            "responseSchema": json.dumps(s.response_schema)}

