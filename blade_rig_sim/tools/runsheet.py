"""``blade-rig runsheet SHEET.yaml``: a wind-tunnel test matrix, one recorded bag per run.

A run sheet::

    output: bags/sweep-1            # created; holds one bag per run, index.json and index.md
    config: config/rig.yaml         # optional base parameters file
    real_time_factor: 0.0           # runs without a controller (0 = as fast as possible)
    defaults: {case: A, theta_s_deg: 0.0, freq_hz: 0.0}
    runs:
      - {name: u10, airspeed_mps: 10.0, dwell_s: 10.0}
      - {name: u11-pd, airspeed_mps: 11.0, dwell_s: 12.0,
         controller: {kd: 0.0025, start_time_s: 4.0}}
      - {name: u11-lqr, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
         controller: {type: suppressor, start_time_s: 4.0, extra_delay_ms: 2}}
      - {name: u11-lqr-half, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
         rig: {real_time_factor: 0.5, command_delay_ms: 10.0},
         controller: {type: suppressor, start_time_s: 4.0}}
      - {name: u11-lqr-gust, airspeed_mps: 11.0, dwell_s: 12.0, free_running: true,
         rig: {sensors: {preset: realistic},
               faults: [{kind: gust_1cos, at_s: 8.0, for_s: 0.5, amplitude_mps: 1.0}]},
         controller: {type: suppressor, start_time_s: 4.0}}

Every run's parameters are validated before the first run starts. A run with a controller runs
in lockstep, so that its result does not depend on the machine's speed, unless it is
``free_running``: then the rig runs in real time and the controller keeps up over DDS as it can
(the HIL case); its clock starts when the controller publishes (a suppressor designs first), so
that ``start_time_s`` means the same on a slow machine. A line's ``rig:`` mapping sets the
rig's own parameters for it (all but those the sheet sets: the bag, the duration, the QoS,
lockstep and the wait), e.g. a free-running run at half speed, where a loaded machine's latency
is half as long in sim time, or a run with the realistic sensors and a gust (``rig.faults`` as
the list itself; the rig takes it as JSON). For a run with a controller the index
gives μ_pp before switch-on and after it, and the run's command-to-state latency from the rig's
final diagnostics.

A line's ``timeline`` changes its run as it goes: each step a trigger (``at_s``, a sim time;
``on_event``, an event of the rig's) and an action (``set``: runtime parameters; ``add_faults``:
faults added from then, the list's others going on)::

      - {name: u11-steps, airspeed_mps: 11.0, dwell_s: 12.0,
         timeline: [{at_s: 4.0, set: {airspeed_mps: 12.0}},
                    {on_event: {event: fault, kind: gust_w_1cos, phase: end},
                     add_faults: [{kind: dropout, for_s: 0.1}]}]}

The runner carries the steps out beside the run (:mod:`blade_rig_sim.rig.script`); the index
says what fired, when, and what the rig answered (``timeline``), and the bag has the exact sim
time each acted at (its ``parameters`` and ``fault`` events).

Every run ends: at its duration, at divergence, when its controller has not answered within
``first_answer_timeout_s`` (a line's own, default :data:`FIRST_ANSWER_TIMEOUT_S`), when its
controller exits before the rig, or at its wall-clock ``deadline_s`` (a line's own, default
:func:`deadline_s`); ``index.json`` says which (``ended``, ``ended_at_s``, ``error``) and the
sheet goes on to the next line. The rig and controllers run under one
:class:`~blade_rig_sim.tools.supervisor.Supervisor`: a controller that cannot start, or a
signal to the runner, stops everything that was started, grandchildren included.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.files import plain_name, write_text
from blade_rig_sim.model.parameter_files import flatten, read_parameter_file, read_yaml
from blade_rig_sim.model.params import validate_values
from blade_rig_sim.protocol import ENDINGS, PROGRESS_PREFIX
from blade_rig_sim.resources import default_config_path
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.parameters import NODE_PARAMETERS, check_rig_values
from blade_rig_sim.rig.script import Script, Step, timeline
from blade_rig_sim.tools import documents, processes
from blade_rig_sim.tools.sheet_index import final_diagnostics, finite_number, markdown, summary
from blade_rig_sim.tools.supervisor import Child, Supervisor

__all__ = ["CONTROLLER_WAIT_S", "FIRST_ANSWER_TIMEOUT_S",
           "SHEET_KEYS", "SHEET_OWNED", "SLOWEST_PACE", "STARTUP_S", "Run", "Sheet", "deadline_s",
           "execute", "load_sheet", "rig_parameters", "sheet_of"]


SHEET_KEYS = {"output", "config", "real_time_factor", "defaults", "runs"}
#: The rig parameters a sheet sets itself for every run (a line's own would be overridden).
SHEET_OWNED = {"rig.record", "rig.bag_dir", "rig.bag_name", "rig.duration_s", "rig.qos",
               "rig.lockstep", "rig.wait_for_controller_s", "rig.first_answer_timeout_s",
               "rig.progress"}
#: How long a line's rig waits for its controller's first answer unless the line says [s of
#: wall time]: a controller starts, joins the graph (and a suppressor designs) well within it.
FIRST_ANSWER_TIMEOUT_S = 10.0
#: A run is taken as hung after STARTUP_S [s of wall time] and its dwell at SLOWEST_PACE of
#: real time.
STARTUP_S = 60.0
#: The slowest pace of real time a line is allowed (see :data:`STARTUP_S`).
SLOWEST_PACE = 0.05


@dataclass(frozen=True)
class Run:
    """One run of a sheet: its name, dwell [s], parameters, controller and timeline."""

    name: str
    dwell_s: float
    params: dict[str, Any]
    controller: dict[str, Any] | None = None
    free_running: bool = False
    first_answer_timeout_s: float = FIRST_ANSWER_TIMEOUT_S
    deadline_s: float | None = None  # wall time; None: :func:`deadline_s`
    timeline: tuple[Step, ...] = ()  # changes made as the run goes


@dataclass(frozen=True)
class Sheet:
    """A run sheet: the output folder, the config, the real-time factor and the runs."""

    output: Path
    config: Path
    real_time_factor: float
    runs: list[Run] = field(default_factory=list)


def load_sheet(path: Path) -> Sheet:
    """The run sheet at ``path``, every run's parameters checked before any runs.

    Parameters
    ----------
    path : Path
        The run sheet's YAML file.
    """
    return sheet_of(read_yaml(path, "run sheet"), path.parent, str(path))


def sheet_of(doc: object, base: Path, path: str) -> Sheet:
    """A run sheet's document, checked (``path`` names it in errors; ``base`` its folder).

    Every run's parameters are checked, by the rig's own rules, before any run starts.

    Parameters
    ----------
    doc : object
        The parsed YAML document.
    base : Path
        The sheet's folder (relative paths start there).
    path : str
        The sheet's name in errors.
    """
    if not isinstance(doc, dict):
        raise InputError(f"{path}: a run sheet is a mapping with output and runs")
    unknown = set(doc) - SHEET_KEYS
    if unknown:
        raise InputError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
    if "output" not in doc or not isinstance(doc.get("runs"), list) or not doc["runs"]:
        raise InputError(f"{path}: needs 'output' and a non-empty list 'runs'")
    config = (documents.path(base, doc["config"], f"{path}: config") if "config" in doc
              else default_config_path())
    rtf = documents.number(doc.get("real_time_factor", 0.0), f"{path}: real_time_factor",
                           minimum=0.0)
    base_values = read_parameter_file(config)
    defaults = flatten(documents.mapping(doc.get("defaults") or {}, f"{path}: defaults"))
    runs: list[Run] = []
    for i, line in enumerate(doc["runs"]):
        if not isinstance(line, dict) or "name" not in line or "dwell_s" not in line:
            raise InputError(f"{path}: run {i + 1} needs a name and a dwell_s")
        item = dict(line)
        raw_name = item.pop("name")
        name = plain_name(str(raw_name) if isinstance(raw_name, int) else documents.text(
            raw_name, f"{path}: run {i + 1}: name"), f"{path}: run name")
        dwell = documents.number(item.pop("dwell_s"), f"{path}: run {name}: dwell_s")
        if not dwell > 0:
            raise InputError(f"{path}: run {name}: dwell_s must be positive")
        ctl = item.pop("controller", None)
        if ctl is not None:
            ctl = documents.controller(ctl, f"{path}: run {name}: controller", base)
        free = item.pop("free_running", False)
        if not isinstance(free, bool) or (free and ctl is None):
            raise InputError(f"{path}: run {name}: free_running is true or false, and needs a "
                             "controller")
        answer = documents.number(item.pop("first_answer_timeout_s", FIRST_ANSWER_TIMEOUT_S),
                                  f"{path}: run {name}: first_answer_timeout_s", minimum=0.0,
                                  maximum=3600.0)
        deadline = item.pop("deadline_s", None)
        if deadline is not None:
            deadline = documents.number(deadline, f"{path}: run {name}: deadline_s",
                                        minimum=1.0, maximum=1e6)
        steps = (timeline(item.pop("timeline"), f"{path}: run {name}: timeline")
                 if "timeline" in item else ())
        params = {**defaults, **flatten(item)}
        try:
            checked = validate_values({**base_values, **params})
            checked.update(_rig_values(params))
        except ConfigError as exc:
            raise InputError(f"{path}: run {name}: {exc}") from None
        params = {k: checked[k] for k in params}  # typed as the rig declares them
        if any(r.name == name for r in runs):
            raise InputError(f"{path}: run name {name!r} is used twice")
        runs.append(Run(name, dwell, params, ctl, free, answer, deadline, steps))
    output = documents.path(base, doc["output"], f"{path}: output")
    if output.exists():
        raise InputError(f"{output} exists already; a run sheet never overwrites")
    sheet = Sheet(output, config, rtf, runs)
    for run in runs:  # what each rig will be started with, by the rig's own rules
        try:
            check_rig_values({**validate_values(base_values), **rig_parameters(sheet, run)})
        except (ConfigError, InputError) as exc:
            raise InputError(f"{path}: run {run.name}: {exc}") from None
    return sheet


def _rig_values(params: dict[str, Any]) -> dict[str, Any]:
    """A line's ``rig.*`` parameters, validated as the rig declares them."""
    out = {}
    for key in (k for k in params if k.startswith("rig.")):
        spec = NODE_PARAMETERS.get(key)
        if spec is None:
            raise ConfigError(key, "unknown rig parameter")
        if key in SHEET_OWNED:
            raise ConfigError(key, "the run sheet sets it (dwell_s, free_running, controller)")
        value = params[key]
        if key == "rig.faults" and isinstance(value, list):  # the list itself, as ROS takes it
            value = faults.text_of(value)
        out[key] = spec.validate(value)
    return out


#: How long a free-running run waits for its controller to be ready (a suppressor designs).
CONTROLLER_WAIT_S = 120.0


def rig_parameters(sheet: Sheet, run: Run) -> dict[str, Any]:
    """The parameters a run's rig is started with: the line's, and what the sheet sets.

    Parameters
    ----------
    sheet : Sheet
        The run sheet.
    run : Run
        One of its runs.
    """
    params: dict[str, Any] = {
        **run.params, "rig.record": True, "rig.bag_dir": str(sheet.output),
        "rig.bag_name": run.name, "rig.duration_s": run.dwell_s, "rig.qos": "reliable",
        "rig.progress": True,
    }
    if run.controller is not None:
        params["rig.first_answer_timeout_s"] = run.first_answer_timeout_s
    if run.free_running:  # in real time (or the line's), from when the controller is ready
        params.setdefault("rig.real_time_factor", 1.0)
        params["rig.wait_for_controller_s"] = CONTROLLER_WAIT_S
    else:  # lockstep with a controller: as fast as it answers, at most the sheet's factor
        params["rig.lockstep"] = run.controller is not None
        params.setdefault("rig.real_time_factor", sheet.real_time_factor)
    return params


def deadline_s(sheet: Sheet, run: Run) -> float:
    """The wall time a run may take before it is taken as hung and stopped [s].

    The line's ``deadline_s``, else :data:`STARTUP_S`, the first answer's wait and the dwell
    at :data:`~blade_rig_sim.tools.runsheet.SLOWEST_PACE` of real time (or half the run's real-time
    factor, if slower).

    Parameters
    ----------
    sheet : Sheet
        The run sheet.
    run : Run
        One of its runs.
    """
    if run.deadline_s is not None:
        return run.deadline_s
    rtf = float(rig_parameters(sheet, run)["rig.real_time_factor"])
    pace = min(SLOWEST_PACE, rtf / 2) if rtf > 0 else SLOWEST_PACE
    return STARTUP_S + run.first_answer_timeout_s + run.dwell_s / pace


def execute(sheet: Sheet, env: Mapping[str, str] | None = None,
            nodes: Callable[[Any], list[Any]] | None = None,
            progress: bool | None = None) -> list[dict[str, Any]]:
    """Run every line of the sheet; write and return the index.

    Parameters
    ----------
    sheet : Sheet
        The checked sheet (:func:`load_sheet`).
    env : mapping, optional
        Added to the environment of the rig and controller processes.
    nodes : callable, optional
        The caller's nodes for each run, spun in this process beside it: ``nodes(context)``
        builds them in the rclpy context it is given, once the rig and its controller have
        started; they go when the rig has ended or at the run's deadline. The bench runs the
        user's own node (an ``in_process`` controller) so.
    progress : bool, optional
        Show each run's sim time as a progress bar on standard error (default: when that is
        a terminal).

    Returns
    -------
    list of dict
        The index: one entry a run, as ``index.json`` holds it.
    """
    if nodes is None and any(r.controller and r.controller["type"] == "in_process"
                              for r in sheet.runs):
        raise InputError("an in_process controller is run by the bench (Bench.run with a node "
                         "factory), not from a run sheet")
    sheet.output.mkdir(parents=True)
    index: list[dict[str, Any]] = []
    show = sys.stderr.isatty() if progress is None else progress
    try:
        with Supervisor() as supervisor:
            for run in sheet.runs:
                entry = _execute_run(supervisor, sheet, run, env, nodes, show)
                index.append(entry)
                result = entry["summary"] or {"error": entry["error"]}
                print(json.dumps({"run": run.name, "ended": entry["ended"], **result}),
                      flush=True)
    finally:  # what ran is indexed, whatever ended the sheet
        write_text(sheet.output / "index.json", json.dumps(index, indent=2, allow_nan=False))
        write_text(sheet.output / "index.md", markdown(index))
    return index


def _execute_run(supervisor: Supervisor, sheet: Sheet, run: Run, env: Mapping[str, str] | None,
                 nodes: Callable[[Any], list[Any]] | None,
                 show: bool) -> dict[str, Any]:
    """One line of the sheet, from the rig's start to its index entry."""
    log = sheet.output / f"{run.name}.log"
    limit = deadline_s(sheet, run)
    deadline = time.monotonic() + limit
    rig = supervisor.start(f"run {run.name}: the rig",
                           processes.rig_command(sheet.config, rig_parameters(sheet, run)), log,
                           env)
    children = [rig]
    kind = run.controller["type"] if run.controller is not None else None
    controller_log = sheet.output / f"{run.name}-controller.log"
    if run.controller is not None and kind != "in_process":
        children.append(supervisor.start(f"run {run.name}: the controller",
                                         processes.controller_command(run.controller),
                                         controller_log, env))
    script = Script(run.timeline)
    if nodes is not None or run.timeline:
        try:
            _spin_beside(rig, deadline, nodes, script, env)
        except BaseException:
            supervisor.stop(children)  # the user's node failed: the rig does not outlive it
            raise
    verdict = _wait(rig, children[1:], deadline, run, log, show)
    codes = supervisor.stop(children)
    final = final_diagnostics(log)
    ended = verdict or _ENDED_BY_STATUS.get(codes[0], "error")
    entry: dict[str, Any] = {
        "name": run.name, "bag": str(sheet.output / run.name), "parameters": run.params,
        "dwell_s": run.dwell_s, "controller": run.controller,
        "free_running": run.free_running, "exit_code": codes[0], "ended": ended,
        "ended_at_s": finite_number(final.get("ended_at_s") or final.get("sim_time_s")),
        "summary": None}
    error = {
        "controller_exited": f"the controller exited (status {codes[-1]}) before the run "
                             f"ended; see {controller_log}",
        "deadline": f"no end after {limit:g} s of wall time (deadline_s); see {log}",
        "no_answer": f"the controller never answered within first_answer_timeout_s = "
                     f"{run.first_answer_timeout_s:g} s; see {controller_log}",
        "error": f"the rig exited with {codes[0]}; see {log}",
    }.get(ended)
    if error is not None:
        entry["error"] = error
    if run.timeline:
        entry["timeline"] = [asdict(fired) for fired in script.fired]
    if ended in ("duration", "diverged"):
        entry["summary"] = summary(sheet.output / run.name, run.controller, final)
    return entry


def _spin_beside(rig: Child, deadline: float, nodes: Callable[[Any], list[Any]] | None,
                 script: Script, env: Mapping[str, str] | None) -> None:
    """The caller's nodes and the run's script, spun here until the rig ends or the deadline."""
    from blade_rig_sim.ros.script_runner import ScriptRunner  # rclpy: only when a run needs it
    from blade_rig_sim.ros.spinning import run_beside

    def made(context: Any) -> list[Any]:
        runner = [ScriptRunner(script, context=context)] if script.steps else []
        return [*(nodes(context) if nodes is not None else []), *runner]

    run_beside(made, {**os.environ, **(env or {})},
               lambda: rig.running and time.monotonic() < deadline)


#: How a rig's exit status names its ending (:data:`~blade_rig_sim.protocol.ENDINGS`).
_ENDED_BY_STATUS = {e.status: e.name for e in ENDINGS.values()}


def _wait(rig: Child, controllers: list[Child], deadline: float, run: Run, log: Path,
          show: bool) -> str | None:
    """Until the rig ends; a verdict if something else ended the run first."""
    bar = tqdm(total=round(run.dwell_s, 3), desc=run.name, unit="s sim", leave=False,
               disable=not show, file=sys.__stderr__,
               bar_format="{desc}: {n:.1f}/{total:g} s sim |{bar}| {elapsed}")
    reader = _ProgressReader(log)
    try:
        while rig.running:
            if any(not c.running for c in controllers):
                return "controller_exited"
            if time.monotonic() > deadline:
                return "deadline"
            t = reader.sim_time_s()
            if t is not None:
                bar.n = min(t, run.dwell_s)
                bar.refresh()
            time.sleep(0.05)
        return None
    finally:
        bar.close()


class _ProgressReader:
    """The rig's last progress line (``rig.progress``) in its log, read as it grows."""

    def __init__(self, log: Path) -> None:
        self.log, self.offset = log, 0
        self.last: float | None = None

    def sim_time_s(self) -> float | None:
        try:
            with self.log.open("rb") as f:
                f.seek(self.offset)
                text = f.read(1 << 20)
        except OSError:
            return self.last
        cut = text.rfind(b"\n") + 1
        self.offset += cut
        for line in text[:cut].splitlines():
            if line.startswith(PROGRESS_PREFIX):
                self.last = finite_number(line.removeprefix(PROGRESS_PREFIX).split()[0].decode())
        return self.last
