"""Named sets of ONERA constants (MODEL.md §4, D6), selectable by one option.

The paper does not list its ONERA coefficients, so every set is a choice with a source and a
confidence. A set gives *every* ``onera.*`` parameter: choosing one replaces whatever a
parameters file says about them, and explicit ``--set`` / ``-p`` values still win over it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from blade_rig_sim.errors import InputError
from blade_rig_sim.model.params import PARAMETERS

__all__ = ["ONERA_KEYS", "ONERA_SETS", "OneraSet", "onera_set"]


ONERA_KEYS = tuple(k for k in PARAMETERS if k.startswith("onera."))


@dataclass(frozen=True)
class OneraSet:
    """A named set of ONERA constants: what it changes, where it comes from, how sure it is."""

    name: str
    source: str
    confidence: str
    changes: Mapping[str, float] = field(default_factory=dict)  # against MODEL.md's defaults

    def values(self) -> dict[str, float]:
        """Every ``onera.*`` parameter of this set (flat keys)."""
        out = {k: float(PARAMETERS[k].default) for k in ONERA_KEYS}
        out.update(self.changes)
        return out


#: The named ONERA sets, by name.
ONERA_SETS: dict[str, OneraSet] = {s.name: s for s in (
    OneraSet(
        "default",
        "MODEL.md D6: lift λ_l = 0.17, α_l = 0.53 (Petot & Dat; Peters 1985); stall law "
        "√r = 0.2 + 0.1ΔC², a = 0.25 + 0.1ΔC², e_P = −0.6ΔC² (Petot/Peters NACA 0012); moment "
        "σ_m = −π/4, λ_m = 0.17, α_m = 0.53 by analogy with lift",
        "lift constants medium-high; √r law confirmed by the paper's 34 Hz at 28°; a law medium; "
        "e2 = −0.6 medium-low; moment constants low (the paper's are unknown)"),
    OneraSet(
        "calibrated",
        "the best variant of the C1 calibration (`blade-rig paper --sensitivity`, "
        "docs/paper-full/sensitivity.json): closest to the paper's C1 amplitudes while case C "
        "keeps its LCO onset above case A's (C2)",
        "fitted to one claim (C1) on a 9 × 6 × 3 grid; not independent evidence of the "
        "paper's values",
        {"onera.sigma_m": -0.2945, "onera.alpha_m": 0.624}),
    OneraSet(
        "petot-e2",
        "e2 = −0.07, the value that published ONERA re-implementations attribute to Petot "
        "1984 (NASA TM-88917, App. B) beside the same √r0 = 0.2, r2 = 0.1, a0 = 0.25, a2 = 0.1 "
        "(MODEL.md §4)",
        "second-hand: the primary source was not available to check; against −0.6 of the "
        "default, whose source is equally indirect",
        {"onera.e2": -0.07}),
)}


def onera_set(name: str) -> OneraSet:
    """The set called ``name``, or :class:`~blade_rig_sim.errors.InputError` naming the sets.

    Parameters
    ----------
    name : str
        A key of :data:`ONERA_SETS`.
    """
    found = ONERA_SETS.get(name)
    if found is None:
        raise InputError(f"unknown ONERA set {name!r}; sets are {', '.join(ONERA_SETS)}")
    return found
