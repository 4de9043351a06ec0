"""The rig's protocol as data: what a peer can rely on, in one place.

Every topic the rig publishes or takes (its type, direction, QoS, the joints and fields with
their units), the services, the MCAP metadata keys of its bags, the diagnostics (status name,
keys, meanings: every value is a string), and the live view's channels and subprotocols. The
session, the node, the recorder, the replay, the live view, the analysis and the controllers
read their names from here; :mod:`blade_rig_sim.ros.qos` turns the QoS into rclpy profiles;
the user guide's tables are generated from it (:mod:`blade_rig_sim.protocol_tables`), and a test
fails when they differ.

No ROS and no third-party import here: it is below every layer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "AERO",
    "AIRSPEED",
    "AIRSPEED_JOINTS",
    "BY_NAME",
    "CLOCK",
    "COMMAND_QOS",
    "COMMAND_TOPICS",
    "CONFIG",
    "CONFIG_METADATA",
    "CONFIG_TOPIC",
    "DIAGNOSTICS",
    "DIAGNOSTICS_QOS",
    "DIAGNOSTIC_KEYS",
    "ENDINGS",
    "EVENTS",
    "EVENTS_METADATA",
    "EVENTS_TOPIC",
    "EVENT_QOS",
    "HARDWARE_ID",
    "INSTRUMENTS",
    "INSTRUMENT_JOINTS",
    "JOINTS",
    "JOINT_STATES",
    "LATCHED_QOS",
    "LIVE_CHANNELS",
    "LIVE_MOTION",
    "LIVE_POINCARE",
    "LIVE_SAMPLES",
    "LIVE_SCENE",
    "LIVE_TRANSFORMS",
    "NODE_NAME",
    "ONCE_TOPICS",
    "PITCH_APPLIED",
    "PITCH_COMMAND",
    "PITCH_JOINTS",
    "POINCARE",
    "POINCARE_JOINTS",
    "PROFILES",
    "PROGRESS_PREFIX",
    "RECORDING_METADATA",
    "RESET_METADATA",
    "SAMPLE_TOPICS",
    "SCENE",
    "SCENE_QOS",
    "SECTION_JOINT",
    "SERVICES",
    "STAMPED_COMMAND",
    "STAMPED_COMMAND_TOPIC",
    "STAMPED_JOINTS",
    "STATUS_NAME",
    "STREAM_QOS",
    "SUBPROTOCOLS",
    "SWASHPLATE",
    "TOPICS",
    "TRUTH_AIRSPEED",
    "TRUTH_JOINT_STATES",
    "TRUTH_TOPICS",
    "Durability",
    "Ending",
    "Qos",
    "Reliability",
    "Service",
    "Topic",
    "strip_joints",
]


Reliability = Literal["reliable", "best_effort"]
Durability = Literal["volatile", "transient_local"]


@dataclass(frozen=True)
class Qos:
    """A QoS profile as plain data (keep-last history of ``depth``)."""

    reliability: Reliability
    durability: Durability = "volatile"
    depth: int = 10

    def text(self) -> str:
        """The profile in words, as the docs' tables state it."""
        latched = ", latched" if self.durability == "transient_local" else ""
        return f"{self.reliability.replace('_', ' ')}{latched}, depth {self.depth}"


#: The high-rate streams, by ``rig.qos``: reliable (it matches reliable and best-effort
#: subscribers alike) or the sensor-data profile.
STREAM_QOS: dict[str, Qos] = {"reliable": Qos("reliable", depth=1000),
                              "sensor_data": Qos("best_effort", depth=5)}
#: The run's configuration: kept for late joiners, and sent again to each new subscriber.
LATCHED_QOS = Qos("reliable", "transient_local", 1)
#: Commands are taken best effort (from any publisher, reliable or not), a second deep at 1 kHz.
COMMAND_QOS = Qos("best_effort", depth=1000)
#: The rig's events and diagnostics: every one delivered.
EVENT_QOS = Qos("reliable", depth=1000)
DIAGNOSTICS_QOS = Qos("reliable", depth=10)
#: The 3D scene: every one sent, a few kept (as RViz subscribes to markers).
SCENE_QOS = Qos("reliable", depth=5)
#: The fixed profiles by the names the docs' tables give them (the streams' is ``rig.qos``'s).
PROFILES = {"latched": LATCHED_QOS, "command": COMMAND_QOS, "event": EVENT_QOS,
             "diagnostics": DIAGNOSTICS_QOS, "scene": SCENE_QOS}


@dataclass(frozen=True)
class Topic:
    """One topic of the rig: ``out`` (the rig publishes) or ``in`` (it takes)."""

    name: str
    type: str  # pkg/msg/Type
    direction: Literal["out", "in"]
    qos: Qos | Literal["stream"]  # a stream's is STREAM_QOS[rig.qos]
    content: str  # what it carries, with units
    recorded: bool = True  # in the rig's own bag
    optional: bool = False  # only on a rig with sensors or faults set (the truth)

    def qos_for(self, rig_qos: str) -> Qos:
        """The topic's QoS when the rig runs with ``rig.qos`` = ``rig_qos``.

        Parameters
        ----------
        rig_qos : str
            The rig's ``rig.qos`` setting.
        """
        return STREAM_QOS[rig_qos] if self.qos == "stream" else self.qos


#: The joints of the three JointState streams and of a stamped command.
JOINTS = ("flap", "pitch")
PITCH_JOINTS = ("theta_con",)
STAMPED_JOINTS = ("theta_cmd",)
#: The per-strip names of /aero/coefficients, and the span mean's.
SECTION_JOINT = "section"
#: The joint of a Poincaré section point.
POINCARE_JOINTS = ("pitch",)


def strip_joints(n_strips: int) -> tuple[str, ...]:
    """The joint names of the strips on the aerodynamics topic: ``strip_1`` … ``strip_N``.

    Parameters
    ----------
    n_strips : int
        The number of strips.
    """
    return tuple(f"strip_{i + 1}" for i in range(n_strips))


JOINT_STATES = Topic(
    "/joint_states", "sensor_msgs/msg/JointState", "out", "stream",
    "joints `flap`, `pitch`: position β, φ [rad]; velocity β', φ' [rad/s]; effort: the "
    "aerodynamic flap and pitch moments over I_β [1/s²]. As the sensors measure them "
    "(`rig.sensors.*`, faults): the true state unless those are set; effort is always true")
#: The true state beside a measured one (sensors or faults set).
TRUTH_JOINT_STATES = Topic(
    "/blade_rig/truth/joint_states", "sensor_msgs/msg/JointState", "out", "stream",
    "the true state in `/joint_states`'s layout, at every publish, when sensors or faults "
    "are set (the analysis reads it before `/joint_states`)", optional=True)
TRUTH_AIRSPEED = Topic(
    "/blade_rig/truth/airspeed", "sensor_msgs/msg/JointState", "out", "stream",
    "joints `airspeed`, `gust_w`, `phi_a`: position U and the vertical gust w [m/s] as the "
    "blade sees them (the set points and the gusts) and the freeplay half-width φ_a [rad] (as "
    "a fault grows it), at every publish, when sensors or faults are set", optional=True)
#: What the rig's other instruments read (the pitot, the servo's position sensor).
INSTRUMENTS = Topic(
    "/blade_rig/instruments", "sensor_msgs/msg/JointState", "out", "stream",
    "joints `airspeed`, `theta_con`: position U [m/s] as the pitot reads it and θ_con [rad] as "
    "the servo's position sensor reads it (`rig.sensors.airspeed.*`, `rig.sensors.servo.*`: "
    "the truth unless those are set), at every publish, when sensors or faults are set",
    optional=True)
AERO = Topic(
    "/aero/coefficients", "sensor_msgs/msg/JointState", "out", "stream",
    "joints `strip_1`…`strip_N`, `section`: position α [rad] (section: span mean); velocity "
    "C_l; effort C_m (about ¼ chord)")
PITCH_APPLIED = Topic(
    "/pitch/applied", "sensor_msgs/msg/JointState", "out", "stream",
    "joint `theta_con`: position θ_con [rad], velocity θ_con' [rad/s], effort θ_con'' "
    "[rad/s²], as the servo applies them")
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "out", "stream",
              "sim time, for `use_sim_time` nodes")
DIAGNOSTICS = Topic(
    "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "out", DIAGNOSTICS_QOS,
    "one status, `blade_rig: physics`, about once a wall second: the keys of the diagnostics "
    "table, every value a string", recorded=False)
CONFIG = Topic(
    "/blade_rig/config", "std_msgs/msg/String", "out", LATCHED_QOS,
    "the run's parameters as one JSON object (keys as in `config/rig.yaml`, flattened): "
    "latched, sent again to every new subscriber and after every change",
    recorded=False)
EVENTS = Topic(
    "/blade_rig/events", "std_msgs/msg/String", "out", EVENT_QOS,
    "JSON events: `{\"event\": \"reset\", \"t_before_s\": …}` when sim time starts again at 0; "
    "`{\"event\": \"parameters\", \"t_s\": …, \"changes\": {…}}` where a change takes effect; "
    "`{\"event\": \"fault\", \"phase\": \"start\" or \"end\", \"t_s\": …, \"kind\": …, …}` "
    "where a fault of `rig.faults` starts and ends; `{\"event\": \"airspeed_held\", \"phase\": "
    "…, \"t_s\": …, \"wanted_mps\": …, \"seen_mps\": …}` where U + gust leaves the airspeed "
    "the blade is stepped at, and comes back")
SWASHPLATE = Topic("/swashplate", "std_msgs/msg/Float64MultiArray", "in", COMMAND_QOS,
                   "[θ0 rad, θs rad, Ω rad/s]: the swashplate law from now on")
PITCH_COMMAND = Topic(
    "/pitch_command", "std_msgs/msg/Float64", "in", COMMAND_QOS,
    "θ_cmd [rad], free-running only: replaces the law while fresh (`rig.command_timeout_s`), "
    "through the servo")
STAMPED_COMMAND = Topic(
    "/pitch_command_stamped", "sensor_msgs/msg/JointState", "in", COMMAND_QOS,
    "joint `theta_cmd`, position θ_cmd [rad]; header stamp = the stamp of the state it "
    "answers (free-running and lockstep; at most 4 KiB)")
AIRSPEED = Topic("/airspeed", "std_msgs/msg/Float64", "in", COMMAND_QOS, "U [m/s]")
SCENE = Topic(
    "/blade_rig/scene", "visualization_msgs/msg/MarkerArray", "out", SCENE_QOS,
    "the rig in 3D, `rig.scene_rate_hz` times a sim second, stamped as the sample it draws: "
    "every marker posed in the fixed frame `tunnel` (x downstream, y along the span, z up), a "
    "`DELETEALL` first (the live and 3D guide)", optional=True)
POINCARE = Topic(
    "/blade_rig/poincare", "sensor_msgs/msg/JointState", "out", "stream",
    "joint `pitch`: position φ [rad], velocity φ' [rad/s] at each external-clock section point "
    "(sin Ωt = 0, cos Ωt > 0, located between samples), stamped at its time; while Ω > 0",
    optional=True)

TOPICS: tuple[Topic, ...] = (JOINT_STATES, AERO, PITCH_APPLIED, CLOCK, TRUTH_JOINT_STATES,
                             TRUTH_AIRSPEED, INSTRUMENTS, POINCARE, SCENE, DIAGNOSTICS, CONFIG,
                             EVENTS, SWASHPLATE, PITCH_COMMAND, STAMPED_COMMAND, AIRSPEED)
BY_NAME = {t.name: t for t in TOPICS}
#: The three JointState streams, in the order of a sample's messages, and /clock.
SAMPLE_TOPICS = (JOINT_STATES.name, AERO.name, PITCH_APPLIED.name, CLOCK.name)
#: A sample's topics that say something happened once: not sent again when a held or lockstep
#: rig offers its last sample again.
ONCE_TOPICS = frozenset({CLOCK.name, POINCARE.name})
#: A sample's topics besides, on a rig with sensors or faults set.
TRUTH_TOPICS = (TRUTH_JOINT_STATES.name, TRUTH_AIRSPEED.name)
AIRSPEED_JOINTS = ("airspeed", "gust_w", "phi_a")
INSTRUMENT_JOINTS = ("airspeed", "theta_con")
COMMAND_TOPICS = frozenset(t.name for t in TOPICS if t.direction == "in")
#: The rig node's name: its services and parameters are under ``/rig_node/``.
NODE_NAME = "rig_node"
#: The names of the latched configuration topic, the events topic and the stamped commands.
CONFIG_TOPIC, EVENTS_TOPIC, STAMPED_COMMAND_TOPIC = CONFIG.name, EVENTS.name, STAMPED_COMMAND.name

@dataclass(frozen=True)
class Service:
    """One of the node's services: name, type, what it does, the session's method for it.

    ``~/`` in the name is ``/rig_node/``; the method is given the request's flag for a SetBool.
    """

    name: str
    type: str
    doc: str
    action: str

    @property
    def takes_flag(self) -> bool:
        """Whether the request carries a flag (``std_srvs/srv/SetBool``'s ``data``)."""
        return self.type == "std_srvs/srv/SetBool"


#: The node's services; the node and the live view both serve these.
SERVICES: tuple[Service, ...] = (
    Service("~/reset", "std_srvs/srv/Trigger",
            "back to the configured initial state, sim time 0", "reset"),
    Service("~/pause", "std_srvs/srv/SetBool", "pause (true) or resume (false)", "pause"),
    Service("~/step", "std_srvs/srv/Trigger", "while paused: take `rig.step_count` steps",
            "step_paused"),
    Service("~/record", "std_srvs/srv/SetBool",
            "start recording into a new bag (true), or close the current one (false)",
            "set_recording"),
)

#: MCAP metadata records of a bag the rig writes.
CONFIG_METADATA = "blade_rig_config"  # {"values": the parameters as JSON}
RESET_METADATA = "blade_rig_reset"  # one per reset: its log time and the segment it begins
RECORDING_METADATA = "blade_rig_recording"  # the writer's settings (flush interval, …)
EVENTS_METADATA = "blade_rig_events"  # e.g. diverged_at_s

#: With ``rig.progress``, the rig prints its sim time on stderr once a wall second, on a line
#: that starts with this (``rig_node: progress t = 4.000 s``): a supervisor's progress bar.
PROGRESS_PREFIX = b"rig_node: progress t = "


@dataclass(frozen=True)
class Ending:
    """How a run ends by itself: its name, the rig process's exit status, what it means."""

    name: str
    status: int
    doc: str


#: The ways a run ends by itself, by name (SIGINT or SIGTERM end it too, with status 0). The
#: final diagnostics say which (``ended``, ``ended_at_s``).
ENDINGS: dict[str, Ending] = {e.name: e for e in (
    Ending("duration", 0, "`rig.duration_s` of sim time reached"),
    Ending("diverged", 3, "|φ| or |β| beyond its limit while `rig.duration_s` is set (without "
           "a duration, `rig.on_divergence` halts, holds or resets the run)"),
    Ending("no_answer", 4, "no pitch command (lockstep), or no controller on the graph "
           "(`rig.wait_for_controller_s`), within `rig.first_answer_timeout_s` of wall time"),
)}

#: The diagnostics: one DiagnosticStatus with this name and hardware id; level OK, WARN
#: (behind, not stepping, real time lost) or ERROR (diverged, recording stopped).
STATUS_NAME = "blade_rig: physics"
HARDWARE_ID = "blade_rig_sim"
#: The diagnostics' keys and what each value is.
DIAGNOSTIC_KEYS: dict[str, str] = {
    "sim_time_s": "sim time [s]",
    "real_time_factor_set": "`rig.real_time_factor`",
    "real_time_factor_achieved": "sim time over wall time since the last report",
    "lateness_p50_ms": "how late a due step ran, median since the last report [ms]",
    "lateness_p99_ms": "the same, 99th percentile [ms]",
    "lateness_max_ms": "the same, largest [ms]",
    "catchup_steps": "steps taken late to catch up after a stall, in all",
    "reanchors": "stalls longer than `rig.max_catchup_steps`, in all",
    "real_time_lost_s": "wall time given up to such stalls, in all [s]",
    "commands_accepted": "commands acted on, in all",
    "commands_rejected": "commands refused (not finite, malformed, too large), in all",
    "commands_saturated": "pitch commands beyond the servo's `rig.servo.position_limit_deg`, "
                          "acted on at the limit, in all",
    "command_fallbacks": "returns to the swashplate law (a stale command, a lockstep timeout)",
    "parameter_refusals": "parameter changes refused, in all",
    "command_source": "`external` (a pitch command) or `swashplate` (the law)",
    "motion": "`static`, `oscillating`, `diverged` or `unknown`, since the last report",
    "paused": "`true` or `false`",
    "airspeed_mps": "U [m/s]",
    "recording": "`true` or `false`",
    "recorded_messages": "messages in the current bag",
    "lockstep": "`true` or `false`",
    "lockstep_timeouts": "lockstep periods the law took for want of an answer",
    "unanswerable_states": "lockstep states whose `/joint_states` the bench itself dropped or "
                           "froze (a loss, dropout or frozen-stamp fault): not waited for, "
                           "the last command held",
    "command_latency_p50_ms": "a state's publication to its stamped answer, median [ms]",
    "command_latency_p99_ms": "the same, 99th percentile [ms]",
    "stale_commands": "stamped answers to a state older than the last answered",
    "duplicate_commands": "second answers to one state",
    "future_commands": "answers to a state not yet published",
    "unstamped_in_lockstep": "Float64 commands in lockstep, which cannot answer a state",
    "late_commands": "stamped answers that came after `rig.command_delay_ms`",
    "qos_incompatible": "peers whose QoS cannot match one of the rig's endpoints",
    "qos_incompatible_last": "the last of them: topic and policy",
    "ended": "how the run ended (the table below), empty while it runs",
    "ended_at_s": "the sim time it ended at [s], empty while it runs",
}

#: The live view: Foxglove WebSocket subprotocols it speaks, and its channels (JSON with JSON
#: schemas): the three JointState streams decimated to ``rig.live_rate_hz`` (one message per
#: sample, as Foxglove's panels plot them), the same at full rate in batches, and the rest.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
LIVE_SAMPLES, LIVE_MOTION = "/blade_rig/samples", "/blade_rig/motion"
LIVE_POINCARE = POINCARE.name
#: The 3D scene in Foxglove's schemas: the parts (``foxglove.SceneUpdate``, on the ROS topic's
#: name) and the frames they hang in (``foxglove.FrameTransforms``).
LIVE_SCENE, LIVE_TRANSFORMS = SCENE.name, "/blade_rig/transforms"
#: The live view's channels and what each carries.
LIVE_CHANNELS: dict[str, str] = {
    JOINT_STATES.name: "the JointState layout of `/joint_states`, as JSON, at most "
                       "`rig.live_rate_hz` samples a wall second",
    AERO.name: "the same",
    PITCH_APPLIED.name: "the same",
    DIAGNOSTICS.name: "`{level, message, values}`, the diagnostics table",
    CONFIG.name: "the parameters object, on subscribing and after every change",
    LIVE_SAMPLES: "every step, in batches of a few ms (at most `rig.live_rate_hz` "
                          "messages a wall second): `{t, beta, phi, beta_dot, phi_dot, "
                          "theta_con}` arrays [s, rad, rad/s] and `alpha`, `cl` [rad, –] as one "
                          "array per step of one value per strip",
    LIVE_POINCARE: "the JointState layout of the ROS topic: each external-clock section "
                   "point (sin Ωt = 0, cos Ωt > 0) as it happens",
    LIVE_SCENE: "`foxglove.SceneUpdate`: the rig's parts in their frames, the blade, axes, "
                "servo chord and freeplay wedge once (to a new subscriber and each wall "
                "second), the tufts, flow, needle and labels with every sample sent",
    LIVE_TRANSFORMS: "`foxglove.FrameTransforms`: `tunnel` → `flap_hinge` (β about x) → "
                     "`pitch_servo` (θ_con about y) → `blade` (φ about y), stamped as the "
                     "sample, with every sample sent",
    LIVE_MOTION: "`{class, section_points}`: the §7.3 class of the recent section "
                         "points, once a second",
}
