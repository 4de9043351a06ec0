"""The rig's recording of itself: one room with one job.

Where a bag goes (``rig.bag_name`` the first time, then ``rig-<UTC time>[-n]``), what each
topic was offered (:mod:`blade_rig_sim.protocol`), the real log time of each sample (the
moment it was due: the bag's log times are wall time, its header stamps sim time), the
segments a reset begins, and the run's events as MCAP metadata. A write error (a full disk)
ends the bag, sealed with everything written, and is kept in :attr:`SelfRecording.error`: the
rig runs on without recording.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from blade_rig_sim.bags import cdr
from blade_rig_sim.bags.metadata import QosDict, qos_profile
from blade_rig_sim.bags.writer import BagWriter
from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.files import plain_name
from blade_rig_sim.protocol import (
    BY_NAME,
    COMMAND_TOPICS,
    CONFIG_METADATA,
    EVENTS_METADATA,
    EVENTS_TOPIC,
    RESET_METADATA,
    TOPICS,
)
from blade_rig_sim.rig.parameters import RigSettings

__all__ = ["RECORDED_TOPICS", "SelfRecording", "offered"]


#: What the rig records of itself (published streams and accepted commands).
RECORDED_TOPICS = {t.name: t.type for t in TOPICS if t.recorded}


def offered(topic: str, rig_qos: str) -> tuple[QosDict, ...]:
    """The QoS the node offers on a topic it publishes, as a bag states it.

    None for the commands it takes.

    Parameters
    ----------
    topic : str
        The topic.
    rig_qos : str
        The rig's ``rig.qos`` setting.
    """
    if topic in COMMAND_TOPICS:
        return ()
    q = BY_NAME[topic].qos_for(rig_qos)
    return (qos_profile(reliability=q.reliability, durability=q.durability, depth=q.depth),)


class SelfRecording:
    """The current bag of a rig (or none), written at the log times of the rig's steps.

    Parameters
    ----------
    settings : RigSettings
        The rig's settings (its bag folder, size limit, QoS).
    dt_ns : int
        The step [ns].
    log : callable
        Where a line about the bag goes (the node's logger).
    epoch_ns : callable, optional
        The wall clock a bag's log times start from [ns].
    """

    def __init__(self, settings: RigSettings, dt_ns: int, log: Callable[[str], None],
                 epoch_ns: Callable[[], int] = time.time_ns) -> None:
        self.folder = Path(settings.bag_dir)
        self.name = settings.bag_name
        if self.name:
            plain_name(self.name, "rig.bag_name")
        self.flush_interval_s = settings.flush_interval_s
        self.rig_qos = settings.qos
        self.dt_ns = dt_ns
        self.log = log
        self.epoch_ns = epoch_ns
        self.bag: BagWriter | None = None
        #: Why the last bag stopped by itself ("" while it records, or after a new start).
        self.error = ""
        #: Log time of sim time 0 [ns since the epoch], the last one written, the segment.
        self._base_ns = 0
        self._last_ns = -1
        self.segments = 1
        self._declared: set[str] = set()

    @property
    def active(self) -> bool:
        """Whether a bag is open."""
        return self.bag is not None and not self.bag.closed

    @property
    def messages(self) -> int:
        """Messages written to the current bag."""
        return sum(self.bag.counts.values()) if self.bag is not None else 0

    def _path(self) -> Path:
        if self.name and self.bag is None:
            return self.folder / self.name
        stem = time.strftime("rig-%Y%m%d-%H%M%S", time.gmtime())
        path, n = self.folder / stem, 1
        while path.exists():
            n += 1
            path = self.folder / f"{stem}-{n}"
        return path

    def start(self, step_count: int, config_json: str) -> Path:
        """A new bag, its log times beginning now at ``step_count``; raises BladeRigError.

        Parameters
        ----------
        step_count : int
            The rig's steps so far.
        config_json : str
            The run's configuration, as JSON (a metadata record).
        """
        path = self._path()
        bag = BagWriter(path, flush_interval_s=self.flush_interval_s)
        #: The topics declared: the truth's come with its first message.
        declared = [t for t in RECORDED_TOPICS if not BY_NAME[t].optional]
        for topic in declared:
            bag.add_topic(topic, RECORDED_TOPICS[topic], qos=offered(topic, self.rig_qos))
        self._declared = set(declared)
        bag.add_metadata(CONFIG_METADATA, {"values": config_json})
        self.bag, self.error = bag, ""
        self._base_ns = self.epoch_ns() - step_count * self.dt_ns
        self._last_ns, self.segments = -1, 1
        self.log(f"recording to {path}")
        return path

    def clock_starts(self) -> None:
        """Sim time 0 is now, after anything already written.

        For a rig that held the clock at 0 for its controller.
        """
        self._base_ns = max(self.epoch_ns(), self._last_ns)

    def write(self, topic: str, step_count: int, data: bytes) -> bool:
        """``data`` at the log time of ``step_count``; False when this write ended the bag.

        Parameters
        ----------
        topic : str
            The topic.
        step_count : int
            The step whose log time the message gets.
        data : bytes
            The message's CDR bytes.
        """
        if self.bag is None or self.bag.closed:
            return True
        log_ns = self._base_ns + step_count * self.dt_ns
        self._last_ns = log_ns
        try:
            if topic not in self._declared:
                self.bag.add_topic(topic, RECORDED_TOPICS[topic],
                                   qos=offered(topic, self.rig_qos))
                self._declared.add(topic)
            self.bag.write(topic, log_ns, data)
        except BladeRigError as exc:  # a full disk: the bag is sealed, the rig runs on
            self.error = str(exc)
            return False
        return True

    def write_sample(self, step_count: int, messages: tuple[tuple[str, bytes], ...]) -> bool:
        """A step's sample messages at its log time; False when a write ended the bag.

        Parameters
        ----------
        step_count : int
            The step whose log time the messages get.
        messages : tuple
            (topic, CDR bytes) of each.
        """
        return all(self.write(topic, step_count, data) for topic, data in messages)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """An MCAP metadata record (a write error ends the bag, kept in :attr:`error`).

        Parameters
        ----------
        name : str
            The record's name.
        values : dict
            Its entries.
        """
        if not self.active:
            return
        assert self.bag is not None
        try:
            self.bag.add_metadata(name, values)
        except BladeRigError as exc:
            self.error = str(exc)

    def diverged(self, t_s: float) -> None:
        """Note in the bag's metadata that the run diverged at ``t_s`` [s].

        Parameters
        ----------
        t_s : float
            Sim time of the divergence [s].
        """
        self.metadata(EVENTS_METADATA, {"diverged_at_s": f"{t_s:.6f}"})

    def new_segment(self, event_json: str, t_before_s: float) -> None:
        """Sim time starts again at 0.

        The reset event, at a log time after everything before it, where the new segment's log times
        begin (and a metadata record of it).

        Parameters
        ----------
        event_json : str
            The reset event, as JSON.
        t_before_s : float
            Sim time the previous segment ended at [s].
        """
        if not self.active:
            return
        self.segments += 1
        self._base_ns = max(self.epoch_ns(), self._last_ns + self.dt_ns)
        self.write(EVENTS_TOPIC, 0, cdr.string(event_json))
        self.metadata(f"{RESET_METADATA}_{self.segments - 1}", {
            "log_time_ns": str(self._base_ns), "segment": str(self.segments),
            "t_before_s": f"{t_before_s:.9f}"})

    def close(self) -> str | None:
        """Finalise the bag (file and metadata.yaml).

        A line saying what it holds, or None without a bag. Safe to call twice.
        """
        if self.bag is None or self.bag.closed:
            return None
        try:
            self.bag.close()
        except BladeRigError as exc:
            return str(exc)
        counts = ", ".join(f"{k} {v}" for k, v in self.bag.counts.items())
        return f"bag {self.bag.path} closed: {counts}"
