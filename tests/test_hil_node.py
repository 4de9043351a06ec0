"""The HIL bench through ROS: a running rig_node measures with noise, takes a fault list at run
time, announces it, and publishes the truth beside the measurement."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from blade_rig_sim.protocol import EVENTS_TOPIC, TRUTH_JOINT_STATES
from tests.rig_harness import RELIABLE, rig, stamp_s

pytestmark = pytest.mark.integration  # real processes, ROS

NOISE_PSD = 1e-6  # rad²/Hz: σ = sqrt(S f / 2) = 0.022 rad at 1 kHz


def set_string(probe: Any, name: str, value: str) -> Any:
    from rcl_interfaces.msg import Parameter as ParamMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    req = SetParameters.Request(parameters=[ParamMsg(name=name, value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value=value))])
    return probe.call(SetParameters, "/rig_node/set_parameters", req).results[0]


def test_a_running_rig_measures_takes_faults_and_publishes_the_truth() -> None:
    with rig("rig.qos:=reliable", f"rig.sensors.pitch.noise_psd:={NOISE_PSD!r}") as (_, probe):
        truth: list[JointState] = []
        events: list[dict[str, Any]] = []
        probe.node.create_subscription(JointState, TRUTH_JOINT_STATES.name, truth.append,
                                       RELIABLE)
        probe.node.create_subscription(
            String, EVENTS_TOPIC, lambda m: events.append(json.loads(m.data)),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        assert probe.spin_until(lambda: len(truth) > 500 and len(probe.joints) > 500)
        true_phi = {round(stamp_s(m), 6): m.position[1] for m in truth}
        error = [m.position[1] - true_phi[round(stamp_s(m), 6)] for m in probe.joints
                 if round(stamp_s(m), 6) in true_phi]
        assert len(error) > 400
        assert np.std(error) == pytest.approx(math.sqrt(NOISE_PSD * 500), rel=0.2)

        done = set_string(probe, "rig.faults", '[{"kind": "dropout", "for_s": 0.3}]')
        assert done.successful, done.reason

        def ended() -> bool:
            return any(e.get("event") == "fault" and e["phase"] == "end" for e in events)

        assert probe.spin_until(ended, 20), events
        start, end = (next(e["t_s"] for e in events if e.get("phase") == phase)
                      for phase in ("start", "end"))
        assert end == pytest.approx(start + 0.3)
        assert probe.spin_until(lambda: max(stamp_s(m) for m in probe.joints) > end + 0.1
                                and max(stamp_s(m) for m in truth) > end + 0.1)
        probe.spin_for(0.2)  # a reliable stream's repaired samples may come after later ones
        measured = {round(stamp_s(m), 3) for m in probe.joints}
        lost = sorted(t for t in {round(stamp_s(m), 3) for m in truth} if t not in measured)
        assert lost[0] == pytest.approx(start + 0.001) and lost[-1] == pytest.approx(end - 0.001)
        assert len(lost) == 299  # every state between the fault's start and its end, no other

        bad = set_string(probe, "rig.faults", "[{")
        assert not bad.successful and "not JSON" in bad.reason and "\n" not in bad.reason
