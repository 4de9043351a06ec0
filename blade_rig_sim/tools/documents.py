"""The fields of the YAML documents users write (run sheets, bring-up files), checked one by one.

A wrong type or value is one :class:`~blade_rig_sim.errors.InputError` naming the file and the
field.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import BladeRigError, ConfigError, InputError
from blade_rig_sim.rig.parameters import (
    CONTROLLER_PARAMETERS,
    FMU_CONTROLLER_PARAMETERS,
    SUPPRESSOR_PARAMETERS,
)

__all__ = ["CONTROLLERS", "controller", "items", "mapping", "number", "path", "text"]


def mapping(value: object, what: str) -> dict[str, Any]:
    """``value`` if it is a mapping with string keys; else refused naming ``what``.

    Parameters
    ----------
    value : object
        The document's value.
    what : str
        Where it is in the document, for the error message.
    """
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise InputError(f"{what} must be a mapping")
    return value


def items(value: object, what: str) -> list[Any]:
    """``value`` if it is a list; else refused naming ``what``.

    Parameters
    ----------
    value : object
        The document's value.
    what : str
        Where it is in the document, for the error message.
    """
    if not isinstance(value, list):
        raise InputError(f"{what} must be a list")
    return value


def text(value: object, what: str) -> str:
    """``value`` if it is a non-empty string; else refused naming ``what``.

    Parameters
    ----------
    value : object
        The document's value.
    what : str
        Where it is in the document, for the error message.
    """
    if not isinstance(value, str) or not value:
        raise InputError(f"{what} must be a non-empty string")
    return value


def number(value: object, what: str, *, minimum: float = -math.inf,
           maximum: float = math.inf) -> float:
    """``value`` as a float if it is a finite number from ``minimum`` to ``maximum``.

    Else refused naming ``what`` (a 400-digit integer too, without echoing it).

    Parameters
    ----------
    value : object
        The document's value.
    what : str
        Where it is in the document, for the error message.
    minimum : float, optional
        The least value accepted.
    maximum : float, optional
        The largest value accepted.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{what} must be a number, got {value!r:.40}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf
    if not (math.isfinite(x) and minimum <= x <= maximum):
        bounds = " and ".join(text for text, bounded in ((f"≥ {minimum:g}", minimum > -math.inf),
                                                         (f"≤ {maximum:g}", maximum < math.inf))
                              if bounded)
        shown = f"{x:g}" if isinstance(value, int) else repr(value)
        raise InputError(f"{what} must be a finite number{' ' * bool(bounds)}{bounds}, got "
                         f"{shown}")
    return x


def path(base: Path, value: object, what: str) -> Path:
    """``value`` (a non-empty string) as a path relative to ``base``.

    Parameters
    ----------
    base : Path
        The document's folder.
    value : object
        The document's value.
    what : str
        Where it is in the document, for the error message.
    """
    return base / text(value, what)


#: The controllers a run sheet or bring-up can start, and their parameter tables.
CONTROLLERS = {"pd": CONTROLLER_PARAMETERS, "suppressor": SUPPRESSOR_PARAMETERS,
               "fmu": FMU_CONTROLLER_PARAMETERS}


def controller(value: object, what: str, base: Path | None = None) -> dict[str, Any]:
    """A controller's parameters, validated against that controller's own table.

    ``type`` is pd (the default), suppressor, fmu (a controller FMU: ``fmu`` and ``mapping``
    relative to ``base``, checked here, before anything starts), or command: a controller of
    the user's own, whose ``argv`` (a list of strings) is run as it is, with ``start_time_s``
    the sim time it switches on (what μ_pp before and after are split at); or in_process, a
    node the caller runs itself beside the rig (the bench's), with its ``start_time_s``.

    Parameters
    ----------
    value : object
        The controller's entry as the document has it.
    what : str
        Where it is in the document, for the error message.
    base : Path or None, optional
        The document's folder, which an FMU controller's ``fmu`` and ``mapping`` are relative
        to; None: the current directory.
    """
    items = dict(mapping(value, what))
    kind = items.pop("type", "pd")
    if kind in ("command", "in_process"):
        return _own_controller(kind, items, what)
    table = CONTROLLERS.get(kind) if isinstance(kind, str) else None
    if table is None:
        raise InputError(f"{what}: type must be one of {', '.join(CONTROLLERS)}, command or "
                         f"in_process, got {kind!r}")
    out: dict[str, Any] = {"type": kind}
    for key, v in items.items():
        spec = table.get(key)
        if spec is None:
            raise InputError(f"{what}: unknown key {key!r}; the keys of a {kind} controller "
                             f"are type, {', '.join(table)}")
        try:
            checked = spec.validate(v)
        except ConfigError as exc:
            raise InputError(f"{what}: {exc}") from None
        out[key] = checked
    if kind == "fmu":
        _check_fmu(out, what, Path.cwd() if base is None else base)
    return out


def _check_fmu(params: dict[str, Any], what: str, base: Path) -> None:
    """An FMU controller's files made absolute and checked (unpacked and wired), in place."""
    import tempfile

    from blade_rig_sim.fmi.archive import open_fmu
    from blade_rig_sim.fmi.mapping import read_mapping, wire

    if not params.get("fmu"):
        raise InputError(f"{what}: an fmu controller names its FMU (fmu: PATH)")
    for key in ("fmu", "mapping"):
        if params.get(key):
            params[key] = str((base / params[key]).resolve())
    try:
        with tempfile.TemporaryDirectory(prefix="blade-fmu-check-") as tmp:
            info = open_fmu(params["fmu"], Path(tmp) / "fmu")
            wire(info, read_mapping(params["mapping"]) if params.get("mapping") else None)
    except BladeRigError as exc:
        raise InputError(f"{what}: {exc}") from None


def _own_controller(kind: str, given: dict[str, Any], what: str) -> dict[str, Any]:
    """A controller of the user's own: a command line (``argv``), or run in process."""
    keys = {"argv", "start_time_s"} if kind == "command" else {"start_time_s"}
    unknown = set(given) - keys
    if unknown:
        raise InputError(f"{what}: unknown key(s) {', '.join(sorted(unknown))}; the keys of a "
                         f"{kind} controller are type, {', '.join(sorted(keys))}")
    out: dict[str, Any] = {"type": kind}
    if kind == "command":
        out["argv"] = [text(a, f"{what}: argv") for a in items(given.get("argv"),
                                                                f"{what}: argv")]
        if not out["argv"]:
            raise InputError(f"{what}: argv must name a command")
    out["start_time_s"] = number(given.get("start_time_s", 0.0), f"{what}: start_time_s",
                                 minimum=0.0, maximum=1e7)
    return out
