"""A static file server for the dashboard: GET of the files in ``dashboard/`` and
``/config.json`` (where the Foxglove WebSocket server is), nothing else, on loopback unless
configured otherwise."""

from __future__ import annotations

import json
import mimetypes
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

DASHBOARD = Path(__file__).resolve().parent / "dashboard"
FILES = {"/": "index.html", "/index.html": "index.html", "/dashboard.js": "dashboard.js",
         "/dashboard.css": "dashboard.css"}


class DashboardServer:
    """Serves the dashboard from a daemon thread until :meth:`stop`."""

    def __init__(self, host: str, port: int, ws_port: int) -> None:
        config = json.dumps({"ws_port": ws_port}).encode()

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                path = self.path.split("?", 1)[0]
                if path == "/config.json":
                    self._send(200, "application/json", config)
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

        self.httpd = ThreadingHTTPServer((host, port), Handler)
        self.httpd.daemon_threads = True
        self.port = int(self.httpd.server_address[1])
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="dashboard",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
