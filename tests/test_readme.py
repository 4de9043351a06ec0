"""The README's walk-through, run as a newcomer runs it: its commands, and the numbers it states.

Steps 1, 2 and 4 are taken from README.md itself and run by bash in a fresh folder that has the
repository's ``examples/`` (the live view of step 3 and the paper of step 5 have tests of their
own). Every ``# {...}`` line under a command is what it prints: a JSON line holding those keys
and values (``...`` stands for keys left out).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.rig_harness import REPO, next_domain

STEPS = ("**1. Run the rig and record.**", "**2. Analyse it, and open the pictures.**",
         "**4. Plug in a controller.**")


def step_block(readme: str, heading: str) -> str:
    """The first bash block after ``heading``."""
    after = readme[readme.index(heading):]
    return re.search(r"```bash\n(.*?)```", after, re.S).group(1)  # type: ignore[union-attr]


def stated(block: str) -> list[dict[str, Any]]:
    """The JSON the block's ``# {...}`` lines say its commands print."""
    out = []
    for line in block.splitlines():
        m = re.match(r"\s*# (\{.*\})", line)
        if m:
            out.append(json.loads(m.group(1).replace(", ...}", "}")))
    return out


def test_the_stated_lines_of_the_walk_through_are_read() -> None:
    readme = (REPO / "README.md").read_text()
    assert [len(stated(step_block(readme, s))) for s in STEPS] == [0, 1, 2]


@pytest.mark.integration
def test_the_walk_through_prints_the_numbers_it_states(tmp_path: Path) -> None:
    readme = (REPO / "README.md").read_text()
    (tmp_path / "examples").symlink_to(REPO / "examples")
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
           "ROS_DOMAIN_ID": str(next_domain()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_LOG_DIR": str(tmp_path / "ros-logs")}
    for heading in STEPS:
        block = step_block(readme, heading)
        res = subprocess.run(["bash", "-euo", "pipefail", "-c", block], cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=300, check=False)
        assert res.returncode == 0, f"{heading}\n{res.stdout}\n{res.stderr[-3000:]}"
        printed = [json.loads(line) for line in res.stdout.splitlines()
                   if line.startswith("{")]
        for want in stated(block):
            assert any(all(got.get(k) == v for k, v in want.items()) for got in printed), (
                heading, want, printed)
