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
"""

from __future__ import annotations

import json
import subprocess
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.files import plain_name, write_text
from blade_rig_sim.model.parameter_files import flatten, read_parameter_file, read_yaml
from blade_rig_sim.model.params import validate_values
from blade_rig_sim.resources import default_config_path
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.parameters import NODE_PARAMETERS, check_rig_values
from blade_rig_sim.tools import documents, processes

SHEET_KEYS = {"output", "config", "real_time_factor", "defaults", "runs"}
#: The rig parameters a sheet sets itself for every run (a line's own would be overridden).
SHEET_OWNED = {"rig.record", "rig.bag_dir", "rig.bag_name", "rig.duration_s", "rig.qos",
               "rig.lockstep", "rig.wait_for_controller_s"}


@dataclass(frozen=True)
class Run:
    """One run of a sheet: its name, dwell [s], parameters and controller."""

    name: str
    dwell_s: float
    params: dict[str, Any]
    controller: dict[str, Any] | None = None
    free_running: bool = False


@dataclass(frozen=True)
class Sheet:
    """A run sheet: the output folder, the config, the real-time factor and the runs."""

    output: Path
    config: Path
    real_time_factor: float
    runs: list[Run] = field(default_factory=list)


def load_sheet(path: Path) -> Sheet:
    """The run sheet at ``path``, every run's parameters checked before any runs."""
    return sheet_of(read_yaml(path, "run sheet"), path.parent, str(path))


def sheet_of(doc: object, base: Path, path: str) -> Sheet:
    """A run sheet's document, checked (``path`` names it in errors; ``base`` its folder).

    Every run's parameters are checked, by the rig's own rules, before any run starts.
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
            ctl = documents.controller(ctl, f"{path}: run {name}: controller")
        free = item.pop("free_running", False)
        if not isinstance(free, bool) or (free and ctl is None):
            raise InputError(f"{path}: run {name}: free_running is true or false, and needs a "
                             "controller")
        params = {**defaults, **flatten(item)}
        try:
            checked = validate_values({**base_values, **params})
            checked.update(_rig_values(params))
        except ConfigError as exc:
            raise InputError(f"{path}: run {name}: {exc}") from None
        params = {k: checked[k] for k in params}  # typed as the rig declares them
        if any(r.name == name for r in runs):
            raise InputError(f"{path}: run name {name!r} is used twice")
        runs.append(Run(name, dwell, params, ctl, free))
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
    """The parameters a run's rig is started with: the line's, and what the sheet sets."""
    params: dict[str, Any] = {
        **run.params, "rig.record": True, "rig.bag_dir": str(sheet.output),
        "rig.bag_name": run.name, "rig.duration_s": run.dwell_s, "rig.qos": "reliable",
    }
    if run.free_running:  # in real time (or the line's), from when the controller is ready
        params.setdefault("rig.real_time_factor", 1.0)
        params["rig.wait_for_controller_s"] = CONTROLLER_WAIT_S
    else:  # lockstep with a controller: as fast as it answers, at most the sheet's factor
        params["rig.lockstep"] = run.controller is not None
        params.setdefault("rig.real_time_factor", sheet.real_time_factor)
    return params


def execute(sheet: Sheet, env: Mapping[str, str] | None = None,
            beside: Callable[[subprocess.Popen[bytes]], None] | None = None
            ) -> list[dict[str, Any]]:
    """Run every line of the sheet; write and return the index.

    ``env`` is added to the environment of the rig and controller processes. An ``in_process``
    controller is ``beside(rig)``: called once the rig has started, it returns when the rig
    has ended (the bench runs the user's node in it).
    """
    if beside is None and any(r.controller and r.controller["type"] == "in_process"
                              for r in sheet.runs):
        raise InputError("an in_process controller is run by the bench (Bench.run with a node "
                         "factory), not from a run sheet")
    from blade_rig_sim.analysis.recording import load_recording
    from blade_rig_sim.analysis.summary import summarize

    sheet.output.mkdir(parents=True)
    index: list[dict[str, Any]] = []
    for run in sheet.runs:
        log = sheet.output / f"{run.name}.log"
        rig = processes.start(processes.rig_command(sheet.config, rig_parameters(sheet, run)),
                              log, env)
        children = [rig]
        if run.controller is not None and run.controller["type"] == "in_process":
            assert beside is not None
            try:
                beside(rig)
            except BaseException:
                processes.stop([rig])  # the user's node failed: the rig does not outlive it
                raise
        elif run.controller is not None:
            children.append(processes.start(processes.controller_command(run.controller),
                                            sheet.output / f"{run.name}-controller.log", env))
        code = rig.wait()
        processes.stop(children[1:])
        entry: dict[str, Any] = {"name": run.name, "bag": str(sheet.output / run.name),
                                 "parameters": run.params, "dwell_s": run.dwell_s,
                                 "controller": run.controller,
                                 "free_running": run.free_running, "exit_code": code}
        if code == 0:
            rec = load_recording(sheet.output / run.name)
            s = summarize(rec).as_dict()
            entry["summary"] = {k: s[k] for k in ("mu", "mu_pp", "class", "dominant_hz")}
            if run.controller is not None:
                entry["summary"].update(_switch_on(rec, run.controller, log))
        else:
            entry["summary"] = None
            entry["error"] = f"the rig exited with {code}; see {log}"
        index.append(entry)
        result = entry["summary"] or {"error": entry["error"]}
        print(json.dumps({"run": run.name, **result}), flush=True)
    write_text(sheet.output / "index.json", json.dumps(index, indent=2))
    write_text(sheet.output / "index.md", _markdown(index))
    return index


FINAL_DIAGNOSTICS = "rig_node: final diagnostics "
#: The final diagnostics' counts an index keeps for a run with a controller.
COUNTS = ("commands_accepted", "commands_rejected", "command_fallbacks", "lockstep_timeouts",
          "stale_commands", "late_commands")


def _switch_on(rec: Any, controller: dict[str, Any], log: Path) -> dict[str, Any]:
    """μ_pp before and after the controller switched on, and the loop's latency."""
    from blade_rig_sim.analysis.amplitude import before_after

    t_on = float(controller.get("start_time_s", 0.0))
    before, after = before_after(rec.t, rec.phi, rec.phi_a, t_on)
    out: dict[str, Any] = {"mu_pp_before": round(before, 6), "mu_pp_after": round(after, 6),
                           "reduction": round(before / after, 1) if after > 0 else None}
    for line in log.read_text(errors="replace").splitlines():
        if line.startswith(FINAL_DIAGNOSTICS):
            final = json.loads(line.removeprefix(FINAL_DIAGNOSTICS))
            out["latency_p50_ms"] = float(final["command_latency_p50_ms"])
            out["latency_p99_ms"] = float(final["command_latency_p99_ms"])
            out["counts"] = {k: int(final[k]) for k in COUNTS}
    return out


def _markdown(index: list[dict[str, Any]]) -> str:
    rows = ["| run | parameters | controller | μ | μ_pp | class | μ_pp before → after | "
            "latency p50 / p99 |", "|---|---|---|---|---|---|---|---|"]
    for e in index:
        s = e["summary"] or {}
        params = ", ".join(f"{k}={v}" for k, v in e["parameters"].items())
        ctl = ", ".join(f"{k}={v}" for k, v in (e["controller"] or {}).items()) or "off"
        if e.get("free_running"):
            ctl += " (free-running)"
        switch = (f"{s['mu_pp_before']:.3g} → {s['mu_pp_after']:.3g}" if "mu_pp_after" in s
                  else "")
        latency = (f"{s['latency_p50_ms']:.2f} / {s['latency_p99_ms']:.2f} ms"
                   if "latency_p99_ms" in s else "")
        rows.append(f"| {e['name']} | {params} | {ctl} | {s.get('mu')} | {s.get('mu_pp')} | "
                    f"{s.get('class', e.get('error'))} | {switch} | {latency} |")
    return "\n".join(rows) + "\n"
