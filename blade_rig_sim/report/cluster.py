"""The dask.distributed cluster a sweep may run on: connecting to one that can be trusted.

dask's protocol unpickles what the scheduler and workers send, so a scheduler can run code in
this process: :func:`connect` takes one on this machine unless told otherwise, bounds the wait
for whatever answers at the address, and checks that the workers run this version of the
package. :func:`~blade_rig_sim.report.sweeps.run` then spreads a sweep's blocks over it.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from blade_rig_sim.errors import InputError
from blade_rig_sim.network import is_loopback

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["SchedulerTLS", "connect"]


@dataclass(frozen=True, kw_only=True)
class SchedulerTLS:
    """Certificates for a dask cluster that requires TLS (``tls://`` addresses)."""

    ca_file: str
    cert_file: str
    key_file: str


def connect(address: str, *, timeout_s: float = 10.0, allow_remote: bool = False,
            tls: SchedulerTLS | None = None) -> Client:
    """A client of the dask.distributed scheduler at ``address``.

    The address is ``tcp://HOST:PORT``, or ``tls://`` with ``tls``; the client is returned
    once the workers are known to run this version of the package.

    dask's protocol unpickles what the scheduler and workers send: a scheduler can run code in
    this process. Only a trusted one may be used, so an address off this machine is refused
    unless ``allow_remote``. ``timeout_s`` holds whatever answers at the address (dask's own
    timeout does not cover a server that accepts the connection and never speaks dask).

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` or ``tls://HOST:PORT``.
    timeout_s : float
        How long to wait for the scheduler and its workers [s].
    allow_remote : bool
        Whether an address off this machine may be used (a scheduler can run code here).
    tls : SchedulerTLS, optional
        The certificates of a ``tls://`` scheduler.
    """
    import distributed

    scheme, sep, rest = address.partition("://")
    host = rest.rsplit(":", 1)[0] if sep else ""
    if not sep or scheme not in ("tcp", "tls") or not host:
        raise InputError(f"cannot use the dask scheduler at {address!r}: expected "
                         "tcp://HOST:PORT or tls://HOST:PORT")
    if not is_loopback(host) and not allow_remote:
        raise InputError(f"the dask scheduler at {address} is not on this machine; dask can "
                         "run code in this process, so only a scheduler you trust may be used: "
                         "pass --allow-remote-scheduler to use it")
    if (scheme == "tls") != (tls is not None):
        raise InputError("a tls:// scheduler needs --tls-ca, --tls-cert and --tls-key, and "
                         "they go with a tls:// address only")
    dist: Any = distributed  # distributed's API carries no type hints
    security = None if tls is None else dist.Security(
        tls_ca_file=tls.ca_file, tls_client_cert=tls.cert_file, tls_client_key=tls.key_file,
        require_encryption=True)
    dask = _client_within(dist, address, timeout_s, security)
    try:
        versions = dask.run(_package_version)
    except Exception as exc:  # a worker that cannot import the package at all
        dask.close()
        raise InputError(f"the workers of {address} cannot run blade_rig_sim: {exc}") from None
    wrong = {w: v for w, v in versions.items() if v != _package_version()}
    if not versions or wrong:
        dask.close()
        raise InputError(f"the scheduler at {address} has no workers with blade_rig_sim "
                         f"{_package_version()}" + (f" (found {wrong})" if wrong else ""))
    client: Client = dask
    return client


def _client_within(dist: Any, address: str, timeout_s: float, security: Any) -> Any:
    """``distributed.Client(address)``, given up on after ``timeout_s`` whatever the server does.

    It runs in a daemon thread, so a server that never answers cannot hold the exit.
    """
    result: dict[str, Any] = {}

    def attempt() -> None:
        try:
            result["client"] = dist.Client(address, timeout=timeout_s, security=security)
        except Exception as exc:  # anything the connection raises is the user's answer
            result["error"] = exc

    thread = threading.Thread(target=attempt, name="dask-connect", daemon=True)
    thread.start()
    thread.join(timeout_s + 2.0)
    if thread.is_alive():
        raise InputError(f"no dask scheduler answered at {address} within {timeout_s:g} s")
    if "error" in result:
        raise InputError(f"cannot use the dask scheduler at {address!r}: "
                         f"{result['error']}") from None
    return result["client"]


def _package_version() -> str:
    from blade_rig_sim import __version__

    return __version__
