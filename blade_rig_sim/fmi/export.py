"""Export the blade as a co-simulation FMU (FMI 2.0 with pythonfmu, FMI 3.0 with pythonfmu3).

The FMU carries a configuration (:data:`~blade_rig_sim.fmi.blade.CONFIGURATION_FILE`: every
parameter's value, the start values of its FMI parameters) and the package's own source in
its resources folder; its binary is the library's, which runs the FMU's script in the
importer's Python. So an importing tool needs a CPython of the version that exported it
with the packages :data:`FMU_NEEDS` installed (the FMI page of the docs lists them). The
model description states every parameter's unit, range and meaning as the parameter table
has them.
"""

from __future__ import annotations

import json
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

from blade_rig_sim.errors import InputError
from blade_rig_sim.files import atomic_output
from blade_rig_sim.fmi.blade import CONFIGURATION_FILE, checked_values
from blade_rig_sim.fmi.variables import INPUTS, OUTPUTS, PARAMETER_SPECS
from blade_rig_sim.model.parameter_table import PARAMETERS
from blade_rig_sim.model.params import config_from_values

__all__ = ["FMU_NEEDS", "MODEL_NAME", "FmiVersion", "export_fmu"]

FmiVersion = Literal[2, 3]
#: The FMU's model name and identifier (its binary's and script's name).
MODEL_NAME = "BladeSection"
#: What the FMU's Python needs installed beside the source it carries (the kernel and the servo).
FMU_NEEDS = ("numpy", "numba", "scipy", "PyYAML")
#: Per FMI version: the module of the slave and the library's base class.
_SCRIPTS = {2: ("blade_rig_sim.fmi.slave2", "pythonfmu", "Fmi2Slave"),
            3: ("blade_rig_sim.fmi.slave3", "pythonfmu3", "Fmi3Slave")}


def export_fmu(values: Mapping[str, object], out: str | Path, *,
               fmi_version: FmiVersion = 2) -> Path:
    """Write an FMU of the blade configured by ``values``.

    Parameters
    ----------
    values : mapping
        Parameter values by name (the parameter table's keys and ``rig.servo.*``); the
        others keep their defaults. They are the FMU's parameters' start values.
    out : str or Path
        The ``.fmu`` file to write (whole or not at all).
    fmi_version : {2, 3}
        The FMI version.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    InputError
        For a value the parameter table refuses, or a file that cannot be written.
    """
    if fmi_version not in _SCRIPTS:
        raise InputError(f"FMI version {fmi_version!r}: expected 2 or 3")
    checked = checked_values(values)
    config_from_values({k: checked[k] for k in PARAMETERS})  # the model's own consistency rules
    target = Path(out)
    if target.suffix != ".fmu":
        raise InputError(f"{target}: an FMU's name ends in .fmu")
    with tempfile.TemporaryDirectory(prefix="blade-fmu-") as tmp:
        stage, build = Path(tmp) / "stage", Path(tmp) / "build"
        stage.mkdir()
        script = stage / f"{MODEL_NAME}.py"
        script.write_text(_script(fmi_version))
        (stage / CONFIGURATION_FILE).write_text(json.dumps(checked, indent=1))
        package = Path(__file__).resolve().parents[1]  # the blade_rig_sim folder
        shutil.copytree(package, stage / package.name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "dashboard"))
        built = _build(fmi_version, script, build, [stage / CONFIGURATION_FILE,
                                                    stage / package.name])
        with atomic_output(target) as tmp_fmu:
            _finish(built, tmp_fmu, fmi_version)
    return target


def _script(fmi_version: FmiVersion) -> str:
    """The FMU's script: the slave, named where the libraries look for it.

    pythonfmu3 finds the class by reading the script for ``class NAME(... Fmi3Slave ...)``, so
    the script defines it, as the package's slave with the base named again.
    """
    module, library, base = _SCRIPTS[fmi_version]
    return (f'"""The blade FMU\'s script (FMI {fmi_version}.0)."""\n\n'
            f"from {library} import {base}\n\nfrom {module} import {MODEL_NAME} as Face\n\n"
            f'__all__ = ["{MODEL_NAME}"]\n\n\n'
            f"class {MODEL_NAME}(Face, {base}):\n"
            f'    """The blade section of Tang & Dowell (:mod:`{module}`)."""\n')


def _build(fmi_version: FmiVersion, script: Path, build: Path, files: list[Path]) -> Path:
    """The library's FMU of ``script`` and ``files`` in the folder ``build``."""
    if fmi_version == 2:
        from pythonfmu.builder import FmuBuilder
    else:
        from pythonfmu3.builder import FmuBuilder
    return Path(FmuBuilder.build_FMU(script, dest=build, project_files=files))


def _finish(built: Path, out: Path, fmi_version: FmiVersion) -> None:
    """``built`` rewritten as ``out``: its model description completed (FMI 2 only)."""
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml" and fmi_version == 2:
                data = _completed_fmi2(data)
            dst.writestr(info.filename, data)


def _completed_fmi2(xml: bytes) -> bytes:
    """Pythonfmu's FMI 2 description with units, ranges and the initial unknowns.

    pythonfmu writes neither units nor ``min``/``max``, and no ``InitialUnknowns``, which
    FMI 2 requires for outputs computed at initialisation (fmpy's validation says so).
    """
    root = ET.fromstring(xml)
    units = {s.name: s.unit for s in (*INPUTS, *OUTPUTS)}
    units |= {k: s.unit for k, s in PARAMETER_SPECS.items()}
    used: set[str] = set()
    outputs: list[int] = []
    for index, var in enumerate(root.iter("ScalarVariable"), start=1):
        name = var.get("name", "")
        real = var.find("Real")
        if var.get("causality") == "output":
            outputs.append(index)
        if real is None:
            continue
        if units.get(name):
            real.set("unit", units[name])
            used.add(units[name])
        spec = PARAMETER_SPECS.get(name)
        if spec is not None:
            for attr, bound in (("min", spec.lo), ("max", spec.hi)):
                if abs(bound) != float("inf"):
                    real.set(attr, repr(float(bound)))
    definitions = ET.Element("UnitDefinitions")
    for unit in sorted(used):
        ET.SubElement(definitions, "Unit", name=unit)
    children = list(root)
    at = next(i for i, child in enumerate(children) if child.tag == "CoSimulation") + 1
    root.insert(at, definitions)
    structure = root.find("ModelStructure")
    assert structure is not None
    initial = ET.SubElement(structure, "InitialUnknowns")
    for index in outputs:
        ET.SubElement(initial, "Unknown", index=str(index))
    return bytes(ET.tostring(root, encoding="utf-8", xml_declaration=True))
