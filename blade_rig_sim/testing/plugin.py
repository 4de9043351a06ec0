"""The pytest plugin ``blade_rig``: the :func:`blade_rig` fixture (a :class:`~.bench.Bench`).

Loaded by pytest through the package's ``pytest11`` entry point, so a user's test needs no
import to use the fixture::

    def test_my_controller(blade_rig):
        result = blade_rig.run(["python", "my_controller.py"], case="A", airspeed_mps=11.0,
                               theta_s_deg=0.0, freq_hz=0.0, start_time_s=4.0)
        assert_suppressed(result, by=10)   # from blade_rig_sim.testing

Each test's runs get a ROS domain of their own, leased (:mod:`~blade_rig_sim.testing.domains`:
a lock on the machine, and no DDS participant on it already), so that two pytest processes,
or pytest-xdist's workers (``pytest -n 2``), never share one and give the numbers of a serial
run; discovery stays on loopback, and bags and logs go under the test's ``tmp_path``.
``--blade-rig-domain N`` holds domain N for the whole session instead, and is refused in one
line when N is taken.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import pytest

from blade_rig_sim.errors import InputError
from blade_rig_sim.testing.bench import Bench
from blade_rig_sim.testing.domains import Lease, lease

__all__ = ["RUN_LINE", "blade_rig", "pytest_addoption", "pytest_configure",
           "pytest_terminal_summary", "pytest_unconfigure"]

#: The key of a run's line among a test's ``user_properties`` (they reach the summary from
#: pytest-xdist's workers too).
RUN_LINE = "blade_rig run"

_SESSION_LEASE = pytest.StashKey[Lease]()


def pytest_addoption(parser: pytest.Parser) -> None:
    """The plugin's option: the ROS domain its benches use.

    Parameters
    ----------
    parser : pytest.Parser
        pytest's option parser.
    """
    parser.addoption("--blade-rig-domain", type=int, default=None,
                     help="the ROS domain id of every blade_rig fixture run, held for the "
                          "session (default: a free one leased per test)")


def pytest_configure(config: pytest.Config) -> None:
    """Lease ``--blade-rig-domain`` for the session, or refuse it in one line if taken.

    pytest-xdist's controller runs no test and leases nothing (its workers each try, and all
    but one are refused: one domain cannot serve two workers).

    Parameters
    ----------
    config : pytest.Config
        pytest's configuration.
    """
    chosen = config.getoption("--blade-rig-domain")
    xdist_controller = bool(getattr(config.option, "numprocesses", None)) and not hasattr(
        config, "workerinput")
    if chosen is None or xdist_controller:
        return
    try:
        config.stash[_SESSION_LEASE] = lease(int(chosen))
    except InputError as exc:
        raise pytest.UsageError(f"--blade-rig-domain: {exc}") from None


def pytest_unconfigure(config: pytest.Config) -> None:
    """Give the session's domain back.

    Parameters
    ----------
    config : pytest.Config
        pytest's configuration.
    """
    held = config.stash.get(_SESSION_LEASE, None)
    if held is not None:
        held.release()


@pytest.fixture
def blade_rig(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[Bench]:
    """A :class:`~.bench.Bench` on a ROS domain of its own, its runs under ``tmp_path``."""
    logs = tmp_path / "ros-logs"
    logs.mkdir()
    held = request.config.stash.get(_SESSION_LEASE, None)
    with lease() if held is None else contextlib.nullcontext(held) as domain:
        yield Bench(tmp_path, {"ROS_DOMAIN_ID": str(domain.domain),
                               "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                               "ROS_LOG_DIR": str(logs)},
                    note=lambda line: request.node.user_properties.append((RUN_LINE, line)))


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Every bench run of the session in one line each, after the tests (no ``-s`` needed).

    Parameters
    ----------
    terminalreporter : pytest.TerminalReporter
        pytest's terminal reporter.
    """
    lines = [f"{report.nodeid.split('::')[-1]}: {value}"
             for reports in terminalreporter.stats.values() for report in reports
             if getattr(report, "when", None) == "call"
             for key, value in getattr(report, "user_properties", ()) if key == RUN_LINE]
    if lines:
        terminalreporter.section("blade_rig runs")
        for line in lines:
            terminalreporter.line(line)

