"""QoS profiles shared by the ROS adapters (node, recorder, replay)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from blade_rig_sim import protocol
from blade_rig_sim.bags.metadata import QosDict

__all__ = ["ANY_STREAM", "COMMANDS", "FRESHEST", "LATCHED", "RECORDING_DEPTH", "RELIABLE_STREAM",
           "as_metadata", "from_metadata", "profile", "subscription_qos"]


def profile(qos: protocol.Qos) -> QoSProfile:
    """The rclpy profile of a protocol QoS.

    Parameters
    ----------
    qos : Qos
        The protocol's QoS.
    """
    return QoSProfile(depth=qos.depth, reliability=ReliabilityPolicy[qos.reliability.upper()],
                      durability=DurabilityPolicy[qos.durability.upper()])


#: Late joiners still get the last message: the run's configuration.
LATCHED = profile(protocol.LATCHED_QOS)
#: Command subscriptions take every publisher: best effort matches reliable and best-effort
#: publishers alike (a reliable subscription would refuse a best-effort controller), and the
#: history is deep enough for a second of 1 kHz commands to wait out a stall of the rig's loop.
#: On loopback nothing is lost in practice (counted in the tests).
COMMANDS = profile(protocol.COMMAND_QOS)
#: The rig's events, and the example controller's answers (a second of history at 1 kHz).
RELIABLE_STREAM = profile(protocol.EVENT_QOS)
#: A free-running controller's view of the state, and its answers: the freshest few, best
#: effort. A controller that falls behind is handed the newest states and its latency stays
#: bounded; with a deep reliable queue it would answer ever older ones, a loop delay that grows
#: until the loop is unstable (seen: p50 38 ms with one core busy). A lost answer is a period
#: in which the rig holds the last command.
FRESHEST = QoSProfile(depth=4, reliability=ReliabilityPolicy.BEST_EFFORT)
#: History of a recorder's subscriptions and a replay's publishers: 10 s of a 1 kHz topic,
#: 2.5 s of one replayed at rate 4, for a recorder that stalls or trails (a depth of 1000 lost
#: 1.8 % of a rate-4 replay on a loaded machine). Memory is taken as samples come, not up front.
RECORDING_DEPTH = 10_000
#: Receive anything, whatever the publisher offers.
ANY_STREAM = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)


def _time(duration: Any) -> dict[str, int]:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def as_metadata(qos: QoSProfile) -> QosDict:
    """A profile in rosbag2's version-9 ``offered_qos_profiles`` form.

    Parameters
    ----------
    qos : rclpy.qos.QoSProfile
        The rclpy profile.
    """
    return {
        "history": qos.history.name.lower(), "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(), "durability": qos.durability.name.lower(),
        "deadline": _time(qos.deadline), "lifespan": _time(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _time(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def _every(profiles: Sequence[QosDict], key: str, value: str) -> bool:
    return bool(profiles) and all(p.get(key) == value for p in profiles)


def _durability(profiles: Sequence[QosDict]) -> DurabilityPolicy:
    """Transient-local (latched) when every publisher offers it, as rosbag2 decides."""
    return (DurabilityPolicy.TRANSIENT_LOCAL if _every(profiles, "durability", "transient_local")
            else DurabilityPolicy.VOLATILE)


def subscription_qos(offered: Sequence[QosDict], depth: int) -> QoSProfile:
    """What a recorder subscribes with (rosbag2's adaptation).

    Reliable if every publisher offers reliable, best effort otherwise; latched as
    ``_durability``.

    Parameters
    ----------
    offered : sequence of dict
        The profiles the publishers offer.
    depth : int
        The history depth.
    """
    reliable = _every(offered, "reliability", "reliable")
    return QoSProfile(
        depth=depth, durability=_durability(offered),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT)


def from_metadata(profiles: Sequence[QosDict], depth: int) -> QoSProfile:
    """What a player offers for a recorded topic.

    Reliable, latched as the recording's publishers were, as ``ros2 bag play`` does.

    Parameters
    ----------
    profiles : sequence of dict
        The profiles the recorded publishers offered.
    depth : int
        The history depth to offer.
    """
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=_durability(profiles))
