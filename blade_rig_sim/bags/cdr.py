"""Exact CDR bytes of the rig's messages, built with the rosbags type store (no rclpy).

The rig records what it publishes without a DDS round trip; ``rclpy.serialize_message`` is not
used because it can append junk bytes to a JointState (ROS-STACK.md §6).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rosbags.serde import SerdeError

from blade_rig_sim.bags.writer import TYPESTORE
from blade_rig_sim.errors import BagError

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
    """A message from its CDR bytes; a damaged one is a :class:`BagError`."""
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except (SerdeError, KeyError) as exc:
        raise BagError(f"a {msgtype} message cannot be decoded ({exc})") from None


def _u32(data: bytes, offset: int) -> int:
    return int.from_bytes(data[offset:offset + 4], "little")


def _joint_state_layout(data: bytes) -> tuple[int, tuple[int, int, int]] | None:
    """(entries, offsets of position, velocity, effort) of a little-endian JointState CDR with
    equally long arrays, or None. Offsets are absolute (after the 4-byte encapsulation)."""
    if len(data) < 24 or data[1] != 1:  # CDR_LE
        return None

    def align(o: int, a: int) -> int:
        return 4 + -(-(o - 4) // a) * a

    o = 4 + 8  # stamp
    o += 4 + _u32(data, o)  # frame_id
    o = align(o, 4)
    names = _u32(data, o)
    o += 4
    for _ in range(names):
        o = align(o, 4)
        o += 4 + _u32(data, o)
    offsets = []
    counts = []
    for _ in range(3):
        o = align(o, 4)
        counts.append(_u32(data, o))
        o = align(o + 4, 8)
        offsets.append(o)
        o += 8 * counts[-1]
    if len(set(counts)) != 1 or o > len(data):
        return None
    return counts[0], (offsets[0], offsets[1], offsets[2])


def decode_joint_states(datas: Sequence[bytes] | np.ndarray) -> dict[str, np.ndarray]:
    """Stamps [s] and the position, velocity, effort arrays (n, k) of many JointStates.

    Messages of one topic share one layout (same names), so a batch is read as one
    (n, length) byte matrix (``datas`` may already be one); anything irregular falls back to
    the rosbags decoder.
    """
    if isinstance(datas, np.ndarray):
        raw = datas
    elif datas and all(len(d) == len(datas[0]) for d in datas):
        raw = np.frombuffer(b"".join(datas), dtype=np.uint8).reshape(len(datas), -1)
    else:
        raw = None
    layout = _joint_state_layout(raw[0].tobytes()) if raw is not None and len(raw) else None
    if raw is not None and layout is not None:
        k, offsets = layout
        stamp = np.ascontiguousarray(raw[:, 4:12]).view("<u4")
        t = stamp[:, 0].astype(np.float64) + stamp[:, 1] * 1e-9
        cols = [np.ascontiguousarray(raw[:, off:off + 8 * k]).view("<f8") for off in offsets]
        return {"t": t, "position": cols[0], "velocity": cols[1], "effort": cols[2]}
    rows = [r.tobytes() for r in raw] if raw is not None else list(datas)
    msgs = [decode(d, JOINT_STATE) for d in rows]
    return {
        "t": np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]),  # type: ignore[attr-defined]
        "position": np.array([m.position for m in msgs]),  # type: ignore[attr-defined]
        "velocity": np.array([m.velocity for m in msgs]),  # type: ignore[attr-defined]
        "effort": np.array([m.effort for m in msgs]),  # type: ignore[attr-defined]
    }
