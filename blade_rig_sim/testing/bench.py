"""A bench that runs one controller against the rig: the run sheet's machinery, as an object.

Each :meth:`Bench.run` is a one-line run sheet (:mod:`blade_rig_sim.tools.runsheet`): the rig
recording itself, the controller beside it, the bag analysed. The rig runs in lockstep with the
controller unless ``free_running`` (then in real time, the controller keeping up over DDS as it
can), so a lockstep result does not depend on the machine's speed.

Every run ends. One that reaches its duration or diverges is a :class:`RunResult` (its
``ended`` says which); one the bench could not run to an end (the controller never answered,
exited first or failed to start, the run passed its wall-clock deadline, the rig failed) raises
:class:`RunError`, an ``AssertionError`` that fails the test with that verdict, what the run
had reached and the rig's warnings.
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from blade_rig_sim.model.params import dotted
from blade_rig_sim.rig.script import Fired, Step
from blade_rig_sim.tools.runsheet import FIRST_ANSWER_TIMEOUT_S, execute, sheet_of

__all__ = ["Bench", "NodeFactory", "RunError", "RunResult", "assert_suppressed"]

#: Builds a user's rclpy node in the rclpy context it is given.
NodeFactory = Callable[[Any], Any]

#: The rig's log lines a result shows (its warnings and errors), at most this many.
SHOWN_LOG_LINES = 20


class RunError(AssertionError):
    """A run the bench could not take to its end: the verdict, and what was seen of it."""


@dataclass(frozen=True)
class RunResult:
    """What one bench run gave: its files, its analysis, and the controller's effect.

    μ and μ_pp are over the run's steady window (MODEL.md §5.4); ``mu_pp_before`` and
    ``mu_pp_after`` over the 2 s before the controller's ``start_time_s`` and over the run's
    steady window; latencies [ms] are the rig's command-to-state p50 and p99.
    """

    name: str
    bag: Path
    log: Path
    exit_code: int
    mu: float | None = None
    mu_pp: float | None = None
    motion: str | None = None
    dominant_hz: tuple[float, ...] = ()
    mu_pp_before: float | None = None
    mu_pp_after: float | None = None
    latency_p50_ms: float | None = None
    latency_p99_ms: float | None = None
    #: The rig's final counts (commands accepted, rejected, fallbacks, lockstep timeouts …).
    counts: Mapping[str, int] = field(default_factory=dict)
    #: When the controller switched on [s of sim time] (0 without one).
    start_time_s: float = 0.0
    #: How the run ended: ``duration`` or ``diverged`` (:data:`~blade_rig_sim.protocol.ENDINGS`),
    #: and at what sim time [s].
    ended: str = "duration"
    ended_at_s: float | None = None
    #: The script's steps that fired (:class:`~blade_rig_sim.rig.script.Fired`), in order.
    script: tuple[Fired, ...] = ()

    @property
    def ok(self) -> bool:
        """Whether the rig ran to its duration and the bag was analysed."""
        return self.exit_code == 0 and self.ended == "duration" and self.mu_pp is not None

    @property
    def diverged(self) -> bool:
        """Whether the run diverged (at :attr:`ended_at_s`)."""
        return self.ended == "diverged"

    @property
    def reduction(self) -> float | None:
        """μ_pp before the controller switched on over μ_pp after it, to 0.1 (None without both).

        As the run sheet's index gives it; inf for a blade parked still (μ_pp after 0 to the
        index's six decimals).
        """
        ratio = _ratio(self.mu_pp_before, self.mu_pp_after)
        return ratio if ratio is None or math.isinf(ratio) else round(ratio, 1)

    def line(self) -> str:
        """The run in one line for a person: how it ended, and the controller's effect."""
        ended = (f"diverged at {self.ended_at_s:g} s" if self.diverged and self.ended_at_s
                 else self.ended)
        effect = (f"μ_pp {self.mu_pp_before:.2g} → {self.mu_pp_after:.2g} after switch-on at "
                  f"{self.start_time_s:g} s ({self.reduction:g}× lower)"
                  if self.reduction is not None else
                  f"μ_pp {self.mu_pp:.2g}" if self.mu_pp is not None else "not analysed")
        return f"{self.name}: {ended}, {self.motion}; {effect}"


def _ratio(before: float | None, after: float | None) -> float | None:
    if before is None or after is None:
        return None
    return before / after if after else math.inf


def assert_suppressed(result: RunResult, *, by: float, within_s: float | None = None) -> None:
    """Fail unless the run ended and the controller cut μ_pp by at least ``by`` times.

    μ_pp after is over the run's steady window, or with ``within_s`` over everything from
    ``within_s`` [s of sim time] after switch-on to the end (read from the run's bag).

    Parameters
    ----------
    result : RunResult
        A bench run.
    by : float
        The least reduction of μ_pp wanted (before over after).
    within_s : float, optional
        Judge μ_pp from this long after switch-on to the end [s of sim time], instead of
        over the steady window.
    """
    if result.diverged:
        raise AssertionError(f"run {result.name} diverged at t = {result.ended_at_s} s; "
                             f"see {result.log}")
    if not result.ok:
        raise AssertionError(f"run {result.name} did not end well (exit {result.exit_code}); "
                             f"see {result.log}")
    after, where = result.mu_pp_after, ""
    reduction = _ratio(result.mu_pp_before, after)
    if within_s is not None and result.mu_pp_before is not None:
        from blade_rig_sim.analysis.amplitude import window_amplitude
        from blade_rig_sim.analysis.signals import load_recording

        rec = load_recording(result.bag)
        after = window_amplitude(rec.phi[rec.t >= result.start_time_s + within_s],
                                 rec.phi_a)[1]
        reduction = result.mu_pp_before / after if after else math.inf
        where = f" from {within_s:g} s after switch-on"
    if reduction is None or reduction < by:
        raise AssertionError(f"run {result.name}: μ_pp {result.mu_pp_before} → {after}"
                             f"{where}, reduced {reduction}×, not {by}×")


class Bench:
    """Runs controllers against the rig, each run into ``directory``.

    The runs' processes get ``environment`` (the fixture's: its own ROS domain, loopback
    discovery, a log folder of its own).

    Parameters
    ----------
    directory : Path
        Where each run's bag, log and index go.
    environment : mapping
        The runs' processes' environment (the fixture's ROS domain, loopback discovery, a
        log folder).
    note : callable
        Where each run's one-line summary goes.
    """

    def __init__(self, directory: Path, environment: Mapping[str, str],
                 note: Callable[[str], None] = lambda _line: None) -> None:
        self.directory = directory
        self.environment = dict(environment)
        self._names = itertools.count(1)
        #: Where each run's one-line summary goes (the plugin: the test session's summary).
        self._note = note

    def run(self, controller: Sequence[str] | Mapping[str, Any] | NodeFactory | None = None, *,
            start_time_s: float = 4.0, dwell_s: float = 12.0, free_running: bool = False,
            name: str | None = None, rig: Mapping[str, Any] | None = None,
            sensors: str | Mapping[str, Any] | None = None,
            faults: Sequence[Mapping[str, Any]] = (), script: Sequence[Step] = (),
            first_answer_timeout_s: float = FIRST_ANSWER_TIMEOUT_S,
            deadline_s: float | None = None, **parameters: Any) -> RunResult:
        """Run the rig for ``dwell_s`` of sim time with ``controller`` beside it.

        Parameters
        ----------
        controller : sequence of str, callable, mapping, or None
            The controller's command line (the user's own); or a callable that builds the
            user's own rclpy node in this process, given the rclpy ``Context`` to build it in
            (a ``Node`` subclass taking ``context=``: ``lambda ctx: MyController(context=ctx)``);
            or a run sheet's controller mapping (``{"type": "suppressor", ...}``); or None.
        start_time_s : float
            When the user's controller switches on [s of sim time]: where μ_pp before and
            after are split.
        dwell_s : float
            The run's length [s of sim time].
        free_running : bool
            Real time, the controller keeping up over DDS; else lockstep.
        name : str, optional
            The run's name (its bag's folder); default ``run-K``.
        rig : mapping, optional
            The rig's own parameters (``rig.*`` without the prefix), e.g. a real-time factor.
        sensors : str or mapping, optional
            A sensor preset's name (``"realistic"``), or ``rig.sensors.*`` as a mapping
            (``{"preset": "realistic", "pitch": {"noise_psd": 1e-9}}``); default perfect.
        faults : sequence of mapping
            ``rig.faults``: the faults and disturbances, each ``{"kind": …, "at_s": …}``.
        script : sequence of Step
            Changes made as the run goes (:mod:`blade_rig_sim.rig.script`): ``at(t)``,
            ``on_event(...)`` or ``when(condition)``, each ``.add_faults([...])`` or
            ``.set(...)``; what fired when is the result's ``script``, and where each acted is
            in the bag's events.
        first_answer_timeout_s : float
            How long the rig waits for the controller's first answer [s of wall time].
        deadline_s : float, optional
            The wall time after which the run is stopped and the test fails [s]; default
            :func:`~blade_rig_sim.tools.runsheet.deadline_s`, derived from ``dwell_s``.
        **parameters
            Model parameters as a run sheet line has them (``case``, ``airspeed_mps``, …),
            a nested key's dots written as ``__`` (``initial__phi_rad``), as for ``preset``.

        Returns
        -------
        RunResult
            The run's analysis and files: it reached ``dwell_s``, or diverged.

        Raises
        ------
        InputError
            For a run the rig would refuse, before anything starts.
        RunError
            When the run could not be taken to its end (the verdict, the sim time reached and
            the rig's warnings in its message).
        """
        run_name = name or f"run-{next(self._names)}"
        line: dict[str, Any] = {"name": run_name, "dwell_s": dwell_s, **dotted(parameters),
                                "first_answer_timeout_s": first_answer_timeout_s}
        if deadline_s is not None:
            line["deadline_s"] = deadline_s
        switch_on = 0.0
        factory = controller if callable(controller) else None
        if factory is not None:
            line["controller"] = {"type": "in_process", "start_time_s": start_time_s}

        if isinstance(controller, Mapping):
            line["controller"] = dict(controller)
        elif controller is not None and not callable(controller):
            line["controller"] = {"type": "command", "argv": list(controller),
                                  "start_time_s": start_time_s}
        if controller is not None:
            switch_on = float(line["controller"].get("start_time_s", 0.0))
            line["free_running"] = free_running
        rig_values: dict[str, Any] = dict(rig or {})
        if sensors is not None:
            rig_values["sensors"] = ({"preset": sensors} if isinstance(sensors, str)
                                     else dict(sensors))
        if faults:
            rig_values["faults"] = [dict(f) for f in faults]
        if rig_values:
            line["rig"] = rig_values
        out = self.directory / run_name
        sheet = sheet_of({"output": str(out), "runs": [line]}, self.directory,
                         f"bench run {run_name}")
        sheet = replace(sheet, runs=[replace(sheet.runs[0], timeline=tuple(script))])
        (entry,) = execute(sheet, self.environment,
                           None if factory is None else lambda context: [factory(context)],
                           progress=_terminal())
        log = out / f"{run_name}.log"
        warnings = _warnings(log)
        if warnings:  # in the test's captured output, which pytest shows when it fails
            print(f"run {run_name}: the rig's warnings ({log}):", *warnings, sep="\n  ",
                  file=sys.stderr)
        if "error" in entry:
            reached = ("the rig was stopped before it reported" if entry["ended_at_s"] is None
                       else f"the rig had reached t = {entry['ended_at_s']} s of {dwell_s:g} s")
            raise RunError("\n  ".join([f"run {run_name}: {entry['error']}; {reached}",
                                         *warnings]))
        summary = entry.get("summary") or {}
        result = RunResult(
            run_name, Path(entry["bag"]), log, int(entry["exit_code"]),
            ended=entry["ended"], ended_at_s=entry["ended_at_s"],
            mu=summary.get("mu"), mu_pp=summary.get("mu_pp"), motion=summary.get("class"),
            dominant_hz=tuple(summary.get("dominant_hz") or ()),
            mu_pp_before=summary.get("mu_pp_before"), mu_pp_after=summary.get("mu_pp_after"),
            latency_p50_ms=summary.get("latency_p50_ms"),
            latency_p99_ms=summary.get("latency_p99_ms"), counts=summary.get("counts") or {},
            start_time_s=switch_on,
            script=tuple(Fired(**fired) for fired in entry.get("timeline", ())))
        self._note(result.line())
        return result


def _terminal() -> bool:
    """Whether the test session's own standard error is a terminal (for a progress bar)."""
    stream = sys.__stderr__
    return stream is not None and stream.isatty()


def _warnings(log: Path) -> list[str]:
    """The rig's warnings and errors in ``log``, the last :data:`SHOWN_LOG_LINES` of them."""
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return []
    return [line for line in lines if "[WARN]" in line or "[ERROR]" in line][-SHOWN_LOG_LINES:]
