"""The one spin loop and the one process lifecycle of the package's ROS processes.

Rig, controller, recorder.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, TypeVar

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.resources import share_file

__all__ = ["DISCOVERY_RANGE", "DRAIN_LIMIT_S", "PROFILE_VARIABLES", "TRANSPORT_PROFILE", "NodeT",
           "Take", "keep_discovery_local", "run_beside", "run_node", "spin_until_shutdown",
           "use_package_profile"]


NodeT = TypeVar("NodeT", bound=Node)


def spin_until_shutdown(executor: Any, done: Callable[[], bool] = lambda: False) -> None:
    """Spin until rclpy's SIGINT/SIGTERM handlers shut the context down, or ``done()``.

    ``EventsExecutor.spin()`` does not return on shutdown in rclpy 7.1.6, hence ``spin_once``;
    a publish that races the shutdown raises RCLError, which ends the loop instead of failing.

    Parameters
    ----------
    executor : object
        The executor.
    done : callable, optional
        Whether to stop spinning.
    """
    while rclpy.ok() and not done():
        try:
            executor.spin_once(timeout_sec=0.1)
        except RCLError:
            if rclpy.ok():
                raise
            break


#: After SIGINT or SIGTERM, a draining node (the recorder) takes what is queued for it until
#: what was sent before the signal is in, for at most DRAIN_LIMIT_S [s]; a second signal ends it.
DRAIN_LIMIT_S = 3.0


class _Signals:
    """SIGINT and SIGTERM, counted, with the wall time [ns] of the first.

    In place of rclpy's handlers, which shut the context down at once and raise KeyboardInterrupt.
    """

    def __init__(self) -> None:
        self.count = 0
        self.first_ns = 0
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, frame: object) -> None:
        if self.count == 0:
            self.first_ns = time.time_ns()
        self.count += 1


#: A drain's one call: take what is queued now; how many were kept, and whether everything
#: sent before the signal is known to be in.
Take = Callable[[], tuple[int, bool]]


def _drain(signals: _Signals, take: Take) -> None:
    """Call ``take()`` until everything sent before the signal is in, at most DRAIN_LIMIT_S.

    Not through the executor: it takes from the queues directly, because the EventsExecutor
    cannot hand a callback the message info (send and receive times) that tells what came
    before the signal. A pause in what arrives does not end it: a reliable sample lost on the
    way is repaired only at the writer's next heartbeat, and samples after it wait for it.
    """
    start = time.monotonic()
    while signals.count < 2 and time.monotonic() - start < DRAIN_LIMIT_S:
        kept, settled = take()
        if settled and not kept:
            return
        if not kept:
            time.sleep(0.01)


DISCOVERY_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
#: Fast DDS reads its default profiles from the file these name (the newer name first).
PROFILE_VARIABLES = ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")
#: The package's Fast DDS profile: quick discovery, and reliable writers that heartbeat every
#: 100 ms so that a lost sample is repaired within the recorder's drain.
TRANSPORT_PROFILE = "config/fastdds_localhost.xml"


def keep_discovery_local(name: str) -> None:
    """Unless the user chose otherwise, ROS discovery stays on this machine.

    Every node on a graph can set the rig's parameters and publish on its topics, so the graph is
    not opened to the network by default. Says so, once, on stderr.

    Parameters
    ----------
    name : str
        The program's name, for its one line.
    """
    if DISCOVERY_RANGE not in os.environ:
        os.environ[DISCOVERY_RANGE] = "LOCALHOST"
        print(f"{name}: ROS discovery kept on this machine ({DISCOVERY_RANGE}=LOCALHOST); "
              f"set {DISCOVERY_RANGE}=SUBNET to open it to the network", file=sys.stderr)


def use_package_profile() -> None:
    """Use the package's Fast DDS profile unless the user names one of their own.

    The profile is :data:`TRANSPORT_PROFILE`, as ``make`` and the tests use it.
    """
    if not any(os.environ.get(v) for v in PROFILE_VARIABLES):
        os.environ[PROFILE_VARIABLES[1]] = str(share_file(TRANSPORT_PROFILE))


def run_node(
    name: str, args: Sequence[str], make: Callable[[], NodeT], *,
    done: Callable[[NodeT], bool] = lambda node: False,
    on_exit: Callable[[NodeT], None] = lambda node: None,
    drain: Callable[[NodeT, int], Take] | None = None,
    status: Callable[[NodeT], int] = lambda node: 0,
) -> int:
    """Run one node as a ROS process; its exit status.

    ``rclpy.init(args)``, build the node, spin it on an ``EventsExecutor`` (the best 1 kHz executor
    here) until shutdown or ``done(node)``, then ``on_exit(node)``, destroy it and shut rclpy down.
    The exit status is ``status(node)`` once it has run (how its work ended).
    A :class:`~blade_rig_sim.errors.BladeRigError` while building or running (a refused parameter, a
    bag that exists) is printed as one line, ``NAME: problem``, and gives exit status 2.

    SIGINT and SIGTERM end the spin between two callbacks, never inside one: rclpy's own
    handlers raise KeyboardInterrupt wherever Python is, and in the rig that was once inside
    the bag writer's chunk flush, which left the recording's last second an empty chunk. With
    ``drain``, ``drain(node, the signal's wall time [ns])`` returns the node's way of taking
    what is queued for it, which ``_drain`` calls until what came before is in, so that nothing
    sent before the signal is lost.

    Parameters
    ----------
    name : str
        The program's name (its error lines start with it).
    args : sequence of str
        ROS arguments.
    make : callable
        Builds the node.
    done : callable, optional
        Whether the node's work is done (the spin ends).
    on_exit : callable, optional
        Runs after the spin, before the node is destroyed.
    drain : callable or None, optional
        The node's way of taking what is queued for it after a signal; None: nothing to drain.
    status : callable, optional
        The exit status, from how the node's work ended.
    """
    from rclpy.experimental import EventsExecutor

    keep_discovery_local(name)
    use_package_profile()
    rclpy.init(args=list(args), signal_handler_options=SignalHandlerOptions.NO)
    signals = _Signals()
    node: NodeT | None = None
    try:
        node = make()
        executor = EventsExecutor()
        executor.add_node(node)
        built = node
        spin_until_shutdown(executor, lambda: done(built) or signals.count > 0)
        if drain is not None and signals.count:
            _drain(signals, drain(built, signals.first_ns))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BladeRigError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0 if node is None else status(node)


def run_beside(make: Callable[[Any], Node | Sequence[Node]], environment: Mapping[str, str],
               keep_going: Callable[[], bool]) -> None:
    """Spin the node (or nodes) ``make(context)`` builds in this process while ``keep_going()``.

    The node joins the graph ``environment`` describes (``ROS_DOMAIN_ID``, the discovery range,
    a log folder; the package's Fast DDS profile unless one is named), set while rclpy and the
    node start and restored after: the bench runs a user's own node beside the rig this way,
    in the user's test process.

    Parameters
    ----------
    make : callable
        Builds the node, or a sequence of nodes, in the context it is given.
    environment : mapping
        The graph's environment variables.
    keep_going : callable
        Whether to spin on.
    """
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    wanted = dict(environment)
    if not any(os.environ.get(v) or wanted.get(v) for v in PROFILE_VARIABLES):
        wanted[PROFILE_VARIABLES[1]] = str(share_file(TRANSPORT_PROFILE))  # as the rig's own
    saved = {k: os.environ.get(k) for k in wanted}
    os.environ.update(wanted)
    try:
        context = Context()
        rclpy.init(context=context, domain_id=int(environment.get("ROS_DOMAIN_ID", "0")),
                   signal_handler_options=SignalHandlerOptions.NO)
        made = make(context)
        nodes = [made] if isinstance(made, Node) else list(made)
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        while keep_going():
            executor.spin_once(timeout_sec=0.05)
    finally:
        for node in nodes:  # each goes while its executor and context still stand
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)

