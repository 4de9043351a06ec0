"""Exact CDR bytes of the rig's messages, built with the rosbags type store (no rclpy).

The rig records what it publishes without a DDS round trip; ``rclpy.serialize_message`` is not
used because it can append junk bytes to a JointState (ROS-STACK.md §6). The JointStates it
records at every step are packed by one precompiled :class:`struct.Struct` per shape (names
and array lengths), some 30× faster than the type store and the same bytes (tested against
it).
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.serde import SerdeError

from blade_rig_sim.bags.writer import TYPESTORE
from blade_rig_sim.errors import BagError

__all__ = ["CLOCK", "FLOAT64", "FLOAT64_ARRAY", "JOINT_STATE", "STRING", "JointLayout", "clock",
           "decode", "decode_joint_states", "float64", "float64_array", "joint_state",
           "joint_state_layout", "string"]


JOINT_STATE = "sensor_msgs/msg/JointState"
CLOCK = "rosgraph_msgs/msg/Clock"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
STRING = "std_msgs/msg/String"

_T = TYPESTORE.types
_Float64 = _T[FLOAT64]
_Float64MultiArray = _T[FLOAT64_ARRAY]
_Layout = _T["std_msgs/msg/MultiArrayLayout"]
_String = _T[STRING]


_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little-endian
_CLOCK = struct.Struct("<4siI")  # rosgraph_msgs/Clock: the stamp alone


def _u32_bytes(value: int) -> bytes:
    return value.to_bytes(4, "little")


@functools.lru_cache(maxsize=64)
def _joint_state_layout(
    names: tuple[str, ...], counts: tuple[int, int, int]
) -> tuple[struct.Struct, tuple[bytes, bytes, bytes, bytes]]:
    """A JointState with these names, an empty frame_id and these array lengths.

    A struct whose fields are the stamp and the three arrays, and the constant bytes before each of
    them (encapsulation; frame_id, names and the first count; each further count), padding included.
    CDR aligns from the end of the 4-byte encapsulation header.
    """
    fmt, consts = ["<"], []
    block, offset = bytearray(_ENCAPSULATION), 0  # offsets count from after it

    def put(data: bytes, align: int = 1) -> None:
        nonlocal offset
        gap = -offset % align
        block.extend(bytes(gap) + data)
        offset += gap + len(data)

    def field(code: str, size: int) -> None:
        nonlocal offset
        fmt.append(f"{len(block)}s{code}")
        consts.append(bytes(block))
        block.clear()
        offset += size

    field("iI", 8)  # stamp: sec, nanosec
    put(_u32_bytes(1) + b"\x00")  # frame_id "": its length with the NUL, the NUL
    put(_u32_bytes(len(names)), 4)
    for name in names:
        text = name.encode("utf-8") + b"\x00"
        put(_u32_bytes(len(text)) + text, 4)
    for count in counts:
        put(_u32_bytes(count), 4)
        if count:  # (an empty array is not aligned)
            put(b"", 8)
        field(f"{count}d", 8 * count)
    return struct.Struct("".join(fmt)), (consts[0], consts[1], consts[2], consts[3])


def joint_state(
    sec: int, nanosec: int, names: Sequence[str], position: Sequence[float],
    velocity: Sequence[float], effort: Sequence[float],
) -> bytes:
    """A JointState's CDR (header stamp, empty frame_id).

    Parameters
    ----------
    sec : int
        Whole seconds of the header stamp.
    nanosec : int
        Nanoseconds past ``sec``.
    names : sequence of str
        The joint names.
    position : sequence of float
        One position per name (or none).
    velocity : sequence of float
        One velocity per name (or none).
    effort : sequence of float
        One effort per name (or none).
    """
    layout, (c0, c1, c2, c3) = _joint_state_layout(
        tuple(names), (len(position), len(velocity), len(effort)))
    return layout.pack(c0, sec, nanosec, c1, *position, c2, *velocity, c3, *effort)


def clock(sec: int, nanosec: int) -> bytes:
    """The CDR of a ``rosgraph_msgs/msg/Clock`` at ``sec`` [s] + ``nanosec`` [ns].

    Parameters
    ----------
    sec : int
        Whole seconds.
    nanosec : int
        Nanoseconds past ``sec``.
    """
    """The CDR of a ``rosgraph_msgs/msg/Clock`` at ``sec`` [s] + ``nanosec`` [ns]."""
    return _CLOCK.pack(_ENCAPSULATION, sec, nanosec)


def float64(value: float) -> bytes:
    """The CDR of a ``std_msgs/msg/Float64``.

    Parameters
    ----------
    value : float
        The message's ``data``.
    """
    """The CDR of a ``std_msgs/msg/Float64``."""
    return bytes(TYPESTORE.serialize_cdr(_Float64(data=float(value)), FLOAT64))


def float64_array(values: Sequence[float]) -> bytes:
    """The CDR of a ``std_msgs/msg/Float64MultiArray`` with an empty layout.

    Parameters
    ----------
    values : sequence of float
        The message's ``data``.
    """
    """The CDR of a ``std_msgs/msg/Float64MultiArray`` with an empty layout."""
    msg = _Float64MultiArray(layout=_Layout(dim=[], data_offset=0),
                             data=np.asarray(values, dtype=np.float64))
    return bytes(TYPESTORE.serialize_cdr(msg, FLOAT64_ARRAY))


def string(text: str) -> bytes:
    """The CDR of a ``std_msgs/msg/String``.

    Parameters
    ----------
    text : str
        The message's ``data``.
    """
    """The CDR of a ``std_msgs/msg/String``."""
    return bytes(TYPESTORE.serialize_cdr(_String(data=text), STRING))


def decode(data: bytes, msgtype: str) -> object:
    """A message from its CDR bytes; a damaged one is a :class:`~blade_rig_sim.errors.BagError`.

    Parameters
    ----------
    data : bytes
        The message's CDR bytes.
    msgtype : str
        Its type, as ``pkg/msg/Type``.
    """
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except (SerdeError, KeyError) as exc:
        raise BagError(f"a {msgtype} message cannot be decoded ({exc})") from None


def _u32(data: bytes, offset: int) -> int:
    return int.from_bytes(data[offset:offset + 4], "little")


@dataclass(frozen=True)
class JointLayout:
    """Where the fields of one little-endian JointState CDR are.

    Offsets are absolute, after the 4-byte encapsulation header.
    """

    names: tuple[str, ...]
    names_span: tuple[int, int]  # the bytes from the name count to the last name
    counts: tuple[int, int, int]  # entries of position, velocity, effort
    offsets: tuple[int, int, int]


def joint_state_layout(data: bytes) -> JointLayout | None:
    """The layout of a JointState CDR, or None for anything irregular.

    Irregular: big-endian, a length past the end, names that are not UTF-8.

    Parameters
    ----------
    data : bytes
        A JointState's CDR bytes.
    """
    if len(data) < 24 or data[1] != 1:  # CDR_LE
        return None

    def align(o: int, a: int) -> int:
        return 4 + -(-(o - 4) // a) * a

    o = 4 + 8  # stamp
    o += 4 + _u32(data, o)  # frame_id
    o = align(o, 4)
    span_start = o
    count = _u32(data, o)
    o += 4
    if count > len(data):
        return None
    names = []
    for _ in range(count):
        o = align(o, 4)
        size = _u32(data, o)
        if o + 4 + size > len(data) or size == 0:
            return None
        try:
            names.append(data[o + 4:o + 4 + size - 1].decode("utf-8"))
        except UnicodeDecodeError:
            return None
        o += 4 + size
    span = (span_start, o)
    offsets, counts = [], []
    for _ in range(3):
        o = align(o, 4)
        if o + 4 > len(data):
            return None
        counts.append(_u32(data, o))
        o = align(o + 4, 8)
        offsets.append(o)
        o += 8 * counts[-1]
    if o > len(data):
        return None
    return JointLayout(tuple(names), span, (counts[0], counts[1], counts[2]),
                       (offsets[0], offsets[1], offsets[2]))


def _missing(joint: str, names: Sequence[str]) -> BagError:
    have = ", ".join(repr(n) for n in names) if names else "none"
    return BagError(f"no joint {joint!r} (its joints: {have})")


def decode_joint_states(
    datas: Sequence[bytes] | np.ndarray, joints: Sequence[str], *, need_velocity: bool = False
) -> dict[str, np.ndarray]:
    """Decode the named ``joints`` of many JointStates.

    Header stamps [s] and the position, velocity and effort (n, len(joints)) of the named
    ``joints``; velocity and effort are nan where a message has none.

    Messages of one topic share one layout (same names), so a batch is read as one
    (n, length) byte matrix (``datas`` may already be one) when every message has the same
    bytes up to its last name; anything else is decoded one by one with the rosbags decoder.
    A joint a message lacks, a position array shorter than its names, or (``need_velocity``)
    a message without velocities, is a BagError.

    Parameters
    ----------
    datas : sequence of bytes or numpy.ndarray
        The messages' CDR bytes (or one byte matrix of them, one row each).
    joints : sequence of str
        The joints to decode, by name.
    need_velocity : bool, optional
        Refuse a message without velocities.
    """
    if isinstance(datas, np.ndarray):
        raw = datas
    elif datas and all(len(d) == len(datas[0]) for d in datas):
        raw = np.frombuffer(b"".join(datas), dtype=np.uint8).reshape(len(datas), -1)
    else:
        raw = None
    layout = joint_state_layout(raw[0].tobytes()) if raw is not None and len(raw) else None
    if raw is not None and layout is not None:
        a, b = layout.names_span
        if np.all(raw[:, a:b] == raw[0, a:b]):
            out = _columns(raw, layout, joints)
        else:
            out = _decoded([r.tobytes() for r in raw], joints)
    else:
        out = _decoded([r.tobytes() for r in raw] if raw is not None else list(datas), joints)
    if need_velocity and np.isnan(out["velocity"]).any():
        raise BagError("a JointState has no velocity for its joints (β' and φ' are needed)")
    return out


def _columns(raw: np.ndarray, layout: JointLayout, joints: Sequence[str]) -> dict[str, np.ndarray]:
    k = len(layout.names)
    if layout.counts[0] != k:
        raise BagError(f"a JointState has {k} names but {layout.counts[0]} positions")
    index = []
    for joint in joints:
        if joint not in layout.names:
            raise _missing(joint, layout.names)
        index.append(layout.names.index(joint))
    stamp = np.ascontiguousarray(raw[:, 4:12]).view("<u4")
    out = {"t": stamp[:, 0].astype(np.float64) + stamp[:, 1] * 1e-9}
    for field, count, off in zip(("position", "velocity", "effort"), layout.counts,
                                 layout.offsets, strict=True):
        if count == k:
            values = np.ascontiguousarray(raw[:, off:off + 8 * k]).view("<f8")
            out[field] = values[:, index]
        else:
            out[field] = np.full((raw.shape[0], len(joints)), np.nan)
    return out


def _decoded(rows: Sequence[bytes], joints: Sequence[str]) -> dict[str, np.ndarray]:
    n = len(rows)
    out = {"t": np.empty(n), **{f: np.full((n, len(joints)), np.nan)
                                for f in ("position", "velocity", "effort")}}
    for r, data in enumerate(rows):
        msg: Any = decode(data, JOINT_STATE)
        names = list(msg.name)
        if len(msg.position) != len(names):
            raise BagError(f"a JointState has {len(names)} names but {len(msg.position)} "
                           "positions")
        out["t"][r] = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        for j, joint in enumerate(joints):
            if joint not in names:
                raise _missing(joint, names)
            i = names.index(joint)
            out["position"][r, j] = msg.position[i]
            for field in ("velocity", "effort"):
                values = getattr(msg, field)
                if len(values) == len(names):
                    out[field][r, j] = values[i]
    return out
