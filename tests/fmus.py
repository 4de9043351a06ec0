"""Controller FMUs this project did not export, built for the tests.

:func:`c_pd_fmu` compiles ``examples/fmu/pd_controller.c`` with gcc against the FMI 2.0
headers fmpy ships and zips it with its model description; ``defines`` make a variant that
crashes or hangs.
"""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "fmu"
HEADERS = Path(fmpy.__file__).parent / "c-code"


def c_pd_fmu(out: Path, **defines: float) -> Path:
    """The C PD controller as an FMU at ``out`` (``CRASH_AT_S=2.0``, ``HANG_AT_S=…``)."""
    so = out.with_suffix(".so")
    flags = [f"-D{k}={v!r}" for k, v in defines.items()]
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", "-Wall", "-Werror", "-Wno-unused-parameter",
                    f"-I{HEADERS}", *flags, "-o", str(so), str(EXAMPLES / "pd_controller.c"),
                    "-lm"], check=True)
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(EXAMPLES / "pd_controller.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/pd_controller.so")
    so.unlink()
    return out


def python_pd_fmu(out: Path) -> Path:
    """The PD controller of ``examples/fmu/pd_pythonfmu.py`` as an FMU built with pythonfmu."""
    from pythonfmu.builder import FmuBuilder

    built = Path(FmuBuilder.build_FMU(EXAMPLES / "pd_pythonfmu.py", dest=out.parent))
    return built.rename(out)
