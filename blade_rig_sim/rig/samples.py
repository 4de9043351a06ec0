"""The rig's samples, one room: what one published step holds, and its encoding.

A :class:`RigSample` is a step's three JointState streams
(:data:`~blade_rig_sim.protocol.SAMPLE_TOPICS`) as values and as the CDR the node publishes and the
bag records, encoded once by :class:`SampleEncoder` (Python floats from the start: a handful of
numbers a step, where numpy's per-call overhead was a quarter of the 1 kHz budget). A step with any
non-finite value is never a sample. On a rig with sensors or faults, :meth:`SampleEncoder.measured`
puts what the sensors measured on ``/joint_states`` (or nothing, for a lost message), the truth
on :data:`~blade_rig_sim.protocol.TRUTH_TOPICS` and what the instruments read on
:data:`~blade_rig_sim.protocol.INSTRUMENTS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from blade_rig_sim.bags import cdr
from blade_rig_sim.protocol import (
    AIRSPEED_JOINTS,
    INSTRUMENT_JOINTS,
    INSTRUMENTS,
    JOINTS,
    ONCE_TOPICS,
    PITCH_JOINTS,
    SAMPLE_TOPICS,
    TRUTH_TOPICS,
)
from blade_rig_sim.rig.faults import Reading
from blade_rig_sim.scene.geometry import View

__all__ = ["JointValues", "RigSample", "SampleEncoder", "Values"]


Values = list[float]


@dataclass(frozen=True, slots=True)
class JointValues:
    """The three parallel arrays of one JointState."""

    position: Values
    velocity: Values
    effort: Values


@dataclass(frozen=True, slots=True)
class RigSample:
    """One published step.

    Its stamp, the three JointState streams' true values, and each message it is as (topic,
    CDR), which the node publishes and the bag records, encoded once:
    :data:`~blade_rig_sim.protocol.SAMPLE_TOPICS` (the three JointStates and the clock), on a
    rig with sensors or faults the truth, and the section point and the scene when due.
    """

    stamp_ns: int
    joints: JointValues  # flap, pitch: β, φ; β', φ'; aero flap and pitch moments
    aero: JointValues  # strips + section: α; C_l; C_m
    pitch: JointValues  # θ_con, θ_con', θ_con''
    messages: tuple[tuple[str, bytes], ...]
    #: What the scene draws of it, and the section point since the last sample (t, φ, φ'),
    #: given at its publish (:class:`~blade_rig_sim.rig.pictures.Pictures`).
    view: View | None = None
    section: tuple[float, float, float] | None = None

    def again(self) -> RigSample:
        """The sample as a held or lockstep rig offers it again.

        Without the messages that say something happened once
        (:data:`~blade_rig_sim.protocol.ONCE_TOPICS`: the clock, a section point).
        """
        return replace(self, messages=tuple(m for m in self.messages if m[0] not in ONCE_TOPICS),
                       section=None)


class SampleEncoder:
    """Samples from a stepper's state and outputs (by their labels), stamped with sim time.

    Parameters
    ----------
    output_index : mapping
        Where each output is in the stepper's output vector.
    state_labels : sequence of str
        The names of the state's coordinates.
    aero_names : sequence of str
        The aerodynamics topic's joint names (strips, then the section).
    dt_ns : int
        The step [ns].
    """

    def __init__(self, output_index: Mapping[str, int | slice], state_labels: Sequence[str],
                 aero_names: Sequence[str], dt_ns: int) -> None:
        self._o: Mapping[str, Any] = output_index  # an index or a strip slice
        self._s = {label: i for i, label in enumerate(state_labels)}
        self.aero_names = tuple(aero_names)
        self.dt_ns = dt_ns

    def sample(self, step_count: int, q: list[float], out: list[Any]) -> RigSample | None:
        """The sample of step ``step_count``, or None if any value is not finite.

        From its state ``q`` and outputs ``out``, indexed by
        :attr:`~blade_rig_sim.model.kernel.output_index` (a value or a strip's list).

        Parameters
        ----------
        step_count : int
            The step.
        q : list of float
            The state.
        out : list of object
            The outputs.
        """
        if not math.isfinite(sum(out) + sum(q)):  # (any nan or inf makes the sum one)
            return None
        o, s = self._o, self._s
        alpha = out[o["alpha"]]
        stamp_ns = step_count * self.dt_ns
        joints = JointValues([q[s["beta"]], q[s["phi"]]], [q[s["beta_dot"]], q[s["phi_dot"]]],
                             [out[o["flap_moment"]], out[o["pitch_moment"]]])
        aero = JointValues([*alpha, sum(alpha) / len(alpha)],
                           [*out[o["cl"]], out[o["cl_section"]]],
                           [*out[o["cm"]], out[o["cm_section"]]])
        pitch = JointValues([out[o["theta_con"]]], [out[o["theta_con_dot"]]],
                            [out[o["theta_con_ddot"]]])
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        return RigSample(stamp_ns, joints, aero, pitch, tuple(zip(SAMPLE_TOPICS, (
            _encoded(stamp_ns, JOINTS, joints), _encoded(stamp_ns, self.aero_names, aero),
            _encoded(stamp_ns, PITCH_JOINTS, pitch), cdr.clock(sec, nsec)), strict=True)))

    @staticmethod
    def measured(sample: RigSample, readings: Sequence[Reading], airspeed_mps: float,
                 gust_w_mps: float, phi_a_rad: float, instruments: Values) -> RigSample:
        """``sample`` with ``/joint_states`` as measured: one message a reading, or none.

        The truth beside it: the true joint states, and the airspeed U and vertical gust w
        [m/s] and the freeplay half-width φ_a [rad] the blade sees.

        Parameters
        ----------
        sample : RigSample
            The true sample.
        readings : sequence of Reading
            What arrives at this publish, in order; empty: nothing (lost, or still on its way).
        airspeed_mps : float
            The airspeed U [m/s] it is published with.
        gust_w_mps : float
            The vertical gust w [m/s] it is published with.
        phi_a_rad : float
            The freeplay half-width φ_a [rad] (a growing freeplay's, as it grows).
        instruments : list of float
            What the pitot and the servo's position sensor read: [U m/s, θ_con rad].
        """
        truth, rest = sample.messages[0][1], sample.messages[1:]
        effort = sample.joints.effort
        measured = tuple((SAMPLE_TOPICS[0], _encoded(r.stamp_ns, JOINTS, JointValues(
            r.angles, r.rates, effort))) for r in readings)
        airspeed = _encoded(sample.stamp_ns, AIRSPEED_JOINTS,
                            JointValues([airspeed_mps, gust_w_mps, phi_a_rad], [], []))
        read = _encoded(sample.stamp_ns, INSTRUMENT_JOINTS, JointValues(instruments, [], []))
        return RigSample(sample.stamp_ns, sample.joints, sample.aero, sample.pitch,
                         (*measured, *rest, *zip(TRUTH_TOPICS, (truth, airspeed), strict=True),
                          (INSTRUMENTS.name, read)))


def _encoded(stamp_ns: int, names: Sequence[str], v: JointValues) -> bytes:
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    return cdr.joint_state(sec, nsec, names, v.position, v.velocity, v.effort)
