"""A static file server for the dashboard.

GET of the files in ``dashboard/`` and ``/config.json`` (where the Foxglove WebSocket server is,
and the blade's dimensions for the side view), nothing else, on loopback unless configured
otherwise.

It answers only requests whose ``Host`` is a name it is reached by (a DNS-rebinding page sends
its own), holds at most :data:`MAX_CONNECTIONS` connections, and drops one idle for
:data:`IDLE_TIMEOUT_S`.
"""

from __future__ import annotations

import json
import mimetypes
import threading
from collections.abc import Mapping
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

__all__ = ["DASHBOARD", "FILES", "IDLE_TIMEOUT_S", "MAX_CONNECTIONS", "DashboardServer"]


DASHBOARD = Path(__file__).resolve().parent / "dashboard"
FILES = {"/": "index.html", "/index.html": "index.html", "/dashboard.js": "dashboard.js",
         "/dashboard.css": "dashboard.css"}
#: Connections served at once; one more is closed unanswered.
MAX_CONNECTIONS = 32
#: A connection that sends nothing for this long is closed [s].
IDLE_TIMEOUT_S = 5.0


class _BoundedServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, address: tuple[str, int], handler: Any) -> None:
        super().__init__(address, handler)
        self._slots = threading.BoundedSemaphore(MAX_CONNECTIONS)

    def process_request(self, request: Any, client_address: Any) -> None:
        if not self._slots.acquire(blocking=False):
            self.shutdown_request(request)
            return
        try:
            super().process_request(request, client_address)
        except BaseException:
            self._slots.release()
            raise

    def process_request_thread(self, request: Any, client_address: Any) -> None:
        try:
            super().process_request_thread(request, client_address)
        finally:
            self._slots.release()


class DashboardServer:
    """Serves the dashboard from a daemon thread until :meth:`stop`.

    ``hosts`` are the names (without port) it answers to.

    Parameters
    ----------
    host : str
        The address it listens on (loopback unless told otherwise).
    port : int
        Its HTTP port (0: any free one).
    ws_port : int
        The live view's WebSocket port, which the page connects to.
    hosts : frozenset of str
        The names (without port) it answers to.
    drawing : mapping, optional
        The blade's dimensions for the dashboard's side view
        (:meth:`~blade_rig_sim.scene.geometry.Geometry.drawing`).
    """

    def __init__(self, host: str, port: int, ws_port: int,
                 hosts: frozenset[str] = frozenset(),
                 drawing: Mapping[str, Any] | None = None) -> None:
        self.ws_port = ws_port
        self.hosts = hosts
        self.drawing = dict(drawing or {})
        server = self

        class Handler(BaseHTTPRequestHandler):
            timeout = IDLE_TIMEOUT_S

            def do_GET(self) -> None:
                if not server.host_ok(self.headers.get("Host")):
                    self._send(403, "text/plain", b"this server is not reached by that name\n")
                    return
                path = self.path.split("?", 1)[0]
                if path == "/config.json":
                    self._send(200, "application/json",
                               json.dumps({"ws_port": server.ws_port,
                                           "drawing": server.drawing}).encode())
                elif path == "/favicon.ico":
                    self._send(204, "image/x-icon", b"")
                elif path in FILES:
                    file = DASHBOARD / FILES[path]
                    kind = mimetypes.guess_type(file.name)[0] or "application/octet-stream"
                    self._send(200, kind, file.read_bytes())
                else:
                    self._send(404, "text/plain", b"not found\n")

            def _send(self, code: int, kind: str, body: bytes) -> None:
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def log_message(self, format: str, *args: object) -> None:
                """Quiet: the rig's log is for the rig."""

        self.httpd = _BoundedServer((host, port), Handler)
        self.port = int(self.httpd.server_address[1])
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="dashboard",
                                        daemon=True)
        self._thread.start()

    def host_ok(self, host: str | None) -> bool:
        """Whether a request's ``Host`` header names this server (DNS-rebinding guard).

        Parameters
        ----------
        host : str or None
            A request's ``Host`` header.
        """
        return host is not None and any(host == f"{h}:{self.port}" for h in self.hosts)

    def stop(self) -> None:
        """Stop serving and close the socket."""
        self.httpd.shutdown()
        self.httpd.server_close()

