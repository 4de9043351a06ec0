"""The rig's ROS command line, checked before anything runs.

rclpy applies ``--params-file`` and ``-p name:=value`` itself, and some mistakes pass through
it silently (an unparsable value beside a params file, a params file that is not UTF-8, a key
with a typo). :func:`check_ros_arguments` reads the same arguments the way rcl does (files as
ROS parameter YAML, ``-p`` values as YAML scalars) and validates every value against the
parameter tables, so that the rig starts only on parameters it can use.
"""

from __future__ import annotations

import difflib
from collections.abc import Sequence

import yaml

from blade_rig_sim.errors import ConfigError
from blade_rig_sim.model.parameter_files import read_parameter_file
from blade_rig_sim.model.params import config_from_values
from blade_rig_sim.rig.parameters import ALL_PARAMETERS

__all__ = ["RCLPY_PARAMETERS", "check_ros_arguments", "ros_parameters"]


#: Parameters that rclpy itself declares; left to it.
RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")


def ros_parameters(argv: Sequence[str], node_name: str) -> dict[str, object]:
    """The parameters an rclpy command line sets: files in order, then ``-p`` overrides.

    Parameters
    ----------
    argv : sequence of str
        The command line, ``--ros-args`` and all.
    node_name : str
        The node whose sections of a parameter file apply (beside ``/**``).
    """
    values: dict[str, object] = {}
    args = list(argv)
    inside = False
    i = 0
    while i < len(args):
        arg = args[i]
        if arg == "--ros-args":
            inside = True
        elif arg == "--":
            inside = False
        elif inside and arg in ("--params-file", "-p", "--param"):
            if i + 1 >= len(args):
                raise ConfigError("command line", f"{arg} needs a value")
            i += 1
            if arg == "--params-file":
                values.update(read_parameter_file(args[i], node_name))
            else:
                name, sep, text = args[i].partition(":=")
                if not sep or not name:
                    raise ConfigError("command line", f"-p expects NAME:=VALUE, got {args[i]!r}")
                values[name] = _scalar(text)
        i += 1
    return values


def _scalar(text: str) -> object:
    """A ``-p`` value as rcl reads it.

    YAML, where an unquoted ``1e-3`` is a number too (YAML 1.2) and a quoted ``'7'`` a string.
    """
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str) and not text.lstrip().startswith(("'", '"')):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def check_ros_arguments(argv: Sequence[str], node_name: str) -> None:
    """Refuse any parameter the rig could not use as given, in one ConfigError.

    The :class:`~blade_rig_sim.errors.ConfigError` names the parameter.

    Parameters
    ----------
    argv : sequence of str
        The command line, ``--ros-args`` and all.
    node_name : str
        The node whose sections of a parameter file apply.
    """
    values = ros_parameters(argv, node_name)
    for key, value in values.items():
        if key in RCLPY_PARAMETERS or key.startswith("qos_overrides."):
            continue
        spec = ALL_PARAMETERS.get(key)
        if spec is None:
            close = difflib.get_close_matches(key, ALL_PARAMETERS, n=1)
            raise ConfigError(key, "unknown parameter" + (
                f" (did you mean '{close[0]}'?)" if close else ""))
        spec.validate(value)
        if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
            raise ConfigError(key, f"got {value}, an integer: ROS takes a float here "
                                   f"(write {value}.0)")
    config_from_values(values)  # the cross-checks (inertia matrix, a.c. offset)
