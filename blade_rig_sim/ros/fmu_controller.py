"""``fmu_controller``: a controller FMU in the loop, answering each stamped state of the rig.

The FMU (FMI 2.0 or 3.0 co-simulation, ``blade_rig_sim.fmi``) is checked, wired through its
mapping and run in a process of its own (:class:`~blade_rig_sim.fmi.host.FmuHost`). For each
state of ``/joint_states`` the rig signals (the state's time, β, β', φ, φ' and the swashplate
law at that time) go to the FMU's inputs, one ``doStep`` is taken from the state's time over
the spacing of the states (the FMU's default step for the first), and the output becomes the
stamped answer on ``/pitch_command_stamped``: lockstep at the state rate. Before
``start_time_s`` the answer is the swashplate law (the FMU is stepped all the same).

A crash, a hang past ``step_deadline_s`` or an error status ends the FMU and this node only,
never the rig: the failure is logged in one line, the state it was answering goes
unanswered, and the node exits with status 1 (a run sheet's line and the bench then end with
the verdict ``controller_exited``, the rig's state and bag intact; a rig on its own falls back
to the swashplate law). On exit the node prints a JSON line: answers, failures, the
failure's line and the mean wall time of a step.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sensor_msgs.msg import JointState

from blade_rig_sim.errors import ConfigError
from blade_rig_sim.fmi.archive import open_fmu
from blade_rig_sim.fmi.host import FmuError, FmuHost
from blade_rig_sim.fmi.mapping import read_mapping, wire
from blade_rig_sim.rig.parameters import FMU_CONTROLLER_PARAMETERS
from blade_rig_sim.ros.controller import StateAnswerer
from blade_rig_sim.ros.spinning import run_node

__all__ = ["FmuController", "main"]


class FmuController(StateAnswerer):
    """A controller FMU answering the rig's stamped states.

    Parameters
    ----------
    **kwargs : object
        Passed on to ``rclpy.node.Node`` (``context``, ``parameter_overrides`` …).

    Raises
    ------
    BladeRigError
        When the FMU or its mapping is refused, or the FMU cannot be initialised (one line).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fmu_controller", **kwargs)
        values = {}
        for name, spec in FMU_CONTROLLER_PARAMETERS.items():
            self.declare_parameter(name, spec.default)
            values[name] = spec.validate(self.get_parameter(name).value)
        if not values["fmu"]:
            raise ConfigError("fmu", "no FMU given (-p fmu:=PATH)")
        self.start_time_s = float(values["start_time_s"])
        self._folder = tempfile.TemporaryDirectory(prefix="blade-fmu-")
        info = open_fmu(str(values["fmu"]), Path(self._folder.name) / "fmu")
        doc = read_mapping(str(values["mapping"])) if values["mapping"] else None
        self.wiring = wire(info, doc)
        self.first_step_s = info.default_step_s or 1e-3
        self.host: FmuHost | None = FmuHost(
            info, [link.variable.value_reference for link in self.wiring.inputs],
            [self.wiring.output.variable.value_reference], self.wiring.parameters,
            step_deadline_s=float(values["step_deadline_s"]))
        self.answers = 0
        self.failure = ""
        self.step_wall_s = 0.0
        self._last_t: float | None = None

    def answer(self, t: float, msg: JointState) -> float | None:
        """The FMU's command for the state; None once the FMU has failed.

        Parameters
        ----------
        t : float
            Sim time of the state [s].
        msg : sensor_msgs.msg.JointState
            The state: flap then pitch.
        """
        host = self.host
        if host is None:
            return None
        law = self.law_at(t)
        signals = {"t": t, "beta": msg.position[0], "beta_dot": msg.velocity[0],
                   "phi": msg.position[1], "phi_dot": msg.velocity[1], "theta_law": law}
        step = t - self._last_t if self._last_t is not None and t > self._last_t \
            else self.first_step_s
        began = time.perf_counter()
        try:
            (out,) = host.step(t, step, self.wiring.input_values(signals))
        except FmuError as exc:
            self.failure = str(exc)
            self.get_logger().error(f"the controller FMU failed, no more answers: {exc}")
            self.close()
            return None
        self.step_wall_s += time.perf_counter() - began
        self._last_t = t
        self.answers += 1
        return self.wiring.command(out) if t >= self.start_time_s else law

    @property
    def failed(self) -> bool:
        """Whether the FMU has failed (the node is done)."""
        return bool(self.failure)

    def close(self) -> None:
        """End the FMU's process and remove its unpacked files."""
        host, self.host = self.host, None
        if host is not None:
            host.close()
        self._folder.cleanup()

    def report(self) -> dict[str, object]:
        """What the node did: answers, the mean wall time of a step, the failure if any."""
        return {"answers": self.answers, "fmu_failures": int(self.failed),
                "failure": self.failure or None,
                "step_us": round(1e6 * self.step_wall_s / self.answers, 1) if self.answers
                else None}


def _on_exit(node: FmuController) -> None:
    node.close()
    print(json.dumps(node.report()), flush=True)


def main(args: Sequence[str] | None = None) -> int:
    """Run the FMU controller node until it is interrupted or its FMU fails.

    Parameters
    ----------
    args : sequence of str or None, optional
        ROS arguments; None: the process's.
    """
    return run_node("fmu_controller", sys.argv if args is None else args, FmuController,
                    done=lambda node: node.failed, on_exit=_on_exit,
                    status=lambda node: 1 if node.failed else 0)


if __name__ == "__main__":
    sys.exit(main())
