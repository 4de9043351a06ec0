"""Real rclpy across processes: start ``rig_node`` in a child on its own domain, probe it here."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from blade_rig_sim.testing.domains import Lease, lease

REPO = Path(__file__).resolve().parent.parent
#: The domains the running test leased (:mod:`blade_rig_sim.testing.domains`), released when
#: it ends (tests/conftest.py): two pytest processes or xdist workers never share one.
LEASES: list[Lease] = []
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10000, reliability=ReliabilityPolicy.BEST_EFFORT)


def next_domain() -> int:
    """A ROS domain of the running test's own, leased until the test ends."""
    held = lease()
    LEASES.append(held)
    return held.domain


def release_domains() -> None:
    """Give back every domain the test leased."""
    while LEASES:
        LEASES.pop().release()


@dataclass
class Probe:
    """A node in this process on the rig's domain, recording what the rig publishes."""

    context: Context
    node: Node
    executor: SingleThreadedExecutor
    joints: list[JointState] = field(default_factory=list)
    diagnostics: list[dict[str, str]] = field(default_factory=list)
    levels: list[int] = field(default_factory=list)

    def spin_until(self, cond: Callable[[], bool], timeout: float = 20.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if cond():
                return True
        return False

    def spin_until_acted(self, send: Callable[[], None], cond: Callable[[], bool],
                         timeout: float = 20.0, every: int = 25) -> bool:
        """Spin until ``cond()``, calling ``send()`` first and every ``every`` spins since.

        Our writers see the rig's readers before those readers know our writers, and the rig's
        command readers are best effort: what arrives before that is dropped, never repaired.
        So a command sent once may be lost; sent until the rig has acted on it, it is not.
        """
        spins = [0]

        def sent_and(cond_now: Callable[[], bool]) -> bool:
            if cond_now():
                return True
            if spins[0] % every == 0:
                send()
            spins[0] += 1
            return False

        return self.spin_until(lambda: sent_and(cond), timeout)

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def publisher(self, msg_type: Any, topic: str) -> Any:
        pub = self.node.create_publisher(msg_type, topic, QoSProfile(
            depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        assert self.spin_until(lambda: pub.get_subscription_count() > 0), f"no match on {topic}"
        return pub

    def call(self, srv_type: Any, name: str, request: Any) -> Any:
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=20.0), f"no service {name}"
        future = client.call_async(request)
        assert self.spin_until(future.done), f"{name} did not answer"
        return future.result()

    def latest_diag(self, timeout: float = 5.0) -> dict[str, str]:
        n = len(self.diagnostics)
        assert self.spin_until(lambda: len(self.diagnostics) > n, timeout), "no diagnostics"
        return self.diagnostics[-1]


@contextmanager
def rig(
    *params: str, config: Path | None = None
) -> Iterator[tuple[subprocess.Popen[str], Probe]]:
    """Run ``rig_node`` with ``-p name:=value`` overrides; yield (process, probe).

    The probe subscribes reliably when the rig is asked for ``rig.qos:=reliable`` (so that a
    test can count every message), best effort otherwise."""
    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    args = [sys.executable, "-m", "blade_rig_sim.ros.node", "--ros-args",
            "--params-file", str(config or REPO / "config/rig.yaml")]
    for p in params:
        args += ["-p", p]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    probe = Probe(context=context, node=node, executor=executor)
    qos = RELIABLE if "rig.qos:=reliable" in params else BEST_EFFORT
    node.create_subscription(JointState, "/joint_states", probe.joints.append, qos)

    def on_diag(msg: DiagnosticArray) -> None:
        probe.diagnostics.append({kv.key: kv.value for kv in msg.status[0].values})
        probe.levels.append(int.from_bytes(msg.status[0].level, "little")
                            if isinstance(msg.status[0].level, bytes) else int(msg.status[0].level))

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    try:
        yield proc, probe
    finally:
        stop(proc)
        executor.remove_node(node)  # the node goes while its executor and context still stand
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def stop(proc: subprocess.Popen[str], grace_s: float = 10.0) -> int:
    """SIGINT ``proc`` (the rig ends cleanly on it), SIGKILL it after ``grace_s``; its status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def stamp_s(msg: JointState) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
