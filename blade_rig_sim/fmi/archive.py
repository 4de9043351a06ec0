"""An FMU from elsewhere, checked before anything of it runs: hostile until then.

:func:`open_fmu` unpacks an FMU into a folder of its own and reads its model description, and
refuses, in one line naming the file, what a rig must not take in:

- an archive that is no zip, a member whose name climbs out of the folder (``..``, an absolute
  path, a drive), a link, a name twice; extraction is bounded by the bytes written
  (:data:`MAX_UNPACKED_BYTES`), never by the sizes the archive claims (a zip bomb stops where
  it passes the bound);
- a ``modelDescription.xml`` over :data:`MAX_DESCRIPTION_BYTES`, with a DTD or entities (an
  entity bomb; read with defusedxml), with more than :data:`MAX_VARIABLES` variables, of an
  FMI version other than 2.0 and 3.0, or without co-simulation (model exchange only);
- no binary for this platform (``binaries/linux64`` for FMI 2, ``binaries/x86_64-linux`` for
  FMI 3).
"""

from __future__ import annotations

import shutil
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Literal
from xml.etree.ElementTree import ParseError

from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring

from blade_rig_sim.errors import InputError

__all__ = ["MAX_DESCRIPTION_BYTES", "MAX_UNPACKED_BYTES", "MAX_VARIABLES", "FmuInfo",
           "Variable", "open_fmu"]

#: The most an FMU may unpack to [bytes].
MAX_UNPACKED_BYTES = 512 * 1024**2
#: The largest model description read [bytes].
MAX_DESCRIPTION_BYTES = 16 * 1024**2
#: The most variables a model description may declare.
MAX_VARIABLES = 100_000
#: The binaries' folder for this platform, per FMI version.
PLATFORM_FOLDER = {"2.0": "linux64", "3.0": "x86_64-linux"}
_CHUNK = 1024**2


@dataclass(frozen=True)
class Variable:
    """One variable of an FMU's model description.

    Parameters
    ----------
    name : str
        Its name.
    value_reference : int
        Its value reference.
    causality : str
        ``input``, ``output``, ``parameter`` …
    type : str
        ``Real``, ``Float64``, ``Integer``, ``Boolean`` …
    unit : str
        Its declared unit ("" when none).
    """

    name: str
    value_reference: int
    causality: str
    type: str
    unit: str


@dataclass(frozen=True)
class FmuInfo:
    """An unpacked, checked FMU.

    Parameters
    ----------
    path : Path
        The FMU file.
    folder : Path
        Where it is unpacked.
    fmi_version : {"2.0", "3.0"}
        Its FMI version.
    model_identifier : str
        Its co-simulation model identifier (its binary's name).
    variables : dict
        Its variables by name.
    default_step_s : float or None
        Its default experiment's step size [s], if it states one.
    token : str
        Its ``guid`` (FMI 2) or ``instantiationToken`` (FMI 3).
    """

    path: Path
    folder: Path
    fmi_version: Literal["2.0", "3.0"]
    model_identifier: str
    variables: dict[str, Variable]
    default_step_s: float | None
    token: str


def open_fmu(path: str | Path, folder: str | Path) -> FmuInfo:
    """Unpack the FMU at ``path`` into ``folder`` (made empty) and check it.

    Parameters
    ----------
    path : str or Path
        The FMU file.
    folder : str or Path
        The folder to unpack it into; what it holds is removed first.

    Raises
    ------
    InputError
        One line naming the FMU and what is wrong with it.
    """
    fmu, out = Path(path), Path(folder)
    if not fmu.is_file():
        raise InputError(f"{fmu}: no such FMU file")
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    try:
        with zipfile.ZipFile(fmu) as archive:
            _unpack(fmu, archive, out)
    except (zipfile.BadZipFile, OSError, EOFError, NotImplementedError) as exc:
        raise InputError(f"{fmu}: not a readable FMU (zip): {exc}") from None
    info = _describe(fmu, out)
    binary = (out / "binaries" / PLATFORM_FOLDER[info.fmi_version]
              / f"{info.model_identifier}.so")
    if not binary.is_file():
        raise InputError(f"{fmu}: no binary for this platform "
                         f"(binaries/{PLATFORM_FOLDER[info.fmi_version]}/"
                         f"{info.model_identifier}.so)")
    return info


def _unpack(fmu: Path, archive: zipfile.ZipFile, out: Path) -> None:
    """Every member into ``out``, each name checked, the bytes written bounded."""
    written, seen = 0, set()
    for member in archive.infolist():
        name = member.filename
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if (not parts or name.startswith(("/", "\\")) or ".." in parts
                or (parts[0].endswith(":"))):
            raise InputError(f"{fmu}: member {name[:200]!r} climbs out of the FMU's folder")
        if stat.S_ISLNK(member.external_attr >> 16):
            raise InputError(f"{fmu}: member {name[:200]!r} is a link")
        if name in seen:
            raise InputError(f"{fmu}: member {name[:200]!r} is in the archive twice")
        seen.add(name)
        target = out.joinpath(*parts)
        if member.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        with archive.open(member) as src, target.open("wb") as dst:
            while chunk := src.read(_CHUNK):
                written += len(chunk)
                if written > MAX_UNPACKED_BYTES:
                    raise InputError(f"{fmu}: unpacks to more than "
                                     f"{MAX_UNPACKED_BYTES // 1024**2} MiB (stopped there)")
                dst.write(chunk)


def _describe(fmu: Path, out: Path) -> FmuInfo:
    """The checked model description of an unpacked FMU."""
    md = out / "modelDescription.xml"
    if not md.is_file():
        raise InputError(f"{fmu}: no modelDescription.xml")
    if md.stat().st_size > MAX_DESCRIPTION_BYTES:
        raise InputError(f"{fmu}: modelDescription.xml is over "
                         f"{MAX_DESCRIPTION_BYTES // 1024**2} MiB")
    try:
        root = fromstring(md.read_bytes(), forbid_dtd=True)
    except DefusedXmlException as exc:
        raise InputError(f"{fmu}: modelDescription.xml has a DTD or entities "
                         f"({type(exc).__name__})") from None
    except ParseError as exc:
        raise InputError(f"{fmu}: modelDescription.xml is not XML: {exc}") from None
    version = root.get("fmiVersion", "")
    major = "3.0" if version.startswith("3.") else "2.0" if version == "2.0" else None
    if major is None:
        raise InputError(f"{fmu}: FMI version {version[:20]!r}; expected 2.0 or 3.0")
    cs = root.find("CoSimulation")
    if cs is None:
        raise InputError(f"{fmu}: no co-simulation (a model-exchange FMU cannot be stepped "
                         "by the rig)")
    identifier = cs.get("modelIdentifier", "")
    if not identifier or "/" in identifier or identifier.startswith("."):
        raise InputError(f"{fmu}: co-simulation modelIdentifier {identifier[:80]!r}")
    variables = _variables(fmu, root, major)
    experiment = root.find("DefaultExperiment")
    step = experiment.get("stepSize") if experiment is not None else None
    try:
        default_step = float(step) if step is not None else None
    except ValueError:
        default_step = None
    token = root.get("guid" if major == "2.0" else "instantiationToken", "")
    return FmuInfo(fmu, out, major, identifier, variables, default_step,  # type: ignore[arg-type]
                   token)


def _variables(fmu: Path, root: object, major: str) -> dict[str, Variable]:
    """The variables of a model description, by name."""
    found: dict[str, Variable] = {}
    container = root.find("ModelVariables")  # type: ignore[attr-defined]
    if container is None:
        raise InputError(f"{fmu}: no ModelVariables")
    for count, node in enumerate(container, start=1):
        if count > MAX_VARIABLES:
            raise InputError(f"{fmu}: more than {MAX_VARIABLES} variables")
        if major == "2.0":
            typed = next(iter(node), None)
            kind, unit = (typed.tag, typed.get("unit", "")) if typed is not None else ("", "")
        else:
            kind, unit = node.tag, node.get("unit", "")
        try:
            vr = int(node.get("valueReference", ""))
        except ValueError:
            raise InputError(f"{fmu}: variable {node.get('name', '')[:80]!r} has no "
                             "valueReference") from None
        name = node.get("name", "")
        found[name] = Variable(name, vr, node.get("causality", "local"), kind, unit)
    return found
