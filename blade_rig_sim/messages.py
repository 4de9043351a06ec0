"""Exact CDR bytes of the rig's messages, built with the rosbags type store (no rclpy).

The rig records what it publishes without a DDS round trip; ``rclpy.serialize_message`` is not
used because it can append junk bytes to a JointState (ROS-STACK.md §6).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from blade_rig_sim.bagio import TYPESTORE

JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"

_T = TYPESTORE.types
_Time = _T["builtin_interfaces/msg/Time"]
_Header = _T["std_msgs/msg/Header"]
_JointState = _T[JOINT_STATE]
_Clock = _T[CLOCK]
_Float64 = _T[FLOAT64]
_Float64MultiArray = _T[FLOAT64_ARRAY]
_Layout = _T["std_msgs/msg/MultiArrayLayout"]


def joint_state(
    sec: int, nanosec: int, names: Sequence[str], position: Sequence[float],
    velocity: Sequence[float], effort: Sequence[float],
) -> bytes:
    msg = _JointState(
        header=_Header(stamp=_Time(sec=sec, nanosec=nanosec), frame_id=""), name=list(names),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64))
    return bytes(TYPESTORE.serialize_cdr(msg, JOINT_STATE))


def clock(sec: int, nanosec: int) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(_Clock(clock=_Time(sec=sec, nanosec=nanosec)), CLOCK))


def float64(value: float) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(_Float64(data=float(value)), FLOAT64))


def float64_array(values: Sequence[float]) -> bytes:
    msg = _Float64MultiArray(layout=_Layout(dim=[], data_offset=0),
                             data=np.asarray(values, dtype=np.float64))
    return bytes(TYPESTORE.serialize_cdr(msg, FLOAT64_ARRAY))


def decode(data: bytes, msgtype: str) -> object:
    return TYPESTORE.deserialize_cdr(data, msgtype)
