"""The one spin loop of the package's ROS processes (rig, controller, recorder)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError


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
