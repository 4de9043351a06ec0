"""A run's signals on one sim-time base, from a bag or a simulated run.

Any rosbag2 MCAP bag with a JointState ``/joint_states`` holding the flap and pitch joints
(found by name: :class:`JointNames`) is read, split or not; the rig's ``/aero/coefficients``
and ``/pitch/applied`` are used when present. Bags are read chunk by chunk into preallocated
columns (:mod:`blade_rig_sim.bags.chunkscan`) and JointStates decoded as byte matrices, so an
hour at 1 kHz loads in seconds.

Time is the header stamps (sim time on the rig); a bag whose stamps are all equal (all zero:
an unstamped driver) is timed by its log times instead, with a warning. A bag is cut into
**segments** where sim time starts again: at each reset event of the rig
(:data:`~blade_rig_sim.protocol.EVENTS_TOPIC`), and wherever the stamps go back by more
than :data:`RESTART_S` in log-time order; each segment is a recording of its own. Repeated
stamps within a segment are dropped (the first is kept), with a warning.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.amplitude import reference_phi
from blade_rig_sim.analysis.streams import JOINT_TOPIC, TRUTH_TOPIC, Streams, read_streams
from blade_rig_sim.bags.cdr import JOINT_STATE
from blade_rig_sim.bags.reader import Bag
from blade_rig_sim.errors import BagError, InputError
from blade_rig_sim.model.params import SimConfig, config_from_values
from blade_rig_sim.stepping.trajectory import Trajectory

__all__ = ["MIN_SAMPLES", "RESTART_S", "FloatArray", "JointNames", "Recording", "load_recording",
           "load_segments"]


FloatArray = npt.NDArray[np.float64]


@dataclass
class Recording:
    """The rig's signals on a common sim-time base."""

    t: FloatArray
    beta: FloatArray
    beta_dot: FloatArray
    phi: FloatArray
    phi_dot: FloatArray
    alpha: FloatArray  # (n, N) per strip [rad]
    cl: FloatArray  # (n, N)
    cm: FloatArray  # (n, N)
    theta_con: FloatArray
    config: SimConfig | None
    omega_radps: float
    diverged: bool = False
    commanded: bool = False  # external pitch commands acted on the run
    #: The sim time of the first external pitch command [s] (None: none came).
    commanded_from_s: float | None = None
    source: str = ""
    warnings: tuple[str, ...] = ()
    segment: tuple[int, int] = (1, 1)  # this one, of how many
    #: (sim time [s], the parameters changed and their new values) of each change during the
    #: run, from the rig's ``parameters`` events: where the law (U, θ0, θs, Ω, …) changed
    parameter_changes: tuple[tuple[float, dict[str, Any]], ...] = ()
    #: (sim time [s], ``start`` or ``end``, kind) of each fault of ``rig.faults`` in the run
    faults: tuple[tuple[float, str, str], ...] = ()

    @property
    def phi_a(self) -> float:
        """The φ that μ is relative to (:func:`~blade_rig_sim.analysis.amplitude.reference_phi`)."""
        return reference_phi(self.config)

    def last(self, duration_s: float) -> slice:
        """The samples of the last ``duration_s`` of sim time: a view.

        Parameters
        ----------
        duration_s : float
            How much sim time, at the end, the view covers [s].
        """
        return slice(int(np.searchsorted(self.t, self.t[-1] - duration_s, side="right")), None)

    @classmethod
    def from_trajectory(cls, traj: Trajectory, source: str = "") -> Recording:
        """A simulated run on the same time base and columns as a recorded one.

        Parameters
        ----------
        traj : Trajectory
            The simulated run.
        source : str, optional
            Where it came from (a file's name), for titles and messages.
        """
        def strips(name: str) -> FloatArray:
            n = traj.config.model.n_strips
            return np.stack([traj.output(f"{name}_{i + 1}") for i in range(n)], axis=1)

        return cls(
            t=traj.t, beta=traj.beta, beta_dot=traj.state("beta_dot"), phi=traj.phi,
            phi_dot=traj.phi_dot, alpha=strips("alpha"), cl=strips("cl"), cm=strips("cm"),
            theta_con=traj.output("theta_con"), config=traj.config,
            omega_radps=traj.config.operating.omega_radps, diverged=traj.diverged_at is not None,
            source=source,
        )


#: Stamps going back by more than this (in log-time order) start a new segment [s].
RESTART_S = 1.0
#: A segment with fewer samples than this cannot be analysed.
MIN_SAMPLES = 16


@dataclass(frozen=True)
class JointNames:
    """The names of the flap (β) and pitch (φ) joints in ``/joint_states``."""

    flap: str = "flap"
    pitch: str = "pitch"

    @classmethod
    def parse(cls, text: str) -> JointNames:
        """``flap=NAME,pitch=NAME`` (either may be left out).

        Parameters
        ----------
        text : str
            The names as ``flap=NAME,pitch=NAME``.
        """
        names: dict[str, str] = {}
        for item in text.split(","):
            key, sep, name = (part.strip() for part in item.partition("="))
            if not sep or key not in ("flap", "pitch") or not name:
                raise InputError(f"--joints expects flap=NAME,pitch=NAME, got {text!r}")
            if key in names:
                raise InputError(f"--joints names {key} twice")
            names[key] = name
        joints = cls(**names)
        if joints.flap == joints.pitch:
            raise InputError(f"--joints: flap and pitch are both {joints.flap!r}")
        return joints

    def __iter__(self) -> Iterator[str]:
        """The flap joint's name, then the pitch joint's."""
        return iter((self.flap, self.pitch))


def load_recording(path: str | Path, joints: JointNames = JointNames(), *,
                   measured: bool = False) -> Recording:
    """A bag's (last) segment or a ``blade-rig simulate`` npz.

    When the bag has several segments (the rig was reset), its warnings say so. A bag of a
    rig with sensors or faults is analysed on its true state
    (:data:`~blade_rig_sim.protocol.TRUTH_JOINT_STATES`), unless ``measured``.

    Parameters
    ----------
    path : str or Path
        A bag directory, one of its ``.mcap`` files, or an ``.npz``.
    joints : JointNames
        The names of the flap and pitch joints in ``/joint_states`` (a foreign bag's may differ).
    measured : bool
        Read ``/joint_states`` (what the controller measured) even where the truth is recorded.

    Returns
    -------
    Recording
        β, φ [rad] and their rates on the bag's sim-time base, with the aerodynamic and pitch
        streams where the bag has them, and the rig's configuration if it was recorded.

    Raises
    ------
    BagError
        For a missing, damaged or foreign file, or one without joint states.
    """
    segments = load_segments(path, joints, measured=measured)
    return segments[-1]


def load_segments(path: str | Path, joints: JointNames = JointNames(), *,
                  measured: bool = False) -> list[Recording]:
    """Every segment of a bag (directory, or .mcap), or the run of a simulate npz.

    On the true state where it is recorded, unless ``measured`` (:func:`load_recording`).

    Parameters
    ----------
    path : str or Path
        A bag directory, an ``.mcap`` file or a ``simulate`` ``.npz``.
    joints : JointNames, optional
        The joint names of flap and pitch in the bag's JointStates.
    measured : bool, optional
        Read the measured states (as a controller saw them) rather than the true ones.
    """
    p = Path(path)
    if p.suffix == ".npz":
        if not p.exists():
            raise BagError(f"no such file: {p}")
        try:
            return [Recording.from_trajectory(Trajectory.load_npz(p), str(p))]
        except (KeyError, ValueError, OSError) as exc:
            raise BagError(f"{p} is not a blade-rig simulate output ({exc})") from None
    bag = Bag(p)
    topics = bag.topics
    truth = topics.get(TRUTH_TOPIC)
    source = (TRUTH_TOPIC if not measured and truth is not None and truth.count
              and truth.type == JOINT_STATE else JOINT_TOPIC)
    joint = topics.get(JOINT_TOPIC)
    if joint is None or joint.count == 0:
        found = sorted(t.name for t in topics.values() if t.count)
        if not found:
            raise BagError(f"{p} is empty")
        raise BagError(f"{p} has no messages on {JOINT_TOPIC}; it has {', '.join(found)}")
    if joint.type != JOINT_STATE:
        raise BagError(f"{p}: {JOINT_TOPIC} is a {joint.type}, not a {JOINT_STATE}")
    values = bag.config_values()
    config = config_from_values(values) if values else None
    streams, warnings = read_streams(bag, list(joints), config.model.n_strips if config else 4,
                                     source)
    return _segments(p, streams, config, bag.mcap_metadata(), warnings)


def _segments(
    path: Path, s: Streams, config: SimConfig | None, metadata: dict[str, dict[str, str]],
    warnings: list[str],
) -> list[Recording]:
    j = s.joints
    t, log = j["t"].astype(np.float64, copy=False), j["log"].astype(np.int64, copy=False)
    if t.size > 1 and np.all(t == t[0]):
        warnings.append(f"the header stamps of {JOINT_TOPIC} are all {t[0]:g} s: timed by the "
                        "log times instead")
        stamp_of_log = True
    else:
        stamp_of_log = False
    restarts = [] if stamp_of_log else log[1:][np.diff(t) < -RESTART_S].tolist()
    starts = sorted({int(log[0]), *s.resets, *restarts})
    bounds = [*starts[1:], np.iinfo(np.int64).max]
    pieces = []
    for k, (lo, hi) in enumerate(zip(starts, bounds, strict=True)):
        rec = _segment(path, s, config, metadata, lo, hi, stamp_of_log, warnings)
        if rec is None:
            count = int(np.count_nonzero((log >= lo) & (log < hi)))
            if count:
                warnings.append(f"segment {k + 1} has {count} samples (< {MIN_SAMPLES}): "
                                "left out")
            continue
        pieces.append(rec)
    if not pieces:
        raise BagError(f"{path}: {JOINT_TOPIC} has {t.size} message(s); at least {MIN_SAMPLES} "
                       "with distinct stamps are needed")
    if len(pieces) > 1:
        warnings.append(f"{len(pieces)} segments (sim time starts again at each reset): "
                        "each is analysed on its own")
    total = len(pieces)
    return [replace(r, warnings=tuple(warnings), segment=(k + 1, total))
            for k, r in enumerate(pieces)]


def _segment(
    path: Path, s: Streams, config: SimConfig | None, metadata: dict[str, dict[str, str]],
    lo: int, hi: int, stamp_of_log: bool, warnings: list[str],
) -> Recording | None:
    def part(cols: dict[str, npt.NDArray[np.generic]], topic: str = ""
             ) -> dict[str, npt.NDArray[np.generic]]:
        if not cols:
            return cols
        log = cols["log"]
        sel = slice(int(np.searchsorted(log, lo)), int(np.searchsorted(log, hi)))
        piece = {k: v[sel] for k, v in cols.items()}
        if stamp_of_log:
            piece["t"] = (piece["log"] - lo).astype(np.float64) * 1e-9
        step = np.diff(piece["t"])
        if not np.all(step >= 0):  # (views throughout when in order: an hour is 2 GB)
            order = np.argsort(piece["t"], kind="stable")
            piece = {k: v[order] for k, v in piece.items()}
            step = np.diff(piece["t"])
        if np.all(step > 0):
            return piece
        keep = np.concatenate(([True], step > 0))
        if topic:
            warnings.append(f"{topic}: {np.count_nonzero(~keep)} messages with repeated stamps "
                            "left out (the first of each is kept)")
        return {k: v[keep] for k, v in piece.items()}

    joints = part(s.joints, JOINT_TOPIC)
    n = joints["t"].size
    if n < MIN_SAMPLES:
        return None
    t = joints["t"].astype(np.float64, copy=False)
    aero, pitch = part(s.aero), part(s.pitch)
    strips = config.model.n_strips if config is not None else 4
    if aero and aero["t"].size:
        ia = _align(aero["t"].astype(np.float64, copy=False), t)
        alpha, cl, cm = (aero[k][ia] for k in ("position", "velocity", "effort"))
    else:
        alpha = cl = cm = np.full((n, strips), np.nan)
    theta = (pitch["position"][_align(pitch["t"].astype(np.float64, copy=False), t), 0]
             if pitch and pitch["t"].size else np.full(n, np.nan))
    omega = config.operating.omega_radps if config else 0.0
    laws = [w for when, w in s.omega if when < hi]
    if laws:  # the law in force at the end of the segment
        omega = laws[-1]
    position, velocity = joints["position"], joints["velocity"]
    commands = np.asarray(s.commands, dtype=np.int64)
    ours = np.sort(commands[(commands >= lo) & (commands < hi)])
    first = (float(t[min(int(np.searchsorted(joints["log"], ours[0])), n - 1)]) if ours.size
             else None)
    def floats(x: npt.NDArray[np.generic]) -> FloatArray:
        return x.astype(np.float64, copy=False)

    return Recording(
        t=t, beta=floats(position[:, 0]), phi=floats(position[:, 1]),
        beta_dot=floats(velocity[:, 0]), phi_dot=floats(velocity[:, 1]),
        alpha=floats(alpha), cl=floats(cl), cm=floats(cm),
        theta_con=floats(theta), config=config, omega_radps=omega,
        diverged=hi == np.iinfo(np.int64).max
        and "diverged_at_s" in metadata.get("blade_rig_events", {}),
        commanded=ours.size > 0, commanded_from_s=first, source=str(path),
        parameter_changes=tuple((t_s, c) for when, t_s, c in s.changes if lo <= when < hi),
        faults=tuple((t_s, phase, kind) for when, t_s, phase, kind in s.faults
                     if lo <= when < hi))


def _align(ts: FloatArray, t: FloatArray) -> slice | npt.NDArray[np.intp]:
    """Indices of ``ts`` at the stamps ``t``: a plain slice (no copy) when they coincide."""
    if ts.size == t.size and np.array_equal(ts, t):
        return slice(None)
    idx: npt.NDArray[np.intp] = np.searchsorted(ts, t).clip(0, ts.size - 1)
    return idx
