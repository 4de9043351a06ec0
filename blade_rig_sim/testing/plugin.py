"""The pytest plugin ``blade_rig``: the :func:`blade_rig` fixture (a :class:`~.bench.Bench`).

Loaded by pytest through the package's ``pytest11`` entry point, so a user's test needs no
import to use the fixture::

    def test_my_controller(blade_rig):
        result = blade_rig.run(["python", "my_controller.py"], case="A", airspeed_mps=11.0,
                               theta_s_deg=0.0, freq_hz=0.0, start_time_s=4.0)
        assert_suppressed(result, by=10)   # from blade_rig_sim.testing

Each test's runs get a ROS domain of their own (``--blade-rig-domain`` or a free pick),
discovery on loopback, and their bags and logs under the test's ``tmp_path``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from blade_rig_sim.testing.bench import DOMAINS, Bench

_picked = [(os.getpid() * 7) % len(DOMAINS)]


def pytest_addoption(parser: pytest.Parser) -> None:
    """The plugin's option: the ROS domain its benches use."""
    parser.addoption("--blade-rig-domain", type=int, default=None,
                     help="the ROS domain id of the blade_rig fixture's runs (default: a "
                          "different one per test)")


def _domain(config: pytest.Config) -> int:
    chosen = config.getoption("--blade-rig-domain")
    if chosen is not None:
        return int(chosen)
    _picked[0] += 1
    return DOMAINS[_picked[0] % len(DOMAINS)]


@pytest.fixture
def blade_rig(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Bench]:
    """A :class:`~.bench.Bench` on a ROS domain of its own, its runs under ``tmp_path``."""
    logs = tmp_path / "ros-logs"
    logs.mkdir()
    yield Bench(tmp_path, {"ROS_DOMAIN_ID": str(_domain(request.config)),
                           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                           "ROS_LOG_DIR": str(logs)})
