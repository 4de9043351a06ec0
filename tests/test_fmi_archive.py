"""An FMU from elsewhere is refused in one line before anything of it runs."""

from __future__ import annotations

import zipfile
from pathlib import Path

import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.fmi import archive
from blade_rig_sim.fmi.archive import open_fmu

_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="{version}" modelName="pd" guid="{{x}}">
  {kinds}
  <DefaultExperiment stepSize="0.001"/>
  <ModelVariables>{variables}</ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""
_VARS2 = """
    <ScalarVariable name="phi" valueReference="0" causality="input">
      <Real unit="rad" start="0"/></ScalarVariable>
    <ScalarVariable name="theta_cmd" valueReference="1" causality="output">
      <Real/></ScalarVariable>"""


def _fmu(path: Path, *, version: str = "2.0", kinds: str = '<CoSimulation modelIdentifier="pd"/>',
         variables: str = _VARS2, md: str | None = None,
         binary: str = "binaries/linux64/pd.so", extra: dict[str, bytes] | None = None) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", md if md is not None else
                   _MD.format(version=version, kinds=kinds, variables=variables))
        if binary:
            z.writestr(binary, b"\x7fELF")
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return path


def test_a_well_formed_fmu_is_read(tmp_path: Path) -> None:
    info = open_fmu(_fmu(tmp_path / "pd.fmu"), tmp_path / "x")
    assert info.fmi_version == "2.0" and info.model_identifier == "pd"
    assert info.variables["phi"].unit == "rad" and info.variables["phi"].causality == "input"
    assert info.variables["theta_cmd"].value_reference == 1 and info.default_step_s == 0.001
    assert (tmp_path / "x" / "binaries" / "linux64" / "pd.so").read_bytes() == b"\x7fELF"


@pytest.mark.parametrize("name", ["../evil.so", "/etc/evil", "resources/../../evil",
                                  "C:/evil", "..\\evil"])
def test_a_member_that_climbs_out_is_refused(tmp_path: Path, name: str) -> None:
    with pytest.raises(InputError, match="climbs out"):
        open_fmu(_fmu(tmp_path / "e.fmu", extra={name: b"x"}), tmp_path / "x")
    assert not (tmp_path / "evil.so").exists() and not (tmp_path / "evil").exists()


def test_a_link_or_a_name_twice_is_refused(tmp_path: Path) -> None:
    path = _fmu(tmp_path / "l.fmu")
    with zipfile.ZipFile(path, "a") as z:
        link = zipfile.ZipInfo("resources/passwd")
        link.external_attr = (0o120777 << 16)
        z.writestr(link, "/etc/passwd")
    with pytest.raises(InputError, match="is a link"):
        open_fmu(path, tmp_path / "x")
    path = _fmu(tmp_path / "d.fmu")
    with zipfile.ZipFile(path, "a") as z, pytest.warns(UserWarning):
        z.writestr("modelDescription.xml", "<x/>")
    with pytest.raises(InputError, match="twice"):
        open_fmu(path, tmp_path / "y")


def test_a_zip_bomb_stops_at_the_bound_of_what_is_written(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(archive, "MAX_UNPACKED_BYTES", 1024**2)
    bomb = _fmu(tmp_path / "b.fmu", extra={"resources/zeros": bytes(8 * 1024**2)})
    assert bomb.stat().st_size < 64 * 1024
    with pytest.raises(InputError, match="unpacks to more than 1 MiB"):
        open_fmu(bomb, tmp_path / "x")
    assert sum(p.stat().st_size for p in (tmp_path / "x").rglob("*") if p.is_file()) \
        <= 1024**2 + 1024**2  # at most the bound and the chunk that crossed it


def test_an_entity_bomb_and_a_million_variables_are_refused(tmp_path: Path) -> None:
    laughs = ('<?xml version="1.0"?><!DOCTYPE l [<!ENTITY a "aaaaaaaaaa">'
              + "".join(f'<!ENTITY {c} "{("&" + p + ";") * 10}">'
                        for p, c in zip("abcdefgh", "bcdefghi", strict=True))
              + ']><fmiModelDescription fmiVersion="2.0">&i;</fmiModelDescription>')
    with pytest.raises(InputError, match="DTD or entities"):
        open_fmu(_fmu(tmp_path / "x.fmu", md=laughs), tmp_path / "x")
    many = "".join(f'<ScalarVariable name="v{i}" valueReference="{i}"><Real/></ScalarVariable>'
                   for i in range(archive.MAX_VARIABLES + 1))
    with pytest.raises(InputError, match="more than 100000 variables"):
        open_fmu(_fmu(tmp_path / "m.fmu", variables=many), tmp_path / "y")


@pytest.mark.parametrize("kwargs, message", [
    ({"kinds": '<ModelExchange modelIdentifier="pd"/>'}, "model-exchange"),
    ({"version": "1.0"}, "FMI version '1.0'"),
    ({"binary": "binaries/win64/pd.dll"}, "no binary for this platform"),
    ({"binary": ""}, "no binary for this platform"),
    ({"md": "not xml <"}, "not XML"),
    ({"kinds": '<CoSimulation modelIdentifier="../pd"/>'}, "modelIdentifier"),
])
def test_what_the_rig_cannot_step_is_refused(tmp_path: Path, kwargs: dict[str, str],
                                             message: str) -> None:
    with pytest.raises(InputError, match=message) as caught:
        open_fmu(_fmu(tmp_path / "f.fmu", **kwargs), tmp_path / "x")  # type: ignore[arg-type]
    assert "\n" not in str(caught.value)


def test_not_a_zip_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "n.fmu").write_bytes(b"PK\x03\x04 but not really")
    with pytest.raises(InputError, match="not a readable FMU"):
        open_fmu(tmp_path / "n.fmu", tmp_path / "x")
    with pytest.raises(InputError, match="no such FMU"):
        open_fmu(tmp_path / "missing.fmu", tmp_path / "x")


@pytest.mark.parametrize("version", [2, 3])
def test_the_exported_blade_passes_the_checks(tmp_path: Path, version: int) -> None:
    from blade_rig_sim.fmi.export import export_fmu

    fmu = export_fmu({}, tmp_path / "blade.fmu", fmi_version=version)  # type: ignore[arg-type]
    info = open_fmu(fmu, tmp_path / "x")
    assert info.fmi_version == f"{version}.0" and info.model_identifier == "BladeSection"
    assert info.variables["U"].causality == "input" and info.variables["U"].unit == "m/s"
    assert info.variables["phi"].causality == "output"
