"""A recorded run: time, states, their derivatives and the per-step outputs, all labelled.

A :class:`Trajectory` is saved to and loaded from npz.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from blade_rig_sim.files import atomic_output
from blade_rig_sim.model.params import SimConfig, config_from_values
from blade_rig_sim.stepping.protocol import FloatArray

__all__ = ["Trajectory"]


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """A recorded run: time, states, their derivatives and the per-step outputs."""

    t: FloatArray
    states: FloatArray
    derivs: FloatArray
    outputs: FloatArray
    state_labels: tuple[str, ...]
    output_labels: tuple[str, ...]
    config: SimConfig
    diverged_at: float | None = None
    meta: dict[str, object] = field(default_factory=dict)

    def state(self, label: str) -> FloatArray:
        """One state over time, by label (``state_labels``; rad, rad/s, or dimensionless).

        Parameters
        ----------
        label : str
            The state's name.
        """
        return self.states[:, self.state_labels.index(label)]

    @property
    def beta(self) -> FloatArray:
        """β, the flap angle [rad], at every step."""
        return self.state("beta")

    @property
    def phi(self) -> FloatArray:
        """φ, the elastic pitch [rad], at every step."""
        return self.state("phi")

    @property
    def phi_dot(self) -> FloatArray:
        """φ', the pitch rate [rad/s], at every step."""
        return self.state("phi_dot")

    def output(self, label: str) -> FloatArray:
        """One output over time, by label (``output_labels``: α_i [rad], C_l,i, C_m,i, …).

        Parameters
        ----------
        label : str
            The output's name.
        """
        return self.outputs[:, self.output_labels.index(label)]

    def save_npz(self, path: str | Path) -> Path:
        """Write time, all states, derivatives, outputs (α, C_l, C_m …) and the parameters.

        Parameters
        ----------
        path : str or Path
            The file.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        cols: dict[str, object] = {"t": self.t}
        cols.update({name: self.states[:, i] for i, name in enumerate(self.state_labels)})
        cols.update({name: self.outputs[:, i] for i, name in enumerate(self.output_labels)})
        with atomic_output(path) as tmp:
            np.savez_compressed(
                tmp,
                **cols,  # type: ignore[arg-type]
                states=self.states,
                derivs=self.derivs,
                outputs=self.outputs,
                state_labels=np.array(self.state_labels),
                output_labels=np.array(self.output_labels),
                parameters=np.array(json.dumps(dict(self.config.values), sort_keys=True)),
                diverged_at=np.array(np.nan if self.diverged_at is None else self.diverged_at),
            )
        return path

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        """A trajectory saved by :meth:`save_npz`, its configuration rebuilt and validated.

        Parameters
        ----------
        path : str or Path
            The file.
        """
        with np.load(path, allow_pickle=False) as z:
            config = config_from_values(json.loads(str(z["parameters"])))
            div = float(z["diverged_at"])
            return cls(
                t=z["t"], states=z["states"], derivs=z["derivs"], outputs=z["outputs"],
                state_labels=tuple(str(s) for s in z["state_labels"]),
                output_labels=tuple(str(s) for s in z["output_labels"]),
                config=config, diverged_at=None if math.isnan(div) else div,
            )
