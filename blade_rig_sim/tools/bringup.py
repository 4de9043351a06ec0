"""``blade-rig up CONFIG.yaml``: the rig, a recorder and controllers as one unit.

A bring-up file::

    rig:                        # required
      config: config/rig.yaml   # parameters file (default: the packaged one)
      params: {rig.real_time_factor: 1.0}
    record: {output: bags/up-1, topics: []}   # optional; [] = every topic
    controllers:                               # optional
      - {kd: 0.0025, start_time_s: 4.0}

The children start in that order, under one :class:`~blade_rig_sim.tools.supervisor.Supervisor`, and
stop together, with anything they started: on SIGINT, SIGTERM or SIGHUP, or as soon as any of them
ends (a rig with ``rig.duration_s`` ends the whole bring-up when its run is over). One that cannot
start stops the others, in one line. The exit status is the rig's.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import ConfigError, InputError
from blade_rig_sim.model.parameter_files import read_parameter_file, read_yaml
from blade_rig_sim.model.params import validate_values
from blade_rig_sim.resources import default_config_path
from blade_rig_sim.rig.parameters import check_rig_values
from blade_rig_sim.tools import documents, processes
from blade_rig_sim.tools.supervisor import Interrupted, Supervisor

__all__ = ["KEYS", "load", "up"]


KEYS = {"rig", "record", "controllers"}


def load(path: Path) -> dict[str, Any]:
    """A bring-up file, checked: a ``rig`` mapping and only known keys.

    Parameters
    ----------
    path : Path
        The bring-up file.
    """
    doc = read_yaml(path, "bring-up")
    if not isinstance(doc, dict) or not isinstance(doc.get("rig"), dict):
        raise InputError(f"{path}: needs a 'rig' mapping")
    if set(doc) - KEYS:
        raise InputError(f"{path}: unknown key(s) {', '.join(sorted(set(doc) - KEYS))}")
    return doc


def up(path: Path) -> int:
    """Start what the bring-up file at ``path`` names, and stop it all together.

    Parameters
    ----------
    path : Path
        The bring-up file.
    """
    doc = load(path)
    base = path.parent
    rig = doc["rig"]
    config = (documents.path(base, rig["config"], f"{path}: rig.config") if "config" in rig
              else default_config_path())
    if not config.exists():
        raise InputError(f"no such file: {config}")
    params = documents.mapping(rig.get("params") or {}, f"{path}: rig.params")
    try:  # by the rig's own rules, before anything starts
        check_rig_values({**validate_values({**read_parameter_file(config), **params}),
                          **params})
    except (ConfigError, InputError) as exc:
        raise InputError(f"{path}: rig.params: {exc}") from None
    commands = [("the rig", processes.rig_command(config, params))]
    record = doc.get("record")
    if record is not None:
        record = documents.mapping(record, f"{path}: record")
        if "output" not in record:
            raise InputError(f"{path}: record needs an output")
        output = documents.path(base, record["output"], f"{path}: record.output")
        if output.exists():
            raise InputError(f"{output} exists already; a bag is never overwritten")
        topics = [documents.text(t, f"{path}: record.topics")
                  for t in documents.items(record.get("topics") or [], f"{path}: record.topics")]
        commands.append(("the recorder", processes.recorder_command(output, topics)))
    for i, ctl in enumerate(documents.items(doc.get("controllers") or [],
                                            f"{path}: controllers")):
        commands.append((f"controller {i + 1}", processes.controller_command(
            documents.controller(ctl, f"{path}: controller {i + 1}"))))

    with Supervisor() as supervisor:
        children = []
        try:
            for name, cmd in commands:
                children.append(supervisor.start(name, cmd))
            while all(c.running for c in children):
                time.sleep(0.05)
        except Interrupted:
            pass  # a signal to the runner: everything stops together, below
        codes = supervisor.stop(children)
    return codes[0] if codes else 0
