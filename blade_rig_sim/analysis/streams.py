"""A bag's analysed topics read into columns, chunk by chunk.

The JointState topics (the joints, the strips' coefficients, the pitch applied) are decoded as
byte matrices into columns preallocated from the bag's message counts
(:mod:`blade_rig_sim.bags.chunkscan`), so an hour at 1 kHz loads in seconds; the swashplate
law's Ω, the pitch commands and the run's events are kept with their log times.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim import protocol
from blade_rig_sim.bags.cdr import FLOAT64_ARRAY, JOINT_STATE, STRING, decode, decode_joint_states
from blade_rig_sim.bags.chunkscan import MessageBatch, iter_batches
from blade_rig_sim.bags.filesummary import READ_ERRORS
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.errors import BagError
from blade_rig_sim.protocol import EVENTS_TOPIC, STAMPED_COMMAND_TOPIC

__all__ = ["AERO_TOPIC", "JOINT_TOPIC", "MAX_MESSAGE_BYTES", "PITCH_TOPIC", "TRUTH_TOPIC",
           "Streams", "read_streams"]

FloatArray = npt.NDArray[np.float64]
#: The longest message of an analysed topic (a JointState of a hundred joints is 5 KB; one of
#: ten million names, 80 MB, would take gigabytes to decode) [bytes].
MAX_MESSAGE_BYTES = 1 << 20
JOINT_TOPIC, AERO_TOPIC, PITCH_TOPIC = (protocol.JOINT_STATES.name, protocol.AERO.name,
                                        protocol.PITCH_APPLIED.name)
TRUTH_TOPIC = protocol.TRUTH_JOINT_STATES.name
_COMMAND_TOPICS = (protocol.PITCH_COMMAND.name, STAMPED_COMMAND_TOPIC)
_OTHER_TOPICS = (protocol.SWASHPLATE.name, *_COMMAND_TOPICS, EVENTS_TOPIC)


class _Stream:
    """One topic's columns (log time, stamps, values), preallocated from its message count."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.filled = 0
        self.cols: dict[str, npt.NDArray[np.generic]] = {}

    def add(self, log_ns: npt.NDArray[np.int64], part: dict[str, FloatArray]) -> None:
        columns: dict[str, npt.NDArray[np.generic]] = {"log": log_ns, **part}
        n = log_ns.size
        if not self.cols:
            self.cols = {k: np.empty((self.count, *v.shape[1:]), v.dtype)
                         for k, v in columns.items()}
        if self.filled + n > self.count:
            raise BagError("the bag holds more messages than its summary says")
        for k, v in columns.items():
            self.cols[k][self.filled:self.filled + n] = v
        self.filled += n

    def arrays(self) -> dict[str, npt.NDArray[np.generic]]:
        """The columns in log-time order."""
        cols = {k: v[:self.filled] for k, v in self.cols.items()}
        if not cols or np.all(np.diff(cols["log"]) >= 0):
            return cols
        order = np.argsort(cols["log"], kind="stable")
        return {k: v[order] for k, v in cols.items()}


@dataclass
class Streams:
    """What a bag's analysed topics hold: columns by topic, and the events by log time [ns]."""

    joints: dict[str, npt.NDArray[np.generic]]
    aero: dict[str, npt.NDArray[np.generic]]
    pitch: dict[str, npt.NDArray[np.generic]]
    omega: list[tuple[int, float]] = field(default_factory=list)  # (log ns, Ω)
    commands: list[int] = field(default_factory=list)  # log ns of each pitch command
    resets: list[int] = field(default_factory=list)  # log ns of each reset event
    #: (log ns, sim time [s], changes) of each parameters event
    changes: list[tuple[int, float, dict[str, Any]]] = field(default_factory=list)
    #: (log ns, sim time [s], phase, kind) of each fault event
    faults: list[tuple[int, float, str, str]] = field(default_factory=list)


def _rows(batch: MessageBatch) -> list[bytes]:
    return batch.rows if isinstance(batch.rows, list) else [r.tobytes() for r in batch.rows]


def read_streams(bag: Bag, joints: Sequence[str], n_strips: int,
                 source: str) -> tuple[Streams, list[str]]:
    """Decode the JointState topics chunk by chunk into preallocated columns.

    Parameters
    ----------
    bag : Bag
        The bag, opened.
    joints : sequence of str
        The flap and the pitch joint's names in ``source``.
    n_strips : int
        The strips whose coefficients ``/aero/coefficients`` holds.
    source : str
        Where the joints are read: ``/joint_states`` or the truth.

    Returns
    -------
    Streams, list of str
        The columns, the Ω commands, pitch commands and events with their log times; and the
        warnings (a topic of the rig's in another shape is left out, said).
    """
    topics = bag.topics
    wanted = {source: list(joints), AERO_TOPIC: list(protocol.strip_joints(n_strips)),
              PITCH_TOPIC: list(protocol.PITCH_JOINTS)}
    streams = {t: _Stream(topics[t].count) for t in wanted if t in topics
               and topics[t].type == JOINT_STATE}
    warnings: list[str] = []
    out = Streams({}, {}, {})
    dropped: set[str] = set()
    for summary in bag.files:
        try:
            for batch in iter_batches(summary.path, summary.channels,
                                      (*streams, *_OTHER_TOPICS), MAX_MESSAGE_BYTES):
                _take(batch, streams, wanted, out, dropped, warnings, source)
        except READ_ERRORS as exc:
            raise BagError(f"{summary.path} is damaged or truncated ({type(exc).__name__}: "
                           f"{exc}); try 'blade-rig bag repair {bag.path}'") from None
    arrays = {t: s.arrays() for t, s in streams.items() if t not in dropped}
    out.joints = arrays[source]
    out.aero, out.pitch = arrays.get(AERO_TOPIC, {}), arrays.get(PITCH_TOPIC, {})
    return out, warnings


def _take(batch: MessageBatch, streams: dict[str, _Stream], wanted: dict[str, list[str]],
          out: Streams, dropped: set[str], warnings: list[str], source: str) -> None:
    topic = batch.topic
    log = batch.log_time_ns.astype(np.int64)
    if topic in streams:
        if topic in dropped:
            return
        try:
            streams[topic].add(log, decode_joint_states(
                batch.rows, wanted[topic], need_velocity=topic == source))
        except BagError as exc:
            if topic == source:
                raise BagError(f"{source}: {exc}; name the joints with "
                               "--joints flap=NAME,pitch=NAME") from None
            dropped.add(topic)  # the rig's extras, in another shape: the analysis does without
            warnings.append(f"{topic} is not the rig's ({exc}): not used")
    elif topic == protocol.SWASHPLATE.name and batch.msgtype == FLOAT64_ARRAY:
        for t, row in zip(log.tolist(), _rows(batch), strict=True):
            data = decode(row, FLOAT64_ARRAY).data  # type: ignore[attr-defined]
            if len(data) == 3 and np.isfinite(data[2]):
                out.omega.append((t, float(data[2])))
    elif topic in _COMMAND_TOPICS:
        out.commands += log.tolist()
    elif topic == EVENTS_TOPIC and batch.msgtype == STRING:
        for t, row in zip(log.tolist(), _rows(batch), strict=True):
            try:
                event = json.loads(decode(row, STRING).data)  # type: ignore[attr-defined]
            except json.JSONDecodeError:
                continue
            if not isinstance(event, dict):
                continue
            if event.get("event") == "reset":
                out.resets.append(t)
            elif event.get("event") == "parameters" and isinstance(event.get("changes"), dict) \
                    and isinstance(event.get("t_s"), (int, float)):
                out.changes.append((t, float(event["t_s"]), event["changes"]))
            elif event.get("event") == "fault" and event.get("phase") in ("start", "end") \
                    and isinstance(event.get("t_s"), (int, float)) \
                    and isinstance(event.get("kind"), str):
                out.faults.append((t, float(event["t_s"]), event["phase"], event["kind"][:64]))
