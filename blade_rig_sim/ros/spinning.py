"""The one spin loop and the one process lifecycle of the package's ROS processes (rig,
controller, recorder)."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from blade_rig_sim.errors import BladeRigError

NodeT = TypeVar("NodeT", bound=Node)


def spin_until_shutdown(executor: Any, done: Callable[[], bool] = lambda: False) -> None:
    """Spin until rclpy's SIGINT/SIGTERM handlers shut the context down, or ``done()``.

    ``EventsExecutor.spin()`` does not return on shutdown in rclpy 7.1.6, hence ``spin_once``;
    a publish that races the shutdown raises RCLError, which ends the loop instead of failing.
    """
    while rclpy.ok() and not done():
        try:
            executor.spin_once(timeout_sec=0.1)
        except RCLError:
            if rclpy.ok():
                raise
            break


DISCOVERY_RANGE = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def keep_discovery_local(name: str) -> None:
    """Unless the user chose otherwise, ROS discovery stays on this machine: every node on a
    graph can set the rig's parameters and publish on its topics, so the graph is not opened to
    the network by default. Says so, once, on stderr."""
    if DISCOVERY_RANGE not in os.environ:
        os.environ[DISCOVERY_RANGE] = "LOCALHOST"
        print(f"{name}: ROS discovery kept on this machine ({DISCOVERY_RANGE}=LOCALHOST); "
              f"set {DISCOVERY_RANGE}=SUBNET to open it to the network", file=sys.stderr)


def run_node(
    name: str, args: Sequence[str], make: Callable[[], NodeT], *,
    done: Callable[[NodeT], bool] = lambda node: False,
    on_exit: Callable[[NodeT], None] = lambda node: None,
) -> int:
    """A ROS process: ``rclpy.init(args)``, build the node, spin it on an ``EventsExecutor``
    (the best 1 kHz executor here) until shutdown or ``done(node)``, then ``on_exit(node)``,
    destroy it and shut rclpy down. A :class:`BladeRigError` while building or running (a
    refused parameter, a bag that exists) is printed as one line, ``NAME: problem``, and gives
    exit status 2."""
    from rclpy.experimental import EventsExecutor

    keep_discovery_local(name)
    rclpy.init(args=list(args))
    node: NodeT | None = None
    try:
        node = make()
        executor = EventsExecutor()
        executor.add_node(node)
        built = node
        spin_until_shutdown(executor, lambda: done(built))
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
    return 0
