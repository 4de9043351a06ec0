"""The process set-up every ROS process of the package shares (no process started here)."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from blade_rig_sim.ros.spinning import PROFILE_VARIABLES, use_package_profile


def test_the_package_profile_is_used_unless_the_user_names_one(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for name in PROFILE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    use_package_profile()
    chosen = Path(next(v for v in map(os.environ.get, PROFILE_VARIABLES) if v))
    period = ET.parse(chosen).getroot().find(".//{*}data_writer/{*}times/{*}heartbeatPeriod")
    assert period is not None and period.findtext("{*}nanosec") == "100000000"

    own = tmp_path / "mine.xml"
    for name in PROFILE_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv(PROFILE_VARIABLES[0], str(own))
    use_package_profile()
    assert not os.environ.get(PROFILE_VARIABLES[1])
