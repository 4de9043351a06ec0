"""The one supervisor of a runner's processes: groups, grandchildren, failed starts, signals."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.tools.supervisor import Supervisor, marked

pytestmark = pytest.mark.integration  # real processes and signals

#: A child that leaves a grandchild in its group, one in a session of its own, and itself.
FAMILY = "sleep {t} & setsid sleep {t} & exec sleep {t}"


def unique_seconds() -> str:
    """A sleep length no other process on the machine has on its command line."""
    return f"{3000 + os.getpid() % 1000}.{time.monotonic_ns() % 10**9}"


def running_with(needle: str) -> list[int]:
    """The pids of live processes whose command line holds ``needle``."""
    found = []
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            cmdline = Path(f"/proc/{entry.name}/cmdline").read_bytes()
            state = Path(f"/proc/{entry.name}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if needle.encode() in cmdline and state != "Z":
            found.append(int(entry.name))
    return found


def wait_until(condition, seconds: float = 20.0) -> bool:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def test_stopping_a_child_stops_its_grandchildren_setsid_ones_too() -> None:
    t = unique_seconds()
    with Supervisor(grace_s=2.0) as supervisor:
        child = supervisor.start("the family", ["sh", "-c", FAMILY.format(t=t)])
        assert wait_until(lambda: len(running_with(t)) == 3)  # sh became one of the sleeps
        assert len(marked(supervisor.token)) == 3
        supervisor.stop([child])
        assert running_with(t) == [] and marked(supervisor.token) == []


def test_a_child_that_cannot_start_stops_the_others_and_is_one_line() -> None:
    t = unique_seconds()
    with Supervisor(grace_s=2.0) as supervisor:
        supervisor.start("the rig", ["sleep", t])
        with pytest.raises(InputError, match=r"^the controller: cannot start "
                                              r"'no-such-program-here': No such file"):
            supervisor.start("the controller", ["no-such-program-here"])
        assert running_with(t) == [] and supervisor.children == []
        supervisor.start("the rig", ["sleep", t])
        with pytest.raises(InputError, match="the controller: cannot start 'python': "
                                             "Argument list too long"):
            supervisor.start("the controller", ["python", "x" * 200_000])  # E2BIG
        assert running_with(t) == []


RUNNER = textwrap.dedent("""
    import os, sys, time
    from blade_rig_sim.tools.supervisor import Interrupted, Supervisor
    with Supervisor(grace_s=2.0) as s:
        try:
            s.start("the family", ["sh", "-c", os.environ["FAMILY"]])
            print(s.token, flush=True)
            while True:
                time.sleep(0.05)
        except Interrupted as stopped:
            code = stopped.exit_status
    sys.exit(code)
""")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_to_the_runner_alone_stops_everything_it_started(sig: signal.Signals) -> None:
    t = unique_seconds()
    runner = subprocess.Popen([sys.executable, "-c", RUNNER], stdout=subprocess.PIPE, text=True,
                              env=dict(os.environ, FAMILY=FAMILY.format(t=t)),
                              start_new_session=True)
    try:
        assert runner.stdout is not None
        token = runner.stdout.readline().strip()
        assert wait_until(lambda: len(running_with(t)) == 3)
        runner.send_signal(sig)  # the runner alone, not its group (a terminal's Ctrl-C is that)
        assert runner.wait(timeout=30) == 128 + sig
        assert running_with(t) == [] and marked(token) == []
    finally:
        runner.kill()
        runner.wait()
