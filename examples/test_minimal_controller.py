"""The README's controller, tested as a user tests their own: with the blade_rig pytest plugin.

The fixture comes with the package (its ``pytest11`` entry point); this file imports only the
plugin's helpers. Run it with ``pytest examples/test_minimal_controller.py``.
"""

import sys
from pathlib import Path

from blade_rig_sim.testing import assert_suppressed

CONTROLLER = [sys.executable, str(Path(__file__).with_name("minimal_controller.py")),
              "--kd", "0.0025", "--start", "4.0"]
#: Case A unforced at 11 m/s: a flutter limit cycle the controller is to suppress.
FLUTTER = {"case": "A", "airspeed_mps": 11.0, "theta0_deg": 0.0, "theta_s_deg": 0.0,
           "freq_hz": 0.0, "initial__phi_rad": 0.1, "initial__phi_dot_radps": 0.0}


def test_the_controller_suppresses_flutter(blade_rig):
    result = blade_rig.run(CONTROLLER, start_time_s=4.0, dwell_s=12.0, **FLUTTER)
    assert result.motion is not None and result.mu_pp_before > 1.0  # it was fluttering
    assert_suppressed(result, by=10)


def test_without_the_controller_the_blade_keeps_fluttering(blade_rig):
    result = blade_rig.run(None, dwell_s=12.0, **FLUTTER)
    assert result.ok and result.mu_pp > 1.0


def test_it_holds_with_real_sensors_and_a_failing_servo(blade_rig):
    result = blade_rig.run(CONTROLLER, start_time_s=4.0, dwell_s=12.0, sensors="realistic",
                           faults=[{"kind": "servo_rate_limit", "at_s": 6.0,
                                    "rate_limit_radps": 2.0}], **FLUTTER)
    assert_suppressed(result, by=10)
