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


@pytest.mark.integration  # waits on the wall clock (under a second)
def test_the_drain_waits_through_a_repair_for_what_was_sent_before_the_signal() -> None:
    """A reliable sample lost before the signal is repaired at its writer's next heartbeat,
    and the samples after it wait for it: nothing arrives for longer than any fixed quiet
    period. The drain ends when what was sent before is known to be in, not when it is quiet
    (with 0.5 s of quiet it ended before the repair: 1 run in 16 lost the burst)."""
    from types import SimpleNamespace

    from blade_rig_sim.ros.spinning import DRAIN_LIMIT_S, _drain

    calls: list[tuple[int, bool]] = []
    script = [(0, False)] * 80 + [(200, False), (0, True)]  # 0.8 s of nothing, then the repair

    def take() -> tuple[int, bool]:
        answer = script[min(len(calls), len(script) - 1)]
        calls.append(answer)
        return answer

    signals = SimpleNamespace(count=1)  # one signal came (not this process's handlers)
    _drain(signals, take)  # type: ignore[arg-type]
    assert (200, False) in calls and calls[-1] == (0, True)
    idle = [(0, True)]
    _drain(signals, lambda: idle[0])  # type: ignore[arg-type]  # all in: ends at once
    assert DRAIN_LIMIT_S > 0.8
