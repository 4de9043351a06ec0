"""rosbag2's ``metadata.yaml`` (Jazzy, version 9): the types, writing and checked reading.

A bag directory lists its MCAP files in ``relative_file_paths`` (a split bag has several, in
time order) and, per topic, its type, message count and the QoS profiles its publishers
offered (``offered_qos_profiles``: a list of profiles in the version-9 form, names in lower
case, times as ``{sec, nsec}``), which ``ros2 bag play`` offers again: a latched topic stays
latched. A file from outside is hostile until checked: :func:`read_metadata_yaml` gives one
:class:`~blade_rig_sim.errors.BagError` line for anything it cannot use.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.files import read_text

__all__ = ["INFINITE_TIME", "MAX_VERSION", "METADATA_FILE", "BagMetadata", "FileMeta", "QosDict",
           "TopicMeta", "parse_qos", "qos_profile", "qos_yaml", "read_metadata_yaml",
           "write_metadata_yaml"]


METADATA_FILE = "metadata.yaml"
#: The newest rosbag2 metadata version this reader understands (Jazzy writes 9).
MAX_VERSION = 9
#: rosbag2's "infinite" duration (deadline, lifespan, lease) in a profile.
INFINITE_TIME = {"sec": 9223372036, "nsec": 854775807}

#: One offered QoS profile in the version-9 form.
QosDict = dict[str, Any]


def qos_profile(
    *, reliability: str, durability: str, depth: int, history: str = "keep_last",
    liveliness: str = "automatic",
) -> QosDict:
    """A version-9 QoS profile; deadline, lifespan and lease infinite, as publishers leave them.

    Parameters
    ----------
    reliability : str
        ``reliable`` or ``best_effort``.
    durability : str
        ``volatile`` or ``transient_local``.
    depth : int
        The history depth.
    history : str, optional
        ``keep_last`` or ``keep_all``.
    liveliness : str, optional
        ``automatic`` or ``manual_by_topic``.
    """
    return {
        "history": history, "depth": int(depth), "reliability": reliability,
        "durability": durability, "deadline": dict(INFINITE_TIME),
        "lifespan": dict(INFINITE_TIME), "liveliness": liveliness,
        "liveliness_lease_duration": dict(INFINITE_TIME),
        "avoid_ros_namespace_conventions": False,
    }


def qos_yaml(profiles: Sequence[QosDict]) -> str:
    """The profiles as the YAML text that rosbag2 stores in an MCAP channel's metadata.

    Parameters
    ----------
    profiles : sequence of dict
        The offered profiles.
    """
    return yaml.safe_dump(list(profiles), sort_keys=False) if profiles else ""


@dataclass(frozen=True)
class TopicMeta:
    """A topic as ``metadata.yaml`` lists it: name, type, message count, offered QoS."""

    """A topic as ``metadata.yaml`` lists it: name, type, message count, offered QoS."""
    name: str
    type: str
    count: int
    qos: tuple[QosDict, ...] = ()
    type_hash: str = ""


@dataclass(frozen=True)
class FileMeta:
    """A file as ``metadata.yaml`` lists it: its path, time range [ns] and message count."""

    """A file as ``metadata.yaml`` lists it: its path, time range [ns] and message count."""
    path: str  # relative to the bag directory
    start_ns: int
    end_ns: int
    count: int


@dataclass(frozen=True)
class BagMetadata:
    """What a ``metadata.yaml`` says (version, files in order, topics)."""

    version: int
    files: tuple[str, ...]
    topics: tuple[TopicMeta, ...]
    start_ns: int
    duration_ns: int
    message_count: int

    def qos_of(self, topic: str) -> tuple[QosDict, ...]:
        """The QoS profiles recorded for ``topic``; none for a topic the bag does not list.

        Parameters
        ----------
        topic : str
            The topic's name.
        """
        """The QoS profiles recorded for ``topic``; none for a topic the bag does not list."""
        return next((t.qos for t in self.topics if t.name == topic), ())


def write_metadata_yaml(bag: Path, files: Sequence[FileMeta], topics: Sequence[TopicMeta]) -> Path:
    """rosbag2 version-9 ``metadata.yaml`` for the MCAP files of ``bag`` (in order).

    MCAP chunk compression is inside the files (rosbag2 calls it a storage preset), so
    ``compression_format`` stays empty whatever the chunks use.

    Parameters
    ----------
    bag : Path
        The bag directory.
    files : sequence of FileMeta
        Its MCAP files, in order.
    topics : sequence of TopicMeta
        Its topics and their counts.
    """
    used = [f for f in files if f.count] or list(files)
    start = min((f.start_ns for f in used), default=0)
    end = max((f.end_ns for f in used), default=0)
    info: dict[str, Any] = {
        "version": MAX_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [f.path for f in files],
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name, "type": t.type, "serialization_format": "cdr",
                    "offered_qos_profiles": list(t.qos),
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [{
            "path": f.path,
            "starting_time": {"nanoseconds_since_epoch": f.start_ns},
            "duration": {"nanoseconds": max(0, f.end_ns - f.start_ns)},
            "message_count": f.count,
        } for f in files],
        "custom_data": None,
        "ros_distro": "jazzy",
    }
    path = bag / METADATA_FILE
    path.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    return path


def _field(mapping: Mapping[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    value = mapping.get(key)
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise BagError(f"{where}: '{key}' is missing or not a {getattr(kind, '__name__', kind)}")
    return value


def _nanoseconds(mapping: Mapping[str, Any], key: str, inner: str) -> int:
    value = mapping.get(key)
    if not isinstance(value, Mapping):
        return 0
    ns = value.get(inner, 0)
    return int(ns) if isinstance(ns, int) and not isinstance(ns, bool) else 0


def parse_qos(value: object, where: str) -> tuple[QosDict, ...]:
    """Offered profiles, a list (version 9) or a YAML string of one (versions 4–8).

    Parameters
    ----------
    value : object
        The ``offered_qos_profiles`` entry as the file has it.
    where : str
        What the entry belongs to, for the error message.
    """
    if value is None or value in ("", []):
        return ()
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            raise BagError(f"{where}: offered_qos_profiles is not YAML") from None
    if not isinstance(value, list) or not all(isinstance(p, dict) for p in value):
        raise BagError(f"{where}: offered_qos_profiles is not a list of profiles")
    return tuple(dict(p) for p in value)


def read_metadata_yaml(bag: Path) -> BagMetadata | None:
    """The checked ``metadata.yaml`` of a bag directory, or None when it has none.

    Parameters
    ----------
    bag : Path
        The bag directory.
    """
    path = bag / METADATA_FILE
    if not path.exists():
        return None
    where = str(path)
    try:
        doc = yaml.safe_load(read_text(path, "bag metadata"))
    except InputError as exc:
        raise BagError(str(exc)) from None
    except yaml.YAMLError as exc:
        raise BagError(f"{where} is not YAML ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("rosbag2_bagfile_information"), dict):
        raise BagError(f"{where} has no rosbag2_bagfile_information: not a rosbag2 bag")
    info = doc["rosbag2_bagfile_information"]
    version = _field(info, "version", int, where)
    if not 1 <= version <= MAX_VERSION:
        raise BagError(f"{where}: rosbag2 metadata version {version} is not one this reader "
                       f"knows (1–{MAX_VERSION})")
    storage = info.get("storage_identifier")
    if storage != "mcap":
        raise BagError(f"{where}: storage {storage!r} is not supported; only MCAP bags "
                       "(convert with 'ros2 bag convert')")
    files = _field(info, "relative_file_paths", list, where)
    for name in files:
        if not isinstance(name, str) or not name or Path(name).name != name:
            raise BagError(f"{where}: {name!r} is not a file name inside the bag")
    topics = []
    for entry in info.get("topics_with_message_count") or []:
        meta = entry.get("topic_metadata") if isinstance(entry, dict) else None
        if not isinstance(meta, dict):
            raise BagError(f"{where}: a topic entry has no topic_metadata")
        name = _field(meta, "name", str, where)
        count = entry.get("message_count", 0)
        topics.append(TopicMeta(
            name=name, type=str(meta.get("type", "")),
            count=count if isinstance(count, int) and not isinstance(count, bool) else 0,
            qos=parse_qos(meta.get("offered_qos_profiles"), f"{where}: topic {name}"),
            type_hash=str(meta.get("type_description_hash", "") or "")))
    count = info.get("message_count", 0)
    return BagMetadata(
        version=version, files=tuple(files), topics=tuple(topics),
        start_ns=_nanoseconds(info, "starting_time", "nanoseconds_since_epoch"),
        duration_ns=_nanoseconds(info, "duration", "nanoseconds"),
        message_count=count if isinstance(count, int) and not isinstance(count, bool) else 0)
