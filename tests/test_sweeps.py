"""Sweeps: Lyapunov companions, a real dask.distributed cluster on loopback, bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from distributed import Client, LocalCluster

from blade_rig_sim.analysis.lyapunov import largest_lyapunov
from blade_rig_sim.errors import InputError
from blade_rig_sim.model.presets import preset
from blade_rig_sim.report.bifurcation import bifurcation
from blade_rig_sim.report.cluster import connect
from blade_rig_sim.report.sweeps import SweepResult, sweep

FORCED_A = preset("A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5, freq_hz=10.0,
                  initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
FORCED_C = preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)


@pytest.fixture(scope="module")
def cluster() -> Iterator[LocalCluster]:
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as lc:
        yield lc


def assert_same(a: SweepResult, b: SweepResult) -> None:
    for name in ("div_step", "max_abs_phi", "min_phi", "max_phi", "std_phi", "sec_phi",
                 "sec_phi_dot", "sec_n", "lyapunov_per_s"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_sweep_lyapunov_equals_benettin_on_one_trajectory() -> None:
    # in exact arithmetic, as the one-trajectory Benettin's
    res = sweep(FORCED_A, duration_s=70.0, transient_s=10.0, lyapunov="all",
                arithmetic="exact", airspeed_mps=np.array([8.0, 22.0]))
    assert res.lyapunov_per_s[0] == largest_lyapunov(FORCED_A, periods=500)  # 600 periods in all
    assert res.lyapunov_per_s[0] > 1.0 and res.lyapunov_per_s[1] < 0.0  # F1 chaos, F2 periodic
    assert res.classify() == ["chaotic", "periodic-5"]


def test_lambda_where_the_section_does_not_decide_is_the_same_lambda() -> None:
    # a periodic row, a chaotic one, one that diverges, a static one, in a shuffled batch: only
    # the chaotic row is left to λ1 by its section, and it gets the one-pass value bit for bit
    kw = {"duration_s": 70.0, "transient_s": 10.0,
          "airspeed_mps": np.array([22.0, 8.0, 30.0, 8.0]),
          "theta_s_rad": np.array([0.026, 0.026, 0.026, 0.0])}
    every = sweep(FORCED_A, lyapunov="all", **kw)
    undecided = sweep(FORCED_A, lyapunov="undecided", **kw)
    assert every.classify() == undecided.classify() == [
        "periodic-5", "chaotic", "divergent", "static"]
    assert undecided.undecided().tolist() == [False, True, False, False]
    assert undecided.lyapunov_per_s[1] == every.lyapunov_per_s[1] > 1.0
    assert np.isnan(undecided.lyapunov_per_s[[0, 2, 3]]).all()
    assert np.isfinite(every.lyapunov_per_s[[0, 3]]).all()
    for name in ("div_step", "sec_phi", "sec_n", "std_phi", "max_abs_phi"):
        np.testing.assert_array_equal(getattr(every, name), getattr(undecided, name))


def test_a_lyapunov_choice_that_is_not_one_is_refused() -> None:
    with pytest.raises(InputError, match="lyapunov must be one of none, all, undecided"):
        sweep(FORCED_A, duration_s=1.0, transient_s=0.5, lyapunov=True)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="arithmetic must be one of exact, fused"):
        sweep(FORCED_A, duration_s=1.0, transient_s=0.5, arithmetic="fast")  # type: ignore[arg-type]


def test_companions_do_not_change_the_trajectories() -> None:
    kw = {"duration_s": 15.0, "transient_s": 5.0, "phi": np.linspace(-0.8, 0.8, 9)}
    with_l, without = sweep(FORCED_C, lyapunov="all", **kw), sweep(FORCED_C, **kw)
    np.testing.assert_array_equal(with_l.sec_phi, without.sec_phi)
    np.testing.assert_array_equal(with_l.div_step, without.div_step)
    assert np.all(np.isnan(without.lyapunov_per_s))
    assert np.all(np.isnan(with_l.lyapunov_per_s[with_l.diverged]))
    assert np.all(np.isfinite(with_l.lyapunov_per_s[~with_l.diverged]))


def test_a_dask_cluster_gives_the_local_numbers_row_for_row(cluster: LocalCluster) -> None:
    kw = {"duration_s": 12.0, "transient_s": 2.0, "lyapunov": "all",
          "phi": np.linspace(-0.8, 0.8, 23), "phi_dot": np.linspace(-80, 80, 23)}
    with Client(cluster) as client:
        remote = sweep(FORCED_C, client=client, **kw)
    local = sweep(FORCED_C, **kw)
    assert remote.diverged.any() and not remote.diverged.all()
    assert_same(remote, local)


def test_a_bifurcation_diagram_on_a_cluster_is_the_local_one(cluster: LocalCluster) -> None:
    values = np.linspace(2.3, 2.7, 9)
    with Client(cluster) as client:
        (remote,) = bifurcation(FORCED_A, "theta_s", values, duration_s=14.0, transient_s=4.0,
                                client=client).diagrams
    (local,) = bifurcation(FORCED_A, "theta_s", values, duration_s=14.0,
                           transient_s=4.0).diagrams
    assert remote.classes == local.classes
    np.testing.assert_array_equal(remote.sec_phi, local.sec_phi)
    np.testing.assert_array_equal(remote.lyapunov_per_s, local.lyapunov_per_s)


@pytest.mark.integration
def test_paper_with_scheduler_writes_the_local_claims(cluster: LocalCluster,
                                                      tmp_path: Path) -> None:
    def paper(out: Path, *extra: str) -> dict[str, object]:
        res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "paper", "--quick",
                              "--only", "fig7", "--out", str(out), *extra],
                             capture_output=True, text=True, timeout=300, check=False)
        assert res.returncode == 0, res.stderr
        claims: dict[str, object] = json.loads((out / "claims.json").read_text())[0]
        return claims

    remote = paper(tmp_path / "remote", "--scheduler", cluster.scheduler_address)
    assert remote == paper(tmp_path / "local")
    assert cluster.scheduler_address in (tmp_path / "remote/report.md").read_text()


@pytest.mark.integration
def test_an_unreachable_scheduler_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot use the dask scheduler"):
        connect("tcp://127.0.0.1:9", timeout_s=1.0)
    res = subprocess.run([sys.executable, "-m", "blade_rig_sim", "paper", "--quick",
                          "--scheduler", "no-port", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=60, check=False)
    assert res.returncode == 2 and "dask scheduler" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "claims.json").exists()


@pytest.mark.parametrize(("rows", "message"), [
    ({"phi": np.zeros(3), "airspeed_mps": np.full(4, 10.0)}, "one common length"),
    ({"pitch": np.zeros(3)}, "unknown sweep rows"),
    ({"phi": np.zeros((2, 2))}, "one-dimensional"),
    ({"airspeed_mps": np.array([10.0, np.nan])}, "finite"),
])
def test_malformed_sweeps_are_refused(rows: dict[str, np.ndarray], message: str) -> None:
    with pytest.raises(InputError, match=message):
        sweep(FORCED_A, duration_s=1.0, transient_s=0.5, **rows)


@pytest.mark.parametrize(("duration_s", "transient_s"), [(1.0, 2.0), (math.inf, 1.0),
                                                         (math.nan, 1.0), (1e12, 1.0),
                                                         (2.0, -1.0)])
def test_a_run_length_no_sweep_can_take_is_refused(duration_s: float, transient_s: float) -> None:
    with pytest.raises(InputError, match=r"need 0 <= transient < duration <= 100000 s"):
        sweep(FORCED_A, duration_s=duration_s, transient_s=transient_s, phi=np.zeros(2))


def test_a_scheduler_off_this_machine_needs_an_explicit_flag() -> None:
    with pytest.raises(InputError, match=r"not on this machine.*--allow-remote-scheduler"):
        connect("tcp://10.1.2.3:8786", timeout_s=1.0)
    with pytest.raises(InputError, match="expected tcp://HOST:PORT"):
        connect("http://127.0.0.1:8786")
    from blade_rig_sim.network import is_loopback

    assert all(map(is_loopback, ("127.0.0.1", "127.1.2.3", "localhost", "::1", "[::1]")))
    assert not any(map(is_loopback, ("10.1.2.3", "0.0.0.0", "example.org", "127.evil.org")))


def test_the_timeout_holds_against_a_server_that_is_not_dask() -> None:
    import http.server
    import threading
    import time

    class Quiet(http.server.BaseHTTPRequestHandler):
        def log_message(self, format: str, *args: object) -> None:
            """Not a test's business."""

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        t0 = time.monotonic()
        with pytest.raises(InputError, match="dask scheduler"):
            connect(f"tcp://127.0.0.1:{server.server_address[1]}", timeout_s=2.0)
        assert time.monotonic() - t0 < 10.0
    finally:
        server.shutdown()


def test_a_tls_cluster_is_used_with_its_certificates(tmp_path: Path) -> None:
    from distributed import Security

    from blade_rig_sim.report.cluster import SchedulerTLS

    security = Security.temporary()
    files = {}
    for name in ("tls_ca_file", "tls_client_cert", "tls_client_key"):
        files[name] = tmp_path / f"{name}.pem"
        files[name].write_text(getattr(security, name))
    tls = SchedulerTLS(ca_file=str(files["tls_ca_file"]), cert_file=str(files["tls_client_cert"]),
                       key_file=str(files["tls_client_key"]))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls",
                      security=security, host="127.0.0.1", dashboard_address=None) as lc:
        assert lc.scheduler_address.startswith("tls://")
        client = connect(lc.scheduler_address, tls=tls)
        try:
            kw = {"duration_s": 2.0, "transient_s": 1.0, "phi": np.linspace(-0.1, 0.1, 4)}
            assert_same(sweep(FORCED_C, client=client, **kw), sweep(FORCED_C, **kw))
        finally:
            client.close()
        with pytest.raises(InputError, match="tls"):
            connect(lc.scheduler_address)
