"""``blade-rig runsheet SHEET.yaml``: a wind-tunnel test matrix, one recorded bag per run.

    output: bags/sweep-1            # created; holds one bag per run, index.json and index.md
    config: config/rig.yaml         # optional base parameters file
    real_time_factor: 0.0           # runs without a controller (0 = as fast as possible)
    defaults: {case: A, theta_s_deg: 0.0, freq_hz: 0.0}
    runs:
      - {name: u10, airspeed_mps: 10.0, dwell_s: 10.0}
      - {name: u11-pd, airspeed_mps: 11.0, dwell_s: 12.0,
         controller: {kd: 0.0025, start_time_s: 4.0}}

Every run's parameters are validated before the first run starts. A run with a controller
runs in lockstep, so that its result does not depend on the machine's speed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.files import plain_name, write_text
from blade_rig_sim.model.params import flatten, read_parameter_file, read_yaml, validate_values
from blade_rig_sim.resources import default_config_path
from blade_rig_sim.tools import documents, processes

SHEET_KEYS = {"output", "config", "real_time_factor", "defaults", "runs"}


@dataclass(frozen=True)
class Run:
    name: str
    dwell_s: float
    params: dict[str, Any]
    controller: dict[str, Any] | None = None


@dataclass(frozen=True)
class Sheet:
    output: Path
    config: Path
    real_time_factor: float
    runs: list[Run] = field(default_factory=list)


def load_sheet(path: Path) -> Sheet:
    doc = read_yaml(path, "run sheet")
    if not isinstance(doc, dict):
        raise InputError(f"{path}: a run sheet is a mapping with output and runs")
    unknown = set(doc) - SHEET_KEYS
    if unknown:
        raise InputError(f"{path}: unknown key(s) {', '.join(sorted(unknown))}")
    if "output" not in doc or not isinstance(doc.get("runs"), list) or not doc["runs"]:
        raise InputError(f"{path}: needs 'output' and a non-empty list 'runs'")
    base = path.parent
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
        params = {**defaults, **flatten(item)}
        try:
            checked = validate_values({**base_values, **params})
        except ConfigError as exc:
            raise InputError(f"{path}: run {name}: {exc}") from None
        params = {k: checked[k] for k in params}  # typed as the rig declares them
        if any(r.name == name for r in runs):
            raise InputError(f"{path}: run name {name!r} is used twice")
        runs.append(Run(name, dwell, params, ctl))
    output = documents.path(base, doc["output"], f"{path}: output")
    if output.exists():
        raise InputError(f"{output} exists already; a run sheet never overwrites")
    return Sheet(output, config, rtf, runs)


def execute(sheet: Sheet) -> list[dict[str, Any]]:
    """Run every line of the sheet; write and return the index."""
    from blade_rig_sim.analysis.recording import load_recording
    from blade_rig_sim.analysis.summary import summarize

    sheet.output.mkdir(parents=True)
    index: list[dict[str, Any]] = []
    for run in sheet.runs:
        rig_params: dict[str, Any] = {
            **run.params, "rig.record": True, "rig.bag_dir": str(sheet.output),
            "rig.bag_name": run.name, "rig.duration_s": run.dwell_s, "rig.qos": "reliable",
        }
        if run.controller is not None:
            rig_params["rig.lockstep"] = True
        else:
            rig_params["rig.real_time_factor"] = sheet.real_time_factor
        log = sheet.output / f"{run.name}.log"
        rig = processes.start(processes.rig_command(sheet.config, rig_params), log)
        children = [rig]
        if run.controller is not None:
            children.append(processes.start(processes.controller_command(run.controller),
                                            sheet.output / f"{run.name}-controller.log"))
        code = rig.wait()
        processes.stop(children[1:])
        entry: dict[str, Any] = {"name": run.name, "bag": str(sheet.output / run.name),
                                 "parameters": run.params, "dwell_s": run.dwell_s,
                                 "controller": run.controller, "exit_code": code}
        if code == 0:
            s = summarize(load_recording(sheet.output / run.name)).as_dict()
            entry["summary"] = {k: s[k] for k in ("mu", "mu_pp", "class", "dominant_hz")}
        else:
            entry["summary"] = None
            entry["error"] = f"the rig exited with {code}; see {log}"
        index.append(entry)
        result = entry["summary"] or {"error": entry["error"]}
        print(json.dumps({"run": run.name, **result}), flush=True)
    write_text(sheet.output / "index.json", json.dumps(index, indent=2))
    write_text(sheet.output / "index.md", _markdown(index))
    return index


def _markdown(index: list[dict[str, Any]]) -> str:
    rows = ["| run | parameters | controller | μ | μ_pp | class |", "|---|---|---|---|---|---|"]
    for e in index:
        s = e["summary"] or {}
        params = ", ".join(f"{k}={v}" for k, v in e["parameters"].items())
        ctl = ", ".join(f"{k}={v}" for k, v in (e["controller"] or {}).items()) or "off"
        rows.append(f"| {e['name']} | {params} | {ctl} | {s.get('mu')} | {s.get('mu_pp')} | "
                    f"{s.get('class', e.get('error'))} |")
    return "\n".join(rows) + "\n"
