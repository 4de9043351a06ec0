"""Run a bench's measuring function under another commit's ``blade_rig_sim``, in a child.

Speed claims are ratios against the previous kernel measured in the same run on the same
machine (the VM's speed varies from day to day by more than the gains): the baseline
commit's package is extracted with ``git archive`` into a temporary directory, put first on
``PYTHONPATH`` with its own numba cache, and the function is called there; the current tree
is measured the same way, in a child of its own, so both pay the same start-up.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path
from typing import Any

#: The last commit with the scalar (one trajectory per thread) kernel.
BASELINE = "c3cc7a6"
BENCHES = Path(__file__).resolve().parent
ROOT = BENCHES.parent


def measure(ref: str | None, module: str, function: str, **kwargs: Any) -> dict[str, Any]:
    """``module.function(**kwargs)`` (a JSON-able dict) under commit ``ref``, or under the
    working tree when ``ref`` is None."""
    with tempfile.TemporaryDirectory() as tmp:
        path = [str(BENCHES)]
        env = dict(os.environ)
        if ref is not None:
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "blade_rig_sim"],
                                     check=True, capture_output=True).stdout
            with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
                tar.extractall(tmp, filter="data")
            path.insert(0, tmp)
            env["NUMBA_CACHE_DIR"] = os.path.join(tmp, "numba-cache")
        env["PYTHONPATH"] = os.pathsep.join(path)
        code = (f"import json, blade_rig_sim, {module}\n"
                f"where = blade_rig_sim.__file__\n"
                f"assert {ref is None!r} or where.startswith({tmp!r}), where\n"
                f"print(json.dumps({module}.{function}(**{kwargs!r})))")
        done = subprocess.run([sys.executable, "-c", code], env=env, check=True, cwd=tmp,
                              capture_output=True, text=True)
        result: dict[str, Any] = json.loads(done.stdout.splitlines()[-1])
        return result

