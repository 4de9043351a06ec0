"""Test environment: ROS on loopback only, logs in a temp dir, a domain per test process."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import settings

# CI runs the same examples every time (a failure there is reproducible); a developer's run
# explores new ones
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

REPO = Path(__file__).resolve().parent.parent

os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="blade_rig_roslog_"))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(REPO / "config/fastdds_localhost.xml"))
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def repo() -> Path:
    return REPO


# --- the two kinds of test --------------------------------------------------------------------
# A unit test starts no process, no ROS context and no browser, needs no root and waits on no
# wall clock; everything else is marked ``integration``. Unmarked tests are held to it: a
# unit test that starts a process or ROS fails, naming the rule (`make test-unit` runs them).
def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "integration: real processes, ROS, browser, root or "
                            "wall-clock waits (`make test-unit` leaves these out)")


def _refuse(what: str) -> object:
    def refused(*_args: object, **_kwargs: object) -> object:
        raise AssertionError(f"a unit test started {what}: mark it @pytest.mark.integration")
    return refused


@pytest.fixture(autouse=True)
def _unit_tests_stay_in_process(request: pytest.FixtureRequest,
                                monkeypatch: pytest.MonkeyPatch) -> None:
    if request.node.get_closest_marker("integration") is not None:
        return
    import multiprocessing.process
    import subprocess

    import rclpy

    monkeypatch.setattr(subprocess.Popen, "__init__", _refuse("a process"))
    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", _refuse("a process"))
    monkeypatch.setattr(rclpy, "init", _refuse("ROS (rclpy.init)"))


@pytest.fixture(autouse=True)
def _domains_given_back() -> Iterator[None]:
    """The ROS domains a test leased through the harness are released when it ends."""
    yield
    from tests.rig_harness import release_domains

    release_domains()
