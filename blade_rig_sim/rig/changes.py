"""A parameter change, validated before anything is applied.

Every door that changes parameters (a peer's SetParameters, the live view, a run sheet's
dwell) goes through :func:`plan`: each value is checked against its
:class:`~blade_rig_sim.model.params.ParamSpec`, a read-only key is refused, a new fault list
is parsed and checked against the run, and the sensors are rebuilt for a new publish period,
all before the session changes anything. The ROS node plans in rclpy's on-set callback and
applies in its post-set callback, so that nothing is applied that rclpy does not store, and
nothing half-applied is ever seen.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.params import ParamValue
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.disturbances import Disturbances
from blade_rig_sim.rig.parameters import ALL_PARAMETERS, RigSettings, publish_every
from blade_rig_sim.rig.sensors import SensorChain

__all__ = ["ParameterPlan", "plan"]


@dataclass(frozen=True)
class ParameterPlan:
    """A parameter change, checked: the new values and what they make, ready to apply."""

    updates: dict[str, ParamValue]
    merged: dict[str, ParamValue]
    settings: RigSettings
    schedule: tuple[faults.Fault, ...] | None  # a new fault list, or None: the list kept
    added: tuple[faults.Fault, ...]  # faults added to the list from now
    publish_every: int
    chain: SensorChain | None  # the sensors on the (new) publish period


def plan(values: Mapping[str, ParamValue], changes: Mapping[str, object], *,
         disturb: Disturbances, time_s: float, dt_s: float) -> ParameterPlan:
    """Everything a change needs, checked, and nothing changed.

    Parameters
    ----------
    values : mapping
        The run's parameters now.
    changes : mapping
        Parameter names and values, as a door gives them; unknown names are ignored (they
        belong to rclpy).
    disturb : Disturbances
        The run's sensors and faults, which a new fault list or publish rate is checked
        against.
    time_s : float
        The sim time [s] a new fault list's times count from.
    dt_s : float
        The step [s].

    Returns
    -------
    ParameterPlan
        What :meth:`~blade_rig_sim.rig.session.RigSession.apply_parameters` applies.

    Raises
    ------
    BladeRigError
        In one line, naming the parameter (an :class:`~blade_rig_sim.errors.InputError` for
        a read-only one or a fault list the run cannot take).
    """
    updates: dict[str, ParamValue] = {}
    for key, value in changes.items():
        spec = ALL_PARAMETERS.get(key)
        if spec is None:
            continue
        updates[key] = spec.validate(value)
        if not spec.runtime:
            raise InputError(f"{key} is read-only")
    merged = {**values, **updates}
    settings = RigSettings.from_values(merged)
    schedule = faults.parse(settings.faults, time_s) if "rig.faults" in updates else None
    if schedule is not None:
        disturb.check_faults(schedule)
    added = faults.parse(settings.add_faults, time_s) if "rig.add_faults" in updates else ()
    if added:
        kept = len(schedule if schedule is not None else disturb.schedule.faults)
        if kept + len(added) > faults.MAX_FAULTS:
            raise InputError(f"rig.add_faults: {len(added)} faults more than the {kept} of the "
                             f"list make more than {faults.MAX_FAULTS}")
        disturb.check_faults(added)
    every = publish_every(settings.publish_rate_hz, dt_s)
    chain = (disturb.chain_for(every * dt_s) if "rig.publish_rate_hz" in updates
             else disturb.chain)
    return ParameterPlan(updates, merged, settings, schedule, added, every, chain)
