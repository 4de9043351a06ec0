"""The live view across processes: a Foxglove-protocol client (websockets) and the dashboard in
a real headless Chromium, both against a real rig_node."""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import json
import math
import socket
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import websockets
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter
from std_msgs.msg import String

from blade_rig_sim.analysis.signals import load_recording
from blade_rig_sim.analysis.summary import summarize
from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.model.presets import preset
from blade_rig_sim.stepping.stepper import Stepper
from tests.rig_harness import Probe, rig, stamp_s

pytestmark = pytest.mark.integration  # real processes, ROS or a browser

CHROMIUM = Path("/usr/bin/chromium")
#: Case A, unforced: the four published joint values are the whole state, so the stream can be
#: re-simulated exactly from any one sample.
CASE_A = ("case:=A", "theta0_deg:=0.0", "theta_s_deg:=0.0", "freq_hz:=0.0",
          "initial.phi_dot_radps:=0.0", "rig.qos:=reliable")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def live_rig(*params: str) -> Iterator[tuple[Probe, int, int]]:
    ws_port, http_port = free_port(), free_port()
    with rig("rig.live:=true", f"rig.live_port:={ws_port}", f"rig.live_http_port:={http_port}",
             *params) as (proc, probe):
        assert probe.spin_until(lambda: len(probe.joints) > 10, 30), "the rig did not start"
        assert proc.poll() is None
        yield probe, ws_port, http_port


async def frames(ws: Any, seconds: float, done: Any = lambda: False) -> Any:
    """Each frame a Foxglove server sends for ``seconds`` (or until ``done()``): an op as its
    JSON object, a message as (its subscription id, its JSON payload)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and not done():
        try:
            frame = await asyncio.wait_for(ws.recv(), 2.0)
        except TimeoutError:
            continue
        yield (json.loads(frame) if isinstance(frame, str)
               else (struct.unpack_from("<I", frame, 1)[0], json.loads(frame[13:])))


async def foxglove_session(port: int, seconds: float) -> dict[str, Any]:
    """Subscribe to everything, send a refused parameter and malformed frames, and collect."""
    seen: dict[str, Any] = {"counts": {}, "first": {}, "status": [], "parameters": [],
                            "sim_times": []}
    async with websockets.connect(f"ws://127.0.0.1:{port}",
                                  subprotocols=["foxglove.sdk.v1"]) as ws:
        topics: dict[int, str] = {}
        async for msg in frames(ws, seconds):
            if isinstance(msg, dict):
                if msg["op"] == "advertise":
                    topics.update({c["id"]: c["topic"] for c in msg["channels"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": cid, "channelId": cid} for cid in topics]}))
                    await ws.send(json.dumps({"op": "setParameters", "id": "bad", "parameters": [
                        {"name": "airspeed_mps", "value": 500.0}]}))
                    await ws.send("{not json")
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": 999, "channelId": 424242}]}))
                    await ws.send(b"\x7f garbage")
                elif msg["op"] == "advertiseServices":
                    pause = next(x["id"] for x in msg["services"] if x["name"].endswith("pause"))
                    for call_id, body in ((1, b"{not json"), (2, b'{"data": "yes"}')):
                        await ws.send(struct.pack("<BIII", 2, pause, call_id, 4) + b"json" + body)
                elif msg["op"] == "serviceCallFailure":
                    seen.setdefault("failures", []).append(msg)
                elif msg["op"] == "status":
                    seen["status"].append(msg)
                elif msg["op"] == "parameterValues":
                    seen["parameters"].append(msg)
                continue
            subscription, body = msg
            topic = topics.get(subscription, "?")
            seen["counts"][topic] = seen["counts"].get(topic, 0) + 1
            seen["first"].setdefault(topic, body)
            if topic == "/diagnostics":
                seen["sim_times"].append(float(body["values"]["sim_time_s"]))
            if topic == "/blade_rig/samples":
                seen.setdefault("t", []).extend(body["t"])
    return seen


def test_a_foxglove_client_gets_decodable_channels_and_clear_refusals() -> None:
    with live_rig() as (probe, ws_port, _):
        seen = asyncio.run(foxglove_session(ws_port, 6.0))
        assert probe.spin_until(lambda: len(probe.diagnostics) > 1, 10)
        assert probe.diagnostics[-1]["airspeed_mps"] == "12"  # the refused value did not apply
    counts = seen["counts"]
    for topic in ("/joint_states", "/aero/coefficients", "/pitch/applied", "/diagnostics",
                  "/blade_rig/config", "/blade_rig/samples", "/blade_rig/poincare",
                  "/blade_rig/motion", "/blade_rig/scene", "/blade_rig/transforms"):
        assert counts.get(topic, 0) > 0, topic
    assert 100 < counts["/joint_states"] <= 110 * 6  # decimated: ≤ 100 Hz of wall time
    assert counts["/blade_rig/samples"] <= 110 * 6  # batches: as few messages
    t = np.array(seen["t"])  # and in them every step, none missing, none twice
    assert t.size > 1000 and np.allclose(np.diff(t), 1e-3, rtol=0, atol=1e-9)
    joints = seen["first"]["/joint_states"]
    assert joints["name"] == ["flap", "pitch"] and all(np.isfinite(joints["position"]))
    assert seen["first"]["/blade_rig/config"]["case"] == "C"
    assert seen["parameters"][0]["parameters"][0]["value"] == 12.0
    messages = [s["message"] for s in seen["status"]]
    assert any("refused" in m and "airspeed_mps" in m for m in messages)
    assert any("Invalid message" in m for m in messages)
    assert any("424242" in m for m in messages)
    assert sorted(f["callId"] for f in seen["failures"]) == [1, 2]  # malformed service calls
    assert any("data" in f["message"] for f in seen["failures"])
    assert seen["sim_times"] == sorted(seen["sim_times"]) and len(seen["sim_times"]) >= 4


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    from playwright.sync_api import sync_playwright

    assert CHROMIUM.exists(), "Debian's chromium is not installed (make installs it)"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=[
            "--no-sandbox", "--disable-gpu", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run"])
        yield browser
        browser.close()


def test_the_dashboard_shows_the_rig_live_and_steers_it(chromium: Any, tmp_path: Path) -> None:
    with live_rig(*CASE_A, "rig.record:=true", f"rig.bag_dir:={tmp_path}",
                  "rig.bag_name:=live") as (probe, _, http_port):
        page = chromium.new_page(viewport={"width": 1200, "height": 760})
        page.goto(f"http://127.0.0.1:{http_port}/")
        page.wait_for_function("window.dashboard.samples > 50", timeout=20000)
        before = page.evaluate("document.getElementById('history').toDataURL()")
        n = page.evaluate("window.dashboard.samples")
        page.wait_for_function(f"window.dashboard.samples > {n + 50}", timeout=20000)
        assert page.evaluate("document.getElementById('history').toDataURL()") != before
        assert page.evaluate("window.dashboard.params.airspeed_mps") == 12

        page.fill("#airspeed_mps", "500")  # out of range: refused, shown, nothing changes
        page.dispatch_event("#airspeed_mps", "change")
        page.wait_for_function("window.dashboard.refused.airspeed_mps === true", timeout=10000)
        assert "refused" in page.inner_text("#message")
        assert "refused" in (page.get_attribute("#airspeed_mps", "class") or "")

        page.fill("#airspeed_mps", "14")
        page.dispatch_event("#airspeed_mps", "change")
        page.wait_for_function("window.dashboard.params.airspeed_mps === 14", timeout=10000)
        assert probe.spin_until(lambda: bool(probe.diagnostics)
                                and probe.diagnostics[-1]["airspeed_mps"] == "14", 10)
        changed_by = float(probe.diagnostics[-1]["sim_time_s"])  # U = 14 from here at the latest
        page.screenshot(path=str(tmp_path / "dashboard.png"))
        page.close()
        # samples still queued from before the change arrive first: wait for later ones
        assert probe.spin_until(lambda: stamp_s(probe.joints[-1]) > changed_by + 1.0, 60)
    # the rig's own stream now follows U = 14: re-simulate 500 steps from its bag, which
    # has every step (a probe that falls behind, with a browser on the same two cores, loses
    # samples from its queue)
    rec = load_recording(tmp_path / "live")
    first = int(np.searchsorted(rec.t, changed_by + 0.25))
    stretch = 500
    assert first + stretch < rec.t.size
    twin = Stepper(preset("A", airspeed_mps=14.0, theta0_deg=0.0, theta_s_deg=0.0, freq_hz=0.0))
    twin.set_state([rec.beta_dot[first], rec.beta[first], rec.phi_dot[first], rec.phi[first]])
    twin.advance(stretch)
    q = twin.current_state()
    np.testing.assert_allclose([q[1], q[3]], [rec.beta[first + stretch], rec.phi[first + stretch]],
                               rtol=1e-9, atol=1e-12)
    assert (tmp_path / "dashboard.png").stat().st_size > 20_000


def run_async(coro: Any) -> Any:
    """``asyncio.run`` in a thread of its own (playwright's sync API holds this thread's loop)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def _handshake(port: int, **headers: str) -> int:
    """The HTTP status of a WebSocket handshake with these headers (101: accepted)."""
    async def go() -> int:
        try:
            async with websockets.connect(f"ws://127.0.0.1:{port}", additional_headers=headers,
                                          subprotocols=["foxglove.websocket.v1"],
                                          origin=headers.pop("Origin", None)):  # type: ignore[arg-type]
                return 101
        except websockets.InvalidStatus as exc:
            return int(exc.response.status_code)
    return int(run_async(go()))


def _raw_handshake(port: int, host: str) -> int:
    """The status of a WebSocket handshake naming ``host`` (as a rebound DNS name sends it)."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET / HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\n"
                  "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                  "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n"
                  "\r\n".encode())
        return int(s.recv(64).split()[1])


def _http_status(port: int, host: str) -> int:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET / HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
        return int(s.recv(64).split()[1])


def test_only_the_dashboard_and_native_clients_reach_the_live_view() -> None:
    with live_rig("rig.live_allowed_origins:=http://localhost:9") as (probe, ws, http):
        assert _handshake(ws) == 101  # a native client sends no Origin
        assert _handshake(ws, Origin=f"http://127.0.0.1:{http}") == 101  # the dashboard's own
        assert _handshake(ws, Origin="http://localhost:9") == 101  # allowed by the user
        assert _handshake(ws, Origin="http://evil.example") == 403
        assert _handshake(ws, Origin=f"http://127.0.0.1:{http + 1}") == 403
        assert _raw_handshake(ws, "evil.example") == 403  # DNS rebinding
        assert _raw_handshake(ws, f"evil.example:{ws}") == 403
        assert _raw_handshake(ws, f"localhost:{ws}") == 101
        assert _http_status(http, f"127.0.0.1:{http}") == 200
        assert _http_status(http, f"localhost:{http}") == 200
        for host in ("evil.example", f"127.0.0.1.evil.example:{http}", f"evil.example:{http}"):
            assert _http_status(http, host) == 403, host

        async def too_much() -> tuple[int, int]:
            clients = [await websockets.connect(f"ws://127.0.0.1:{ws}") for _ in range(16)]
            try:
                status = 101
                try:
                    async with websockets.connect(f"ws://127.0.0.1:{ws}"):
                        pass
                except websockets.InvalidStatus as exc:
                    status = int(exc.response.status_code)
                await clients[0].send("x" * (100 << 10))  # over the 64 KiB frame bound
                try:
                    while True:
                        await asyncio.wait_for(clients[0].recv(), 10)
                except websockets.ConnectionClosed as exc:
                    code = exc.rcvd.code if exc.rcvd else -1
                return status, code
            finally:
                for c in clients:
                    await c.close()
        assert run_async(too_much()) == (503, 1009)

        idle = [socket.create_connection(("127.0.0.1", http)) for _ in range(40)]
        for s in idle:
            s.sendall(b"GET / HTTP/1.1\r\n")  # half a request, then nothing
        refused = socket.create_connection(("127.0.0.1", http), timeout=10)
        assert refused.recv(16) == b""  # over the cap: closed unanswered
        for s in idle:  # each idle one is closed by the server within its timeout
            s.settimeout(30)
            assert s.recv(16) == b""
        for s in (*idle, refused):
            s.close()
        assert _http_status(http, f"127.0.0.1:{http}") == 200
        assert probe.spin_until(lambda: len(probe.joints) > 100, 10)  # the rig ran on


def test_a_page_from_another_site_cannot_steer_the_rig(chromium: Any, tmp_path: Path) -> None:
    page_port = free_port()
    with live_rig(f"rig.live_allowed_origins:=http://localhost:{page_port}") as (_, ws, http):
        (tmp_path / "index.html").write_text(
            "<script>const ws = new WebSocket('ws://127.0.0.1:" + str(ws) + "', "
            "['foxglove.sdk.v1']); ws.onopen = () => { window.result = 'open'; };"
            "ws.onclose = () => { window.result = window.result || 'refused'; };</script>")
        server = subprocess.Popen([sys.executable, "-m", "http.server", str(page_port),
                                   "--bind", "127.0.0.1", "--directory", str(tmp_path)],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            assert wait_for_port(page_port)
            results = {}
            for origin in (f"http://127.0.0.1:{page_port}", f"http://localhost:{page_port}",
                           f"http://127.0.0.1:{http}"):
                page = chromium.new_page()
                page.goto(origin + "/")
                if origin.endswith(str(page_port)):
                    page.wait_for_function("window.result !== undefined", timeout=15000)
                    results[origin] = page.evaluate("window.result")
                else:  # the dashboard itself connects
                    page.wait_for_function("window.dashboard.connected", timeout=15000)
                    results[origin] = "open"
                page.close()
        finally:
            server.terminate()
            server.wait()
    assert results == {f"http://127.0.0.1:{page_port}": "refused",
                       f"http://localhost:{page_port}": "open",
                       f"http://127.0.0.1:{http}": "open"}


def wait_for_port(port: int, timeout_s: float = 15.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return True
        time.sleep(0.05)
    return False


class LiveClient:
    """A Foxglove-protocol client in a thread of its own: it keeps every text message, and
    sends when asked (while the test drives ROS in this thread)."""

    def __init__(self, port: int) -> None:
        self.texts: list[dict[str, Any]] = []
        self._loop = asyncio.new_event_loop()
        self._ws: Any = None
        self._ready = concurrent.futures.Future[None]()
        self._thread = threading.Thread(target=self._loop.run_until_complete,
                                        args=(self._run(port),), daemon=True)
        self._thread.start()
        self._ready.result(timeout=20)

    async def _run(self, port: int) -> None:
        async with websockets.connect(f"ws://127.0.0.1:{port}",
                                      subprotocols=["foxglove.sdk.v1"]) as ws:
            self._ws = ws
            self._ready.set_result(None)
            with contextlib.suppress(websockets.ConnectionClosed):
                async for frame in ws:
                    if isinstance(frame, str):
                        self.texts.append(json.loads(frame))

    def send(self, message: dict[str, Any]) -> None:
        asyncio.run_coroutine_threadsafe(self._ws.send(json.dumps(message)), self._loop).result(10)

    def values(self, name: str) -> list[object]:
        """Every value of ``name`` the server has sent, asked for or not, in order."""
        return [p["value"] for m in self.texts if m.get("op") == "parameterValues"
                for p in m["parameters"] if p["name"] == name]

    def close(self) -> None:
        """Close, and wait for the thread: its loop ends with the connection (before the
        close coroutine's own future would be resolved)."""
        asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop)
        self._thread.join(timeout=20)
        assert not self._thread.is_alive()


def test_every_door_answers_with_the_same_parameters_and_announces_each_change(
        tmp_path: Path) -> None:
    """U set from the live view is what ROS GetParameters says; θ0 set over ROS reaches the
    live view unasked; a volatile depth-10 subscriber (the tutorials' QoS) gets the config on
    subscribing and after each change; the bag says where each change took effect."""
    with live_rig("rig.record:=true", f"rig.bag_dir:={tmp_path}", "rig.bag_name:=doors",
                  "rig.duration_s:=60.0") as (probe, ws, _):
        configs: list[dict[str, Any]] = []
        probe.node.create_subscription(String, "/blade_rig/config",
                                       lambda m: configs.append(json.loads(m.data)), 10)
        assert probe.spin_until(lambda: bool(configs), 10), "a volatile subscriber got nothing"
        assert configs[0]["airspeed_mps"] == 12.0
        client = LiveClient(ws)
        try:
            client.send({"op": "setParameters", "id": "u", "parameters": [
                {"name": "airspeed_mps", "value": 13.5}]})
            assert probe.spin_until(lambda: 13.5 in client.values("airspeed_mps"), 10)
            got = probe.call(GetParameters, "/rig_node/get_parameters",
                             GetParameters.Request(names=["airspeed_mps"]))
            assert got.values[0].double_value == 13.5  # rclpy's store: the one path
            assert probe.spin_until(lambda: configs[-1]["airspeed_mps"] == 13.5, 10)
            done = probe.call(SetParameters, "/rig_node/set_parameters", SetParameters.Request(
                parameters=[Parameter("theta0_deg", value=0.5).to_parameter_msg()]))
            assert done.results[0].successful
            assert probe.spin_until(lambda: 0.5 in client.values("theta0_deg"), 10)
            assert probe.spin_until(lambda: configs[-1]["theta0_deg"] == 0.5, 10)
        finally:
            client.close()
        assert probe.spin_until(lambda: probe.latest_diag().get("airspeed_mps") == "13.5", 10)
    summary = summarize(load_recording(tmp_path / "doors"), lyapunov=False)
    changes = [c for _, c in summary.parameter_changes]
    assert changes == [{"airspeed_mps": 13.5}, {"theta0_deg": 0.5}]
    times = [t for t, _ in summary.parameter_changes]
    assert 0 < times[0] <= times[1] < 60.0
    assert any("parameters changed during the run" in w for w in summary.warnings)


SIDE_VIEW = """() => {
  const svg = document.getElementById('side-view');
  const angle = (id) => Number(document.getElementById(id).getAttribute('transform')
    .match(/rotate\\(([-\\d.e+]+)/)[1]);
  return svg.dataset.stamp === undefined ? null : { stamp: svg.dataset.stamp,
    flap: angle('flap-blade'), servo: angle('servo-frame'), section: angle('section'),
    needle: angle('gap-needle') };
}"""


def test_the_dashboards_side_view_draws_the_joints_of_its_stamp(chromium: Any,
                                                                 tmp_path: Path) -> None:
    with live_rig("case:=C", "theta0_deg:=2.0", "theta_s_deg:=2.0", "freq_hz:=8.0",
                  "rig.record:=true", f"rig.bag_dir:={tmp_path}",
                  "rig.bag_name:=side") as (_, _, http_port):
        page = chromium.new_page(viewport={"width": 1200, "height": 1000})
        page.goto(f"http://127.0.0.1:{http_port}/")
        drawn = []
        for _k in range(3):  # three pictures of three stamps: it moves with the state
            known = {d["stamp"] for d in drawn}
            page.wait_for_function(f"({SIDE_VIEW})() !== null && !{sorted(known)!r}"
                                   f".includes(({SIDE_VIEW})().stamp)", timeout=20000)
            drawn.append(page.evaluate(SIDE_VIEW))
        page.screenshot(path=str(tmp_path / "side.png"))
        page.close()
    joints, pitch = {}, {}
    for m in Bag(tmp_path / "side").messages(["/joint_states", "/pitch/applied"]):
        js = cdr.decode(m.data, cdr.JOINT_STATE)
        stamp = str(js.header.stamp.sec * 1_000_000_000 + js.header.stamp.nanosec)
        (joints if m.topic == "/joint_states" else pitch)[stamp] = list(js.position)
    deg = 180 / math.pi
    for d in drawn:  # SVG turns clockwise on screen: nose up +θ, the tip up −β
        beta, phi = joints[d["stamp"]]
        assert d["flap"] == pytest.approx(-beta * deg, abs=1e-9)
        assert d["servo"] == pytest.approx(pitch[d["stamp"]][0] * deg, abs=1e-9)
        assert d["section"] == pytest.approx(phi * deg, abs=1e-9)
        assert d["needle"] == pytest.approx(max(-80, min(80, 20 * phi * deg)), abs=1e-9)
    assert len({(d["flap"], d["section"]) for d in drawn}) == 3
    assert (tmp_path / "side.png").stat().st_size > 20_000
