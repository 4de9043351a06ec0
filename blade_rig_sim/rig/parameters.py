"""The rig's own parameters (``rig.*``), beside the model's.

The model's are :data:`~blade_rig_sim.model.parameter_table.PARAMETERS`.

One table, read by the session, declared by the ROS node with the same ranges and documentation.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

from blade_rig_sim.model.params import PARAMETERS, ParamSpec, ParamValue, whole_steps
from blade_rig_sim.rig import faults
from blade_rig_sim.rig.sensors import SENSOR_PARAMETERS, SensorChain, SensorSpec

__all__ = ["ALL_PARAMETERS", "CONTROLLER_PARAMETERS", "FMU_CONTROLLER_PARAMETERS",
           "NODE_PARAMETERS", "SUPPRESSOR_PARAMETERS", "RigSettings", "check_rig_values",
           "publish_every"]


#: The node's own parameters (the model's are
#: :data:`~blade_rig_sim.model.parameter_table.PARAMETERS`).
NODE_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("rig.real_time_factor", 1.0,
                  "sim seconds per wall second (0 = as fast as possible)", lo=0.01, hi=100.0,
                  also=(0.0,), runtime=True),
        ParamSpec("rig.publish_rate_hz", 1000.0, "publish rate in sim time (capped at 1/dt)",
                  unit="Hz", lo=0.1, hi=1e6, runtime=True),
        ParamSpec("rig.scene_rate_hz", 30.0,
                  "rate of the 3D scene (/blade_rig/scene) in sim time, at most the publish "
                  "rate; 0 = no scene", unit="Hz", lo=0.0, hi=1e6),
        ParamSpec("rig.max_catchup_steps", 200,
                  "steps one tick may take to catch up after a stall", lo=1, hi=100000),
        ParamSpec("rig.on_divergence", "stop", "what a diverged run does",
                  choices=("stop", "reset", "hold")),
        ParamSpec("rig.command_timeout_s", 0.1, "sim time after which a pitch command is stale",
                  unit="s", lo=0.0, hi=60.0, lo_open=True),
        ParamSpec("rig.qos", "reliable", "QoS of the high-rate streams (reliable matches "
                  "reliable and best-effort subscribers alike)",
                  choices=("sensor_data", "reliable")),
        ParamSpec("rig.start_paused", False, "start paused (for lockstep use)"),
        ParamSpec("rig.wait_for_controller_s", 0.0,
                  "free-running: hold sim time at 0 until a peer publishes pitch commands, at "
                  "most this long (0 = start at once; lockstep always waits)", unit="s",
                  lo=0.0, hi=3600.0),
        ParamSpec("rig.command_delay_ms", 0.0,
                  "a stamped command takes effect this long in sim time after the state it "
                  "answers (a fixed loop delay; free-running, one arriving later takes effect "
                  "at once, counted as late_commands); 0 = on arrival", unit="ms", lo=0.0,
                  hi=1000.0),
        ParamSpec("rig.step_count", 1, "steps one ~/step call takes", lo=1, hi=100000,
                  runtime=True),
        ParamSpec("rig.servo.bandwidth_hz", 40.0, "pitch servo natural frequency", unit="Hz",
                  lo=0.0, hi=1000.0, lo_open=True),
        ParamSpec("rig.servo.damping", 0.7, "pitch servo damping ratio", lo=0.0, hi=10.0,
                  lo_open=True),
        ParamSpec("rig.servo.rate_limit_radps", 10.0, "pitch servo rate limit", unit="rad/s",
                  lo=0.0, hi=1000.0, lo_open=True),
        ParamSpec("rig.servo.position_limit_deg", 20.0, "pitch servo position limit",
                  unit="deg", lo=0.0, hi=90.0, lo_open=True),
        ParamSpec("rig.lockstep", False,
                  "wait for a pitch command after every publish (HIL lockstep)"),
        ParamSpec("rig.lockstep_timeout_s", 1.0, "wall time a lockstep rig waits for a command",
                  unit="s", lo=0.0, hi=600.0, lo_open=True),
        ParamSpec("rig.first_answer_timeout_s", 0.0,
                  "wall time a rig waiting for a controller (lockstep, or "
                  "rig.wait_for_controller_s) waits for its first command (lockstep) or for "
                  "it to appear, after which the run ends as no_answer (0 = wait for ever)",
                  unit="s", lo=0.0, hi=3600.0),
        ParamSpec("rig.progress", False, "print the sim time on stderr once a wall second "
                  "(for a supervisor's progress bar)"),
        ParamSpec("rig.record", False, "record what the rig publishes and accepts into a bag"),
        ParamSpec("rig.bag_dir", "bags", "directory of the rig's bags"),
        ParamSpec("rig.bag_name", "",
                  "bag name (default rig-<UTC timestamp>); never overwritten"),
        ParamSpec("rig.flush_interval_s", 1.0, "longest stretch of data a crash may lose",
                  unit="s", lo=0.0, hi=60.0, lo_open=True),
        ParamSpec("rig.live", False, "serve the live view (Foxglove WebSocket and dashboard)"),
        ParamSpec("rig.live_host", "127.0.0.1",
                  "address the live view listens on; anything but loopback is a warning"),
        ParamSpec("rig.live_port", 8765, "Foxglove WebSocket port (0 = any free port)",
                  lo=0, hi=65535),
        ParamSpec("rig.live_http_port", 8780, "dashboard HTTP port (0 = any free port)",
                  lo=0, hi=65535),
        ParamSpec("rig.live_allowed_origins", "",
                  "browser origins besides the dashboard's own that may connect to the live "
                  "view, comma-separated scheme://host[:port] ('foxglove' names the Foxglove "
                  "web app's, https://app.foxglove.dev); native clients send none and may"),
        ParamSpec("rig.live_rate_hz", 100.0, "live view messages per wall second, at most",
                  unit="Hz", lo=1.0, hi=200.0),
        ParamSpec("rig.duration_s", 0.0,
                  "stop (and close the bag) after this sim time; 0 = never", unit="s",
                  lo=0.0, hi=1e7),
        ParamSpec("rig.faults", "", "faults and disturbances scheduled in sim time: a JSON "
                  "list of {kind, at_s, for_s, …} (the HIL guide); a new list replaces the "
                  "old", runtime=True),
        ParamSpec("rig.add_faults", "", "faults added from now, the list's others going on "
                  "(a JSON list as `rig.faults`'s, its times counted from now): a test "
                  "script's door", runtime=True),
    )
} | SENSOR_PARAMETERS
ALL_PARAMETERS = {**PARAMETERS, **NODE_PARAMETERS}


def check_rig_values(values: Mapping[str, ParamValue]) -> None:
    """The rig's rules for a full set of values, before a rig starts on them.

    Each declared key in its range, and the durations at least one step of ``dt_s``.

    Parameters
    ----------
    values : mapping
        Validated values of every parameter.
    """
    for key, value in values.items():
        spec = ALL_PARAMETERS.get(key)
        if spec is not None:
            spec.validate(value)
    dt = float(values.get("dt_s", PARAMETERS["dt_s"].default))
    whole_steps(float(values.get("rig.duration_s", 0.0)), dt, "rig.duration_s")
    faults.parse(str(values.get("rig.faults", "")))
    sensors = SensorSpec.from_values(values)
    if not sensors.perfect:  # the sensors' rates and filters against the publish period
        rate = float(values.get("rig.publish_rate_hz", 1.0 / dt))
        SensorChain(sensors, publish_every(rate, dt) * dt)


def publish_every(rate_hz: float, dt_s: float) -> int:
    """Steps between two publishes at ``rig.publish_rate_hz`` (at least one).

    Parameters
    ----------
    rate_hz : float
        The publish rate [Hz].
    dt_s : float
        The step [s].
    """
    return max(1, round(1.0 / (rate_hz * dt_s)))


@dataclass(frozen=True, kw_only=True)
class RigSettings:
    """The rig's own parameters (``rig.*``), typed and read once.

    The rooms read attributes, not keys; the servo's parameters are :class:`~.servo.ServoSpec`.
    """

    real_time_factor: float
    publish_rate_hz: float
    scene_rate_hz: float
    max_catchup_steps: int
    on_divergence: str
    command_timeout_s: float
    qos: str
    start_paused: bool
    wait_for_controller_s: float
    command_delay_ms: float
    step_count: int
    lockstep: bool
    lockstep_timeout_s: float
    first_answer_timeout_s: float
    progress: bool
    record: bool
    bag_dir: str
    bag_name: str
    flush_interval_s: float
    duration_s: float
    faults: str
    add_faults: str

    @classmethod
    def from_values(cls, values: Mapping[str, ParamValue]) -> RigSettings:
        """From validated values (each as its parameter declares it).

        Parameters
        ----------
        values : mapping
            Validated values by parameter name.
        """
        def typed(name: str) -> ParamValue:
            spec = NODE_PARAMETERS[f"rig.{name}"]
            value: ParamValue = spec.kind(values[spec.key])
            return value

        return cls(**{f.name: typed(f.name) for f in fields(cls)})  # type: ignore[arg-type]


#: The example pitch controller's parameters (``pitch_controller``, run sheets, bring-up).
CONTROLLER_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("kp", 0.0, "proportional gain on φ", unit="rad/rad", lo=-100.0, hi=100.0,
                  runtime=True),
        ParamSpec("kd", 0.0025, "derivative gain on φ'", unit="s", lo=-1.0, hi=1.0,
                  runtime=True),
        ParamSpec("enabled", True, "add the PD term to the swashplate law", runtime=True),
        ParamSpec("start_time_s", 0.0, "sim time at which the PD term switches on", unit="s",
                  lo=0.0, hi=1e7, runtime=True),
        ParamSpec("limit_deg", 5.0, "bound of the PD term |θ_cmd − law|", unit="deg", lo=0.0,
                  hi=30.0, runtime=True),
        ParamSpec("slew_limit_radps", 50.0, "slew-rate limit of θ_cmd (the servo's own is 10)",
                  unit="rad/s", lo=0.0,
                  hi=1000.0, lo_open=True, runtime=True),
        ParamSpec("delay_s", 0.0, "artificial processing time per command (tests)", unit="s",
                  lo=0.0, hi=1.0, runtime=True),
    )
}

#: The model-based flutter suppressor's parameters (``flutter_suppressor``, run sheets).
SUPPRESSOR_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("delay_steps", 1, "loop delay the design assumes besides the injected one "
                  "(DDS and the controller: p50 0.8 ms, p99 1.2 ms measured)",
                  unit="control periods", lo=0, hi=40),
        ParamSpec("command_weight", 1.0, "LQR weight on θ_cmd² against φ² (larger: gentler)",
                  lo=1e-6, hi=1e9),
        ParamSpec("extra_delay_ms", 0, "injected extra delay: each answer is held this long "
                  "(whole periods) before it is sent; the design adds it", unit="ms", lo=0,
                  hi=40),
        ParamSpec("start_time_s", 0.0, "sim time at which the suppressor switches on",
                  unit="s", lo=0.0, hi=1e7),
        ParamSpec("limit_deg", 10.0, "bound of the feedback |θ_cmd − law|", unit="deg",
                  lo=0.0, hi=30.0),
    )
}

#: A controller FMU's node's parameters (``fmu_controller``, run sheets, the bench).
FMU_CONTROLLER_PARAMETERS: dict[str, ParamSpec] = {
    s.key: s
    for s in (
        ParamSpec("fmu", "", "the controller FMU (FMI 2.0 or 3.0 co-simulation)"),
        ParamSpec("mapping", "", "the mapping of rig signals to FMU variables (YAML or JSON; "
                  "empty: by the signals' names)"),
        ParamSpec("start_time_s", 0.0, "sim time from which the FMU's command is sent (the "
                  "swashplate law before)", unit="s", lo=0.0, hi=1e7),
        ParamSpec("step_deadline_s", 0.5, "the longest one doStep may take before the FMU is "
                  "taken as hung", unit="s", lo=0.0, hi=60.0, lo_open=True),
    )
}
