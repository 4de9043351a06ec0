"""The command lines of the rig's tools' child processes (there is no ``launch`` on PyPI).

Used by ``blade-rig runsheet`` and ``blade-rig up``, which start them under a
:class:`~blade_rig_sim.tools.supervisor.Supervisor`. Every child is this interpreter running a
module of this package, in the caller's environment (so the wheels' bootstrap variables travel
together).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from blade_rig_sim.errors import InputError

__all__ = ["STOP_TIMEOUT_S", "controller_command", "recorder_command", "rig_command", "ros_args",
           "ros_value"]


STOP_TIMEOUT_S = 10.0


def ros_value(value: object) -> str:
    """A parameter value as ``-p name:=value`` wants it.

    ROS's YAML parser reads it back as the same value and type: floats keep their decimal point,
    ``"7"`` stays a string.

    Parameters
    ----------
    value : object
        The value.
    """
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):  # quoted: ROS would read 7, 1e3 or true as another type
        return "'" + value.replace("'", "''") + "'"
    raise InputError(f"parameter value {value!r} must be a number, a string or a boolean")


def ros_args(params_file: Path | None, params: Mapping[str, object]) -> list[str]:
    """``--ros-args`` with a parameters file and ``-p`` for each parameter.

    Parameters
    ----------
    params_file : Path or None
        A parameters file; None: none.
    params : mapping
        Parameters, each as ``-p``.
    """
    args = ["--ros-args"]
    if params_file is not None:
        args += ["--params-file", str(params_file)]
    for name, value in params.items():
        args += ["-p", f"{name}:={ros_value(value)}"]
    return args


def rig_command(params_file: Path, params: Mapping[str, object]) -> list[str]:
    """The command line of a rig node process.

    Parameters
    ----------
    params_file : Path
        The parameters file the rig reads.
    params : mapping
        Parameters set on the command line, over the file's.
    """
    return [sys.executable, "-m", "blade_rig_sim.ros.node", *ros_args(params_file, params)]


def controller_command(params: Mapping[str, object]) -> list[str]:
    """The command of a controller a document describes.

    As :func:`~blade_rig_sim.tools.documents.controller` checked it.

    Parameters
    ----------
    params : mapping
        The controller's entry (its type and parameters).
    """
    if params.get("type") == "command":
        argv = params["argv"]
        assert isinstance(argv, list)
        return [str(a) for a in argv]
    module = {"pd": "controller", "suppressor": "suppressor",
              "fmu": "fmu_controller"}[str(params.get("type", "pd"))]
    rest = {k: v for k, v in params.items() if k != "type"}
    return [sys.executable, "-m", f"blade_rig_sim.ros.{module}", *ros_args(None, rest)]


def recorder_command(output: Path, topics: Sequence[str]) -> list[str]:
    """The command line of a recorder process for ``topics``.

    Parameters
    ----------
    output : Path
        The bag directory to create.
    topics : sequence of str
        The topics to record.
    """
    return [sys.executable, "-m", "blade_rig_sim", "record", *topics, "-o", str(output)]
