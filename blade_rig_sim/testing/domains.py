"""ROS domains leased, so that two runs on one machine never share one by accident.

A :class:`Lease` holds an exclusive lock on one file per domain, in a folder of the machine's
temporary directory, for as long as the domain is used; and it is taken only where no DDS
participant is on the domain already, whoever started it. Fast DDS binds the i-th participant
of domain d to UDP port ``7400 + 250 d + 10 + 2 i`` (the RTPS well-known metatraffic unicast
port), so a port among the first :data:`PROBED_PARTICIPANTS` that cannot be bound here means a
participant is there. Two pytest processes, pytest-xdist's workers, the package's own tests and
a user's graph on this machine thus each get a domain of their own.
"""

from __future__ import annotations

import contextlib
import fcntl
import itertools
import os
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from blade_rig_sim.errors import InputError

__all__ = ["DOMAINS", "LOCKS", "PROBED_PARTICIPANTS", "Lease", "lease", "occupied",
           "participant_port"]

#: The domains a lease takes (Fast DDS allows 0–232; 0 is left to the user's own graph).
DOMAINS = range(1, 233)
#: Where the locks are, one file a domain.
LOCKS = Path(tempfile.gettempdir()) / "blade_rig_sim-domains"
#: How many participants of a domain the port check looks for.
PROBED_PARTICIPANTS = 32
_offsets = itertools.count((os.getpid() * 7) % len(DOMAINS))


def participant_port(domain: int, index: int) -> int:
    """The UDP port Fast DDS binds for participant ``index`` of ``domain``.

    Parameters
    ----------
    domain : int
        The ROS domain id.
    index : int
        The participant's number on that domain, from 0.

    Returns
    -------
    int
        ``7400 + 250 domain + 10 + 2 index`` (RTPS: PB + DG d + d1 + PG i).
    """
    return 7400 + 250 * domain + 10 + 2 * index


def occupied(domain: int) -> int | None:
    """The port of a DDS participant already on ``domain`` on this machine, or None.

    Parameters
    ----------
    domain : int
        The ROS domain id.

    Returns
    -------
    int or None
        The first of its participants' ports that cannot be bound here.
    """
    for index in range(PROBED_PARTICIPANTS):
        port = participant_port(domain, index)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", port))  # taken too when a participant binds 0.0.0.0
            except OSError:
                return port
    return None


@dataclass
class Lease:
    """A ROS domain held by this process until :meth:`release` (or the ``with`` block ends)."""

    domain: int
    path: Path
    fd: int

    def release(self) -> None:
        """Give the domain back (safe to call twice)."""
        if self.fd >= 0:
            os.close(self.fd)  # closing the file releases its lock
            self.fd = -1

    def __enter__(self) -> Lease:
        """The lease itself."""
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Release the domain."""
        self.release()


def _try(domain: int) -> tuple[Lease | None, str]:
    """A lease of ``domain``, or None and why it is taken."""
    LOCKS.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(PermissionError):
        LOCKS.chmod(0o1777)  # every user's runs lease from the one folder
    path = LOCKS / f"{domain}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None, f"another run on this machine holds it ({path})"
    port = occupied(domain)
    if port is not None:
        os.close(fd)
        return None, f"a DDS participant is on it (UDP port {port} is bound)"
    return Lease(domain, path, fd), ""


def lease(domain: int | None = None) -> Lease:
    """Lease ``domain``, or the next free one of :data:`DOMAINS`.

    Parameters
    ----------
    domain : int, optional
        The domain wanted; default any free one, the search starting at a place of this
        process's own (so that processes started together spread out).

    Returns
    -------
    Lease
        Held until released.

    Raises
    ------
    InputError
        For a domain outside 0–232 or one that is taken (saying by what), or when every
        domain is taken.
    """
    if domain is not None:
        if not 0 <= domain <= DOMAINS[-1]:
            raise InputError(f"ROS domain {domain} is outside 0–{DOMAINS[-1]}")
        held, why = _try(domain)
        if held is None:
            raise InputError(f"ROS domain {domain} is taken: {why}")
        return held
    start = next(_offsets)
    for k in range(len(DOMAINS)):
        held, _ = _try(DOMAINS[(start + k) % len(DOMAINS)])
        if held is not None:
            return held
    raise InputError(f"every ROS domain {DOMAINS[0]}–{DOMAINS[-1]} is taken on this machine")
