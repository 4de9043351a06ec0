"""The one supervisor of the processes a runner starts: run sheets, ``blade-rig up``, the bench.

A :class:`Supervisor` starts every child in a process group and session of its own, with a
token of its own in the child's environment. Stopping a child sends SIGINT to its group, waits
a grace period, then SIGKILLs whatever of it is left: its group, and every process that carries
the token, which finds grandchildren that left the group (``setsid``) or were orphaned. While a
supervisor is open this process is the subreaper of its descendants (Linux's
``PR_SET_CHILD_SUBREAPER``), so that orphans are reparented here and reaped, not left to init.

A child that cannot start (no such program, an argument list too long) stops those already
started and is one :class:`~blade_rig_sim.errors.InputError` naming it. SIGINT, SIGTERM and
SIGHUP to the runner raise :class:`Interrupted` (a ``KeyboardInterrupt``, so pytest and the
command line end as they do on Ctrl-C) and leaving the ``with`` block stops every child; a
second signal while stopping cuts the grace period short. Nothing outlives the runner but what
clears its own environment and leaves its session, or a runner killed by SIGKILL.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import secrets
import signal
import subprocess
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from blade_rig_sim.errors import InputError

__all__ = ["GRACE_S", "TOKEN_VARIABLE", "Child", "Interrupted", "Supervisor", "marked"]

#: How long a child has to end after SIGINT before it is killed [s].
GRACE_S = 10.0
#: The environment variable that marks a supervisor's descendants (its value: the token).
TOKEN_VARIABLE = "BLADE_RIG_SUPERVISOR"
#: The signals that stop a run.
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_PR_SET_CHILD_SUBREAPER, _PR_GET_CHILD_SUBREAPER = 36, 37


class Interrupted(KeyboardInterrupt):
    """The runner was sent ``signum``: everything it started is being stopped.

    Parameters
    ----------
    signum : int
        The signal the runner was sent.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_status(self) -> int:
        """The shell's status for a process ended by this signal (128 + its number)."""
        return 128 + self.signum


@dataclass
class Child:
    """A started child: its name (what errors call it), its process and its log, if any."""

    name: str
    process: subprocess.Popen[bytes]
    log: Path | None = None

    @property
    def running(self) -> bool:
        """Whether the child itself is still running (asked without reaping it).

        Unreaped, its pid stays its own, so its process group can still be signalled.
        """
        if self.process.returncode is not None:
            return False
        try:
            return os.waitid(os.P_PID, self.process.pid,
                             os.WEXITED | os.WNOHANG | os.WNOWAIT) is None
        except ChildProcessError:
            return False


def marked(token: str) -> list[int]:
    """The pids of the running processes whose environment carries ``token``.

    Parameters
    ----------
    token : str
        A supervisor's token, the value of :data:`TOKEN_VARIABLE`.

    Returns
    -------
    list of int
        Never this process; processes that exited, or whose environment cannot be read, are
        left out.
    """
    needle = f"{TOKEN_VARIABLE}={token}".encode()
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            with open(f"/proc/{entry.name}/environ", "rb") as f:
                if needle in f.read().split(b"\0"):
                    found.append(int(entry.name))
        except OSError:
            continue
    return found


def _prctl(option: int, value: int = 0) -> int:
    libc = ctypes.CDLL(None, use_errno=True)
    if option == _PR_GET_CHILD_SUBREAPER:
        out = ctypes.c_int(0)
        libc.prctl(option, ctypes.byref(out), 0, 0, 0)
        return out.value
    return int(libc.prctl(option, value, 0, 0, 0))


class Supervisor:
    """Starts children and stops them, with all they started, however the runner ends.

    Parameters
    ----------
    grace_s : float
        How long a child has after SIGINT before it is killed [s].
    """

    def __init__(self, grace_s: float = GRACE_S) -> None:
        self.grace_s = grace_s
        self.token = secrets.token_hex(8)
        self.children: list[Child] = []
        self._handlers: dict[int, Any] = {}
        self._subreaper = 0
        self._stopping = False
        self._hurry = False  # a second signal: no more grace

    # --- the runner's lifetime -----------------------------------------------------------
    def __enter__(self) -> Supervisor:
        """Become the subreaper of what is started, and take SIGINT, SIGTERM and SIGHUP."""
        self._subreaper = _prctl(_PR_GET_CHILD_SUBREAPER)
        _prctl(_PR_SET_CHILD_SUBREAPER, 1)
        if threading.current_thread() is threading.main_thread():
            self._handlers = {s: signal.signal(s, self._on_signal) for s in SIGNALS}
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        """Stop every child, however the block ended; then restore the signals."""
        self._stopping = True  # a signal from here on hurries the stop instead of raising
        try:
            self.stop(self.children)
        finally:
            for s, handler in self._handlers.items():
                signal.signal(s, handler)
            _prctl(_PR_SET_CHILD_SUBREAPER, self._subreaper)

    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        if self._stopping:
            self._hurry = True
            return
        self._stopping = True
        raise Interrupted(signum)

    # --- children ------------------------------------------------------------------------
    def start(self, name: str, command: Sequence[str], log: Path | None = None,
              env: Mapping[str, str] | None = None) -> Child:
        """Start ``command`` as the child ``name``, in a process group of its own.

        Parameters
        ----------
        name : str
            What messages call it ("the rig", "the controller of run u11").
        command : sequence of str
            The program and its arguments.
        log : Path, optional
            Where its standard output and error go (default: this process's).
        env : mapping, optional
            Added to this process's environment, with the supervisor's token.

        Returns
        -------
        Child
            The running child.

        Raises
        ------
        InputError
            When it cannot start (one line naming it and why); the children already
            started are stopped first.
        """
        environment = {**os.environ, **(env or {}), TOKEN_VARIABLE: self.token}
        out = log.open("ab") if log is not None else None
        try:
            process = subprocess.Popen(list(command), stdin=subprocess.DEVNULL, stdout=out,
                                       stderr=subprocess.STDOUT if out else None,
                                       env=environment, start_new_session=True)
        except (OSError, ValueError) as exc:
            self.stop(self.children)
            why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise InputError(f"{name}: cannot start {str(command[0])[:200]!r}: {why}") from None
        finally:
            if out is not None:
                out.close()
        child = Child(name, process, log)
        self.children.append(child)
        return child

    def stop(self, children: Sequence[Child]) -> list[int]:
        """Stop ``children`` and everything they started; their exit statuses, in order.

        SIGINT to each child's process group, up to ``grace_s`` for the children to end
        (less after a second signal), then SIGKILL to each group; once no child of this
        supervisor is left, SIGKILL to every process that still carries the token, and the
        orphans this process adopted are reaped.

        Parameters
        ----------
        children : sequence of Child
            The children to stop, in the order they are signalled.
        """
        for c in children:
            if c.running:
                _signal_group(c.process.pid, signal.SIGINT)
        deadline = time.monotonic() + self.grace_s
        while not self._hurry and time.monotonic() < deadline and any(c.running
                                                                        for c in children):
            time.sleep(0.02)
        for c in children:  # unreaped: the group is still the child's own
            if c.process.returncode is None:
                _signal_group(c.process.pid, signal.SIGKILL)
        codes = [c.process.wait() for c in children]
        self.children = [c for c in self.children if c not in children]
        if not self.children:
            self._kill_marked()
        return codes

    def _kill_marked(self) -> None:
        """SIGKILL every process of this supervisor's that is left, then reap the adopted."""
        for _ in range(10):  # a dying parent can leave one more orphan behind
            pids = marked(self.token)
            if not pids:
                return
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    continue
            for pid in pids:
                try:
                    os.waitpid(pid, 0)  # adopted here (the subreaper): reaped
                except ChildProcessError:
                    continue  # another's child: its parent reaps it


def _signal_group(pid: int, sig: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, sig)  # the child leads its own group (start_new_session)
