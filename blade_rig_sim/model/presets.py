"""Configurations a user starts from: the paper's presets and parameter files.

:func:`preset` is one of the paper's cases on its defaults, with flat-key overrides;
:func:`load_config` a ROS 2 parameters file (the packaged ``config/rig.yaml`` by default).
Both validate every key through :func:`~blade_rig_sim.model.params.config_from_values`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from blade_rig_sim.model.parameter_files import read_parameter_file
from blade_rig_sim.model.params import (
    Case,
    ParamValue,
    SimConfig,
    config_from_values,
    defaults,
    dotted,
)

__all__ = ["UNFORCED", "load_config", "preset"]


def load_config(
    path: str | Path | None = None, overrides: Mapping[str, object] | None = None, *,
    onera: Mapping[str, float] | None = None,
) -> SimConfig:
    """Load and validate a parameters file (default: the packaged ``config/rig.yaml``).

    Parameters
    ----------
    path : str or Path, optional
        A ROS 2 parameters file; its ``/**`` and ``rig_node`` sections are read.
    overrides : mapping, optional
        Flat parameter keys (``onera.sigma_m``) and values, applied last.
    onera : mapping, optional
        The values of a named ONERA set
        (:meth:`~blade_rig_sim.model.onera_sets.OneraSet.values`), applied after the file.

    Returns
    -------
    SimConfig
        The validated configuration.

    Raises
    ------
    ConfigError
        For a missing or malformed file, an unknown key or a value out of its range.
    """
    from blade_rig_sim.resources import default_config_path

    values = read_parameter_file(path if path is not None else default_config_path())
    values.update(onera or {})
    values.update(overrides or {})
    return config_from_values(values)


#: Overrides for an unforced run at θ0 = 0 starting with φ' = 0 (the paper's autonomous cases).
UNFORCED: dict[str, ParamValue] = {
    "theta_s_deg": 0.0, "freq_hz": 0.0, "theta0_deg": 0.0, "initial__phi_dot_radps": 0.0}


def preset(case: Case, **overrides: ParamValue) -> SimConfig:
    """Build the paper's defaults for one case, with flat-key overrides.

    Parameters
    ----------
    case : {"A", "B", "C"}
        A: freeplay and linear aerodynamics; B: a linear spring and ONERA stall; C: both.
    **overrides
        Parameters of the table by flat key, a nested key's dots written as ``__``
        (``initial__phi_rad=0.1``), in the table's units.

    Returns
    -------
    SimConfig
        The case's configuration, every override validated.

    Raises
    ------
    ConfigError
        For an unknown key or a value out of its range.

    Examples
    --------
    >>> cfg = preset("A", airspeed_mps=10.0, initial__phi_rad=0.1)
    >>> cfg.operating.airspeed_mps, cfg.initial.phi
    (10.0, 0.1)
    """
    flat: dict[str, object] = dict(defaults())
    flat["case"] = case
    flat.update(dotted(overrides))
    return config_from_values(flat)
