"""A controller FMU in a process of its own, so that a crash or a hang ends the FMU only.

:class:`FmuHost` starts ``python -m blade_rig_sim.fmi.host`` in a session of its own, which
loads the FMU with fmpy (FMI 2.0 or 3.0 co-simulation), sets its parameters and initialises
it; then each :meth:`FmuHost.step` sends the inputs and one ``doStep`` over a pipe and waits
for the outputs at most ``step_deadline_s`` of wall time. A binary that crashes (a segfault),
a ``doStep`` that never returns or one that answers with an error status is a
:class:`FmuError` in one line; the child is killed (its whole process group) and the host is
done. The child dies with its parent (``PR_SET_PDEATHSIG``) and when its pipe closes.

The wire: the parent sends one JSON line (the FMU's folder, version, identifier and token;
the value references of the inputs and outputs; the parameters), then per step the doubles
(t, h, inputs...); the child answers each with a status byte, a message length and the
message (UTF-8), then (status 0) the outputs as doubles.
"""

from __future__ import annotations

import json
import os
import select
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Sequence
from contextlib import suppress
from typing import IO, Any

from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.fmi.archive import FmuInfo

__all__ = ["START_DEADLINE_S", "FmuError", "FmuHost"]

#: The longest the child may take to load and initialise an FMU [s of wall time].
START_DEADLINE_S = 120.0
_HEADER = struct.Struct("<BI")


class FmuError(BladeRigError):
    """The FMU crashed, hung or answered with an error: it is done."""


class FmuHost:
    """One FMU instance in a child process.

    Parameters
    ----------
    info : FmuInfo
        The checked FMU (:func:`~blade_rig_sim.fmi.archive.open_fmu`).
    inputs : sequence of int
        The value references of the real inputs set before each step, in order.
    outputs : sequence of int
        The value references of the real outputs read after each step, in order.
    parameters : dict
        Real parameter values by value reference, set before initialisation.
    step_deadline_s : float
        The longest one step may take [s of wall time].

    Raises
    ------
    FmuError
        When the FMU cannot be loaded or initialised, in one line.
    """

    def __init__(self, info: FmuInfo, inputs: Sequence[int], outputs: Sequence[int],
                 parameters: dict[int, float], *, step_deadline_s: float) -> None:
        self.name = info.path.name
        self.step_deadline_s = step_deadline_s
        self.n_in, self.n_out = len(inputs), len(outputs)
        self.steps = 0
        self._proc: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-m", "blade_rig_sim.fmi.host"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, start_new_session=True)
        header = {"folder": str(info.folder), "version": info.fmi_version,
                  "identifier": info.model_identifier, "token": info.token,
                  "inputs": list(inputs), "outputs": list(outputs),
                  "parameters": {str(k): v for k, v in parameters.items()}}
        self._send(json.dumps(header).encode() + b"\n")
        self.initial = self._answer(START_DEADLINE_S, "initialisation")

    def step(self, t_s: float, step_s: float, values: Sequence[float]) -> list[float]:
        """Set the inputs, take one ``doStep`` from ``t_s`` and read the outputs.

        Parameters
        ----------
        t_s : float
            The communication point the step starts at [s].
        step_s : float
            The communication step [s].
        values : sequence of float
            The inputs' values, in the order of ``inputs``.

        Raises
        ------
        FmuError
            When the FMU crashed, took longer than ``step_deadline_s`` or returned an error;
            the host is closed then.
        """
        self._send(struct.pack(f"<dd{self.n_in}d", t_s, step_s, *values))
        out = self._answer(self.step_deadline_s, f"doStep at t = {t_s:g} s")
        self.steps += 1
        return out

    def close(self) -> None:
        """End the child: its pipe closed, then its process group killed."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        for pipe in (proc.stdin, proc.stdout):
            if pipe is not None:
                pipe.close()
        with suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=2.0)
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()

    def __enter__(self) -> FmuHost:
        """The host itself."""
        return self

    def __exit__(self, *exc: object) -> None:
        """:meth:`close`."""
        self.close()

    def _send(self, data: bytes) -> None:
        proc = self._proc
        if proc is None or proc.stdin is None:
            raise FmuError(f"{self.name}: the FMU is closed")
        try:
            proc.stdin.write(data)
            proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self._fail("the FMU's process is gone")

    def _answer(self, deadline_s: float, what: str) -> list[float]:
        proc = self._proc
        assert proc is not None and proc.stdout is not None
        head = self._read(proc.stdout, _HEADER.size, deadline_s, what)
        status, length = _HEADER.unpack(head)
        message = self._read(proc.stdout, length, deadline_s, what).decode(errors="replace")
        if status != 0:
            self._fail(f"{what}: {message}")
        n = self.n_out
        return list(struct.unpack(f"<{n}d", self._read(proc.stdout, 8 * n, deadline_s, what)))

    def _read(self, pipe: IO[bytes], n: int, deadline_s: float, what: str) -> bytes:
        end = time.monotonic() + deadline_s
        data = b""
        fd = pipe.fileno()
        while len(data) < n:
            left = end - time.monotonic()
            ready = select.select([fd], [], [], max(left, 0.0))[0] if left > 0 else []
            if not ready:
                self._fail(f"{what} did not return within {deadline_s:g} s")
            chunk = os.read(fd, n - len(data))
            if not chunk:
                self._fail(f"{what}: the FMU's process ended ({self._ended()})")
            data += chunk
        return data

    def _ended(self) -> str:
        proc = self._proc
        code = proc.wait(timeout=5.0) if proc is not None else None
        if code is not None and code < 0:
            return f"killed by {signal.Signals(-code).name}"
        return f"exit status {code}"

    def _fail(self, why: str) -> None:
        self.close()
        raise FmuError(f"{self.name}: {why}")


# --- the child --------------------------------------------------------------------------------

def _die_with_parent() -> None:
    """Ask the kernel for SIGKILL when the parent goes (Linux)."""
    import ctypes

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)


def _reply(out: IO[bytes], status: int, message: str, values: Sequence[float] = ()) -> None:
    text = message.encode()[:4096]
    out.write(_HEADER.pack(status, len(text)) + text
              + (struct.pack(f"<{len(values)}d", *values) if status == 0 else b""))
    out.flush()


def _load(h: dict[str, Any]) -> Any:
    """The instantiated, initialised FMU of the header ``h``."""
    params = {int(k): float(v) for k, v in h["parameters"].items()}
    common = {"unzipDirectory": h["folder"], "modelIdentifier": h["identifier"],
              "instanceName": "controller"}
    if h["version"] == "2.0":
        from fmpy.fmi2 import FMU2Slave

        fmu = FMU2Slave(guid=h["token"], **common)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if params:
            fmu.setReal(list(params), list(params.values()))
        fmu.exitInitializationMode()
        fmu.set_in, fmu.get_out = fmu.setReal, fmu.getReal
    else:
        from fmpy.fmi3 import FMU3Slave

        fmu = FMU3Slave(guid=h["token"], **common)  # fmpy names the token guid
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        if params:
            fmu.setFloat64(list(params), list(params.values()))
        fmu.exitInitializationMode()
        fmu.set_in, fmu.get_out = fmu.setFloat64, fmu.getFloat64
    return fmu


def _child() -> int:
    _die_with_parent()
    stdin, stdout = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing but replies on the pipe
    h = json.loads(stdin.readline())
    ins, outs = list(h["inputs"]), list(h["outputs"])
    try:
        fmu = _load(h)
        _reply(stdout, 0, "", fmu.get_out(outs) if outs else [])
    except Exception as exc:
        _reply(stdout, 1, f"cannot load or initialise: {exc}")
        return 1
    frame = struct.Struct(f"<dd{len(ins)}d")
    while True:
        data = stdin.read(frame.size)
        if len(data) < frame.size:
            return 0
        t, h_s, *values = frame.unpack(data)
        try:
            if ins:
                fmu.set_in(ins, values)
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h_s)
            _reply(stdout, 0, "", fmu.get_out(outs) if outs else [])
        except Exception as exc:
            _reply(stdout, 1, str(exc))
            return 1


if __name__ == "__main__":
    sys.exit(_child())
