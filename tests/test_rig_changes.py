"""Parameter changes on their own: everything checked before anything is applied."""

from __future__ import annotations

import json

import pytest

from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.model.params import config_from_values
from blade_rig_sim.rig.changes import ParameterPlan, plan
from blade_rig_sim.rig.diagnostics import Counters
from blade_rig_sim.rig.disturbances import Disturbances
from blade_rig_sim.rig.findings import FINDINGS, Tally
from blade_rig_sim.rig.inputs import KernelInputs
from blade_rig_sim.rig.parameters import ALL_PARAMETERS
from blade_rig_sim.rig.sensors import SensorSpec
from blade_rig_sim.rig.servo import Servo, ServoSpec
from blade_rig_sim.stepping.stepper import Stepper


def _plan(changes: dict[str, object]) -> ParameterPlan:
    values = {k: s.default for k, s in ALL_PARAMETERS.items()}
    config = config_from_values(values)
    inputs = KernelInputs(Stepper(config), airspeed_mps=config.operating.airspeed_mps,
                          law=config.operating.law, on_held=lambda *_: None)
    disturb = Disturbances(SensorSpec.from_values(values), (), inputs=inputs,
                           servo=Servo(ServoSpec.from_values(values), config.dt_s),
                           period_s=config.dt_s)
    return plan(values, changes, disturb=disturb, time_s=2.0, dt_s=config.dt_s)


def test_a_plan_holds_the_checked_values_and_what_they_make() -> None:
    faults = json.dumps([{"kind": "gust_step", "amplitude_mps": 2.0}])
    planned = _plan({"airspeed_mps": 14, "rig.publish_rate_hz": 500.0, "rig.faults": faults,
                     "use_sim_time": False})  # rclpy's own: ignored
    assert planned.updates == {"airspeed_mps": 14.0, "rig.publish_rate_hz": 500.0,
                               "rig.faults": faults}
    assert planned.publish_every == 2 and planned.settings.publish_rate_hz == 500.0
    assert planned.schedule is not None and planned.schedule[0].at_s == 2.0  # from now, t = 2 s


@pytest.mark.parametrize(("changes", "said"), [
    ({"airspeed_mps": 1e6}, "airspeed_mps"),
    ({"dt_s": 1e-4}, "dt_s is read-only"),
    ({"rig.faults": '[{"kind": []}]'}, "kind"),
    ({"rig.faults": '[{"kind": "gust_step", "at_s": 1e300}]'}, "at_s"),
])
def test_a_refused_change_names_its_parameter_in_one_line(changes: dict[str, object],
                                                          said: str) -> None:
    with pytest.raises(BladeRigError, match=said) as refused:
        _plan(changes)
    assert "\n" not in str(refused.value)


def test_every_finding_counts_a_counter_that_exists_or_warns() -> None:
    names = set(Counters.__dataclass_fields__)
    for name, finding in FINDINGS.items():
        assert finding.counter in names | {""} and (finding.counter or finding.warning), name
    assert names <= {f.counter for f in FINDINGS.values()}  # every counter has its finding
    tally = Tally(lambda: 0.0, lambda _: None)
    tally.note("qos", topic="/t", policy="RELIABILITY")
    assert tally.counts.qos_incompatible == 1
