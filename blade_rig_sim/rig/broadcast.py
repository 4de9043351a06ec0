"""What a run says: its samples, events and configuration, to its outputs and into its bag.

One place for both, so that nothing is published that the bag does not record where it
happens, and a bag that stops by itself (a full disk) is said once, with a diagnostics report,
while the rig runs on.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from blade_rig_sim.bags import cdr
from blade_rig_sim.errors import BladeRigError
from blade_rig_sim.protocol import EVENTS_TOPIC
from blade_rig_sim.rig.diagnostics import Diagnostics
from blade_rig_sim.rig.outputs import Outcome, RigOutputs
from blade_rig_sim.rig.own_bag import SelfRecording
from blade_rig_sim.rig.samples import RigSample

__all__ = ["Broadcast"]


class Broadcast:
    """A run's outputs and its bag, written together.

    Parameters
    ----------
    outputs : RigOutputs
        Where samples, events, logs and diagnostics go.
    recorder : SelfRecording
        The run's bag (or none).
    step : callable
        The step count now: where a record's log time is.
    report : callable
        The diagnostics now, sent when the bag stops by itself.
    """

    def __init__(self, outputs: RigOutputs, recorder: SelfRecording, *,
                 step: Callable[[], int], report: Callable[[], Diagnostics]) -> None:
        self.outputs, self.recorder = outputs, recorder
        self._step, self._report = step, report
        #: The last sample published fresh (None before the first).
        self.last_sample: RigSample | None = None

    def sample(self, sample: RigSample) -> None:
        """A step's sample, published and recorded.

        Parameters
        ----------
        sample : RigSample
            The step's three JointState streams, as values and as CDR.
        """
        self.last_sample = sample
        self.outputs.publish(sample, fresh=True)
        if not self.recorder.write_sample(self._step(), sample.messages):
            self._stopped()

    def again(self) -> None:
        """The last sample published again (a held rig, a lockstep rig offering its state).

        Without its clock and section point (:meth:`RigSample.again
        <blade_rig_sim.rig.samples.RigSample.again>`).
        """
        if self.last_sample is not None:
            self.outputs.publish(self.last_sample.again(), fresh=False)

    def record(self, topic: str, data: bytes) -> None:
        """A message of ``topic`` into the bag, at the step's log time.

        Parameters
        ----------
        topic : str
            One of the rig's recorded topics.
        data : bytes
            The message, CDR-encoded.
        """
        if not self.recorder.write(topic, self._step(), data):
            self._stopped()

    def event(self, event: dict[str, Any]) -> None:
        """An event of the run: on the events topic, and recorded where it happens.

        Parameters
        ----------
        event : dict
            The event's JSON object (``{"event": ..., ...}``).
        """
        text = json.dumps(event)
        self.outputs.event(text)
        self.record(EVENTS_TOPIC, cdr.string(text))

    def reset(self, t_before_s: float) -> None:
        """Sim time starts again at 0.

        The event goes out on ROS and, when recording, into the bag (a message and a metadata
        record) at a log time after everything before it, where the new segment's log times
        begin.

        Parameters
        ----------
        t_before_s : float
            The sim time the run had reached [s].
        """
        event = json.dumps({"event": "reset", "t_before_s": round(t_before_s, 9)})
        self.outputs.event(event)
        self.recorder.new_segment(event, t_before_s)

    def set_recording(self, on: bool, config_json: str) -> Outcome:
        """Start recording into a new bag, or close the current one.

        Parameters
        ----------
        on : bool
            Start (true) or close (false).
        config_json : str
            The run's parameters, which a new bag holds as metadata.

        Returns
        -------
        Outcome
            Refused when already so; else what was done.
        """
        if on == self.recorder.active:
            return Outcome(False, "recording already" if on else "not recording")
        if not on:
            return Outcome(True, self.recorder.close() or "")
        try:
            path = self.recorder.start(self._step(), config_json)
        except BladeRigError as exc:
            return Outcome(False, str(exc))
        return Outcome(True, f"recording to {path}")

    def _stopped(self) -> None:
        self.outputs.log("error", f"recording stopped: {self.recorder.error}; the rig keeps "
                         "running")
        self.outputs.diagnostics(self._report())
