"""A run's signals on one sim-time base, from a rig bag or a simulated run.

Bags are read chunk by chunk into preallocated columns (:mod:`blade_rig_sim.bags.chunkscan`)
and JointStates decoded as byte matrices, so an hour at 1 kHz loads in seconds.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.amplitude import reference_phi
from blade_rig_sim.bags.cdr import decode, decode_joint_states
from blade_rig_sim.bags.chunkscan import iter_batches, message_counts
from blade_rig_sim.bags.reader import READ_ERRORS, find_mcap, iter_messages, read_metadata
from blade_rig_sim.bags.writer import CONFIG_METADATA
from blade_rig_sim.errors import BagError
from blade_rig_sim.model.params import SimConfig, config_from_values
from blade_rig_sim.stepping.trajectory import Trajectory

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
    source: str = ""

    @property
    def phi_a(self) -> float:
        """The φ that μ is relative to (:func:`~blade_rig_sim.analysis.amplitude.reference_phi`)."""
        return reference_phi(self.config)

    def last(self, duration_s: float) -> slice:
        """The samples of the last ``duration_s`` of sim time: a view."""
        return slice(int(np.searchsorted(self.t, self.t[-1] - duration_s, side="right")), None)

    @classmethod
    def from_trajectory(cls, traj: Trajectory, source: str = "") -> Recording:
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


def load_recording(path: str | Path) -> Recording:
    """Load a rig bag (directory or .mcap) or a ``blade-rig simulate`` npz."""
    p = Path(path)
    if p.suffix == ".npz":
        if not p.exists():
            raise BagError(f"no such file: {p}")
        try:
            return Recording.from_trajectory(Trajectory.load_npz(p), str(p))
        except (KeyError, ValueError, OSError) as exc:
            raise BagError(f"{p} is not a blade-rig simulate output ({exc})") from None
    streams, omega_cmds, commanded = _read_streams(p)
    joints = streams["/joint_states"]
    if joints["t"].size == 0:
        found = sorted(_topics_of(p))
        if not found:
            raise BagError(f"{p} is empty")
        raise BagError(f"{p} has no rig topics (/joint_states); it has {', '.join(found)}")
    t = joints["t"]
    aero = streams["/aero/coefficients"]
    if aero["t"].size == 0:  # a recording of the joint states alone
        aero = {"t": t, "position": np.full((t.size, 2), np.nan),
                "velocity": np.full((t.size, 2), np.nan), "effort": np.full((t.size, 2), np.nan)}
    pitch = streams["/pitch/applied"]
    # align the streams on the joint-state stamps (the rig stamps all three alike)
    ia = _align(aero["t"], t)
    metadata = read_metadata(p)
    raw = metadata.get(CONFIG_METADATA, {}).get("values")
    config = config_from_values(json.loads(raw)) if raw else None
    omega = config.operating.omega_radps if config else 0.0
    if omega_cmds:  # the law in force at the end of the run
        omega = omega_cmds[-1]
    n = aero["position"].shape[1] - 1
    theta = (pitch["position"][_align(pitch["t"], t), 0] if pitch["t"].size
             else np.full(t.size, np.nan))
    return Recording(
        t=t, beta=joints["position"][:, 0], phi=joints["position"][:, 1],
        beta_dot=joints["velocity"][:, 0], phi_dot=joints["velocity"][:, 1],
        alpha=aero["position"][ia, :n], cl=aero["velocity"][ia, :n], cm=aero["effort"][ia, :n],
        theta_con=theta, config=config, omega_radps=omega,
        diverged="diverged_at_s" in metadata.get("blade_rig_events", {}),
        commanded=commanded, source=str(p),
    )


def _align(ts: FloatArray, t: FloatArray) -> slice | npt.NDArray[np.intp]:
    """Indices of ``ts`` at the stamps ``t``: a plain slice (no copy) when they coincide."""
    if ts.size == t.size and np.array_equal(ts, t):
        return slice(None)
    idx: npt.NDArray[np.intp] = np.searchsorted(ts, t).clip(0, ts.size - 1)
    return idx


_JOINT_TOPICS = ("/joint_states", "/aero/coefficients", "/pitch/applied")


class _Stream:
    """One JointState topic's columns, preallocated from the bag's message counts."""

    def __init__(self, count: int) -> None:
        self.count = count
        self.filled = 0
        self.cols: dict[str, FloatArray] = {}

    def add(self, part: dict[str, FloatArray]) -> None:
        n = part["t"].size
        if not self.cols:
            self.cols = {k: np.empty((self.count, *v.shape[1:])) for k, v in part.items()}
        if self.filled + n > self.count:
            raise BagError("the bag holds more messages than its summary says")
        for k, v in part.items():
            self.cols[k][self.filled:self.filled + n] = v
        self.filled += n

    def arrays(self) -> dict[str, FloatArray]:
        if not self.cols:
            return {"t": np.empty(0), "position": np.empty((0, 1))}
        cols = {k: v[:self.filled] for k, v in self.cols.items()}
        if np.all(np.diff(cols["t"]) >= 0):
            return cols
        order = np.argsort(cols["t"], kind="stable")
        return {k: v[order] for k, v in cols.items()}


def _read_streams(
    path: Path,
) -> tuple[dict[str, dict[str, FloatArray]], list[float], bool]:
    """Decode the rig's JointState topics chunk by chunk into preallocated columns, and the
    Ω commands."""
    omega: list[float] = []
    file = find_mcap(path)
    try:
        counts = message_counts(file)
        commanded = counts.get("/pitch_command", 0) > 0
        streams = {t: _Stream(counts.get(t, 0)) for t in _JOINT_TOPICS}
        for batch in iter_batches(file, (*_JOINT_TOPICS, "/swashplate")):
            if batch.topic == "/swashplate":
                rows = batch.rows if isinstance(batch.rows, list) else [
                    r.tobytes() for r in batch.rows]
                omega += [float(decode(r, batch.msgtype).data[2]) for r in rows]  # type: ignore[attr-defined]
            else:
                streams[batch.topic].add(decode_joint_states(batch.rows))
    except READ_ERRORS as exc:
        raise BagError(f"{file} is damaged or truncated ({type(exc).__name__}: {exc}); "
                       f"try 'blade-rig bag repair {path}'") from None
    return {t: s.arrays() for t, s in streams.items()}, omega, commanded


def _topics_of(path: Path) -> set[str]:
    return {m.topic for m in iter_messages(path)}


