"""The options that several ``blade-rig`` verbs share.

A run's operating point, ``--set``, ``--onera-set``, and how they become the model's parameters;
the dask cluster a batch of runs may go to.
"""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from blade_rig_sim.errors import InputError

__all__ = ["add_onera_set", "add_run_options", "add_sweep_options", "load", "onera_values",
           "overrides", "scalar", "scheduler", "set_values"]


def add_run_options(p: argparse.ArgumentParser) -> None:
    """Add the operating-point options (``--config``, ``--case``, ``--U``, …, ``--set``).

    Parameters
    ----------
    p : argparse.ArgumentParser
        The verb's parser.
    """
    p.add_argument("--config", type=Path, help="ROS parameters YAML (default: config/rig.yaml)")
    p.add_argument("--case", choices=("A", "B", "C"))
    p.add_argument("--U", dest="airspeed_mps", type=float, metavar="M_PER_S", help="airspeed")
    p.add_argument("--theta0-deg", type=float)
    p.add_argument("--theta-s-deg", type=float)
    p.add_argument("--freq-hz", type=float)
    p.add_argument("--phi0", type=float, metavar="RAD", help="initial φ")
    p.add_argument("--phid0", type=float, metavar="RAD_PER_S", help="initial φ'")
    p.add_argument("--beta0", type=float, metavar="RAD", help="initial β")
    p.add_argument("--betad0", type=float, metavar="RAD_PER_S", help="initial β'")
    p.add_argument("--dt", type=float, metavar="S", help="RK4 step")
    add_onera_set(p)
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="any model parameter, e.g. --set onera.sigma_m=0 (repeatable)",
    )


def add_onera_set(p: argparse.ArgumentParser) -> None:
    """Add ``--onera-set``.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The verb's parser.
    """
    from blade_rig_sim.model.onera_sets import ONERA_SETS

    p.add_argument("--onera-set", metavar="NAME", help="a named set of ONERA constants ("
                   f"{', '.join(ONERA_SETS)}); replaces the file's onera.*, --set still wins")


_OPTION_KEYS = {
    "case": "case", "airspeed_mps": "airspeed_mps", "theta0_deg": "theta0_deg",
    "theta_s_deg": "theta_s_deg", "freq_hz": "freq_hz", "phi0": "initial.phi_rad",
    "phid0": "initial.phi_dot_radps", "beta0": "initial.beta_rad",
    "betad0": "initial.beta_dot_radps", "dt": "dt_s",
}


def overrides(args: argparse.Namespace) -> dict[str, object]:
    """The model parameters the options set, as ``{key: value}``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    """
    out: dict[str, object] = {
        key: getattr(args, attr)
        for attr, key in _OPTION_KEYS.items()
        if getattr(args, attr, None) is not None
    }
    out.update(set_values(args.set))
    return out


def set_values(items: Sequence[str]) -> dict[str, int | float | str]:
    """``--set KEY=VALUE`` options as a flat mapping (values typed as int, float or str).

    Parameters
    ----------
    items : sequence of str
        The ``KEY=VALUE`` texts.
    """
    out: dict[str, int | float | str] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise InputError(f"--set expects KEY=VALUE, got {item!r}")
        out[key.strip()] = scalar(text.strip())
    return out


def scalar(text: str) -> int | float | str:
    """A ``--set`` value: an int, else a float, else the text.

    Parameters
    ----------
    text : str
        The value's text.
    """
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def load(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """The run's configuration from ``--config`` and the options.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    """
    from blade_rig_sim.model.presets import load_config

    return load_config(args.config, overrides(args), onera=onera_values(args))


def onera_values(args: argparse.Namespace) -> dict[str, float] | None:
    """The values of the set ``--onera-set`` names, if any.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    """
    from blade_rig_sim.model.onera_sets import onera_set

    return None if args.onera_set is None else onera_set(args.onera_set).values()




def add_sweep_options(p: argparse.ArgumentParser) -> None:
    """Add how sweeps run.

    ``--arithmetic``, ``--scheduler``, ``--allow-remote-scheduler`` and the ``--tls-*`` files.

    Parameters
    ----------
    p : argparse.ArgumentParser
        The verb's parser.
    """
    from blade_rig_sim.model.arithmetic import ARITHMETIC, SWEEP_ARITHMETIC

    p.add_argument("--arithmetic", choices=tuple(ARITHMETIC), default=SWEEP_ARITHMETIC,
                   help="the batch kernel's: exact, or fused multiply-adds (faster, the last "
                        f"bits differ; default {SWEEP_ARITHMETIC})")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the sweeps on this dask.distributed cluster (default: local cores)")
    p.add_argument("--allow-remote-scheduler", action="store_true",
                   help="accept a scheduler off this machine (dask can run code here: only "
                        "one you trust)")
    p.add_argument("--tls-ca", metavar="FILE", help="CA of a tls:// dask cluster")
    p.add_argument("--tls-cert", metavar="FILE", help="this client's certificate")
    p.add_argument("--tls-key", metavar="FILE", help="this client's private key")


@contextlib.contextmanager
def scheduler(args: argparse.Namespace) -> Iterator[Any]:
    """The dask client ``--scheduler`` names (None without one), closed at the end.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.
    """
    from blade_rig_sim.report.cluster import SchedulerTLS, connect

    tls_files = (args.tls_ca, args.tls_cert, args.tls_key)
    if any(tls_files) and not all(tls_files):
        raise InputError("--tls-ca, --tls-cert and --tls-key go together")
    tls = SchedulerTLS(ca_file=args.tls_ca, cert_file=args.tls_cert,
                       key_file=args.tls_key) if all(tls_files) else None
    client = connect(args.scheduler, allow_remote=args.allow_remote_scheduler,
                     tls=tls) if args.scheduler else None
    try:
        yield client
    finally:
        if client is not None:
            client.close()  # type: ignore[no-untyped-call]
