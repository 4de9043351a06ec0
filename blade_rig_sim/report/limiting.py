"""Claim B3: whether stall limits the amplitude above the case-B flutter boundary.

The study of the stall-law variants, its table and its conclusion, each sentence from the bands it
states.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from blade_rig_sim.model.onera_sets import ONERA_SETS
from blade_rig_sim.model.params import PARAMETERS
from blade_rig_sim.model.presets import UNFORCED
from blade_rig_sim.report import figures
from blade_rig_sim.report.collect import DEG, MOVING, Report
from blade_rig_sim.report.refine import product
from blade_rig_sim.report.sweeps import SweepJob

__all__ = ["STALL_ONSET_DEG", "STALL_VARIANTS", "limiting", "limiting_conclusion"]


#: Variants of the limiting-mechanism study: (label, changes). The terms of the stall equations
#: (7), where the paper's hysteretic damping would come from (MODEL.md §4), then what they act
#: on: the moment's stall deficit (the C_ms cubic, D4) and its circulatory constants.
STALL_VARIANTS: tuple[tuple[str, dict[str, float]], ...] = (
    ("this set", {}),
    ("e2 = 0", {"onera.e2": 0.0}),
    ("e2 sign reversed", {"onera.e2": 0.6}),
    ("a2 × 10", {"onera.a2": 1.0}),
    ("r2 = 0", {"onera.r2": 0.0}),
    ("moment stall × 4 (b1, b2)", {k: 4 * float(PARAMETERS[k].default)
                                   for k in ("airfoil.b1", "airfoil.b2")}),
    ("σ_m, α_m calibrated", dict(ONERA_SETS["calibrated"].changes)),
)
#: The tip strip's lift stalls beyond this ``|α|`` (eq. 23: the deficit starts at 10°).
STALL_ONSET_DEG = 10.0


def limiting(rep: Report) -> None:
    """Claim B3: whether stall limits the amplitude above the case-B flutter boundary.

    The study of the stall-law variants, its table and its conclusion, each sentence from the bands
    it states.

    Case B unforced at three θ0 from a small and a large disturbance, over U across the
    boundary, for the report's constants and for the stall-law variants of STALL_VARIANTS.

    Parameters
    ----------
    rep : Report
        The report being built.
    """
    thetas = (0.0, 8.0, 12.0)
    speeds = np.arange(14.0, 34.01, 2.0 if rep.quick else 0.5)
    ics = (0.01, 0.1)
    grid = product(theta0_deg=thetas, U=speeds, phi0=ics)
    jobs = [SweepJob.of(rep.preset("B", **{**UNFORCED, **changes}), duration_s=40.0,
                        transient_s=30.0, airspeed_mps=grid["U"],
                        theta0_rad=np.radians(grid["theta0_deg"]), phi=grid["phi0"])
            for _, changes in STALL_VARIANTS]
    shape = (len(thetas), speeds.size, len(ics))
    bands: dict[str, dict[str, list[float]]] = {}
    #: per variant: the largest μ and whether a run diverged, per θ0 and U
    drawn: dict[str, tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]] = {}
    for (label, _), res in zip(STALL_VARIANTS, rep.sweeps(jobs), strict=True):
        diverged = res.diverged.reshape(shape)
        osc = ((~res.diverged) & (res.mu_pp > MOVING)).reshape(shape)
        amp = np.where(res.diverged, np.nan, res.mu).reshape(shape)
        bands[label] = {}
        for k, theta0 in enumerate(thetas):
            unstable = (diverged[k] | osc[k]).any(axis=1)
            bounded = osc[k].all(axis=1)  # an LCO from both disturbances
            u_b = speeds[unstable].min(initial=np.inf)
            lco_speeds = speeds[bounded & (speeds >= u_b)]
            bands[label][f"theta0_{theta0:g}"] = [float(u_b), float(lco_speeds.max())
                                                  if lco_speeds.size else math.nan]
        drawn[label] = (np.fmax.reduce(amp, axis=2), np.any(diverged, axis=2))
    rep.figure("limiting_case_b", "Case B above its flutter boundary: bounded or divergent, by "
               "stall law", figures.limiting(speeds, thetas, drawn),
               f"{speeds.size} speeds × {len(thetas)} θ0 × φ(0) = 0.01, 0.1; 40 s runs, the last "
               "10 s judged; per variant")
    ours = bands["this set"]
    limited = {t: not math.isnan(b[1]) for t, b in ours.items()}
    stalled = {}  # where every run diverges: how long the tip was stalled before it did
    for theta0, (key, (u_b, _)) in zip(thetas, ours.items(), strict=True):
        if limited[key] or not math.isfinite(u_b):
            continue
        rec = rep.trajectory("B", 40.0, airspeed_mps=u_b + 0.5, initial__phi_rad=0.01,
                             **{**UNFORCED, "theta0_deg": theta0})
        tip = np.abs(rec.alpha[:, -1]) * DEG
        stalled[key] = {"airspeed_mps": u_b + 0.5, "diverged_at_s": float(rec.t[-1])
                        if rec.diverged else math.nan, "tip_alpha_max_deg": float(tip.max()),
                        "tip_stalled_s": float(np.sum(tip > STALL_ONSET_DEG)
                                                * np.mean(np.diff(rec.t)))}
    helps = [label for label, b in bands.items() if label != "this set" and any(
        not math.isnan(x[1]) and not x[1] <= ours[t][1] for t, x in b.items())]
    rep.claim("B3", "cases B, C: stall adds hysteretic damping, so LCOs exist near the flutter "
              "boundary (case B, above it)", any(limited.values()),
              "[U_boundary, last speed with a bounded LCO from both disturbances] per θ0; "
              + ("variants that bound LCOs where this set does not, or further above "
                 "the boundary: " + ", ".join(helps) if helps else
                 "no variant bounds LCOs further above the boundary than this set"),
              bands=bands, stalled_before_divergence=stalled)
    rep.sections.append("\n".join([
        "## The limiting mechanism (case B above its flutter boundary)", "",
        "Per stall-law variant and θ0: the lowest unstable speed and the highest speed at or "
        "above it where both disturbances (φ(0) = 0.01, 0.1) end in a bounded oscillation "
        f"(μ_pp > {MOVING:g}); — when every unstable run diverges.", "",
        "| variant | " + " | ".join(f"θ0 = {t:g}°" for t in thetas) + " |",
        "|---|" + "---|" * len(thetas),
        *(f"| {label} | " + " | ".join(
            f"{b[0]:g} → {'—' if math.isnan(b[1]) else f'{b[1]:g}'}" for b in band.values())
          + " |" for label, band in bands.items()), "",
        *(f"At θ0 = {k.removeprefix('theta0_')}°, U = {s['airspeed_mps']:g} m/s from φ(0) = "
          f"0.01 the tip is stalled (|α| > {STALL_ONSET_DEG:g}°) for {s['tip_stalled_s']:.2f} s "
          f"before the run diverges at {s['diverged_at_s']:.1f} s (|α| up to "
          f"{s['tip_alpha_max_deg']:.0f}°): stall acts there, and does not bound the motion."
          for k, s in stalled.items()), "",
        *limiting_conclusion(limited, helps)]))


def limiting_conclusion(limited: dict[str, bool], helps: list[str]) -> list[str]:
    """The section's conclusion, from what its bands show.

    A model change that bounds the motion changes the sentence too, never leaving fixed text to
    contradict the table.

    Parameters
    ----------
    limited : dict
        By variant, whether stall bounded the motion above the boundary.
    helps : list of str
        The variants that bound it further than the set's own.
    """
    unbounded = [key.removeprefix("theta0_") + "°" for key, ok in limited.items() if not ok]
    if not unbounded:
        return ["With this set every θ0 of the table has a bounded oscillation above its "
                "flutter boundary.", ""]
    where = ", ".join(unbounded)
    if helps:
        return [f"At θ0 = {where} every unstable run of this set diverges; "
                f"{', '.join(helps)} bound the motion where this set does not, or further above "
                "the boundary (the table).", ""]
    others = "; ".join(label for label, _ in STALL_VARIANTS if label != "this set")
    return [f"Where every run diverges (θ0 = {where}), the flutter grows from φ(0) = 0.01 to "
            "stall within about a second and the pitch then runs away in a few cycles. None of "
            f"the stall-law variants of the table ({others}) changes that. A limit there would "
            "need the stalled aerodynamics to take energy out of the pitch motion at these "
            "amplitudes: a moment-stall loop traversed with positive damping (the C_ms curve "
            "beyond 13° and its lag, eq. 24 and eq. 7 for z = m). That is an inference from "
            "what does not work; our Table-2 moment curve with the Petot e law does not give "
            "it.", ""]
